//! Soap-film surface tension: `E = σ · area(x0, x1, x2)` (docs/DESIGN.md §3, `"model": "tension"`;
//! not in the paper). σ in N/mm, positions in mm, energy in N·mm.
//!
//! With `n = (x1 − x0) × (x2 − x0)`, area `A = ½|n|`, `n̂ = n/|n|`, and the edge opposite
//! vertex a (counter-clockwise) `e_a = x_{a+2} − x_{a+1}` (indices mod 3), one has
//! `∂n/∂x_a = [e_a]×`, hence `∂A/∂x_a = ½ n̂ × e_a`.
//!
//! **Degenerate triangles.** `A = ½|n|` is not differentiable where `n = 0` (a cone in the
//! transverse direction). When `|n| ≤ DEGENERATE_REL · (|e_0|² + |e_1|² + |e_2|²)` (in
//! particular for coincident or collinear vertices) the energy is returned as `σ·½|n|` (≈ 0)
//! and the gradient and Hessian as exact zeros: 0 is a valid subgradient of the area at its
//! minimum, and the true transverse curvature (∝ 1/|n|) is unbounded, so no finite Hessian is
//! "exact" there. Above the threshold the formulas are exact; the Hessian grows like 1/|n|
//! as a triangle approaches degeneracy. All returned values are finite for finite input.

use crate::model::frames::skew;
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// Relative threshold on `|n| / Σ|e|²` below which a triangle is treated as degenerate.
pub const DEGENERATE_REL: f64 = 1e-14;

#[inline]
fn normal_and_edges(
    x0: &Vector3<f64>,
    x1: &Vector3<f64>,
    x2: &Vector3<f64>,
) -> (Vector3<f64>, [Vector3<f64>; 3]) {
    let e = [x2 - x1, x0 - x2, x1 - x0];
    (e[2].cross(&(-e[1])), e)
}

#[inline]
fn is_degenerate(n: &Vector3<f64>, e: &[Vector3<f64>; 3]) -> bool {
    let scale = e[0].norm_squared() + e[1].norm_squared() + e[2].norm_squared();
    !(n.norm() > DEGENERATE_REL * scale)
}

/// Energy `E = σ · ½ |(x1 − x0) × (x2 − x0)|` (soap film, docs/DESIGN.md §3 `tension`).
pub fn energy(x0: &Vector3<f64>, x1: &Vector3<f64>, x2: &Vector3<f64>, sigma: f64) -> f64 {
    let (n, _) = normal_and_edges(x0, x1, x2);
    sigma * 0.5 * n.norm()
}

/// Exact gradient `∂E/∂x_a = σ · ½ n̂ × e_a`, `e_a = x_{a+2} − x_{a+1}` (edge opposite a,
/// counter-clockwise); from `δA = ½ n̂·δn` and `∂n/∂x_a = [e_a]×`.
/// Zero for a degenerate triangle (see module docs).
pub fn gradient(
    x0: &Vector3<f64>,
    x1: &Vector3<f64>,
    x2: &Vector3<f64>,
    sigma: f64,
) -> SVector<f64, 9> {
    let (n, e) = normal_and_edges(x0, x1, x2);
    let mut g = SVector::<f64, 9>::zeros();
    if is_degenerate(&n, &e) {
        return g;
    }
    let nh = n / n.norm();
    for a in 0..3 {
        g.fixed_rows_mut::<3>(3 * a)
            .copy_from(&(0.5 * sigma * nh.cross(&e[a])));
    }
    g
}

