//! Diagonal regularization H + μD of an indefinite Hessian (D = |diag H|, floored), the
//! factorizations it needs, and the certificates that skip factorizations bound to fail.

use super::termination::Termination;
use super::Solver;

/// vᵀHv < −this · vᵀDv certifies H + μD indefinite for μ ≤ −vᵀHv / vᵀDv (the quadratic
/// form's round-off is ≈ 1e-14 of vᵀ|H|v; the regularizations that occur are 1e-8–1e-5).
pub(super) const INDEFINITE_CERTIFICATE: f64 = 1e-9;

/// Shift (relative to |diag H|) of the round-off certificate: at a residual below tolerance
/// where H does not factor but H + 1e-12·D does, every eigenvalue of H v = λ D v is above
/// −1e-12, which is within the Cholesky factorization's own backward error (≈ γ_k ≈ k·ε per
/// entry with k ≈ 10²–10³ nonzeros in a column of L, summed over a row: 1e-13–1e-11), so the
/// failure says nothing about stability. Found on disk-spokes: at residual 1.4e-10 H failed,
/// H + 1e-12·D factored, the lowest curvature Lanczos found was +4e-9.
pub(super) const ROUNDOFF_SHIFT: f64 = 1e-12;

impl Solver {
    /// Factorize H + m·D (D = `dscale` on the diagonal) and leave H in the assembled matrix
    /// (the factorization holds the shifted one; the diagonal is restored bit for bit, so
    /// no copy of the whole matrix is needed). True when positive definite.
    pub(super) fn factorize_shifted(&mut self, m: f64, dscale: &[f64]) -> bool {
        let vals = self.asm.mat.val_mut();
        self.diag_scratch.clear();
        self.diag_scratch
            .extend(self.asm.diag.iter().map(|&p| vals[p]));
        for (i, &d) in dscale.iter().enumerate() {
            vals[self.asm.diag[i]] += m * d;
        }
        let ok = self.chol.factorize(&self.asm.mat);
        let vals = self.asm.mat.val_mut();
        for (i, &v) in self.diag_scratch.iter().enumerate() {
            vals[self.asm.diag[i]] = v;
        }
        ok
    }

    /// Factorize the assembled H; if it does not factor, whether H + ROUNDOFF_SHIFT·D does
    /// (positive definite to round-off: every eigenvalue of H v = λ D v above −1e-12, within
    /// the factorization's backward error). Returns (positive definite, to round-off only).
    /// D is formed into `dscale` unless already there (the caller's regularization reuses it).
    pub(super) fn factorize_to_roundoff(&mut self, dscale: &mut Option<Vec<f64>>) -> (bool, bool) {
        if self.chol.factorize(&self.asm.mat) {
            return (true, false);
        }
        let d = dscale.get_or_insert_with(|| self.regularization_scale());
        let ok = self.factorize_shifted(ROUNDOFF_SHIFT, d);
        (ok, ok)
    }

    /// The regularization scaling D = |diag H| (floored at 1e-8 of its mean) of the
    /// assembled Hessian, over free DOFs.
    pub(super) fn regularization_scale(&self) -> Vec<f64> {
        let nf = self.free_dofs.len();
        let vals = self.asm.mat.val();
        let mean = (0..nf).map(|i| vals[self.asm.diag[i]].abs()).sum::<f64>() / nf.max(1) as f64;
        (0..nf)
            .map(|i| vals[self.asm.diag[i]].abs().max(1e-8 * mean).max(1e-300))
            .collect()
    }

    /// −vᵀHv / vᵀDv for the last negative-curvature direction v when it is still negative
    /// curvature of the assembled Hessian, beyond `INDEFINITE_CERTIFICATE` (far above the
    /// quadratic form's round-off): then H + μD is indefinite for every μ up to that value.
    /// None when there is no direction yet or it no longer certifies anything. Tried at
    /// every iterate (one quadratic form, ≈ 1 % of an iteration at Car size).
    pub(super) fn indefinite_bound(&self, dscale: &[f64]) -> Option<f64> {
        if self.last_dir.len() != dscale.len() {
            return None;
        }
        let v = &self.last_dir;
        let vdv: f64 = v.iter().zip(dscale).map(|(a, d)| a * a * d).sum();
        let q = self.asm.quadratic_form(v);
        (vdv > 0.0 && q < -INDEFINITE_CERTIFICATE * vdv).then(|| -q / vdv)
    }

    /// Factorize H + m·D unless certified to fail (m below the bound `lb`, with a margin for
    /// the factorization's round-off). True when positive definite.
    fn try_shift(&mut self, m: f64, lb: f64, dscale: &[f64]) -> bool {
        if m < lb - INDEFINITE_CERTIFICATE {
            return false;
        }
        self.factorize_shifted(m, dscale)
    }

    /// Factorize H + μD with μ near the smallest that makes it positive definite (which keeps
    /// the regularized step undamped and the escape's Lanczos run short), starting from the
    /// previous level `mu`: warm, try μ/4, then μ, then grow ×4 (1–2 factorizations in the
    /// common case); cold (μ = 0), grow ×10 from 1e-6, then bisect (log scale) 3 times.
    /// Returns the new μ with H + μD factored; the assembled matrix stays H.
    pub(super) fn regularize(
        &mut self,
        mu: f64,
        lb: f64,
        dscale: &[f64],
    ) -> Result<f64, Termination> {
        let mut hi;
        if mu > 0.0 {
            let mut ok = self.try_shift(0.25 * mu, lb, dscale);
            hi = 0.25 * mu;
            if !ok {
                hi = mu;
                for _ in 0..40 {
                    if self.try_shift(hi, lb, dscale) {
                        ok = true;
                        break;
                    }
                    hi *= 4.0;
                }
            }
            if !ok {
                return Err(Termination::NotRegularizable);
            }
        } else {
            hi = 1e-6;
            let mut lo = 0.0;
            let mut ok = false;
            for _ in 0..40 {
                if self.try_shift(hi, lb, dscale) {
                    ok = true;
                    break;
                }
                lo = hi;
                hi *= 10.0;
            }
            if !ok {
                return Err(Termination::NotRegularizable);
            }
            if lo > 0.0 {
                let mut last_ok = true;
                for _ in 0..3 {
                    let mid = (lo * hi).sqrt();
                    last_ok = self.try_shift(mid, lb, dscale);
                    if last_ok {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                // Leave the factorization of H + hi·D in place.
                if !last_ok && !self.try_shift(hi, lb, dscale) {
                    return Err(Termination::RegularizedFactorizationFailed);
                }
            }
        }
        Ok(hi)
    }
}
