//! What the rejected trial solves of an inverse run did (result trials, stretch-compensation
//! candidates), counted for the message of a run that found nothing better.

use crate::error::Result;
use crate::model::system::State;
use crate::scene::Scene;
use crate::solve::newton::{largest_move, SolveReport};

/// The `NewtonSettings::max_move` of a trial solve warm-started from `from` (the scene holds
/// the warm start): `MOVE_FACTOR` × the warm start's own largest vertex move plus `floor` ×
/// the diameter (`MOVE_FLOOR` for the result trials); beyond it the solve is heading for
/// another equilibrium.
/// Why: measured on Car's 2 % drag (rest kept), the 13 result trials that stayed on the branch
/// ended at most 2.1× their predicted move from the warm start (0.005–6.0 mm), the 4 that went
/// to other equilibria 3.8–61× (51–158 mm) after 80–100 Newton iterations each, 371 of the
/// run's 480; stopped by this rule they took 17–41, the run 57 s instead of 121 s for the same
/// result.
pub(crate) fn trial_max_move(scene: &Scene, from: &State, floor: f64) -> f64 {
    let n3 = 3 * scene.layout.len();
    let predicted = largest_move(&scene.state.z[..n3], &from.z[..n3]);
    MOVE_FACTOR * predicted + floor * scene.diameter()
}

const MOVE_FACTOR: f64 = 2.0;
pub(crate) const MOVE_FLOOR: f64 = 0.02;

/// Counts of rejected trials by outcome.
#[derive(Default)]
pub(crate) struct Tally {
    /// Did not converge, and the last such solve's message.
    not_converged: u32,
    last_failure: String,
    /// Stopped heading for another equilibrium (`trial_max_move`).
    strayed: u32,
    /// Converged to an unstable state.
    unstable: u32,
    /// Converged, and no better than the best (`no_better_is` says what that means), with the
    /// range of the values reached when the caller records them (mm).
    no_better: u32,
    no_better_range: Option<(f64, f64)>,
    /// Ended farther from the goal.
    pub farther: u32,
    /// Would need a remesh (the layout change inverts or flattens a fabric triangle).
    pub remesh: u32,
}

impl Tally {
    /// A trial solve that did not end at a converged, stable state.
    pub fn failed(&mut self, sr: &SolveReport, res: &Result<()>) {
        match res {
            _ if sr.strayed => self.strayed += 1,
            Err(e) => {
                self.not_converged += 1;
                self.last_failure.clone_from(&e.message);
            }
            Ok(()) => self.unstable += 1,
        }
    }

    /// A trial that converged to no better a state; `value` (mm) if the message should give
    /// the range reached.
    pub fn no_better(&mut self, value: Option<f64>) {
        self.no_better += 1;
        if let Some(v) = value {
            let (lo, hi) = self.no_better_range.unwrap_or((v, v));
            self.no_better_range = Some((lo.min(v), hi.max(v)));
        }
    }

    /// Trial solves counted (remesh refusals are not solves).
    pub fn solves(&self) -> u32 {
        self.not_converged + self.strayed + self.unstable + self.no_better + self.farther
    }

    /// "2 did not converge (the last: …), 1 headed for another equilibrium (…), 3 re-solved to
    /// no smaller change (2.1–43.4 mm)", `no_better_is` naming the no-better outcome; None
    /// when nothing was counted.
    pub fn describe(&self, no_better_is: &str) -> Option<String> {
        let mut parts = Vec::new();
        if self.not_converged > 0 {
            parts.push(format!(
                "{} did not converge (the last: {})",
                self.not_converged, self.last_failure
            ));
        }
        if self.strayed > 0 {
            parts.push(format!(
                "{} headed for another equilibrium (a vertex moved more than twice the warm \
                 start's predicted move plus 2 % of the diameter)",
                self.strayed
            ));
        }
        if self.unstable > 0 {
            parts.push(format!("{} ended at an unstable state", self.unstable));
        }
        if self.no_better > 0 {
            parts.push(match self.no_better_range {
                Some((lo, hi)) if lo == hi => {
                    format!("{} {no_better_is} ({lo:.4} mm)", self.no_better)
                }
                Some((lo, hi)) => format!("{} {no_better_is} ({lo:.4}–{hi:.4} mm)", self.no_better),
                None => format!("{} {no_better_is}", self.no_better),
            });
        }
        if self.farther > 0 {
            parts.push(format!("{} ended farther from the goal", self.farther));
        }
        if self.remesh > 0 {
            parts.push(format!("{} would need a remesh", self.remesh));
        }
        (!parts.is_empty()).then(|| parts.join(", "))
    }
}
