//! The projected Newton step: element Hessians projected onto the PSD cone
//! (`crate::linalg::psd`), the competing step of strongly regularized iterations
//! (`NewtonSettings::projected_step_mu`).

use super::Solver;
use crate::model::system::{Model, State};

impl Solver {
    /// The projected Newton step −P⁻¹g at `st` into `step`, P the sum of the element
    /// Hessians projected onto the PSD cone. P is only semidefinite (zero curvature where
    /// every element is flat along a direction), so a vanishing diagonal shift is grown from
    /// 1e-10·|diag P| until it factors. Overwrites the assembled matrix and the factorization;
    /// false if no shift up to |diag P| factors.
    pub(super) fn projected_direction(
        &mut self,
        model: &Model,
        st: &State,
        step: &mut [f64],
    ) -> bool {
        let nf = self.free_dofs.len();
        self.asm.project_psd = true;
        model.assemble(st, &mut self.g, &mut self.gabs, Some(&mut self.asm));
        self.asm.project_psd = false;
        let diag: Vec<f64> = (0..nf)
            .map(|i| self.asm.mat.val()[self.asm.diag[i]].abs())
            .collect();
        let mut shift = 0.0;
        while !self.chol.factorize(&self.asm.mat) {
            let next = if shift == 0.0 { 1e-10 } else { 10.0 * shift };
            if next > 1.0 {
                return false;
            }
            let vals = self.asm.mat.val_mut();
            for (i, d) in diag.iter().enumerate() {
                vals[self.asm.diag[i]] += (next - shift) * d.max(1e-300);
            }
            shift = next;
        }
        self.newton_direction(step);
        step.iter().all(|v| v.is_finite())
    }
}
