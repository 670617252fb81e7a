//! The smallest eigenvalue of a factored positive definite Hessian (the stability margin the
//! report gives), by inverse iteration from numbering-independent start vectors.

use super::Solver;

impl Solver {
    /// Deterministic all-non-zero start vector of the eigensolvers, a function of each free
    /// DOF's rank in DOF order (so independent of the free-index numbering).
    pub(super) fn start_vector(&self) -> Vec<f64> {
        self.natural
            .iter()
            .map(|&k| 1.0 + 0.25 * ((k as f64) * 0.7548776662).sin())
            .collect()
    }

    /// Smallest eigenpair (free-DOF vector) of the last factored matrix, by inverse iteration.
    pub fn min_eigenpair(&mut self, sweeps: usize) -> (f64, Vec<f64>) {
        let mut v = self.start_vector();
        let mut lambda = f64::NAN;
        for _ in 0..sweeps {
            let n = v.iter().map(|a| a * a).sum::<f64>().sqrt();
            v.iter_mut().for_each(|a| *a /= n);
            let mut w = v.clone();
            let _ = self.chol.solve_vec(&mut w);
            let vw: f64 = v.iter().zip(&w).map(|(a, b)| a * b).sum();
            lambda = 1.0 / vw;
            v = w;
        }
        let n = v.iter().map(|a| a * a).sum::<f64>().sqrt();
        v.iter_mut().for_each(|a| *a /= n);
        (lambda, v)
    }

    /// Smallest eigenvalue of the (positive definite, factored) Hessian by inverse power
    /// iteration, started from the previous call's vector (the soft mode changes little
    /// between the converged states of an edit session) and stopped when the estimate moves
    /// by less than 1e-4 of itself (at most `sweeps`). Why: 30 fixed sweeps (≈ 7 ms each at
    /// Car size) were a third of a warm 3-iteration re-solve.
    pub(super) fn min_eigenvalue_pd(&mut self, sweeps: usize) -> f64 {
        let nf = self.free_dofs.len();
        if nf == 0 {
            return f64::NAN;
        }
        let mut v = self.start_vector();
        if self.last_min_vec.len() == nf {
            // Mostly the previous mode, plus a little of every component.
            for (a, p) in v.iter_mut().zip(&self.last_min_vec) {
                *a = 1e-3 * *a / (nf as f64).sqrt() + p;
            }
        }
        let mut lambda = f64::NAN;
        let mut w = vec![0.0; nf];
        for k in 0..sweeps {
            let n = v.iter().map(|a| a * a).sum::<f64>().sqrt();
            v.iter_mut().for_each(|a| *a /= n);
            w.copy_from_slice(&v);
            if self.chol.solve_vec(&mut w).is_err() {
                break;
            }
            let vw: f64 = v.iter().zip(&w).map(|(a, b)| a * b).sum();
            let next = 1.0 / vw;
            std::mem::swap(&mut v, &mut w);
            let settled = k >= 2 && (next - lambda).abs() <= 1e-4 * next.abs();
            lambda = next;
            if settled {
                break;
            }
        }
        let n = v.iter().map(|a| a * a).sum::<f64>().sqrt();
        self.last_min_vec = v.iter().map(|a| a / n).collect();
        lambda
    }
}
