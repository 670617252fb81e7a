//! Trial points and backtracking on the energy E_k (rod frames transported from the base),
//! within the step limits of the rods' tangents and twists.

use super::{NewtonSettings, Solver};
use crate::model::system::{Model, State};

/// The energy's resolution relative to its size: changes below 1e-13·|E| are round-off of
/// the sum over elements.
const ENERGY_RESOLUTION: f64 = 1e-13;

/// The point a line search starts from.
pub(super) struct Origin<'a> {
    pub model: &'a Model,
    pub st: &'a State,
    /// E at `st`.
    pub energy: f64,
    pub set: &'a NewtonSettings,
}

/// The decrease a line search asks for.
#[derive(Clone, Copy, Debug)]
pub(super) enum Decrease {
    /// Armijo on the slope gᵀp; at a positive definite Hessian (or a predicted decrease below
    /// the energy's resolution) a full step whose energy change is round-off is accepted.
    Armijo { slope: f64, positive_definite: bool },
    /// Along a negative-curvature direction d (gᵀd = 0 to round-off): sufficient decrease on
    /// the curvature term ½α²·`hd`, hd = dᵀHd < 0.
    Curvature { hd: f64 },
}

/// Where a line search ended: the step length and the energy there.
#[derive(Clone, Copy, Debug)]
pub(super) struct Found {
    pub alpha: f64,
    pub energy: f64,
}

impl Solver {
    /// The point x + α dir (over the free DOFs) into `trial`.
    pub(super) fn step_point(&self, st: &State, dir: &[f64], alpha: f64, trial: &mut [f64]) {
        trial.copy_from_slice(&st.z);
        for (i, &d) in self.free_dofs.iter().enumerate() {
            trial[d] += alpha * dir[i];
        }
    }

    /// The trial point x + α dir into `trial` and its energy E_k (possibly not finite), or
    /// None when the step exceeds the step limits.
    pub(super) fn trial_energy(
        &self,
        at: &Origin,
        dir: &[f64],
        alpha: f64,
        trial: &mut [f64],
    ) -> Option<f64> {
        self.step_point(at.st, dir, alpha, trial);
        let (rot, inc) = at.model.step_limits(at.st, trial);
        (rot.is_finite()
            && inc.is_finite()
            && rot <= at.set.max_tangent_rotation
            && inc <= at.set.max_twist_increment)
            .then(|| at.model.energy_trial(at.st, trial))
    }

    /// The full step x + dir into `trial` and its energy, if within the step limits and finite.
    pub(super) fn full_step(&self, at: &Origin, dir: &[f64], trial: &mut [f64]) -> Option<f64> {
        self.trial_energy(at, dir, 1.0, trial)
            .filter(|e| e.is_finite())
    }

    /// Backtracking (halving, at most 60 times) along `dir` from `at` for `decrease`. On
    /// success `trial` holds the accepted point. `full_energy` receives the energy of the full
    /// step α = 1 when it was within the step limits (the watchdog reuses it).
    pub(super) fn line_search(
        &self,
        at: &Origin,
        dir: &[f64],
        decrease: Decrease,
        trial: &mut [f64],
        full_energy: &mut Option<f64>,
    ) -> Option<Found> {
        let energy = at.energy;
        let armijo = at.set.armijo;
        let mut alpha = 1.0;
        for _ in 0..60 {
            if let Some(e) = self.trial_energy(at, dir, alpha, trial) {
                if alpha == 1.0 {
                    *full_energy = Some(e);
                }
                let (sufficient, roundoff) = match decrease {
                    Decrease::Curvature { hd } => {
                        (e <= energy + armijo * alpha * alpha * 0.5 * hd, false)
                    }
                    Decrease::Armijo {
                        slope,
                        positive_definite,
                    } => {
                        // At round-off level the energy cannot decide: accept a full PD Newton
                        // step, or a full regularized one whose predicted decrease is below the
                        // resolution too (disk-spokes stopped at residual 3.6e-9 with "no step
                        // decreases the energy").
                        let resolution = ENERGY_RESOLUTION * energy.abs().max(1e-300);
                        let roundoff = (positive_definite || 0.5 * slope.abs() <= resolution)
                            && alpha == 1.0
                            && e.is_finite()
                            && (e - energy).abs() <= resolution;
                        (e <= energy + armijo * alpha * slope, roundoff)
                    }
                };
                if e.is_finite() && (sufficient || roundoff) {
                    return Some(Found { alpha, energy: e });
                }
            }
            alpha *= 0.5;
        }
        None
    }
}
