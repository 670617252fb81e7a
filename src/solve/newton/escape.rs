//! The negative-curvature escape from saddles (the flat layout is one): the most negative
//! curvature direction by Lanczos on the regularized factorization, its sign by the design's
//! `initial` rule (docs/DESIGN.md §3), and its first trial length.

use super::line_search::Origin;
use super::report::Branch;
use super::Solver;
use crate::model::system::{Model, State};

/// Relative Ritz residual ‖Op y − θy‖_D ≤ tol·θ at which the escape direction's Lanczos
/// process stops (`Solver::negative_curvature`). 1e-2 took the catenoid 63 iterations, 1e-3
/// 40; Table 1 cold solves changed by −11 … +22 % in iterations either way (chaotically).
const ESCAPE_RITZ_TOLERANCE: f64 = 1e-3;

/// Residual above which the escape direction's Lanczos run is capped at
/// `NewtonSettings::far_escape_steps` (the residual below which deformed starts look for
/// escapes at all, `Scene::solve`).
pub(crate) const FAR_ESCAPE_RESIDUAL: f64 = 1e-4;

impl Solver {
    /// The escape candidate at a regularized iterate: the most negative curvature direction,
    /// signed and scaled so that its largest vertex move is `escape_fraction` of the diameter,
    /// into `curv`. Returns the curvature estimate λ (vᵀHv / vᵀDv) and, when λ < 0, the
    /// curvature term dᵀHd of the scaled step.
    pub(super) fn escape_candidate(
        &mut self,
        at: &Origin,
        dscale: &[f64],
        residual: f64,
        branch: Branch,
        curv: &mut [f64],
    ) -> (f64, Option<f64>) {
        let (model, set) = (at.model, at.set);
        let steps = if residual > FAR_ESCAPE_RESIDUAL {
            set.far_escape_steps
        } else {
            set.escape_lanczos_steps
        };
        let (d, lambda) = self.negative_curvature(dscale, steps);
        if lambda >= 0.0 || lambda.is_nan() {
            return (lambda, None);
        }
        let s = self.escape_sign(model, at.st, &d, branch);
        let maxd = (0..model.n_vertices)
            .map(|v| {
                (0..3)
                    .filter_map(|k| self.free[3 * v + k])
                    .map(|i| d[i] * d[i])
                    .sum::<f64>()
                    .sqrt()
            })
            .fold(0.0, f64::max);
        let scale = s * set.escape_fraction * self.diameter / maxd.max(1e-300);
        for (c, di) in curv.iter_mut().zip(&d) {
            *c = scale * di;
        }
        (lambda, Some(lambda * scale * scale))
    }

