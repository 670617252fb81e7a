//! C API: other stable states of the same design (multistability).

use super::guard::{guard, out, FfiError};
use super::scene::{with_scene, KpsScene};
use super::solve::{settings, KpsSolveOptions};
use super::status::KpsStatus;
use crate::scene::StateSearch;
use crate::solve::newton::NewtonSettings;
use std::os::raw::c_void;

/// Called before each probe of `kps_scene_find_states` with the probe's number (0-based) and
/// the number of probes; a non-zero return cancels the search (KPS_ERROR_CANCELLED; the
/// states found so far are kept).
pub type KpsStateSearchProgressFn =
    Option<extern "C" fn(probe: u32, probes: u32, user_data: *mut c_void) -> i32>;

/// Options of `kps_scene_find_states`; fill with `kps_state_search_options_default`.
#[repr(C)]
#[derive(Clone, Copy)]
pub struct KpsStateSearchOptions {
    /// Number of probes, 1 … 64 (default 6). Each is one cold deploy of a perturbed copy of
    /// the design plus a re-solve on this scene's mesh: about 1–2 cold solves of time.
    pub probes: u32,
    /// Control-point move of a probe, mm (default 1e-6: the same design to any printer).
    pub perturbation: f64,
    /// States whose control points lie within this RMS distance (mm, after the best rigid
    /// alignment of each part) are one state (default 0.5).
    pub distinct: f64,
    /// States whose energies agree to this relative difference are one state drifting along
    /// a near-zero-energy mode, however far apart (default 1e-7).
    pub same_energy: f64,
    /// Newton settings of every solve (NULL: `kps_solve_options_default`; callbacks in it
    /// are not called).
    pub solve: *const KpsSolveOptions,
    /// Optional callback before each probe (NULL for none).
    pub progress: KpsStateSearchProgressFn,
    /// Passed unchanged to `progress`.
    pub user_data: *mut c_void,
}

/// What `kps_scene_find_states` did. Written on KPS_OK and on KPS_ERROR_CANCELLED.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct KpsStateSearchReport {
    /// Probes run.
    pub probes: u32,
    /// Probes that reached a stable state on this scene's mesh.
    pub solved: u32,
    /// Probes that came back to the current state.
    pub current: u32,
    /// Largest control-point RMS distance (mm) among those: how far the shape drifts along
    /// near-zero-energy modes (0 when none came back).
    pub current_spread: f64,
    /// Distinct other stable states found (`kps_scene_found_state`).
    pub states: u32,
    /// Energy of the current state (N·mm).
    pub current_energy: f64,
    /// Lowest energy among the current and the found states (N·mm).
    pub lowest_energy: f64,
    /// Wall time, seconds.
    pub seconds: f64,
}

/// One found stable state (`kps_scene_found_state`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct KpsFoundState {
    /// Energy (N·mm).
    pub energy: f64,
    /// Smallest Hessian eigenvalue estimate of its stability check (DOF units, > 0).
    pub min_eigenvalue: f64,
    /// RMS distance of its control points from the current state's (mm), after the best
    /// rigid alignment of each part (disconnected parts move independently).
    pub rms: f64,
    /// Largest control-point distance from the current state (mm), same alignment.
    pub max: f64,
    /// The probe that found it first (0-based).
    pub probe: u32,
    /// How many probes reached it.
    pub hits: u32,
    /// Largest control-point RMS distance (mm) of a probe result counted as this state.
    pub spread: f64,
}

/// Default options: 6 probes, 1e-6 mm, distinct beyond 0.5 mm and 1e-7 in energy, default
/// solve options, no callback.
#[no_mangle]
pub extern "C" fn kps_state_search_options_default(
    options: *mut KpsStateSearchOptions,
) -> KpsStatus {
    guard("kps_state_search_options_default", || {
        let o = out(options, "options")?;
        let d = StateSearch::default();
        *o = KpsStateSearchOptions {
            probes: d.probes,
            perturbation: d.perturbation,
            distinct: d.distinct,
            same_energy: d.same_energy,
            solve: std::ptr::null(),
            progress: None,
            user_data: std::ptr::null_mut(),
        };
        Ok(())
    })
}

