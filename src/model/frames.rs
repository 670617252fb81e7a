//! Frames, parallel transport, signed angles, rotations and the time-parallel reference-frame
//! bookkeeping of Discrete Elastic Rods.
//!
//! All formulas follow `reference/discrete-elastic-rods-derivatives.md` ("the sheet"):
//! §1.2 (transport, rotation, signed angle), §1.4 (reference twist, unwrapping) and §1.6
//! (time-parallel update, step limit). Convention: every reference frame is `(a1, a2, t)` with
//! **a2 = t × a1** (right-handed); only `a1` is stored.

use nalgebra::{Matrix3, Vector2, Vector3};

/// Cross-product matrix: `skew(v) * w = v × w`, i.e. `[v]×` of the sheet's notation section.
#[inline]
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Parallel transport (minimal rotation) of `v` from unit tangent `t` to unit tangent `t_new`
/// (sheet §1.2):
///
/// `P_t^{t'}(v) = c v + b × v + (b·v)/(1+c) b`,  with `b = t × t'`, `c = t·t'`.
///
/// No trigonometry; exact rotation for unit `t`, `t_new`; singular only at `t_new = −t`
/// (`c = −1`), which the step limit (§1.6 item 5) must exclude. `P(t, t, v) = v` up to round-off.
#[inline]
pub fn parallel_transport(
    t: &Vector3<f64>,
    t_new: &Vector3<f64>,
    v: &Vector3<f64>,
) -> Vector3<f64> {
    let b = t.cross(t_new);
    let c = t.dot(t_new);
    v * c + b.cross(v) + b * (b.dot(v) / (1.0 + c))
}

/// Transport a reference director `a1` (⟂ `t`) from `t` to `t_new` (sheet §1.2/§1.6 item 4) and
/// remove round-off drift: `a1' = normalize(P(a1) − (P(a1)·t') t')`.
///
/// In exact arithmetic the clean-up is the identity (P maps `t⊥` onto `t'⊥` isometrically); it
/// only keeps `|a1| = 1`, `a1 ⟂ t` from drifting over many accepted iterates. Every transport
/// in this crate (line-search energies, accept/update) goes through this one function, so
/// `E_{k+1}(z_{k+1}) = E_k(z_{k+1})` holds bit-for-bit. If `t_new == t` bitwise, `a1` is returned
/// unchanged (so the line-search energy at the base equals the base energy bit-for-bit).
#[inline]
pub fn transport_director(
    t: &Vector3<f64>,
    t_new: &Vector3<f64>,
    a1: &Vector3<f64>,
) -> Vector3<f64> {
    if t == t_new {
        return *a1;
    }
    let p = parallel_transport(t, t_new, a1);
    let p = p - t_new * p.dot(t_new);
    p / p.norm()
}

/// Signed angle from `u` to `v` about the unit axis `n` (`u, v ⟂ n`), sheet §1.2:
///
/// `φ(u, v; n) = atan2((u × v)·n, u·v) ∈ (−π, π]`. Accurate at every angle (no `acos`).
#[inline]
pub fn signed_angle(u: &Vector3<f64>, v: &Vector3<f64>, n: &Vector3<f64>) -> f64 {
    u.cross(v).dot(n).atan2(u.dot(v))
}

/// Rotation of `u` about the unit axis `n` by `angle` (Rodrigues, sheet §1.2):
///
/// `Rot_n(α) u = cos α u + sin α n × u + (1 − cos α)(n·u) n`.
#[inline]
pub fn rotate_about(n: &Vector3<f64>, angle: f64, u: &Vector3<f64>) -> Vector3<f64> {
    let (s, c) = angle.sin_cos();
    u * c + n.cross(u) * s + n * ((1.0 - c) * n.dot(u))
}

/// Rotation matrix `exp([w]×)` (Rodrigues' formula, used for the junction rotation
/// `R = exp([ω]×) R_prev` of sheet §4):
///
/// `exp([w]×) = I + (sin φ/φ)[w]× + ((1 − cos φ)/φ²)[w]×²`, `φ = |w|`;
/// for `φ < 1e-2` the coefficients use their Taylor series
/// `1 − φ²/6 + φ⁴/120` and `1/2 − φ²/24 + φ⁴/720` (truncation < 1e-16).
pub fn exp_so3(w: &Vector3<f64>) -> Matrix3<f64> {
    let p2 = w.norm_squared();
    let (a, b) = if p2 < 1e-4 {
        (
            1.0 - p2 / 6.0 + p2 * p2 / 120.0,
            0.5 - p2 / 24.0 + p2 * p2 / 720.0,
        )
    } else {
        let p = p2.sqrt();
        (p.sin() / p, (1.0 - p.cos()) / p2)
    };
    let k = skew(w);
    Matrix3::identity() + k * a + k * k * b
}

