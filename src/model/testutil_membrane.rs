//! Test helpers: deterministic xorshift PRNG, random geometry, finite-difference checks.

use nalgebra::{Matrix2, Matrix3, SMatrix, SVector, Unit, UnitQuaternion, Vector2, Vector3};

/// xorshift64* (Vigna 2016); deterministic, no dependencies.
pub struct XorShift(u64);

impl XorShift {
    pub fn new(seed: u64) -> Self {
        XorShift(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    /// uniform in [0, 1)
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }
    pub fn unit3(&mut self) -> Vector3<f64> {
        loop {
            let v = Vector3::new(
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
            );
            let n = v.norm();
            if n > 0.1 && n <= 1.0 {
                return v / n;
            }
        }
    }
}

pub fn random_rotation(rng: &mut XorShift) -> Matrix3<f64> {
    let axis = Unit::new_normalize(rng.unit3());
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
pub fn random_rest_triangle(rng: &mut XorShift) -> [Vector2<f64>; 3] {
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

/// Central-difference gradient check; returns (best relative error over HS, index of best h).
/// Relative to `scale` (normally ‖g‖).
pub fn best_fd_gradient<const N: usize>(
    e: &dyn Fn(&SVector<f64, N>) -> f64,
    x: &SVector<f64, N>,
    g: &SVector<f64, N>,
    scale: f64,
) -> (f64, usize) {
    let mut best = (f64::INFINITY, 0);
    for (hi, &h) in HS.iter().enumerate() {
        let mut fd = SVector::<f64, N>::zeros();
        for i in 0..N {
            let mut xp = *x;
            let mut xm = *x;
            xp[i] += h;
            xm[i] -= h;
            fd[i] = (e(&xp) - e(&xm)) / (2.0 * h);
        }
        let err = (fd - g).norm() / scale;
        if err < best.0 {
            best = (err, hi);
        }
    }
    best
}

/// Central-difference Jacobian check; relative Frobenius error, best over HS.
pub fn best_fd_jacobian<const N: usize, const M: usize>(
    f: &dyn Fn(&SVector<f64, M>) -> SVector<f64, N>,
    x: &SVector<f64, M>,
    j: &SMatrix<f64, N, M>,
) -> (f64, usize) {
    let scale = j.norm();
    let mut best = (f64::INFINITY, 0);
    for (hi, &h) in HS.iter().enumerate() {
        let mut fd = SMatrix::<f64, N, M>::zeros();
        for i in 0..M {
            let mut xp = *x;
            let mut xm = *x;
            xp[i] += h;
            xm[i] -= h;
            fd.set_column(i, &((f(&xp) - f(&xm)) / (2.0 * h)));
        }
        let err = (fd - j).norm() / scale;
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
