//! Stretching energy of one rod edge, DOFs `(x0, x1) ∈ R⁶` (sheet §1.5, §2.6, §3).
//!
//! `E_s = ½ k_s (ℓ/ℓ̄ − 1)² ℓ̄`, `e = x1 − x0`, `ℓ = |e|`, `t = e/ℓ`. `k_s = EA` is a force.
//! Frame-free: valid at any configuration (no base-point restriction).

use nalgebra::{Matrix3, SMatrix, SVector, Vector2, Vector3};

/// Stretch parameters of one edge: axial stiffness `ks = EA` and rest length `ℓ̄`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StretchParams {
    /// Axial stiffness `k_s = EA` (a force).
    pub ks: f64,
    /// Rest length `ℓ̄`.
    pub rest_len: f64,
}

/// `E_s = ½ k_s (ℓ/ℓ̄ − 1)² ℓ̄` (sheet §1.5).
pub fn energy(p: &StretchParams, x0: &Vector3<f64>, x1: &Vector3<f64>) -> f64 {
    let s = (x1 - x0).norm() / p.rest_len - 1.0;
    0.5 * p.ks * s * s * p.rest_len
}

/// Gradient in `(x0, x1)`: `∇_e E_s = k_s (ℓ/ℓ̄ − 1) t`, `∇_{x0} = −∇_e`, `∇_{x1} = ∇_e`
/// (sheet §2.6).
pub fn gradient(p: &StretchParams, x0: &Vector3<f64>, x1: &Vector3<f64>) -> SVector<f64, 6> {
    let e = x1 - x0;
    let l = e.norm();
    let ge = (e / l) * (p.ks * (l / p.rest_len - 1.0));
    let mut g = SVector::<f64, 6>::zeros();
    g.fixed_rows_mut::<3>(0).copy_from(&(-ge));
    g.fixed_rows_mut::<3>(3).copy_from(&ge);
    g
}

/// Hessian (sheet §2.6): `H_ee = (k_s/ℓ̄) t tᵀ + k_s (1/ℓ̄ − 1/ℓ)(I − t tᵀ)` — the second term is
/// the geometric stiffness (needed for Euler buckling) — and the vertex blocks are
/// `[[H, −H], [−H, H]]`. Exactly symmetric.
pub fn hessian(p: &StretchParams, x0: &Vector3<f64>, x1: &Vector3<f64>) -> SMatrix<f64, 6, 6> {
    let e = x1 - x0;
    let l = e.norm();
    let t = e / l;
    let tt = t * t.transpose();
    let h = tt * (p.ks / p.rest_len)
        + (Matrix3::identity() - tt) * (p.ks * (1.0 / p.rest_len - 1.0 / l));
    let h = (h + h.transpose()) * 0.5;
    let mut out = SMatrix::<f64, 6, 6>::zeros();
    out.fixed_view_mut::<3, 3>(0, 0).copy_from(&h);
    out.fixed_view_mut::<3, 3>(3, 3).copy_from(&h);
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-h));
    out.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-h));
    out
}

/// Mixed derivative `∂(∇_{x0}E, ∇_{x1}E)/∂(r0x, r0y, r1x, r1y)` with the rest length taken from
/// the planar rest vertices, `ℓ̄ = |r1 − r0|` (rest vertex = `(r.x, r.y, 0)`), sheet §3:
///
/// `∂∇_e E_s/∂ē = M = −k_s (ℓ/ℓ̄²) t t̄ᵀ` and the vertex blocks are `[[M, −M], [−M, M]]`
/// (restricted to the in-plane columns of `t̄`).
///
/// `p.rest_len` is **not used** (ℓ̄ is recomputed from `r0, r1`; pass consistent data).
pub fn d_gradient_d_rest(
    p: &StretchParams,
    x0: &Vector3<f64>,
    x1: &Vector3<f64>,
    r0: &Vector2<f64>,
    r1: &Vector2<f64>,
) -> SMatrix<f64, 6, 4> {
    let e = x1 - x0;
    let l = e.norm();
    let t = e / l;
    let eb = r1 - r0;
    let lb = eb.norm();
    let tb = eb / lb;
    let m: SMatrix<f64, 3, 2> = t * tb.transpose() * (-p.ks * l / (lb * lb));
    let mut out = SMatrix::<f64, 6, 4>::zeros();
    out.fixed_view_mut::<3, 2>(0, 0).copy_from(&m);
    out.fixed_view_mut::<3, 2>(3, 2).copy_from(&m);
    out.fixed_view_mut::<3, 2>(0, 2).copy_from(&(-m));
    out.fixed_view_mut::<3, 2>(3, 0).copy_from(&(-m));
    out
}

