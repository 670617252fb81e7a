//! Watchdog (non-monotone) steps, Chamberlain et al. 1982: where the Armijo line search of a
//! positive definite iteration would shorten the Newton step, the full step is taken on
//! trial, and the next iterate's full Newton step must end with sufficient decrease relative
//! to the point before (E ≤ E_w + armijo·gᵀp there); if it does not, or the next Hessian is
//! indefinite, the solve returns to that point and takes the shortened step after all. Why:
//! near-inextensible rods make the energy a curved valley (the post-buckling path contracts
//! in-plane ∝ a²), so a straight step of Δa leaves it at a stretch cost ∝ EA·Δa⁴ and the
//! monotone line search caps Δa ≲ (g/EA)^{1/3}; the next Newton step restores the rod
//! lengths, so a pair of full steps gets far along the valley (the Maratos effect of SQP).
//! Measurements: bench/TUNING.md.

use super::line_search::Origin;
use super::Solver;
use crate::model::system::State;

/// A watchdog step on trial (`NewtonSettings::watchdog`).
pub(super) struct Watch {
    /// The point the step left, its energy and gᵀp of its Newton direction p.
    pub point: State,
    pub energy: f64,
    pub slope: f64,
    /// Where the monotone line search from `point` ended (the fallback) and its step length.
    pub fallback: Vec<f64>,
    pub fallback_alpha: f64,
}

impl Solver {
    /// The watchdog's verdict at the iterate `at` after a watchdog step: its full Newton step
    /// (into `step`, the point into `trial`) must reach sufficient decrease relative to the
    /// watchdog point. True when it stands (then `trial` is the next iterate); false when the
    /// solve must return to `w.fallback`.
    pub(super) fn watchdog_stands(
        &mut self,
        at: &Origin,
        w: &Watch,
        positive_definite: bool,
        step: &mut [f64],
        trial: &mut [f64],
    ) -> bool {
        if !positive_definite {
            return false;
        }
        self.newton_direction(step);
        self.full_step(at, step, trial)
            .is_some_and(|e| e <= w.energy + at.set.armijo * w.slope)
    }

    /// Offer a watchdog step after a positive definite line search shortened the Newton step
    /// `step` to `alpha` (its end in `trial`): when the full step's energy `full_energy` is
    /// finite and its rise is within `watchdog_max_rise`·|gᵀp|, the full step goes into
    /// `trial` (using `scratch`), the watch is set, and its energy is returned.
    pub(super) fn offer_watchdog(
        &mut self,
        at: &Origin,
        step: &[f64],
        alpha: f64,
        full_energy: Option<f64>,
        trial: &mut Vec<f64>,
        scratch: &mut Vec<f64>,
    ) -> Option<f64> {
        let slope = self.slope(step);
        let bound = at.energy + at.set.watchdog_max_rise * slope.abs();
        let e = full_energy.filter(|&e| e.is_finite() && e <= bound)?;
        self.step_point(at.st, step, 1.0, scratch);
        self.watch = Some(Watch {
            point: at.st.clone(),
            energy: at.energy,
            slope,
            fallback: trial.clone(),
            fallback_alpha: alpha,
        });
        std::mem::swap(trial, scratch);
        Some(e)
    }
}
