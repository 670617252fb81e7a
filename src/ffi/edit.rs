//! C API: inverse design edit sessions (docs/DESIGN.md §7): goals, the first-order target (eq. 7)
//! and the nonlinear result optimization (eq. 8).

use super::guard::{guard, out, out_slice, slice, FfiError};
use super::handles::Registry;
use super::scene::{with_scene, KpsScene};
use super::status::KpsStatus;
use crate::error::Error;
use crate::inverse::edit::{Edit, TargetResult};
use crate::inverse::result::{optimize, ResultSettings};
use std::os::raw::c_void;

/// Opaque edit-session handle: a snapshot of its scene's equilibrium (x₀, p₀, S).
pub struct KpsEdit {
    _private: [u8; 0],
}

pub(crate) struct EditSession {
    edit: Edit,
    /// The scene's handle value (looked up on every call: a freed scene is detected).
    scene: usize,
    last_target: Option<TargetResult>,
}

pub(crate) static EDITS: Registry<EditSession> = Registry::new("KpsEdit");

fn with_edit<R>(
    h: *const KpsEdit,
    f: impl FnOnce(&mut EditSession) -> Result<R, FfiError>,
) -> Result<R, FfiError> {
    EDITS.with(h as usize, "edit", f)
}

/// What `kps_edit_target` computed.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct KpsTargetReport {
    /// ‖W(Δx̃ − (x* − x₀))‖ over the goal vertices, mm.
    pub predicted_error: f64,
    /// ‖f‖ over the free DOFs at (p₀ + Δp, x*), N: grows as the edit leaves the range where the
    /// linearization is valid.
    pub force_norm: f64,
    /// The same force as the solver's dimensionless residual (compare with its tolerance).
    pub force_residual: f64,
    /// Time of the target optimization, s.
    pub seconds: f64,
    /// Time of the force evaluation, s.
    pub force_seconds: f64,
    /// ‖W(x̃ − x₀)‖: the goal's weighted distance from the snapshot, mm.
    pub initial_error: f64,
    /// Fraction of that distance the target closes: 1 − predicted_error / initial_error.
    pub goal_fraction: f64,
    /// Fraction of the unlimited first-order step the target takes (1 unless `limits` ≠ 0).
    pub step_fraction: f64,
    /// Why the step was shortened: `KPS_TARGET_LIMIT_TRUST_REGION` (a control point would move
    /// more than 10 % of the design diameter, or a width by more than 50 %) and/or
    /// `KPS_TARGET_LIMIT_INVALID_DESIGN` (halved until the design validates and keeps the mesh:
    /// rods would cross, a triangle would invert); 0 when it was not.
    pub limits: u32,
}

/// `KpsTargetReport::limits` bit: the step was shortened to the target's trust region.
pub const KPS_TARGET_LIMIT_TRUST_REGION: u32 = 1;
/// `KpsTargetReport::limits` bit: the step was shortened until the design it implies validates.
pub const KPS_TARGET_LIMIT_INVALID_DESIGN: u32 = 2;
const _: () = assert!(
    KPS_TARGET_LIMIT_TRUST_REGION == crate::inverse::edit::LIMIT_TRUST_REGION
        && KPS_TARGET_LIMIT_INVALID_DESIGN == crate::inverse::edit::LIMIT_INVALID_DESIGN
);

/// Progress callback of `kps_edit_result`: called before every SQP iteration with the
/// iteration number and the current objective (mm²); non-zero cancels.
pub type KpsResultProgressFn =
    Option<extern "C" fn(iteration: u32, objective: f64, user_data: *mut c_void) -> i32>;