/// Angle between two tangents, `atan2(|t × t'|, t·t') ∈ [0, π]` (for the step limit, sheet §1.6
/// item 5: reject or shorten a step when it exceeds about π/4).
#[inline]
pub fn tangent_rotation(t: &Vector3<f64>, t_new: &Vector3<f64>) -> f64 {
    t.cross(t_new).norm().atan2(t.dot(t_new))
}

/// Raw unwrapping increment of a reference twist (sheet §1.4):
///
/// `u = Rot_{t1}(m_ref_old) P_{t0}^{t1}(a1_0)`,  increment `= φ(u, a1_1; t1) ∈ (−π, π]`.
///
/// Inputs are the **new** unit tangents `t0, t1` of the two consecutive edges (in stencil order:
/// edge i−1 then edge i) and their **new** (already transported) reference directors
/// `a1_0 ⟂ t0`, `a1_1 ⟂ t1`. The step limit (§1.6 item 5) wants `|increment| ≲ π/2`.
#[inline]
pub fn reference_twist_increment(
    m_ref_old: f64,
    t0: &Vector3<f64>,
    a1_0: &Vector3<f64>,
    t1: &Vector3<f64>,
    a1_1: &Vector3<f64>,
) -> f64 {
    let u = rotate_about(t1, m_ref_old, &parallel_transport(t0, t1, a1_0));
    signed_angle(&u, a1_1, t1)
}

/// Unwrapped reference twist (sheet §1.4):
///
/// `m_ref = m_ref_old + φ(Rot_{t1}(m_ref_old) P_{t0}^{t1}(a1_0), a1_1; t1)`.
///
/// The angle, about `t1`, from `P_{t0}^{t1}(a1_0)` to `a1_1`, as a real number **not reduced mod
/// 2π**, chosen as the representative closest to `m_ref_old`. Correct only if the true change
/// since `m_ref_old` is below π (hence the step limit). Arguments as in
/// [`reference_twist_increment`]. Initialise from the rest state with `m_ref_old = 0`.
#[inline]
pub fn unwrap_reference_twist(
    m_ref_old: f64,
    t0: &Vector3<f64>,
    a1_0: &Vector3<f64>,
    t1: &Vector3<f64>,
    a1_1: &Vector3<f64>,
) -> f64 {
    m_ref_old + reference_twist_increment(m_ref_old, t0, a1_0, t1, a1_1)
}

/// Time-parallel frame update of a whole rod on acceptance (sheet §1.6 item 4):
/// `a1^j ← P_{t^j_old}^{t^j_new}(a1^j)` (via [`transport_director`]) for every edge, then
/// `m_ref,i` unwrapped (§1.4) for every interior vertex. θ is left unchanged by the caller.
///
/// * `edges_old`, `edges_new`: edge vectors `e^j = x_{j+1} − x_j` (need not be unit), length n.
/// * `a1`: reference directors, length n, updated in place.
/// * `m_ref`: reference twists of the interior vertices, length n − 1; `m_ref[i-1]` belongs to
///   vertex i (between edges i−1 and i), updated in place.
///
/// Returns the largest raw unwrapping increment `|φ|` (step-limit check, §1.6 item 5:
/// should stay below about π/2). Panics if the slice lengths disagree.
pub fn update_frames(
    edges_old: &[Vector3<f64>],
    edges_new: &[Vector3<f64>],
    a1: &mut [Vector3<f64>],
    m_ref: &mut [f64],
) -> f64 {
    let n = edges_old.len();
    assert!(edges_new.len() == n && a1.len() == n && m_ref.len() + 1 == n.max(1));
    for j in 0..n {
        let to = edges_old[j].normalize();
        let tn = edges_new[j].normalize();
        a1[j] = transport_director(&to, &tn, &a1[j]);
    }
    let mut max_inc: f64 = 0.0;
    for i in 1..n {
        let t0 = edges_new[i - 1].normalize();
        let t1 = edges_new[i].normalize();
        let inc = reference_twist_increment(m_ref[i - 1], &t0, &a1[i - 1], &t1, &a1[i]);
        m_ref[i - 1] += inc;
        max_inc = max_inc.max(inc.abs());
    }
    max_inc
}

/// Largest tangent rotation `max_j atan2(|t^j × t'^j|, t^j·t'^j)` between two configurations,
/// given their edge vectors (sheet §1.6 item 5: reject or shorten a step above about π/4;
/// transport is singular at π).
pub fn max_tangent_rotation(edges_old: &[Vector3<f64>], edges_new: &[Vector3<f64>]) -> f64 {
    assert_eq!(edges_old.len(), edges_new.len());
    edges_old
        .iter()
        .zip(edges_new)
        .map(|(a, b)| tangent_rotation(&a.normalize(), &b.normalize()))
        .fold(0.0, f64::max)
}

