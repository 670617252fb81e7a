//! Inverse design (paper §5.3; docs/DESIGN.md §7): edit sessions with the interactive first-order
//! target (eq. 7), progressive steps towards a goal and the nonlinear result optimization
//! (eq. 8, SQP), and the nonlinear stretch compensation (§5.1).

pub mod advance;
pub mod edit;
pub mod result;
pub mod stretch;
mod tally;

use crate::model::system::State;
use crate::scene::Scene;
use crate::solve::newton::largest_move;

/// The `NewtonSettings::max_move` of a trial solve warm-started from `from` (the scene holds
/// the warm start): `MOVE_FACTOR` × the warm start's own largest vertex move plus
/// `MOVE_FLOOR` × the diameter; beyond it the solve is heading for another equilibrium.
/// Why: measured on Car's 2 % drag (rest kept), the 13 result trials that stayed on the branch
/// ended at most 2.1× their predicted move from the warm start (0.005–6.0 mm), the 4 that went
/// to other equilibria 3.8–61× (51–158 mm) after 80–100 Newton iterations each, 371 of the
/// run's 480; stopped by this rule they took 17–41, the run 57 s instead of 121 s for the same
/// result.
pub(crate) fn trial_max_move(scene: &Scene, from: &State) -> f64 {
    let n3 = 3 * scene.layout.len();
    let predicted = largest_move(&scene.state.z[..n3], &from.z[..n3]);
    MOVE_FACTOR * predicted + MOVE_FLOOR * scene.diameter()
}

const MOVE_FACTOR: f64 = 2.0;
const MOVE_FLOOR: f64 = 0.02;