/// Options of `kps_edit_result`; fill with `kps_result_options_default`.
#[repr(C)]
#[derive(Clone, Copy)]
pub struct KpsResultOptions {
    /// Relative reduction of the bound-projected objective gradient that counts as converged
    /// (default 1e-9).
    pub tolerance: f64,
    /// SQP iteration limit (default 30; each iteration solves the equilibrium 1+ times).
    pub max_iterations: u32,
    /// Weight of the constraint penalty ½k‖c(x)‖² relative to the target term (default 100).
    pub constraint_weight: f64,
    /// b of the objective, in [0, 1]. 1 (default): the goal itself at goal vertices, each
    /// weighted by its soft-selection weight squared, which a feasible goal reaches exactly.
    /// 0: the paper's eq. 8, the first-order target x* at every vertex (it carries the
    /// linearization's error, and after a large edit it can lead away from the goal). Values in
    /// between blend the two objectives: ½(1 − b)‖X − x*‖² + ½b Σ wᵢ²|Xᵢ − x̃ᵢ|².
    pub goal_blend: f64,
    /// "Keep the rest where it is": weight ρ of ½ρ Σ |X − x₀|² over the vertices not in the goal
    /// (relative to a goal vertex of weight 1; default 0, the rest is free).
    pub rest_weight: f64,
    /// Optional progress/cancel callback (NULL for none).
    pub progress: KpsResultProgressFn,
    /// Passed unchanged to `progress`.
    pub user_data: *mut c_void,
}

/// What `kps_edit_result` did (written whenever it ran, also on failure or cancel).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct KpsResultReport {
    /// Accepted SQP iterations.
    pub iterations: u32,
    /// The objective (see `KpsResultOptions::goal_blend`, plus ½k‖c‖²) at the start, mm².
    pub initial_objective: f64,
    /// The objective at the scene's final (best accepted) state.
    pub objective: f64,
    /// Equilibrium solves performed (line-search trials).
    pub solves: u32,
    /// Wall time of the call, seconds.
    pub seconds: f64,
    /// The scene's final state is a stable equilibrium.
    pub stable: bool,
    /// The call's status (same as its return value).
    pub status: KpsStatus,
    /// ‖W(x̃ − X)‖ over the goal vertices at the start, mm, with X the positions
    /// `kps_scene_positions` reports (output frame) and W the soft-selection weights.
    pub goal_distance_before: f64,
    /// The same at the scene's final state; never more than `goal_distance_before`.
    pub goal_distance_after: f64,
    /// Fraction of the goal distance closed: 1 − after / before (1 when there was none).
    pub goal_fraction: f64,
    /// What kept the result from the goal, where it did not reach it: `KPS_RESULT_LIMIT_*`
    /// bits (0 when the goal was reached or nothing but the objective's own optimum did).
    pub limits: u32,
}

/// `KpsResultReport::limits` bit: steps of the last iterations were refused because the moved
/// layout would need a remesh (the status is then KPS_ERROR_NOT_CONVERGED; to go on,
/// `kps_scene_remesh`, solve, and start a new edit on the new mesh).
pub const KPS_RESULT_LIMIT_MESH: u32 = 1;
/// `KpsResultReport::limits` bit: steps were refused because rods would cross (status
/// KPS_ERROR_NOT_CONVERGED).
pub const KPS_RESULT_LIMIT_INVALID_DESIGN: u32 = 2;
/// `KpsResultReport::limits` bit: widths ended at their `width_bounds`.
pub const KPS_RESULT_LIMIT_WIDTH_BOUNDS: u32 = 4;
/// `KpsResultReport::limits` bit: the iteration limit was reached.
pub const KPS_RESULT_LIMIT_ITERATIONS: u32 = 8;
/// `KpsResultReport::limits` bit: the design's constraint vertices were held.
pub const KPS_RESULT_LIMIT_CONSTRAINTS: u32 = 16;
const _: () = {
    use crate::inverse::result as r;
    assert!(
        KPS_RESULT_LIMIT_MESH == r::LIMIT_MESH
            && KPS_RESULT_LIMIT_INVALID_DESIGN == r::LIMIT_INVALID_DESIGN
            && KPS_RESULT_LIMIT_WIDTH_BOUNDS == r::LIMIT_WIDTH_BOUNDS
            && KPS_RESULT_LIMIT_ITERATIONS == r::LIMIT_ITERATIONS
            && KPS_RESULT_LIMIT_CONSTRAINTS == r::LIMIT_CONSTRAINTS
    )
};