/// Rest-state frame initialisation for a planar rod (sheet §1.4 and §3): with rest vertices
/// `r̄_k = (r_k.x, r_k.y, 0)`, `a1^j = d̄1^j = ẑ × t̄^j` (so `a2 = d̄2 = ẑ`), θ = 0 (caller), and
/// `m_ref,i` computed by [`unwrap_reference_twist`] from 0 — which gives `m̄_i = 0` (up to
/// round-off) for the planar rest rod.
///
/// `rest`: n+1 layout points; `a1`: n outputs; `m_ref`: n−1 outputs (`m_ref[i-1]` for vertex i).
pub fn init_frames_from_layout(rest: &[Vector2<f64>], a1: &mut [Vector3<f64>], m_ref: &mut [f64]) {
    let n = rest.len().saturating_sub(1);
    assert!(a1.len() == n && m_ref.len() + 1 == n.max(1));
    let z = Vector3::z();
    for j in 0..n {
        let t = planar_tangent(&rest[j], &rest[j + 1]);
        a1[j] = z.cross(&t);
    }
    for i in 1..n {
        let t0 = planar_tangent(&rest[i - 1], &rest[i]);
        let t1 = planar_tangent(&rest[i], &rest[i + 1]);
        m_ref[i - 1] = unwrap_reference_twist(0.0, &t0, &a1[i - 1], &t1, &a1[i]);
    }
}

/// Unit 3D tangent of the planar rest edge from `a` to `b` (z = 0).
#[inline]
pub fn planar_tangent(a: &Vector2<f64>, b: &Vector2<f64>) -> Vector3<f64> {
    let d = (b - a).normalize();
    Vector3::new(d.x, d.y, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::testutil_rod::*;
    use std::f64::consts::PI;

    #[test]
    fn transport_properties() {
        let mut rng = Rng::new(1);
        for _ in 0..200 {
            let t = rng.unit();
            let mut t2 = rng.unit();
            if t.dot(&t2) < -0.9 {
                t2 = -t2;
            }
            let v = rng.vec3();
            let p = parallel_transport(&t, &t2, &v);
            assert!((parallel_transport(&t, &t2, &t) - t2).norm() < 1e-14);
            assert!((p.norm() - v.norm()).abs() < 1e-13 * v.norm().max(1.0));
            // axis b = t × t' is fixed
            let b = t.cross(&t2);
            assert!((parallel_transport(&t, &t2, &b) - b).norm() < 1e-14);
            assert!((parallel_transport(&t, &t, &v) - v).norm() < 1e-15 * 4.0);
            assert_eq!(transport_director(&t, &t, &v), v);
            // rotate_about / signed_angle consistency
            let n = rng.unit();
            let u = rng.perp(&n);
            let a = rng.range(-3.1, 3.1);
            let w = rotate_about(&n, a, &u);
            assert!((signed_angle(&u, &w, &n) - a).abs() < 1e-13);
            // exp_so3 orthogonal and consistent with rotate_about
            let r = exp_so3(&(n * a));
            assert!((r * u - w).norm() < 1e-14);
            assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-14);
        }
        // small-angle series branch continuity
        let n = Vector3::new(0.3, -0.5, 0.8).normalize();
        for &p in &[1e-9, 1e-5, 9.99e-3, 1.001e-2, 0.1] {
            let w = n * p;
            let r = exp_so3(&w);
            let u = Vector3::new(1.0, 2.0, -0.5);
            assert!((r * u - rotate_about(&n, p, &u)).norm() < 1e-15 * 4.0);
        }
    }

    #[test]
    fn unwrap_tracks_winding() {
        // Twist the second director of a fixed pair of tangents by many small increments:
        // the unwrapped m_ref must follow the total angle, far beyond ±π.
        let mut rng = Rng::new(2);
        let t0 = rng.unit();
        let t1 = (t0 + rng.vec3() * 0.5).normalize();
        let a0 = rng.perp(&t0);
        let base = parallel_transport(&t0, &t1, &a0);
        let mut m = 2.0 * PI * 3.0; // offset by 2πk
        let mut total = 0.0;
        for _ in 0..100 {
            total += 0.3;
            let a1 = rotate_about(&t1, total, &base);
            m = unwrap_reference_twist(m, &t0, &a0, &t1, &a1);
            assert!((m - 6.0 * PI - total).abs() < 1e-11);
        }
    }
}