/// Look for other stable states of the scene's design. Which stable state a cold deploy
/// reaches can hinge on round-off (a control point moved by 1e-9 mm changes the mesh and the
/// path off the flat layout); each probe deploys a copy of the design with one control point
/// moved by `perturbation` (first, where the problem is not symmetric about the layout plane,
/// the opposite `initial`), carries that shape onto this scene's mesh and re-solves it here,
/// so every state found is a stable equilibrium of exactly this design and mesh. The scene
/// must be at a stable equilibrium (a solve that returned KPS_OK) and is left exactly as it
/// was. Results are kept on the scene until its state or design changes: read them with
/// `kps_scene_found_state`, switch with `kps_scene_adopt_state`. `options` may be NULL
/// (defaults). Errors: KPS_ERROR_NOT_CONVERGED (not at a stable equilibrium),
/// KPS_ERROR_INVALID_ARGUMENT (an option out of range, named), KPS_ERROR_CANCELLED.
#[no_mangle]
pub extern "C" fn kps_scene_find_states(
    scene: *mut KpsScene,
    options: *const KpsStateSearchOptions,
    report_out: *mut KpsStateSearchReport,
) -> KpsStatus {
    let mut rep_copy: Option<KpsStateSearchReport> = None;
    let status = guard("kps_scene_find_states", || {
        // SAFETY: a non-NULL `options` points to a valid KpsStateSearchOptions (API contract).
        let o = unsafe { options.as_ref() }.copied();
        let d = StateSearch::default();
        let search = o.map_or(d.clone(), |o| StateSearch {
            probes: o.probes,
            perturbation: o.perturbation,
            distinct: o.distinct,
            same_energy: o.same_energy,
        });
        search
            .validate()
            .map_err(|e| FfiError::invalid(format!("options.{}", e.message)))?;
        // SAFETY: a non-NULL `solve` points to a valid KpsSolveOptions (API contract).
        let newton = match o.and_then(|o| unsafe { o.solve.as_ref() }) {
            Some(s) => settings(s)?,
            None => NewtonSettings::default(),
        };
        let (progress, user_data) =
            o.map_or((None, std::ptr::null_mut()), |o| (o.progress, o.user_data));
        let mut cancel = |k: u32, n: u32| progress.is_some_and(|f| f(k, n, user_data) != 0);
        with_scene(scene, |s| {
            let r = s.find_states(&newton, &search, &mut cancel);
            // A finished or cancelled search keeps its full report on the scene.
            let done = r
                .as_ref()
                .map_or_else(|e| e.kind == crate::error::ErrorKind::Cancelled, |_| true);
            if done {
                rep_copy = s.state_search().map(|r| KpsStateSearchReport {
                    probes: r.probes,
                    solved: r.solved,
                    current: r.current,
                    current_spread: r.current_spread,
                    states: r.states as u32,
                    current_energy: r.current_energy,
                    lowest_energy: r.lowest_energy,
                    seconds: r.seconds,
                });
            }
            r.map(|_| ()).map_err(FfiError::from)
        })
    });
    if let (Some(r), false) = (rep_copy, report_out.is_null()) {
        // SAFETY: non-NULL report pointer provided by the caller.
        unsafe { *report_out = r };
    }
    status
}

/// Found state `index` of the last `kps_scene_find_states` (lowest energy first; the count is
/// the report's `states`). KPS_ERROR_INVALID_ARGUMENT when `index` is out of range (also once
/// the state or design changed, which clears the list).
#[no_mangle]
pub extern "C" fn kps_scene_found_state(
    scene: *const KpsScene,
    index: u32,
    state_out: *mut KpsFoundState,
) -> KpsStatus {
    guard("kps_scene_found_state", || {
        let o = out(state_out, "state_out")?;
        let f = with_scene(scene, |s| {
            let list = s.found_states();
            list.get(index as usize).cloned().ok_or_else(|| {
                FfiError::invalid(format!(
                    "index: {index} is out of range ({} found states)",
                    list.len()
                ))
            })
        })?;
        *o = KpsFoundState {
            energy: f.energy,
            min_eigenvalue: f.min_eigenvalue,
            rms: f.rms,
            max: f.max,
            probe: f.probe,
            hits: f.hits,
            spread: f.spread,
        };
        Ok(())
    })
}

/// Make found state `index` the scene's state (positions, exports, S and edits then refer to
/// it). The state it replaces takes its place in the list (the order is kept), so adopting
/// the same index again goes back; distances are then measured from the new state. Errors:
/// KPS_ERROR_INVALID_ARGUMENT (`index` out of range).
#[no_mangle]
pub extern "C" fn kps_scene_adopt_state(scene: *mut KpsScene, index: u32) -> KpsStatus {
    guard("kps_scene_adopt_state", || {
        with_scene(scene, |s| {
            s.adopt_state(index as usize).map_err(FfiError::from)
        })
    })
}