/// Exact Hessian of `σ·½|n|`:
/// `H_ab = σ/2 · ( [e_a]×ᵀ (I − n̂n̂ᵀ) [e_b]× / |n|  +  M_ab )`, where the second term is
/// `n̂ · ∂²n/∂x_a∂x_b`: `M_{a,a+1} = −[n̂]×`, `M_{a+1,a} = +[n̂]×`, `M_aa = 0`
/// (n is bilinear, `n = Σ_cyc x_a × x_{a+1}`). Not positive semidefinite in general.
/// Zero for a degenerate triangle (see module docs).
pub fn hessian(
    x0: &Vector3<f64>,
    x1: &Vector3<f64>,
    x2: &Vector3<f64>,
    sigma: f64,
) -> SMatrix<f64, 9, 9> {
    let (n, e) = normal_and_edges(x0, x1, x2);
    let mut h = SMatrix::<f64, 9, 9>::zeros();
    if is_degenerate(&n, &e) {
        return h;
    }
    let len = n.norm();
    let nh = n / len;
    let proj = (Matrix3::identity() - nh * nh.transpose()) / len;
    let j = [skew(&e[0]), skew(&e[1]), skew(&e[2])];
    let sn = skew(&nh);
    for a in 0..3 {
        for b in 0..3 {
            let mut blk = j[a].transpose() * proj * j[b];
            if b == (a + 1) % 3 {
                blk -= sn;
            } else if a == (b + 1) % 3 {
                blk += sn;
            }
            h.fixed_view_mut::<3, 3>(3 * a, 3 * b)
                .copy_from(&(0.5 * sigma * blk));
        }
    }
    0.5 * (h + h.transpose())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::testutil_membrane::*;
    use nalgebra::Vector2;

    fn cases() -> Vec<([Vector3<f64>; 3], f64)> {
        let mut rng = Rng::new(0x7e45_1011);
        (0..40)
            .map(|_| {
                let r = random_rest_triangle(&mut rng);
                let l1 = rng.range(0.7, 1.8);
                let l2 = rng.range(0.7, 1.8);
                let f2 = rot2(rng.range(0.0, 6.3))
                    * nalgebra::Matrix2::new(l1, 0.0, 0.0, l2)
                    * rot2(rng.range(0.0, 6.3));
                let rot = random_rotation(&mut rng);
                let t = Vector3::new(
                    rng.range(-5.0, 5.0),
                    rng.range(-5.0, 5.0),
                    rng.range(-5.0, 5.0),
                );
                let x = r.map(|p: Vector2<f64>| {
                    let q = f2 * p;
                    rot * Vector3::new(q.x, q.y, 0.0) + t
                });
                (x, rng.range(0.01, 2.0))
            })
            .collect()
    }

    #[test]
    fn gradient_matches_fd_and_formula() {
        let mut worst: f64 = 0.0;
        let mut worst_formula: f64 = 0.0;
        let mut hist = [0usize; 5];
        for (x, sigma) in cases() {
            let xv = stack9v(&x);
            let e = |v: &SVector<f64, 9>| {
                let [a, b, c] = unstack9(v);
                energy(&a, &b, &c, sigma)
            };
            let g = gradient(&x[0], &x[1], &x[2], sigma);
            let (err, hi) = fd_gradient_best_index(&e, &xv, &g, g.norm());
            hist[hi] += 1;
            worst = worst.max(err);
            // independent formula: ∂A/∂x_a = ½ n × (opposite edge, ccw)
            let n = (x[1] - x[0]).cross(&(x[2] - x[0])).normalize();
            let f = [
                0.5 * n.cross(&(x[2] - x[1])),
                0.5 * n.cross(&(x[0] - x[2])),
                0.5 * n.cross(&(x[1] - x[0])),
            ];
            for a in 0..3 {
                let ga = Vector3::new(g[3 * a], g[3 * a + 1], g[3 * a + 2]);
                worst_formula = worst_formula.max((ga - sigma * f[a]).norm() / g.norm());
                // it points inward, in-plane, ⟂ to the opposite edge, |∂A/∂x_a| = |e_a|/2
                let opp = [x[2] - x[1], x[0] - x[2], x[1] - x[0]][a];
                assert!((ga.norm() / sigma - 0.5 * opp.norm()).abs() < 1e-12 * opp.norm());
                assert!(
                    ga.dot(&n).abs() < 1e-12 * ga.norm()
                        && ga.dot(&opp).abs() < 1e-12 * ga.norm() * opp.norm()
                );
            }
            // area-weighted check: Σ x_a·∂A/∂x_a = 2A (Euler, A homogeneous of degree 2)
            let a2: f64 = (0..3)
                .map(|a| x[a].dot(&Vector3::new(g[3 * a], g[3 * a + 1], g[3 * a + 2])))
                .sum();
            assert!((a2 - 2.0 * energy(&x[0], &x[1], &x[2], sigma)).abs() < 1e-10 * a2.abs());
        }
        report("tension gradient", worst, &hist);
        println!("tension gradient vs ½ n̂×e formula: {worst_formula:.2e}");
        assert!(worst <= 1e-6 && worst_formula <= 1e-14);
    }

    #[test]
    fn hessian_matches_fd_and_symmetric() {
        let mut worst: f64 = 0.0;
        let mut worst_sym: f64 = 0.0;
        let mut hist = [0usize; 5];
        for (x, sigma) in cases() {
            let xv = stack9v(&x);
            let gf = |v: &SVector<f64, 9>| {
                let [a, b, c] = unstack9(v);
                gradient(&a, &b, &c, sigma)
            };
            let h = hessian(&x[0], &x[1], &x[2], sigma);
            let (err, hi) = fd_jacobian_best_index(&gf, &xv, &h);
            hist[hi] += 1;
            worst = worst.max(err);
            worst_sym = worst_sym.max((h - h.transpose()).norm() / h.norm());
        }
        report("tension hessian", worst, &hist);
        println!("tension hessian asymmetry {worst_sym:.2e}");
        assert!(worst <= 1e-6 && worst_sym <= 1e-12);
    }

    #[test]
    fn rigid_invariance() {
        let mut rng = Rng::new(1);
        let mut we: f64 = 0.0;
        let mut wm: f64 = 0.0;
        for (x, sigma) in cases() {
            let rot = random_rotation(&mut rng);
            let t = Vector3::new(
                rng.range(-9.0, 9.0),
                rng.range(-9.0, 9.0),
                rng.range(-9.0, 9.0),
            );
            let y = x.map(|p| rot * p + t);
            let e0 = energy(&x[0], &x[1], &x[2], sigma);
            let e1 = energy(&y[0], &y[1], &y[2], sigma);
            we = we.max((e1 - e0).abs() / e0);
            wm = wm.max(rigid_mode_residual(
                &x,
                &gradient(&x[0], &x[1], &x[2], sigma),
            ));
        }
        println!("tension rigid: energy rel {we:.2e}, gradient·rigid modes rel {wm:.2e}");
        assert!(we <= 1e-12 && wm <= 1e-12);
    }

    #[test]
    fn degenerate_triangles_are_finite() {
        let p = Vector3::new(1.0, 2.0, 3.0);
        let d = Vector3::new(0.3, -0.2, 0.5);
        for (a, b, c) in [
            (p, p, p),
            (p, p + d, p + 2.0 * d),
            (p, p + d, p + d),
            (p, p + d, p - 0.4 * d),
        ] {
            let e = energy(&a, &b, &c, 1.0);
            let g = gradient(&a, &b, &c, 1.0);
            let h = hessian(&a, &b, &c, 1.0);
            assert!(e.is_finite() && e.abs() < 1e-14);
            assert!(g.iter().all(|v| *v == 0.0));
            assert!(h.iter().all(|v| *v == 0.0));
        }
        // nearly degenerate but above the threshold: finite and exact-formula
        let c = p + 0.5 * d + Vector3::new(0.0, 0.0, 1e-9);
        let h = hessian(&p, &(p + d), &c, 1.0);
        assert!(h.iter().all(|v| v.is_finite()));
    }
}
