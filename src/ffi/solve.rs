//! C API: static equilibrium (options, step, solve, report), forward edits, mesh export.

use super::design::{with_design, KpsDesign};
use super::guard::{cstr, guard, out, slice, FfiError};
use super::scene::{with_scene, KpsScene};
use super::status::KpsStatus;
use crate::error::Error;
use crate::solve::newton::{NewtonSettings, SolveReport};
use std::os::raw::{c_char, c_void};

/// Progress callback: called at every iterate — before each Newton iteration and once more at
/// the final state, so `iterations + 1` times — with the number of iterations done so far in
/// this call, the dimensionless residual and the energy (N·mm); a non-zero return cancels the solve
/// (KPS_ERROR_CANCELLED; the scene keeps the last accepted iterate). Called on the solving
/// thread; it must not call kps functions on the same scene (that returns KPS_ERROR_BUSY).
pub type KpsProgressFn = Option<
    extern "C" fn(iteration: u32, residual: f64, energy: f64, user_data: *mut c_void) -> i32,
>;

/// `KpsProgress::phase`: solving a coarser mesh of the design (the coarse start).
pub const KPS_PHASE_COARSE: u32 = 0;
/// `KpsProgress::phase`: an intermediate anchor-continuation stage (supports on their way).
pub const KPS_PHASE_STAGE: u32 = 1;
/// `KpsProgress::phase`: the scene's own mesh with the supports at their targets.
pub const KPS_PHASE_FINAL: u32 = 2;

/// Where a solve is (`KpsSolveOptions::progress_info`).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct KpsProgress {
    /// Iterations done so far in the call (coarse levels included), as `KpsProgressFn` gets it.
    pub iteration: u32,
    /// Dimensionless residual of the current iterate.
    pub residual: f64,
    /// Its energy (N·mm).
    pub energy: f64,
    /// `KPS_PHASE_COARSE`, `KPS_PHASE_STAGE` or `KPS_PHASE_FINAL`.
    pub phase: u32,
    /// Mesh level, 1 = coarsest, `levels` = the scene's own mesh (1 of 1 without a coarse start).
    pub level: u32,
    /// Number of mesh levels of this solve.
    pub levels: u32,
    /// Anchor-continuation stage at this level, 1-based, of `stages` (1 of 1 without supports
    /// to move).
    pub stage: u32,
    /// Number of stages at this level.
    pub stages: u32,
    /// Estimate of the fraction done, in [0, 1], nondecreasing within a call and 1 at a
    /// converged end, for a progress bar: the coarsest level of a coarse start counts 70 %, the
    /// finer levels share the rest, stages of a level count equally, each stage by its
    /// iterations (0.85·i/(i + 30)) until its residual is within 3 decades of the tolerance,
    /// then by the decades left (0.9 at 2, 0.95 at 1). Measured on the bundled designs, the
    /// mean |fraction − i/N| over a solve of N iterations is 0.16.
    pub fraction: f64,
}

/// Progress callback with the phase (`KpsProgress`), called with `progress` at every iterate;
/// a non-zero return cancels the solve.
pub type KpsProgressInfoFn =
    Option<extern "C" fn(info: *const KpsProgress, user_data: *mut c_void) -> i32>;

/// Options of `kps_scene_solve`; fill with `kps_solve_options_default`.
#[repr(C)]
#[derive(Clone, Copy)]
pub struct KpsSolveOptions {
    /// Dimensionless residual target ‖g‖/‖Σ|g_e|‖ over free DOFs (default 1e-9).
    pub tolerance: f64,
    /// Newton iteration limit (default 500; each iteration is one factorization).
    pub max_iterations: u32,
    /// Optional progress/cancel callback (NULL for none).
    pub progress: KpsProgressFn,
    /// Passed unchanged to `progress`.
    pub user_data: *mut c_void,
    /// A solve from the flat layout of a scene with at least this many vertices and no
    /// anchors first solves the design at twice the edge lengths (recursively) and starts
    /// from that shape; 0 = never. Iterations, budget and progress numbers include the coarse
    /// levels. Default 2000 (Table 1 sizes: 2–3× faster cold; the result can be a different,
    /// equally stable equilibrium than the direct solve's).
    pub coarse_start_vertices: u32,
    /// Optional progress callback with the phase and a fraction-done estimate (NULL for
    /// none); it gets `user_data` too. Both callbacks may be set.
    pub progress_info: KpsProgressInfoFn,
}