/// Start an edit session on a scene at a converged, stable equilibrium: snapshots x₀, p₀ and S
/// (computed if not cached). x₀ and S are those of the reported positions (the output frame of
/// `kps_scene_positions`), so goals are given, and targets come back, in the frame the user
/// sees, whichever vertices the solver's gauge holds. The edit refers to its scene; freeing
/// the scene first makes the edit's calls return KPS_ERROR_INVALID_HANDLE. Errors:
/// KPS_ERROR_NOT_CONVERGED (solve first).
#[no_mangle]
pub extern "C" fn kps_edit_new(scene: *mut KpsScene, out_edit: *mut *mut KpsEdit) -> KpsStatus {
    guard("kps_edit_new", || {
        let o = out(out_edit, "out_edit")?;
        let edit = with_scene(scene, |s| Ok(Edit::new(s)?))?;
        *o = EDITS.insert(EditSession {
            edit,
            scene: scene as usize,
            last_target: None,
        }) as *mut KpsEdit;
        Ok(())
    })
}

/// Release an edit. NULL is a no-op; KPS_ERROR_BUSY (not freed) while it is in use.
#[no_mangle]
pub extern "C" fn kps_edit_free(edit: *mut KpsEdit) -> KpsStatus {
    guard("kps_edit_free", || EDITS.remove(edit as usize))
}

fn goal_arrays<'a>(
    vertices: *const u32,
    weights: *const f64,
    n: usize,
) -> Result<(&'a [u32], &'a [f64]), FfiError> {
    Ok((
        slice(vertices, n, "vertices")?,
        slice(weights, n, "weights")?,
    ))
}

/// The goal: `n` vertices, their target positions `xyz` (3n, mm, absolute, in the frame of
/// `kps_scene_positions` at the snapshot) and soft-selection weights in [0, 1] (W of eq. 7). Replaces the previous goal; on error it stays.
#[no_mangle]
pub extern "C" fn kps_edit_set_goal(
    edit: *mut KpsEdit,
    vertices: *const u32,
    xyz: *const f64,
    weights: *const f64,
    n: usize,
) -> KpsStatus {
    guard("kps_edit_set_goal", || {
        let (v, w) = goal_arrays(vertices, weights, n)?;
        let x = slice(xyz, 3 * n, "xyz")?;
        with_edit(edit, |e| Ok(e.edit.set_goal(v, x, w)?))
    })
}

/// Goal helper: the selected vertices' snapshot positions transformed by `f`.
fn transformed_goal(
    edit: *mut KpsEdit,
    vertices: *const u32,
    weights: *const f64,
    n: usize,
    f: impl Fn([f64; 3]) -> [f64; 3],
) -> Result<(), FfiError> {
    let (v, w) = goal_arrays(vertices, weights, n)?;
    with_edit(edit, |e| {
        let nv = e.edit.n_vertices;
        let mut xyz = Vec::with_capacity(3 * n);
        for (i, &vi) in v.iter().enumerate() {
            let vi = vi as usize;
            if vi >= nv {
                return Err(FfiError::invalid(format!(
                    "vertices[{i}]: vertex {vi} does not exist ({nv} vertices)"
                )));
            }
            let x0 = &e.edit.x0;
            xyz.extend(f([x0[3 * vi], x0[3 * vi + 1], x0[3 * vi + 2]]));
        }
        Ok(e.edit.set_goal(v, &xyz, w)?)
    })
}

fn vec3(p: *const f64, name: &str) -> Result<[f64; 3], FfiError> {
    let s = slice(p, 3, name)?;
    if s.iter().any(|x| !x.is_finite()) {
        return Err(FfiError::invalid(format!("{name}: not finite")));
    }
    Ok([s[0], s[1], s[2]])
}

/// Goal: translate the selection by `d` (3 values, mm).
#[no_mangle]
pub extern "C" fn kps_edit_goal_translate(
    edit: *mut KpsEdit,
    vertices: *const u32,
    weights: *const f64,
    n: usize,
    d: *const f64,
) -> KpsStatus {
    guard("kps_edit_goal_translate", || {
        let d = vec3(d, "d")?;
        transformed_goal(edit, vertices, weights, n, |x| {
            [x[0] + d[0], x[1] + d[1], x[2] + d[2]]
        })
    })
}