    /// Most negative eigenpair of the generalized problem H v = λ D v (D = the regularization
    /// scaling, which makes positions, twists and rotations commensurable) as the largest
    /// eigenpair of (H + μD)⁻¹ D (Lanczos, `crate::linalg::lanczos`) with the regularized
    /// factorization; μ sits just above −λ_min, so that eigenvalue is well separated. At most
    /// `sweeps` steps. Returns the direction (unit D-norm) and its Rayleigh quotient
    /// vᵀHv / vᵀDv with the unregularized values.
    fn negative_curvature(&mut self, dscale: &[f64], sweeps: usize) -> (Vec<f64>, f64) {
        let nf = self.free_dofs.len();
        // Start from the previous direction (the mode changes little between iterations) plus
        // a deterministic all-non-zero vector so that no component is missing.
        let mut v = self.start_vector();
        if self.last_dir.len() == nf {
            let scale = 1e3 / (nf as f64).sqrt();
            for (a, d) in v.iter_mut().zip(&self.last_dir) {
                *a = 1e-3 * *a + scale * d;
            }
        }
        let dnorm = |v: &[f64]| {
            v.iter()
                .zip(dscale)
                .map(|(a, d)| a * a * d)
                .sum::<f64>()
                .sqrt()
        };
        // Lanczos on the shift-and-invert operator (H + μD)⁻¹D (self-adjoint in the D inner
        // product), to a Ritz residual of 1e-3 of its value. Why not power iteration: with
        // clustered negative eigenvalues it needed up to 60 solves for a direction Lanczos
        // finds in ≈ 3–14, and stopped at directions up to 4 % off (bench/TUNING.md).
        let chol = &mut self.chol;
        let mut apply = |x: &[f64], out: &mut [f64]| {
            for ((o, a), d) in out.iter_mut().zip(x).zip(dscale) {
                *o = a * d;
            }
            let _ = chol.solve_vec(out);
        };
        let ritz = crate::linalg::lanczos::largest(
            &mut apply,
            dscale,
            &v,
            sweeps,
            ESCAPE_RITZ_TOLERANCE,
            &mut self.lanczos_basis,
        );
        let v = if ritz.vector.iter().all(|a| a.is_finite()) {
            ritz.vector
        } else {
            let n0 = dnorm(&v);
            v.iter().map(|a| a / n0).collect()
        };
        self.last_dir.clone_from(&v);
        // The assembled matrix is H (`factorize_shifted` restores it).
        let mut hv = vec![0.0; nf];
        self.asm.mul(&v, &mut hv);
        let lambda: f64 = v.iter().zip(&hv).map(|(a, b)| a * b).sum();
        (v, lambda)
    }

    /// Sign of the escape direction: against the gradient when it has a component along d;
    /// off the flat state, along the current shape; else docs/DESIGN.md §3's rule (weighted
    /// mean z positive for `up`; on a symmetric saddle the largest |z| entry, lowest vertex on
    /// ties).
    fn escape_sign(&self, model: &Model, st: &State, d: &[f64], branch: Branch) -> f64 {
        let gd: f64 = (0..d.len()).map(|i| self.g[self.free_dofs[i]] * d[i]).sum();
        let gn = self
            .free_dofs
            .iter()
            .map(|&k| self.g[k] * self.g[k])
            .sum::<f64>()
            .sqrt();
        let dn = d.iter().map(|a| a * a).sum::<f64>().sqrt();
        // Beyond round-off the gradient decides (descent); at a symmetric saddle g·d vanishes
        // to round-off and the design's rule picks the branch.
        if gd.abs() > 1e-9 * gn * dn {
            return -gd.signum();
        }
        // Off the flat state, keep going the way the shape already went (no branch flips):
        // the sign that correlates the step's z with the current z (length/area-weighted).
        let (mut corr, mut zz, mut dd) = (0.0, 0.0, 0.0);
        for v in 0..model.n_vertices {
            if let Some(i) = self.free[3 * v + 2] {
                let w = model.vertex_weight[v];
                corr += w * st.z[3 * v + 2] * d[i];
                zz += w * st.z[3 * v + 2] * st.z[3 * v + 2];
                dd += w * d[i] * d[i];
            }
        }
        if corr.abs() > 1e-6 * (zz * dd).sqrt() && zz > 0.0 {
            return corr.signum();
        }
        let want = if branch == Branch::Up { 1.0 } else { -1.0 };
        let (mut mean, mut wsum, mut big, mut big_v) = (0.0, 0.0, 0.0f64, 0.0);
        for v in 0..model.n_vertices {
            if let Some(i) = self.free[3 * v + 2] {
                mean += model.vertex_weight[v] * d[i];
                wsum += model.vertex_weight[v];
                if d[i].abs() > big.abs() * (1.0 + 1e-9) {
                    big = d[i];
                    big_v = d[i];
                }
            }
        }
        let maxz = big.abs();
        if wsum > 0.0 && (mean / wsum).abs() > 1e-6 * maxz {
            want * (mean / wsum).signum()
        } else if big_v != 0.0 {
            want * big_v.signum()
        } else {
            want
        }
    }
}
