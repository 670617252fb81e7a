//! Nonlinear stretch compensation (paper §5.1): raise the pre-stretch s₀ → s₁ and change the
//! widths w so that the *re-solved* deployed shape changes least.
//!
//! The measure is the one a user sees: e(w) = RMS per vertex of x(s₁, w) − x₀ after the best
//! rigid alignment of the re-solved equilibrium x(s₁, w) onto the starting one x₀ (Kabsch,
//! src/align.rs). The first-order compensation (src/sensitivity/stretch.rs, x_s Δs + S_w Δw at
//! x₀) is only a first guess: measured on a 100 mm star network, 1.35 → 1.45, it predicted
//! 0.69 mm and re-solved to 6.5 mm, worse than the bare stretch (4.0 mm).
//!
//! Gauss-Newton on the re-solved residual r(w) = align(x(s₁, w)) − x₀ with Levenberg-Marquardt
//! damping, in relative width changes y (Δw = w y):
//!   min ‖r + R P S_w D y‖² + λ μ₀ ‖y‖²,  w(1 + y) within `width_bounds`, |y_j| ≤ `step_cap`,
//! with S_w the width columns of the sensitivity at the current equilibrium, P the rigid-mode
//! projection and R the alignment rotation (r is expressed in x₀'s frame), μ₀ the largest
//! diagonal of the normal matrix. Every trial is re-solved warm from the best iterate so far
//! and kept only if e decreases; a rejected trial multiplies λ by 10, an accepted one divides
//! it by 3. The candidates, in order: the bare stretch (widths unchanged), the first-order
//! compensation, a continuation (the stretch raised in steps of at most `continuation_step`,
//! each with the first-order compensation at the previous step's equilibrium), then
//! Gauss-Newton steps from the best, and last, where the continuation left the start's
//! branch, its last design on the branch at s₁. Holding the shape while the stretch rises
//! can drive the compensated designs to a fold: measured on Table 1's Car and flower from
//! 1.30, the smallest Hessian eigenvalue fell to 7e-10 and 2e-9 by s = 1.3325 and 1.310 and
//! the next steps jumped 12–44 mm to other states; widths alone cannot hold the shape beyond
//! (Car: 12.6 mm from the design compensated up to the fold, against 15.7 mm for the stretch
//! alone). The result is the best re-solved design, so it is never worse than the bare
//! stretch.
//!
//! Stop: converged when e is below `tolerance` of the diameter, when an accepted step lowers e
//! by less than `min_gain` of itself, when the model predicts less than that, or when no
//! damped trial lowers e; not converged at the iteration limit (the best design is still
//! returned), and not converged when the best is not `min_gain` below the bare stretch: then
//! nothing was compensated (measured, the 100 mm star with its widths pinned by
//! `width_bounds`), and the message says what the candidates re-solved to. The scene ends
//! where it started.

use super::tally::{trial_max_move, Tally};
use crate::align::kabsch;
use crate::design::{edit, Design};
use crate::error::{Error, ErrorKind, Result};
use crate::model::system::State;
use crate::scene::Scene;
use crate::sensitivity::stretch::{
    bounded_least_squares, project, rms_per_vertex, stvk_stretch, width_columns,
};
use crate::sensitivity::Sensitivity;
use crate::solve::newton::{largest_move, NewtonSettings};
use std::time::Instant;

/// Result of `first_order`.
#[derive(Clone, Debug)]
pub struct StretchCompensation {
    /// The design at the new stretch with compensated widths.
    pub design: Design,
    /// Predicted RMS shape change per vertex (mm, rigid motion removed) without compensation.
    pub predicted_uncompensated: f64,
    /// The same with the compensated widths.
    pub predicted_compensated: f64,
    /// Largest relative width change |Δw|/w.
    pub max_relative_width_change: f64,
    /// Widths held at a bound.
    pub clamped: usize,
    pub seconds: f64,
}