/// Goal: rotate the selection by `angle` (radians, right-handed) about the axis `axis`
/// (3 values, any length > 0) through `pivot` (3 values, mm).
#[no_mangle]
pub extern "C" fn kps_edit_goal_rotate(
    edit: *mut KpsEdit,
    vertices: *const u32,
    weights: *const f64,
    n: usize,
    axis: *const f64,
    pivot: *const f64,
    angle: f64,
) -> KpsStatus {
    guard("kps_edit_goal_rotate", || {
        let a = vec3(axis, "axis")?;
        let c = vec3(pivot, "pivot")?;
        let len = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        if !(len > 0.0) || !angle.is_finite() {
            return Err(FfiError::invalid("axis must be nonzero and angle finite"));
        }
        let k = nalgebra::Vector3::new(a[0], a[1], a[2]) / len;
        let r = nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_unchecked(k), angle);
        transformed_goal(edit, vertices, weights, n, |x| {
            let p = r * nalgebra::Vector3::new(x[0] - c[0], x[1] - c[1], x[2] - c[2]);
            [p.x + c[0], p.y + c[1], p.z + c[2]]
        })
    })
}

/// Goal: scale the selection by `factor` about `pivot` (3 values, mm).
#[no_mangle]
pub extern "C" fn kps_edit_goal_scale(
    edit: *mut KpsEdit,
    vertices: *const u32,
    weights: *const f64,
    n: usize,
    pivot: *const f64,
    factor: f64,
) -> KpsStatus {
    guard("kps_edit_goal_scale", || {
        let c = vec3(pivot, "pivot")?;
        if !factor.is_finite() {
            return Err(FfiError::invalid("factor must be finite"));
        }
        transformed_goal(edit, vertices, weights, n, |x| {
            [
                c[0] + factor * (x[0] - c[0]),
                c[1] + factor * (x[1] - c[1]),
                c[2] + factor * (x[2] - c[2]),
            ]
        })
    })
}

/// The first-order target (eq. 7) for the current goal: x* into `xyz_out` (`len` ≥ 3·vertices,
/// x* = x₀ + S Δp in the snapshot's output frame: without anchors the frame's rule keeps the rod
/// network's weighted centroid and best-fit rotation over the layout, so a dragged region lifts
/// relative to the rest) and the report. The step stays where the linearization can hold: it
/// is shortened to a trust region and until the design it implies validates (see
/// `KpsTargetReport::limits`), so a well-formed goal never yields an invalid design; a large
/// edit is then reached by `kps_edit_advance`. Does not change the scene. The target and its
/// parameters are kept for `kps_edit_target_parameters` and `kps_edit_result`. Errors:
/// KPS_ERROR_INVALID_ARGUMENT (no goal), KPS_ERROR_INVALID_HANDLE (the scene was freed).
#[no_mangle]
pub extern "C" fn kps_edit_target(
    edit: *mut KpsEdit,
    xyz_out: *mut f64,
    len: usize,
    target_report: *mut KpsTargetReport,
) -> KpsStatus {
    guard("kps_edit_target", || {
        with_edit(edit, |e| {
            let o = out_slice(xyz_out, len, 3 * e.edit.n_vertices, "xyz_out")?;
            let scene = e.scene as *mut KpsScene;
            let t = with_scene(scene, |s| Ok(e.edit.target(s)?))?;
            o.copy_from_slice(&t.x_star);
            // SAFETY: a non-NULL `target_report` points to writable storage (API contract).
            if let Some(r) = unsafe { target_report.as_mut() } {
                *r = KpsTargetReport {
                    predicted_error: t.predicted_error,
                    force_norm: t.force_norm,
                    force_residual: t.force_residual,
                    seconds: t.seconds,
                    force_seconds: t.force_seconds,
                    initial_error: t.initial_error,
                    goal_fraction: t.goal_fraction,
                    step_fraction: t.step_fraction,
                    limits: t.limits,
                };
            }
            e.last_target = Some(t);
            Ok(())
        })
    })
}

/// What `kps_edit_advance` did (written whenever it ran).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct KpsAdvanceReport {
    /// ‖W(x̃ − X)‖ over the goal at the edit's snapshot, mm (X as `kps_scene_positions`).
    pub goal_distance_before: f64,
    /// The same at the new equilibrium (= before when no step was kept).
    pub goal_distance_after: f64,
    /// Fraction of the target's parameter step applied: 1, ½, … 1/32 (0 when none was kept).
    pub step_fraction: f64,
    /// Equilibrium solves (one per step fraction tried).
    pub solves: u32,
    /// Their Newton iterations in all.
    pub iterations: u32,
    /// Wall time of the call (solves and the new snapshot's S), seconds.
    pub seconds: f64,
    /// The call's status (same as its return value).
    pub status: KpsStatus,
}