/// What a step or solve did. Written whenever the solver ran, also when it returns
/// KPS_ERROR_NOT_CONVERGED, KPS_ERROR_CANCELLED or KPS_ERROR_NUMERICAL (then `status` says so).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct KpsSolveReport {
    /// Newton iterations taken (factorizations of the Hessian).
    pub iterations: u32,
    /// Final dimensionless residual.
    pub residual: f64,
    /// Final total energy (N·mm).
    pub energy: f64,
    /// Estimate of the smallest eigenvalue of the gauge-fixed Hessian (DOF units); its sign
    /// agrees with the Cholesky inertia test behind `stable`. NaN when not estimated.
    pub min_eigenvalue: f64,
    /// Wall time of the call, seconds.
    pub seconds: f64,
    /// Residual ≤ tolerance and the Hessian factored without regularization.
    pub stable: bool,
    /// The call's status (same as its return value).
    pub status: KpsStatus,
}

fn report(r: &SolveReport, status: KpsStatus) -> KpsSolveReport {
    KpsSolveReport {
        iterations: r.iterations,
        residual: r.residual,
        energy: r.energy,
        min_eigenvalue: r.min_eigenvalue,
        seconds: r.seconds,
        stable: r.stable,
        status,
    }
}

fn status_of(e: &Error) -> KpsStatus {
    FfiError::from(e.clone()).status
}

/// Default options (tolerance 1e-9, 500 iterations, no callback, coarse start from 2000
/// vertices).
#[no_mangle]
pub extern "C" fn kps_solve_options_default(options: *mut KpsSolveOptions) -> KpsStatus {
    guard("kps_solve_options_default", || {
        let o = out(options, "options")?;
        let d = NewtonSettings::default();
        *o = KpsSolveOptions {
            tolerance: d.tolerance,
            max_iterations: d.max_iterations,
            progress: None,
            user_data: std::ptr::null_mut(),
            coarse_start_vertices: d.coarse_start_vertices as u32,
            progress_info: None,
        };
        Ok(())
    })
}

pub(crate) fn settings(o: &KpsSolveOptions) -> Result<NewtonSettings, FfiError> {
    let set = NewtonSettings {
        tolerance: o.tolerance,
        max_iterations: o.max_iterations,
        coarse_start_vertices: o.coarse_start_vertices as usize,
        ..Default::default()
    };
    set.validate("options")?;
    Ok(set)
}

/// Run Newton to static equilibrium from the current state (warm after an edit; the flat
/// layout, left deterministically along `initial`, for a new scene). Returns KPS_OK when the
/// residual reached the tolerance and the equilibrium is stable; KPS_ERROR_NOT_CONVERGED,
/// KPS_ERROR_CANCELLED or KPS_ERROR_NUMERICAL otherwise, with the scene at the last accepted
/// iterate and `*report_out` (if non-NULL) describing what happened. `options` may be NULL
/// (defaults). The message (kps_last_error_message) says why it stopped.
#[no_mangle]
pub extern "C" fn kps_scene_solve(
    scene: *mut KpsScene,
    options: *const KpsSolveOptions,
    report_out: *mut KpsSolveReport,
) -> KpsStatus {
    let mut rep_copy: Option<KpsSolveReport> = None;
    let status = guard("kps_scene_solve", || {
        // SAFETY: a non-NULL `options` points to a valid KpsSolveOptions (API contract).
        let opts = match unsafe { options.as_ref() } {
            Some(o) => *o,
            None => {
                let d = NewtonSettings::default();
                KpsSolveOptions {
                    tolerance: d.tolerance,
                    max_iterations: d.max_iterations,
                    progress: None,
                    user_data: std::ptr::null_mut(),
                    coarse_start_vertices: d.coarse_start_vertices as u32,
                    progress_info: None,
                }
            }
        };
        let set = settings(&opts)?;
        let (rep, res) = with_scene(scene, |s| {
            let mut cb = |p: &crate::scene::Progress| -> bool {
                let a = opts
                    .progress
                    .is_some_and(|f| f(p.iteration, p.residual, p.energy, opts.user_data) != 0);
                let b = opts.progress_info.is_some_and(|f| {
                    let info = KpsProgress {
                        iteration: p.iteration,
                        residual: p.residual,
                        energy: p.energy,
                        phase: match p.phase {
                            crate::scene::Phase::Coarse => KPS_PHASE_COARSE,
                            crate::scene::Phase::Stage => KPS_PHASE_STAGE,
                            crate::scene::Phase::Final => KPS_PHASE_FINAL,
                        },
                        level: p.level,
                        levels: p.levels,
                        stage: p.stage,
                        stages: p.stages,
                        fraction: p.fraction,
                    };
                    f(&info, opts.user_data) != 0
                });
                a || b
            };
            Ok(s.solve_phased(&set, &mut cb))
        })?;
        let st = match &res {
            Ok(()) if rep.stable => KpsStatus::KPS_OK,
            Ok(()) => KpsStatus::KPS_ERROR_NOT_CONVERGED,
            Err(e) => status_of(e),
        };
        rep_copy = Some(report(&rep, st));
        match res {
            Ok(()) if rep.stable => Ok(()),
            Ok(()) => Err(FfiError::new(
                KpsStatus::KPS_ERROR_NOT_CONVERGED,
                rep.message,
            )),
            Err(e) => Err(FfiError::new(
                status_of(&e),
                format!(
                    "{} ({} iterations, residual {:.3e})",
                    rep.message, rep.iterations, rep.residual
                ),
            )),
        }
    });
    if let (Some(r), false) = (rep_copy, report_out.is_null()) {
        // SAFETY: non-NULL report pointer provided by the caller.
        unsafe { *report_out = r };
    }
    status
}

