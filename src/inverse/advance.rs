//! Progressive edits (paper §5.3: "when the norm of the nonlinear forces exceeds a given
//! threshold … the full nonlinear problem is solved with the current parameter values, and the
//! matrices S, J, P are recomputed"): apply the last first-order target's parameters, solve the
//! equilibrium, and re-snapshot the edit there, keeping its goal. A large drag is reached by
//! alternating `Edit::target` and `advance`, each step starting where the linearization is
//! fresh.
//!
//! A step is kept only if the re-solved shape (the reported positions) is closer to the goal
//! than the snapshot; otherwise the step is halved (p₀ + β(p_t − p₀), β = 1, ½, …, 1/32; widths
//! stay within bounds since both ends are), the scene restored in between. If no fraction helps
//! the scene and the edit stay as they were.

use super::edit::Edit;
use crate::error::{Error, ErrorKind, Result};
use crate::scene::Scene;
use crate::solve::newton::NewtonSettings;
use std::time::Instant;

/// Halvings of the target step tried before giving up (β down to 2⁻⁵).
const MAX_HALVINGS: u32 = 5;

/// What `advance` did.
#[derive(Clone, Debug, Default)]
pub struct AdvanceReport {
    /// ‖W(x̃ − X)‖ at the snapshot and at the new equilibrium (mm, output frame).
    pub goal_distance_before: f64,
    pub goal_distance_after: f64,
    /// Fraction β of the target's parameter step applied (0 if none was kept).
    pub step_fraction: f64,
    /// Equilibrium solves and their Newton iterations.
    pub solves: u32,
    pub iterations: u32,
    pub seconds: f64,
    pub message: String,
}

/// One progressive step towards the edit's goal from the target parameters `target_p`.
pub fn advance(
    edit: &mut Edit,
    scene: &mut Scene,
    target_p: &[f64],
    newton: &NewtonSettings,
) -> (AdvanceReport, Result<()>) {
    let t0 = Instant::now();
    let mut rep = AdvanceReport::default();
    let res = run(edit, scene, target_p, newton, &mut rep);
    rep.seconds = t0.elapsed().as_secs_f64();
    if let Err(e) = &res {
        rep.message = e.message.clone();
    }
    (rep, res)
}

fn run(
    edit: &mut Edit,
    scene: &mut Scene,
    target_p: &[f64],
    newton: &NewtonSettings,
    rep: &mut AdvanceReport,
) -> Result<()> {
    if scene.design != edit.design0 || scene.state.z != edit.z0 || !scene.at_equilibrium {
        return Err(Error::invalid_argument(
            "edit: the scene changed since the edit's snapshot (start a new edit)",
        ));
    }
    if target_p.len() != edit.p0.len() {
        return Err(Error::invalid_argument(
            "edit: no target (kps_edit_target first)",
        ));
    }
    let before = edit.goal_distance(&edit.x0);
    rep.goal_distance_before = before;
    rep.goal_distance_after = before;
    let (d0, st0) = (edit.design0.clone(), scene.state.clone());
    let mut beta = 1.0;
    for _ in 0..=MAX_HALVINGS {
        let p: Vec<f64> = edit
            .p0
            .iter()
            .zip(target_p)
            .map(|(a, b)| a + beta * (b - a))
            .collect();
        let design = match d0.with_parameters(&p) {
            Ok(d) if scene.warm_layout(&d)?.is_some() => d,
            _ => {
                beta *= 0.5;
                continue;
            }
        };
        scene.set_design(&design)?;
        rep.solves += 1;
        let (sr, res) = scene.solve(newton, &mut crate::solve::newton::no_progress);
        rep.iterations += sr.iterations;
        if res.is_ok() && sr.stable {
            let x: Vec<f64> = scene.reported_positions_flat();
            let after = edit.goal_distance(&x);
            if after < before {
                let goal = edit.goal.clone();
                let mut next = Edit::new(scene)?;
                let verts: Vec<u32> = goal.vertices.iter().map(|&v| v as u32).collect();
                let xyz: Vec<f64> = goal.targets.iter().flatten().copied().collect();
                next.set_goal(&verts, &xyz, &goal.weights)?;
                *edit = next;
                rep.goal_distance_after = after;
                rep.step_fraction = beta;
                rep.message = format!(
                    "advanced {:.0} % of the target step: goal distance {before:.4} → {after:.4} mm",
                    100.0 * beta
                );
                return Ok(());
            }
        }
        scene.restore(&d0, st0.clone(), true)?;
        beta *= 0.5;
    }
    Err(Error::new(
        ErrorKind::NotConverged,
        format!(
            "no fraction of the target step (down to 1/{}) brings the re-solved shape closer to the goal ({before:.4} mm): the edit and the scene are unchanged",
            1 << MAX_HALVINGS
        ),
    ))
}