/// `∂∇E_s/∂k_s = ∇E_s / k_s = (ℓ/ℓ̄ − 1)(−t, t)` (sheet §3 stiffness derivatives; computed
/// directly, so `k_s = 0` is fine).
pub fn d_gradient_d_ks(p: &StretchParams, x0: &Vector3<f64>, x1: &Vector3<f64>) -> SVector<f64, 6> {
    gradient(
        &StretchParams {
            ks: 1.0,
            rest_len: p.rest_len,
        },
        x0,
        x1,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::testutil_rod::*;

    fn split(y: &SVector<f64, 6>) -> (Vector3<f64>, Vector3<f64>) {
        (
            y.fixed_rows::<3>(0).into_owned(),
            y.fixed_rows::<3>(3).into_owned(),
        )
    }

    #[test]
    fn stretch_fd() {
        let mut rng = Rng::new(11);
        let (mut wg, mut wh, mut wr, mut wk) = (
            Worst::new("stretch gradient"),
            Worst::new("stretch Hessian (FD of gradient)"),
            Worst::new("stretch d_gradient_d_rest"),
            Worst::new("stretch d_gradient_d_ks"),
        );
        let mut wh2 = Worst::new("stretch Hessian (energy 2nd diff)");
        for _ in 0..25 {
            let x0 = rng.vec3();
            let x1 = x0 + rng.unit() * rng.range(0.5, 1.5);
            let r0 = nalgebra::Vector2::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
            let ang = rng.range(0.0, std::f64::consts::TAU);
            let r1 = r0 + nalgebra::Vector2::new(ang.cos(), ang.sin()) * rng.range(0.5, 1.5);
            let p = StretchParams {
                ks: rng.range(0.5, 100.0),
                rest_len: (r1 - r0).norm(),
            };
            let mut y = SVector::<f64, 6>::zeros();
            y.fixed_rows_mut::<3>(0).copy_from(&x0);
            y.fixed_rows_mut::<3>(3).copy_from(&x1);
            let f = |y: &SVector<f64, 6>| {
                let (a, b) = split(y);
                energy(&p, &a, &b)
            };
            let gf = |y: &SVector<f64, 6>| {
                let (a, b) = split(y);
                gradient(&p, &a, &b)
            };
            let g = gradient(&p, &x0, &x1);
            let h = hessian(&p, &x0, &x1);
            assert_eq!(h, h.transpose());
            wg.add(fd_gradient_best(&f, &y, &g, &HS_GRAD));
            wh.add(fd_jacobian_best(&gf, &y, &h, &HS_GRAD));
            wh2.add(fd_hessian_best(&f, &y, &h, &HS_HESS));
            let rv = nalgebra::Vector4::new(r0.x, r0.y, r1.x, r1.y);
            let gr = |rv: &nalgebra::Vector4<f64>| {
                let a = nalgebra::Vector2::new(rv[0], rv[1]);
                let b = nalgebra::Vector2::new(rv[2], rv[3]);
                gradient(
                    &StretchParams {
                        ks: p.ks,
                        rest_len: (b - a).norm(),
                    },
                    &x0,
                    &x1,
                )
            };
            wr.add(fd_jacobian_best(
                &gr,
                &rv,
                &d_gradient_d_rest(&p, &x0, &x1, &r0, &r1),
                &HS_GRAD,
            ));
            let gk = |k: &nalgebra::Vector1<f64>| {
                gradient(
                    &StretchParams {
                        ks: k[0],
                        rest_len: p.rest_len,
                    },
                    &x0,
                    &x1,
                )
            };
            let dk: SMatrix<f64, 6, 1> = d_gradient_d_ks(&p, &x0, &x1);
            wk.add(fd_jacobian_best(
                &gk,
                &nalgebra::Vector1::new(p.ks),
                &dk,
                &HS_GRAD,
            ));
            // invariance
            let q = crate::model::frames::exp_so3(&(rng.vec3() * 3.0));
            let c = rng.vec3() * 5.0;
            let e0 = energy(&p, &x0, &x1);
            let e1 = energy(&p, &(q * x0 + c), &(q * x1 + c));
            assert!((e0 - e1).abs() <= 1e-12 * e0.abs().max(1e-300) + 1e-300);
        }
        wg.check(1e-6);
        wh.check(1e-6);
        wh2.check(1e-6);
        wr.check(1e-6);
        wk.check(1e-6);
    }
}