/// One Newton iteration from the current state (none if it is already a stable equilibrium:
/// then `iterations` is 0); `*report_out` describes the state reached. KPS_OK unless the step
/// failed. Not thread-safe per scene (KPS_ERROR_BUSY on concurrent use).
#[no_mangle]
pub extern "C" fn kps_scene_step(
    scene: *mut KpsScene,
    report_out: *mut KpsSolveReport,
) -> KpsStatus {
    let mut rep_copy: Option<KpsSolveReport> = None;
    let status = guard("kps_scene_step", || {
        let (rep, res) = with_scene(scene, |s| Ok(s.step(&NewtonSettings::default())))?;
        let st = match &res {
            Ok(()) => KpsStatus::KPS_OK,
            Err(e) => status_of(e),
        };
        rep_copy = Some(report(&rep, st));
        res.map_err(|e| FfiError::new(status_of(&e), e.message))
    });
    if let (Some(r), false) = (rep_copy, report_out.is_null()) {
        // SAFETY: non-NULL report pointer provided by the caller.
        unsafe { *report_out = r };
    }
    status
}

/// Forward edit: give the scene a new design (the design handle is copied). With the same
/// topology (control-point count, rods, splits, fabric presence and holes, resolution,
/// anchors) the mesh is kept, the rest state follows the new parameters, and the current
/// equilibrium is carried along by a first-order prediction of the edit (so positions move
/// at once: x + SΔp when S is cached, else one solve with the equilibrium's factorization,
/// else a push-forward of the rest change) as the warm start of the next solve; otherwise the
/// scene is rebuilt and seeded from the current shape. On error the scene is unchanged.
/// Errors: KPS_ERROR_INVALID_DESIGN (the new mesh cannot be built, e.g. beyond the vertex
/// limit).
#[no_mangle]
pub extern "C" fn kps_scene_set_design(
    scene: *mut KpsScene,
    design: *const KpsDesign,
) -> KpsStatus {
    guard("kps_scene_set_design", || {
        let d = with_design(design, |d| Ok(d.clone()))?;
        // Scene::set_design commits only on success.
        with_scene(scene, |s| {
            s.set_design(&d).map(|_| ()).map_err(FfiError::from)
        })
    })
}

/// Remesh the fabric at the scene's current design (the mesh a new scene of it would get) and
/// start from the current deployed shape, carried over by interpolation; solve next. Use it
/// after edits that moved the layout far from the mesh it was built on (a result limited by
/// `KPS_RESULT_LIMIT_MESH`); edit sessions and vertex indices of the old mesh no longer apply.
/// On error the scene is unchanged.
#[no_mangle]
pub extern "C" fn kps_scene_remesh(scene: *mut KpsScene) -> KpsStatus {
    guard("kps_scene_remesh", || {
        with_scene(scene, |s| s.remesh().map_err(FfiError::from))
    })
}