/// A progressive step (paper §5.3): apply the last target's parameters to the scene, solve
/// the equilibrium (warm) and re-snapshot the edit there (x₀, p₀, S recomputed), keeping its
/// goal. Then `kps_edit_target` continues from the new state: alternating the two reaches a
/// large drag whose first-order target the trust region or the force residual limits. The step
/// is kept only if the re-solved shape is closer to the goal; otherwise it is halved (down to
/// 1/32, the scene restored in between). `options` may be NULL (defaults). On KPS_OK the scene
/// holds the new equilibrium and the edit its snapshot; on KPS_ERROR_NOT_CONVERGED (no
/// fraction brought the shape closer) both are unchanged. Errors: KPS_ERROR_INVALID_ARGUMENT
/// (no target yet, or the scene was changed since the snapshot), KPS_ERROR_INVALID_HANDLE.
#[no_mangle]
pub extern "C" fn kps_edit_advance(
    edit: *mut KpsEdit,
    options: *const super::solve::KpsSolveOptions,
    report: *mut KpsAdvanceReport,
) -> KpsStatus {
    let mut rep_copy: Option<KpsAdvanceReport> = None;
    let status = guard("kps_edit_advance", || {
        // SAFETY: a non-NULL `options` points to a valid KpsSolveOptions (API contract).
        let set = match unsafe { options.as_ref() } {
            Some(o) => super::solve::settings(o)?,
            None => crate::solve::newton::NewtonSettings::default(),
        };
        with_edit(edit, |e| {
            let target_p = e
                .last_target
                .as_ref()
                .ok_or_else(|| FfiError::invalid("no target yet: call kps_edit_target first"))?
                .parameters
                .clone();
            let scene = e.scene as *mut KpsScene;
            let (rep, res) = with_scene(scene, |s| {
                Ok(crate::inverse::advance::advance(
                    &mut e.edit,
                    s,
                    &target_p,
                    &set,
                ))
            })?;
            if res.is_ok() {
                e.last_target = None; // the snapshot moved: a new target is needed
            }
            let status = match &res {
                Ok(()) => KpsStatus::KPS_OK,
                Err(err) => FfiError::from(err.clone()).status,
            };
            rep_copy = Some(KpsAdvanceReport {
                goal_distance_before: rep.goal_distance_before,
                goal_distance_after: rep.goal_distance_after,
                step_fraction: rep.step_fraction,
                solves: rep.solves,
                iterations: rep.iterations,
                seconds: rep.seconds,
                status,
            });
            res.map_err(FfiError::from)
        })
    });
    // SAFETY: a non-NULL `report` points to writable storage (API contract).
    if let (Some(r), Some(o)) = (rep_copy, unsafe { report.as_mut() }) {
        *o = KpsAdvanceReport { status, ..r };
    }
    status
}

/// The parameters p₀ + Δp of the last target (`n` ≥ parameter count; widths within bounds).
#[no_mangle]
pub extern "C" fn kps_edit_target_parameters(
    edit: *const KpsEdit,
    p: *mut f64,
    n: usize,
) -> KpsStatus {
    guard("kps_edit_target_parameters", || {
        with_edit(edit, |e| {
            let t = e
                .last_target
                .as_ref()
                .ok_or_else(|| FfiError::invalid("no target yet: call kps_edit_target first"))?;
            let o = out_slice(p, n, t.parameters.len(), "p")?;
            o.copy_from_slice(&t.parameters);
            Ok(())
        })
    })
}

/// Default result options (tolerance 1e-9, 30 iterations, constraint weight 100, goal blend 1,
/// rest weight 0, no callback).
#[no_mangle]
pub extern "C" fn kps_result_options_default(options: *mut KpsResultOptions) -> KpsStatus {
    guard("kps_result_options_default", || {
        let o = out(options, "options")?;
        let d = ResultSettings::default();
        *o = KpsResultOptions {
            tolerance: d.tolerance,
            max_iterations: d.max_iterations,
            constraint_weight: d.constraint_weight,
            goal_blend: d.goal_blend,
            rest_weight: d.rest_weight,
            progress: None,
            user_data: std::ptr::null_mut(),
        };
        Ok(())
    })
}

