//! Test helpers of the fabric terms: random geometry and finite-difference checks (the PRNG
//! is the one of `testutil_rod`).

use nalgebra::{Matrix2, Matrix3, SMatrix, SVector, Unit, UnitQuaternion, Vector2, Vector3};

pub use super::testutil_rod::{fd_gradient_at, fd_jacobian_at, Rng};

pub fn random_rotation(rng: &mut Rng) -> Matrix3<f64> {
    let axis = Unit::new_normalize(rng.unit());
    let angle = rng.range(-std::f64::consts::PI, std::f64::consts::PI);
    UnitQuaternion::from_axis_angle(&axis, angle)
        .to_rotation_matrix()
        .into_inner()
}

pub fn rot2(a: f64) -> Matrix2<f64> {
    let (s, c) = a.sin_cos();
    Matrix2::new(c, -s, s, c)
}

pub fn min_angle(p: &[Vector2<f64>; 3]) -> f64 {
    let mut m = f64::INFINITY;
    for i in 0..3 {
        let a = p[(i + 1) % 3] - p[i];
        let b = p[(i + 2) % 3] - p[i];
        let ang = (a.x * b.y - a.y * b.x).abs().atan2(a.dot(&b));
        m = m.min(ang);
    }
    m
}

/// Random rest triangle, all angles ≥ 15°, size ~0.5–2, random position, either orientation.
pub fn random_rest_triangle(rng: &mut Rng) -> [Vector2<f64>; 3] {
    loop {
        let s = rng.range(0.5, 2.0);
        let o = Vector2::new(rng.range(-3.0, 3.0), rng.range(-3.0, 3.0));
        let p = [0, 1, 2].map(|_| o + s * Vector2::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)));
        if min_angle(&p) >= 15f64.to_radians() {
            return p;
        }
    }
}

pub fn stack6(r: &[Vector2<f64>; 3]) -> SVector<f64, 6> {
    SVector::<f64, 6>::from_iterator(r.iter().flat_map(|v| [v.x, v.y]))
}
pub fn unstack6(v: &SVector<f64, 6>) -> [Vector2<f64>; 3] {
    [0, 1, 2].map(|i| Vector2::new(v[2 * i], v[2 * i + 1]))
}
pub fn unstack9(v: &SVector<f64, 9>) -> [Vector3<f64>; 3] {
    [0, 1, 2].map(|i| Vector3::new(v[3 * i], v[3 * i + 1], v[3 * i + 2]))
}
pub fn stack9v(x: &[Vector3<f64>; 3]) -> SVector<f64, 9> {
    SVector::<f64, 9>::from_iterator(x.iter().flat_map(|v| [v.x, v.y, v.z]))
}
pub fn stack12(x: &[Vector3<f64>; 4]) -> SVector<f64, 12> {
    SVector::<f64, 12>::from_iterator(x.iter().flat_map(|v| [v.x, v.y, v.z]))
}
pub fn unstack12(v: &SVector<f64, 12>) -> [Vector3<f64>; 4] {
    [0, 1, 2, 3].map(|i| Vector3::new(v[3 * i], v[3 * i + 1], v[3 * i + 2]))
}
pub fn stack8(r: &[Vector2<f64>; 4]) -> SVector<f64, 8> {
    SVector::<f64, 8>::from_iterator(r.iter().flat_map(|v| [v.x, v.y]))
}
pub fn unstack8(v: &SVector<f64, 8>) -> [Vector2<f64>; 4] {
    [0, 1, 2, 3].map(|i| Vector2::new(v[2 * i], v[2 * i + 1]))
}

pub const HS: [f64; 5] = [1e-3, 1e-4, 1e-5, 1e-6, 1e-7];

/// Central-difference gradient check over `HS`: (best error relative to `scale`, normally
/// ‖g‖, and the index of that step in `HS`, for `report`'s histogram).
pub fn fd_gradient_best_index<const N: usize>(
    e: &dyn Fn(&SVector<f64, N>) -> f64,
    x: &SVector<f64, N>,
    g: &SVector<f64, N>,
    scale: f64,
) -> (f64, usize) {
    let mut best = (f64::INFINITY, 0);
    for (hi, &h) in HS.iter().enumerate() {
        let err = (fd_gradient_at(e, x, h) - g).norm() / scale;
        if err < best.0 {
            best = (err, hi);
        }
    }
    best
}

/// Central-difference Jacobian check over `HS`: (best relative Frobenius error, index of
/// that step in `HS`).
pub fn fd_jacobian_best_index<const N: usize, const M: usize>(
    f: &dyn Fn(&SVector<f64, M>) -> SVector<f64, N>,
    x: &SVector<f64, M>,
    j: &SMatrix<f64, N, M>,
) -> (f64, usize) {
    let scale = j.norm();
    let mut best = (f64::INFINITY, 0);
    for (hi, &h) in HS.iter().enumerate() {
        let err = (fd_jacobian_at(f, x, h) - j).norm() / scale;
        if err < best.0 {
            best = (err, hi);
        }
    }
    best
}

/// max(‖Σ g_a‖, ‖Σ x_a × g_a‖ / L) / ‖g‖ with L = max ‖x_a‖: zero iff g ⟂ rigid modes.
pub fn rigid_mode_residual<const K: usize, const N: usize>(
    x: &[Vector3<f64>; K],
    g: &SVector<f64, N>,
) -> f64 {
    assert_eq!(3 * K, N);
    let mut t = Vector3::zeros();
    let mut r = Vector3::zeros();
    let mut l: f64 = 0.0;
    for a in 0..K {
        let ga = Vector3::new(g[3 * a], g[3 * a + 1], g[3 * a + 2]);
        t += ga;
        r += x[a].cross(&ga);
        l = l.max(x[a].norm());
    }
    (t.norm()).max(r.norm() / l) / g.norm()
}

pub fn report(name: &str, worst: f64, hist: &[usize; 5]) {
    let mut s = String::new();
    for (i, h) in HS.iter().enumerate() {
        if hist[i] > 0 {
            s += &format!(" h={h:.0e}:{}", hist[i]);
        }
    }
    println!(
        "{name}: worst (over configs) of best-h relative FD error = {worst:.2e}; best h counts:{s}"
    );
}