/// New design at `stretch` with widths compensated to first order
/// (`crate::sensitivity::stretch`'s module doc). The scene
/// must be at a converged, stable equilibrium; it is not changed (S is cached).
pub fn first_order(scene: &mut Scene, stretch: f64) -> Result<StretchCompensation> {
    let t0 = std::time::Instant::now();
    let s0 = stvk_stretch(&scene.design)?;
    let target = edit::set_stretch(&scene.design, stretch)?;
    let xs = scene.stretch_derivative()?;
    let ds = stretch - s0;
    let nv = scene.positions.len();
    let nq = scene.design.control_points.len();
    let p0 = scene.design.parameters();
    let x: Vec<f64> = scene.positions.iter().flatten().copied().collect();
    let t = crate::align::rigid_modes(&x);
    let mut b: Vec<f64> = xs[..3 * nv].iter().map(|v| v * ds).collect();
    project(&t, &mut b);
    let sens: &Sensitivity = scene.sensitivity()?;
    let nw = 2 * nq;
    let cols = width_columns(sens, &p0, nq, nv, &t);
    let [lo, hi] = scene.design.width_bounds;
    let ylo: Vec<f64> = (0..nw).map(|j| lo / p0[2 * nq + j] - 1.0).collect();
    let yhi: Vec<f64> = (0..nw).map(|j| hi / p0[2 * nq + j] - 1.0).collect();
    let fit = bounded_least_squares(&cols, &b, 1e-6, &ylo, &yhi)?;
    let (y, fixed, resid) = (fit.y, fit.at_bound, fit.residual);
    let mut p = p0.clone();
    for j in 0..nw {
        p[2 * nq + j] = (p0[2 * nq + j] * (1.0 + y[j])).clamp(lo, hi);
    }
    let design = target.with_parameters(&p)?;
    Ok(StretchCompensation {
        design,
        predicted_uncompensated: rms_per_vertex(&b),
        predicted_compensated: rms_per_vertex(&resid),
        max_relative_width_change: y.iter().fold(0.0, |m: f64, v| m.max(v.abs())),
        clamped: fixed.iter().filter(|f| **f).count(),
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// Settings of the nonlinear compensation (defaults in `Default`).
#[derive(Clone, Debug)]
pub struct CompensationSettings {
    /// Gauss-Newton iterations (accepted steps) at most (10).
    pub max_iterations: u32,
    /// An accepted step, or a predicted one, that lowers the re-solved change by less than
    /// this fraction of itself counts as converged (0.05: the change has stopped decreasing).
    /// Why: where widths cannot cancel the stretch exactly Gauss-Newton converges linearly to
    /// the floor (measured, a 100 mm star 1.35 → 1.45: 0.64 mm bare, then 0.145, 0.078, 0.028,
    /// 0.022, 0.0063, 0.0020, 0.00163, 0.00159 mm).
    pub min_gain: f64,
    /// A re-solved change below this fraction of the design diameter counts as converged
    /// (1e-5: 1 µm on a 100 mm design, far below print accuracy).
    pub tolerance: f64,
    /// Largest relative width change per step (0.5): keeps each re-solve on the branch.
    pub step_cap: f64,
    /// Damped trials per iteration before giving up (4; λ × 10 each).
    pub max_trials: u32,
    /// Largest stretch change per step of the continuation candidate (0.02; see `run`).
    pub continuation_step: f64,
    /// Newton settings of the re-solves (tolerance 1e-10, falling back to 1e-9 where a nearly
    /// neutral mode puts 1e-10 out of reach (`NewtonSettings::fallback_tolerance`), at most
    /// 100 iterations: a trial that needs more is a step too far).
    pub newton: NewtonSettings,
}

impl Default for CompensationSettings {
    fn default() -> Self {
        CompensationSettings {
            max_iterations: 10,
            min_gain: 0.05,
            tolerance: 1e-5,
            step_cap: 0.5,
            max_trials: 4,
            continuation_step: 0.02,
            newton: NewtonSettings {
                tolerance: 1e-10,
                fallback_tolerance: 1e-9,
                max_iterations: 100,
                ..Default::default()
            },
        }
    }
}

/// What the nonlinear compensation did.
#[derive(Clone, Debug, Default)]
pub struct CompensationReport {
    /// First-order predictions at x₀ (RMS per vertex, mm, rigid motion removed): the bare
    /// stretch and the first-order compensation.
    pub predicted_uncompensated: f64,
    pub predicted_compensated: f64,
    /// Re-solved changes (the module's e, mm): the bare stretch and the returned design.
    pub resolved_uncompensated: f64,
    pub resolved_compensated: f64,
    /// Of the returned design: the largest |Δw|/w and the widths at a bound.
    pub max_relative_width_change: f64,
    pub clamped: usize,
    /// Accepted steps: each candidate that became the best (the first-order guess, the
    /// continuation's end, its last design on the branch) and each Gauss-Newton step.
    pub iterations: u32,
    /// Where the continuation in the stretch left the start's branch (a fold of the
    /// compensated designs, or drift along a nearly neutral mode): the last stretch on it and
    /// the step's stretch; None when it stayed (or did not run).
    pub left_branch: Option<[f64; 2]>,
    /// Equilibrium solves.
    pub solves: u32,
    pub seconds: f64,
    pub message: String,
}

/// The best design found so far and its equilibrium.
struct Best {
    design: Design,
    state: State,
    change: f64,
}

/// Compensate the stretch change to `stretch` on the scene's (converged, stable) equilibrium.
/// Returns the report, the best design (None only when the bare stretch itself could not be
/// re-solved or the arguments are invalid) and whether the compensation converged to a
/// design at least `min_gain` better than the bare stretch.
pub fn compensate(
    scene: &mut Scene,
    stretch: f64,
    set: &CompensationSettings,
) -> (CompensationReport, Option<Design>, Result<()>) {
    let t0 = Instant::now();
    let mut rep = CompensationReport::default();
    let start = (
        scene.design.clone(),
        scene.state.clone(),
        scene.at_equilibrium,
    );
    let mut best = None;
    let res = run(scene, stretch, set, &mut rep, &mut best);
    // The scene ends where it started (every trial was re-solved in it).
    if scene.design != start.0 || scene.state.z != start.1.z {
        if let Err(e) = scene.restore(&start.0, start.1, start.2) {
            return (rep, None, Err(e));
        }
    }
    rep.seconds = t0.elapsed().as_secs_f64();
    if let Err(e) = &res {
        if rep.message.is_empty() {
            rep.message = e.message.clone();
        }
    }
    let design = best.map(|b: Best| b.design);
    (rep, design, res)
}

fn flat(p: &[[f64; 3]]) -> Vec<f64> {
    p.iter().flatten().copied().collect()
}

/// The rigidly aligned residual align(x) − x₀ and the alignment rotation.
fn aligned_residual(x: &[f64], x0: &[f64]) -> (Vec<f64>, nalgebra::Matrix3<f64>) {
    let (r, ca, cb) = kabsch(x, x0);
    let res = x
        .chunks_exact(3)
        .zip(x0.chunks_exact(3))
        .flat_map(|(p, q)| {
            let y = r * nalgebra::Vector3::new(p[0] - ca[0], p[1] - ca[1], p[2] - ca[2]);
            [y.x + cb[0] - q[0], y.y + cb[1] - q[1], y.z + cb[2] - q[2]]
        })
        .collect();
    (res, r)
}

/// Re-solve design `d` warm from `from` (the scene is put there first if it is elsewhere):
/// the equilibrium and its change, or None if it does not converge to a stable state or would
/// need a remesh. A rejected trial leaves the scene at `from`.
fn trial(
    scene: &mut Scene,
    d: &Design,
    from: &Best,
    x0: &[f64],
    set: &CompensationSettings,
    rep: &mut CompensationReport,
    tally: &mut Tally,
) -> Result<Option<(State, f64)>> {
    if scene.design != from.design || scene.state.z != from.state.z {
        scene.restore(&from.design, from.state.clone(), true)?;
    }
    if scene.warm_layout(d)?.is_none() {
        tally.remesh += 1;
        return Ok(None);
    }
    scene.set_design(d)?;
    rep.solves += 1;
    // (no `trial_max_move` limit here: measured, butterfly 1.3 → 1.4, it stopped the
    // Gauss-Newton trials that led to 0.089 mm and the compensation failed at 16.1 mm)
    let (sr, res) = scene.solve(&set.newton, &mut crate::solve::newton::no_progress);
    if res.is_err() || !sr.stable {
        tally.failed(&sr, &res);
        scene.restore(&from.design, from.state.clone(), true)?;
        return Ok(None);
    }
    let (r, _) = aligned_residual(&flat(&scene.positions), x0);
    Ok(Some((scene.state.clone(), rms_per_vertex(&r))))
}

/// The continuation's outcome: its design at the target stretch with the equilibrium and
/// change (None when a step did not re-solve), and where it left the start's branch (None
/// when it never did).
struct Continued {
    end: Option<(Design, State, f64)>,
    left: Option<Departure>,
}

/// The first continuation step whose equilibrium left the start's branch.
struct Departure {
    /// The last step on the branch: its design and equilibrium, stretch and smallest Hessian
    /// eigenvalue (a fold drives it to 0).
    last: Best,
    stretch: f64,
    min_eigenvalue: f64,
    /// The stretch of the step that left.
    to: f64,
}

/// `trial_max_move`'s floor (of the diameter) by which a continuation step counts as having
/// left the branch: measured, Car and flower 1.30 → 1.40 in steps of 0.001–0.02, the steps
/// that stayed took 3–7 Newton iterations and moved 0.01–0.09 mm (RMS); those that left went
/// 11.8–43.8 mm to other states, after the smallest eigenvalue had fallen to 2e-9 (flower at
/// 1.310) and 7e-10 (Car at 1.3325), folds of the compensated designs.
const CONTINUATION_MOVE_FLOOR: f64 = 0.005;

/// The continuation candidate (see `run`): from `start`, the stretch raised in `steps` equal
/// steps, each step's widths from the first-order compensation at the previous step's
/// equilibrium. A step that leaves the branch (`CONTINUATION_MOVE_FLOOR`) is recorded and the
/// continuation goes on from the state it reached (measured, flower: the states beyond its
/// fold re-solved 13.8 mm from the start against the bare stretch's 22.9). The scene is back
/// at `start` when a step does not re-solve.
fn continuation(
    scene: &mut Scene,
    start: &Best,
    [s0, stretch]: [f64; 2],
    steps: usize,
    x0: &[f64],
    rep: &mut CompensationReport,
    tally: &mut Tally,
) -> Result<Continued> {
    scene.restore(&start.design, start.state.clone(), true)?;
    let mut left = None;
    // The step before the current one (its `to` unused until it is the departure's).
    let mut previous = Departure {
        last: Best {
            design: start.design.clone(),
            state: start.state.clone(),
            change: f64::NAN,
        },
        stretch: s0,
        min_eigenvalue: f64::NAN,
        to: f64::NAN,
    };
    let failed = Continued {
        end: None,
        left: None,
    };
    // Each step is a full solve (default settings): near-singular soft modes (the star
    // network's λ_min ≈ 1e-9) creep past the trials' 100-iteration budget at tolerance 1e-10.
    for k in 1..=steps {
        let sk = if k == steps {
            stretch
        } else {
            s0 + (stretch - s0) * k as f64 / steps as f64
        };
        let Ok(c) = first_order(scene, sk) else {
            return Ok(failed);
        };
        if scene.warm_layout(&c.design)?.is_none() {
            tally.remesh += 1;
            return Ok(failed);
        }
        scene.set_design(&c.design)?;
        let from = &previous.last.state;
        let bound = trial_max_move(scene, from, CONTINUATION_MOVE_FLOOR);
        rep.solves += 1;
        let (sr, res) = scene.solve(
            &NewtonSettings::default(),
            &mut crate::solve::newton::no_progress,
        );
        if res.is_err() || !sr.stable {
            tally.failed(&sr, &res);
            scene.restore(&start.design, start.state.clone(), true)?;
            return Ok(failed);
        }
        let n3 = 3 * scene.layout.len();
        let moved = largest_move(&scene.state.z[..n3], &from.z[..n3]);
        let here = Departure {
            last: Best {
                design: c.design,
                state: scene.state.clone(),
                change: f64::NAN,
            },
            stretch: sk,
            min_eigenvalue: sr.min_eigenvalue,
            to: f64::NAN,
        };
        let prev = std::mem::replace(&mut previous, here);
        if left.is_none() && moved > bound {
            left = Some(Departure { to: sk, ..prev });
        }
    }
    let (r, _) = aligned_residual(&flat(&scene.positions), x0);
    Ok(Continued {
        end: Some((
            scene.design.clone(),
            scene.state.clone(),
            rms_per_vertex(&r),
        )),
        left,
    })
}

fn run(
    scene: &mut Scene,
    stretch: f64,
    set: &CompensationSettings,
    rep: &mut CompensationReport,
    best_out: &mut Option<Best>,
) -> Result<()> {
    if !stretch.is_finite() || stretch <= 0.0 {
        return Err(Error::invalid_argument(format!(
            "stretch: must be finite and > 0 (got {stretch})"
        )));
    }
    let design0 = scene.design.clone();
    let s0 = design0.membrane.as_ref().map_or(1.0, |m| m.stretch);
    let start = Best {
        design: design0.clone(),
        state: scene.state.clone(),
        change: 0.0,
    };
    let x0 = flat(&scene.positions);
    let fo: StretchCompensation = first_order(scene, stretch)?;
    rep.predicted_uncompensated = fo.predicted_uncompensated;
    rep.predicted_compensated = fo.predicted_compensated;
    let bare = edit::set_stretch(&design0, stretch)?;
    // The bare stretch may take a full solve's budget (it is the reference, not a trial).
    let bare_set = CompensationSettings {
        newton: NewtonSettings {
            max_iterations: NewtonSettings::default().max_iterations,
            ..set.newton.clone()
        },
        ..set.clone()
    };
    let mut tally = Tally::default();
    let Some((state, change)) = trial(scene, &bare, &start, &x0, &bare_set, rep, &mut tally)?
    else {
        return Err(Error::new(
            ErrorKind::NotConverged,
            format!(
                "stretch {stretch}: the stretched design does not re-solve to a stable equilibrium from the current one"
            ),
        ));
    };
    rep.resolved_uncompensated = change;
    let mut best = Best {
        design: bare.clone(),
        state,
        change,
    };
    let w_of = |d: &Design| -> Vec<f64> {
        let p = d.parameters();
        let nq = d.control_points.len();
        p[2 * nq..].to_vec()
    };
    let w0 = w_of(&design0);
    let finish = |best: &Best, rep: &mut CompensationReport| {
        rep.resolved_compensated = best.change;
        let w = w_of(&best.design);
        rep.max_relative_width_change = w
            .iter()
            .zip(&w0)
            .fold(0.0f64, |m, (a, b)| m.max((a / b - 1.0).abs()));
        let [lo, hi] = design0.width_bounds;
        rep.clamped = w
            .iter()
            .zip(&w0)
            .filter(|(a, b)| *a != *b && (**a <= lo || **a >= hi))
            .count();
    };
    // The failures of the bare stretch are not the candidates' (it returned above if any).
    tally = Tally::default();
    // From the start: the first-order compensation predicts its equilibrium near x₀ (that is
    // its point), while the bare stretch's is a whole stretch change away (Car 1.3 → 1.4:
    // 15.7 mm RMS; started there, it re-solved to another state).
    if let Some((state, change)) = trial(scene, &fo.design, &start, &x0, set, rep, &mut tally)? {
        if change >= best.change {
            tally.no_better(Some(change));
        }
        if change < best.change {
            best = Best {
                design: fo.design.clone(),
                state,
                change,
            };
            rep.iterations += 1;
        }
    }
    // Continuation: the stretch raised in steps of at most `continuation_step`, each step's
    // widths from the first-order compensation at the previous step's equilibrium, so every
    // linearization is short and the shape never leaves the start's neighbourhood (a single
    // first-order step re-solved to another state on the Table 1 designs).
    let steps = ((stretch - s0).abs() / set.continuation_step).ceil() as usize;
    let mut departure = None;
    if steps >= 2 {
        let c = continuation(scene, &start, [s0, stretch], steps, &x0, rep, &mut tally)?;
        rep.left_branch = c.left.as_ref().map(|d| [d.stretch, d.to]);
        departure = c.left;
        if let Some((design, state, change)) = c.end {
            if change >= best.change {
                tally.no_better(Some(change));
            } else {
                best = Best {
                    design,
                    state,
                    change,
                };
                rep.iterations += 1;
            }
        }
    }
    let nq = design0.control_points.len();
    let nv = scene.positions.len();
    let diameter = scene.diameter();
    let [lo, hi] = design0.width_bounds;
    let mut lambda = 1e-6;
    let mut result = Err(Error::new(
        ErrorKind::NotConverged,
        format!(
            "iteration limit {} reached while the shape change still decreased",
            set.max_iterations
        ),
    ));
    while rep.iterations < set.max_iterations {
        if best.change <= set.tolerance * diameter {
            result = Ok(());
            rep.message = format!(
                "converged: the re-solved shape change is {:.1e} of the diameter (≤ {:.0e})",
                best.change / diameter,
                set.tolerance
            );
            break;
        }
        if scene.design != best.design || scene.state.z != best.state.z {
            scene.restore(&best.design, best.state.clone(), true)?;
        }
        let x = flat(&scene.positions);
        let (r, rot) = aligned_residual(&x, &x0);
        let t = crate::align::rigid_modes(&x);
        let p = best.design.parameters();
        let sens = scene.sensitivity()?;
        let mut cols = width_columns(sens, &p, nq, nv, &t);
        // The residual lives in x₀'s frame: rotate each column's vertex blocks by R.
        for c in cols.iter_mut() {
            for b in c.chunks_exact_mut(3) {
                let v = rot * nalgebra::Vector3::new(b[0], b[1], b[2]);
                b.copy_from_slice(v.as_slice());
            }
        }
        let w = &p[2 * nq..];
        let ylo: Vec<f64> = w
            .iter()
            .map(|w| (lo / w - 1.0).max(-set.step_cap))
            .collect();
        let yhi: Vec<f64> = w.iter().map(|w| (hi / w - 1.0).min(set.step_cap)).collect();
        let mut accepted = None;
        let mut predicted_small = false;
        for _ in 0..set.max_trials {
            let fit = bounded_least_squares(&cols, &r, lambda, &ylo, &yhi)?;
            let mut pred = fit.residual.clone();
            project(&t, &mut pred);
            if rms_per_vertex(&pred) >= (1.0 - set.min_gain) * best.change {
                // Even the model sees no real gain (undamped enough already, or at a bound).
                predicted_small = lambda <= 1e-6;
                if predicted_small {
                    break;
                }
                lambda = (lambda / 10.0).max(1e-6);
                continue;
            }
            let mut pn = p.clone();
            for (j, y) in fit.y.iter().enumerate() {
                pn[2 * nq + j] = (w[j] * (1.0 + y)).clamp(lo, hi);
            }
            let d = match best.design.with_parameters(&pn) {
                Ok(d) => d,
                Err(_) => {
                    lambda *= 10.0;
                    continue;
                }
            };
            match trial(scene, &d, &best, &x0, set, rep, &mut tally)? {
                Some((state, change)) if change < best.change => {
                    accepted = Some(Best {
                        design: d,
                        state,
                        change,
                    });
                    lambda = (lambda / 3.0).max(1e-6);
                    break;
                }
                Some((_, change)) => {
                    tally.no_better(Some(change));
                    lambda *= 10.0
                }
                None => lambda *= 10.0,
            }
        }
        let Some(next) = accepted else {
            result = Ok(());
            rep.message = if predicted_small {
                format!(
                    "converged: the linearized model predicts less than {:.0} % further gain",
                    100.0 * set.min_gain
                )
            } else {
                "converged: no damped width change lowers the re-solved shape change".into()
            };
            break;
        };
        let gain = (best.change - next.change) / best.change;
        best = next;
        rep.iterations += 1;
        if gain < set.min_gain {
            result = Ok(());
            rep.message = format!(
                "converged: the last step lowered the change by {:.2} % (< {:.0} %)",
                100.0 * gain,
                100.0 * set.min_gain
            );
            break;
        }
    }
    // Where the continuation left the start's branch (a fold), its last design on the branch
    // at the target stretch is one more candidate: compensated up to the fold, the stretch
    // alone beyond it. Tried after Gauss-Newton, which starts from the best of the others as
    // before (measured, Car 1.30 → 1.40: 12.6 mm against the stretch alone's 15.7 and
    // Gauss-Newton's 15.7; from it Gauss-Newton found nothing better).
    let mut from_fold = None;
    if let Some(dep) = departure.as_ref().filter(|d| d.stretch != s0) {
        let d = edit::set_stretch(&dep.last.design, stretch)?;
        if let Some((state, change)) = trial(scene, &d, &dep.last, &x0, set, rep, &mut tally)? {
            if change < best.change {
                from_fold = Some((best.change, change));
                best = Best {
                    design: d,
                    state,
                    change,
                };
                rep.iterations += 1;
            } else {
                tally.no_better(Some(change));
            }
        }
    }
    finish(&best, rep);
    // A stop that kept (nearly) the bare stretch did not compensate: the request is not met.
    let bare_change = rep.resolved_uncompensated;
    if result.is_ok()
        && bare_change > set.tolerance * diameter
        && best.change > (1.0 - set.min_gain) * bare_change
    {
        rep.message = format!(
            "not compensated: no width change lowers the re-solved shape change by {:.0} % or more; of the candidates and trials, {} (the first-order compensation predicted {:.4} mm)",
            100.0 * set.min_gain,
            tally
                .describe("re-solved to no smaller change")
                .unwrap_or_else(|| "no trial was made".into()),
            rep.predicted_compensated
        );
        result = Err(Error::new(ErrorKind::NotConverged, rep.message.clone()));
    }
    if rep.message.is_empty() {
        if let Err(e) = &result {
            rep.message = e.message.clone();
        }
    }
    if let Some(d) = departure {
        let lambda = if d.min_eigenvalue.is_finite() {
            format!(
                " (smallest Hessian eigenvalue before it {:.2e})",
                d.min_eigenvalue
            )
        } else {
            String::new()
        };
        rep.message.push_str(&format!(
            "; the continuation in the stretch left the compensated shape's branch between \
             stretch {:.4} and {:.4}{lambda}: a fold of the compensated designs, or drift along \
             a nearly neutral mode",
            d.stretch, d.to
        ));
    }
    if let Some((gn, fold)) = from_fold {
        rep.message.push_str(&format!(
            "; returned: the continuation's last design on the branch at the target stretch \
             ({fold:.4} mm; Gauss-Newton ended at {gn:.4} mm)"
        ));
    }
    rep.message.push_str(&format!(
        "; re-solved shape change {:.4} mm (bare stretch {:.4} mm)",
        best.change, rep.resolved_uncompensated
    ));
    if rep.clamped > 0 {
        rep.message.push_str(&format!(
            "; {} widths at their bounds [{lo}, {hi}]",
            rep.clamped
        ));
    }
    *best_out = Some(best);
    result
}