fn write_file<T: AsRef<[u8]>>(
    path: *const c_char,
    text: impl FnOnce() -> Result<T, FfiError>,
) -> Result<(), FfiError> {
    let p = cstr(path, "path")?;
    let t = text()?;
    std::fs::write(p, t).map_err(|e| FfiError::new(KpsStatus::KPS_ERROR_IO, format!("{p}: {e}")))
}

/// Write the scene's mesh and rods as Wavefront OBJ at caller-given positions `xyz` (3 per
/// vertex, `n` ≥ 3·vertices; e.g. an edit target, a goal, or positions plus a mode's shape), in
/// the same layout as `kps_scene_write_obj`. Errors: KPS_ERROR_BUFFER_TOO_SMALL (`n`),
/// KPS_ERROR_INVALID_ARGUMENT (a coordinate is not finite), KPS_ERROR_IO.
#[no_mangle]
pub extern "C" fn kps_scene_write_obj_positions(
    scene: *const KpsScene,
    xyz: *const f64,
    n: usize,
    path: *const c_char,
) -> KpsStatus {
    guard("kps_scene_write_obj_positions", || {
        write_file(path, || {
            with_scene(scene, |s| {
                let need = 3 * s.layout.len();
                if n < need {
                    return Err(FfiError::new(
                        KpsStatus::KPS_ERROR_BUFFER_TOO_SMALL,
                        format!("xyz: {n} values given, {need} needed (3 per vertex)"),
                    ));
                }
                let v = slice(xyz, need, "xyz")?;
                if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                    return Err(FfiError::invalid(format!(
                        "xyz[{i}]: not a finite number (vertex {}, axis {})",
                        i / 3,
                        i % 3
                    )));
                }
                let p: Vec<[f64; 3]> = v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
                Ok(crate::export::mesh_files::obj_of(s, &p, "given positions"))
            })
        })
    })
}

/// Write the current shape as Wavefront OBJ (vertices in mm, fabric triangles, each design
/// rod as a polyline `l` in group `rod_<id>`). Errors: KPS_ERROR_IO.
#[no_mangle]
pub extern "C" fn kps_scene_write_obj(scene: *const KpsScene, path: *const c_char) -> KpsStatus {
    guard("kps_scene_write_obj", || {
        write_file(path, || {
            with_scene(scene, |s| Ok(crate::export::mesh_files::obj(s)))
        })
    })
}

/// Write the current shape as `kps_scene_write_obj` does, plus every printed (non-ghost) rod as
/// a solid: its rectangular cross-section (the binormal width along the material frame's first
/// director, in the fabric plane at rest; the normal width along the second, the fabric normal
/// at rest; centred on the centreline) swept along the deployed rod, closed by end caps on open
/// rods, quads with outward normals. The solid's corners follow the mesh vertices (4 per rod
/// vertex, so the mesh's vertex numbering is unchanged); faces in group `rod_<id>_solid`.
/// Errors: KPS_ERROR_IO.
#[no_mangle]
pub extern "C" fn kps_scene_write_obj_solids(
    scene: *const KpsScene,
    path: *const c_char,
) -> KpsStatus {
    guard("kps_scene_write_obj_solids", || {
        write_file(path, || {
            with_scene(scene, |s| Ok(crate::export::mesh_files::obj_with_solids(s)))
        })
    })
}

/// Write the current shape as binary STL (mm, f32): the fabric triangles (a surface without
/// thickness) and the rod solids of `kps_scene_write_obj_solids`, each quad as two triangles,
/// with unit normals. Errors: KPS_ERROR_IO.
#[no_mangle]
pub extern "C" fn kps_scene_write_stl(scene: *const KpsScene, path: *const c_char) -> KpsStatus {
    guard("kps_scene_write_stl", || {
        write_file(path, || {
            with_scene(scene, |s| Ok(crate::export::mesh_files::stl(s)))
        })
    })
}

/// Write the current shape as ASCII PLY with per-vertex `min_stretch` (fabric minimum
/// principal stretch relative to its rest; < 1 = sagging; NaN off fabric) and `rod_strain`
/// (rod axial strain; < 0 = compression; 0 off rods). Errors: KPS_ERROR_IO.
#[no_mangle]
pub extern "C" fn kps_scene_write_ply(scene: *const KpsScene, path: *const c_char) -> KpsStatus {
    guard("kps_scene_write_ply", || {
        write_file(path, || {
            with_scene(scene, |s| Ok(crate::export::mesh_files::ply(s)))
        })
    })
}