/// The nonlinear result optimization (eq. 8, SQP; objective: `KpsResultOptions::goal_blend`)
/// from the edit's snapshot, towards the goal and/or the last target x*: on KPS_OK (it
/// converged) the scene's design and state are the optimized result, and the report says how
/// close to the goal it got (in the frame of `kps_scene_positions`); it never ends farther
/// from the goal than it started. On KPS_ERROR_NOT_CONVERGED (iteration
/// limit, or no step decreases the objective), KPS_ERROR_CANCELLED or another failure the scene
/// is at the best accepted iterate — the state before the call if no iterate was accepted.
/// `options` may be NULL (defaults); `result_report` (may be NULL) is written whenever it ran.
#[no_mangle]
pub extern "C" fn kps_edit_result(
    edit: *mut KpsEdit,
    options: *const KpsResultOptions,
    result_report: *mut KpsResultReport,
) -> KpsStatus {
    let mut rep_copy: Option<KpsResultReport> = None;
    let status = guard("kps_edit_result", || {
        // SAFETY: a non-NULL `options` points to a valid KpsResultOptions (API contract).
        let opts = match unsafe { options.as_ref() } {
            Some(o) => *o,
            None => {
                let mut o = std::mem::MaybeUninit::<KpsResultOptions>::uninit();
                kps_result_options_default(o.as_mut_ptr());
                // SAFETY: kps_result_options_default wrote every field.
                unsafe { o.assume_init() }
            }
        };
        if !(opts.tolerance.is_finite() && opts.tolerance > 0.0) {
            return Err(FfiError::invalid(
                "options.tolerance: must be positive and finite",
            ));
        }
        if !(opts.constraint_weight.is_finite() && opts.constraint_weight >= 0.0) {
            return Err(FfiError::invalid(
                "options.constraint_weight: must be finite and ≥ 0",
            ));
        }
        if !(opts.goal_blend >= 0.0 && opts.goal_blend <= 1.0) {
            return Err(FfiError::invalid("options.goal_blend: must be in [0, 1]"));
        }
        if !(opts.rest_weight >= 0.0 && opts.rest_weight.is_finite()) {
            return Err(FfiError::invalid(
                "options.rest_weight: must be a finite number ≥ 0",
            ));
        }
        let set = ResultSettings {
            tolerance: opts.tolerance,
            max_iterations: opts.max_iterations,
            constraint_weight: opts.constraint_weight,
            goal_blend: opts.goal_blend,
            rest_weight: opts.rest_weight,
            ..Default::default()
        };
        with_edit(edit, |e| {
            let x_star = e
                .last_target
                .as_ref()
                .ok_or_else(|| FfiError::invalid("no target yet: call kps_edit_target first"))?
                .x_star
                .clone();
            let scene = e.scene as *mut KpsScene;
            let (rep, res) = with_scene(scene, |s| {
                let mut cb = |it: u32, f: f64| -> bool {
                    match opts.progress {
                        Some(p) => p(it, f, opts.user_data) != 0,
                        None => false,
                    }
                };
                Ok(optimize(&e.edit, s, &x_star, &set, &mut cb))
            })?;
            let status = match &res {
                Ok(()) => KpsStatus::KPS_OK,
                Err(err) => FfiError::from(err.clone()).status,
            };
            rep_copy = Some(KpsResultReport {
                iterations: rep.iterations,
                initial_objective: rep.initial_objective,
                objective: rep.objective,
                solves: rep.solves,
                seconds: rep.seconds,
                stable: rep.stable,
                status,
                goal_distance_before: rep.goal_distance_before,
                goal_distance_after: rep.goal_distance_after,
                goal_fraction: crate::inverse::edit::fraction_closed(
                    rep.goal_distance_before,
                    rep.goal_distance_after,
                ),
                limits: rep.limits,
            });
            res.map_err(|err: Error| {
                FfiError::new(
                    FfiError::from(err).status,
                    format!("{} ({} iterations)", rep.message, rep.iterations),
                )
            })
        })
    });
    // SAFETY: a non-NULL `result_report` points to writable storage (API contract).
    if let (Some(r), Some(o)) = (rep_copy, unsafe { result_report.as_mut() }) {
        *o = KpsResultReport { status, ..r };
    }
    status
}
