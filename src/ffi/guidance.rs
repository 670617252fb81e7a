//! C API: design guidance (paper §5.1; issue 8) — per-vertex fields, per-rod strain and the
//! design report of the scene's current state.

use super::guard::{guard, out, out_slice, write_string, FfiError};
use super::scene::{with_scene, KpsScene};
use super::status::KpsStatus;
use crate::export::{fields, report};
use std::os::raw::c_char;

/// `kps_scene_field`: rod axial strain ℓ/ℓ̄ − 1 per vertex (mean over incident simulated rod
/// edges; compression < 0; 0 off rods).
pub const KPS_FIELD_ROD_STRAIN: u32 = 0;
/// `kps_scene_field`: fabric minimum principal stretch per vertex relative to the rest
/// (layout / s), area-weighted over incident triangles; below 1 the fabric sags or wrinkles;
/// NaN off fabric and for `tension` films.
pub const KPS_FIELD_FABRIC_MIN_STRETCH: u32 = 1;
/// `kps_scene_field`: fabric maximum principal stretch per vertex (as the minimum).
pub const KPS_FIELD_FABRIC_MAX_STRETCH: u32 = 2;

/// Axial strain summary of one design rod (`kps_scene_rod_strain`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct KpsRodStrain {
    /// Most compressive (lowest) edge strain.
    pub min: f64,
    /// Length-weighted mean strain (relative change of the rod's length).
    pub mean: f64,
    /// Highest edge strain.
    pub max: f64,
    /// Mesh vertex at the start of the most compressed edge.
    pub min_vertex: u32,
}

/// Fill `values` (length `n` ≥ vertex count) with guidance field `field` (KPS_FIELD_*) of the
/// current state, one value per mesh vertex. Errors: KPS_ERROR_INVALID_ARGUMENT (unknown
/// field), KPS_ERROR_BUFFER_TOO_SMALL.
#[no_mangle]
pub extern "C" fn kps_scene_field(
    scene: *const KpsScene,
    field: u32,
    values: *mut f64,
    n: usize,
) -> KpsStatus {
    guard("kps_scene_field", || {
        let v = with_scene(scene, |s| {
            Ok(match field {
                KPS_FIELD_ROD_STRAIN => fields::rod_axial_strain(&s.model, &s.positions),
                KPS_FIELD_FABRIC_MIN_STRETCH => fields::fabric_min_stretch(&s.model, &s.positions),
                KPS_FIELD_FABRIC_MAX_STRETCH => fields::fabric_max_stretch(&s.model, &s.positions),
                f => {
                    return Err(FfiError::invalid(format!(
                        "field: unknown field {f} (KPS_FIELD_ROD_STRAIN, _FABRIC_MIN_STRETCH, _FABRIC_MAX_STRETCH)"
                    )))
                }
            })
        })?;
        out_slice(values, n, v.len(), "values")?.copy_from_slice(&v);
        Ok(())
    })
}

/// Strain summary of design rod `rod` in the current state. Errors: KPS_ERROR_INVALID_ARGUMENT
/// (no such rod, or a ghost rod — it has no rod mechanics).
#[no_mangle]
pub extern "C" fn kps_scene_rod_strain(
    scene: *const KpsScene,
    rod: usize,
    out_strain: *mut KpsRodStrain,
) -> KpsStatus {
    guard("kps_scene_rod_strain", || {
        let o = out(out_strain, "out_strain")?;
        let s = with_scene(scene, |s| {
            let n = s.design.rods.len();
            if rod >= n {
                return Err(FfiError::invalid(format!(
                    "rod: {rod} does not exist ({n} rods)"
                )));
            }
            fields::rod_strains(s)[rod].ok_or_else(|| {
                FfiError::invalid(format!("rod: {rod} is a ghost rod (no rod mechanics)"))
            })
        })?;
        *o = KpsRodStrain {
            min: s.min,
            mean: s.mean,
            max: s.max,
            min_vertex: s.min_vertex as u32,
        };
        Ok(())
    })
}

/// The design report of the current state as JSON (UTF-8, NUL-terminated): the most
/// compressed rods (strains, where, suggestions `ghost_rod` / `split_rod`) and the sagging
/// fabric regions (λ_min < 1: triangles, layout area and centroid, suggested
/// `increase_stretch` with width compensation), `other_stable_states` (null until
/// `kps_scene_find_states` searched the current state; then the probes that came back, their
/// spread in mm and each other state's `index`, `energy`, `rms_mm`, `max_mm`, `hits`, with the
/// suggestion `adopt_state` where its energy is lower) and `warnings` (strings: a layout whose
/// size is implausible in millimetres, e.g. drawn in metres). snprintf convention: `(NULL, 0, &len)` gives
/// the needed length (including the NUL); a short buffer returns KPS_ERROR_BUFFER_TOO_SMALL.
#[no_mangle]
pub extern "C" fn kps_scene_design_report(
    scene: *const KpsScene,
    buf: *mut c_char,
    cap: usize,
    len: *mut usize,
) -> KpsStatus {
    guard("kps_scene_design_report", || {
        let text = with_scene(scene, |s| Ok(report::design_report(s)))?;
        write_string(&text, buf, cap, len, "buf")
    })
}

/// Outcome of `kps_scene_compensate_stretch`. Shape changes are RMS per vertex (mm) after the
/// best rigid alignment onto the equilibrium the call started from.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct KpsStretchReport {
    /// First-order prediction of the stretch change alone (x_s Δs).
    pub predicted_uncompensated: f64,
    /// First-order prediction with the first-order compensated widths (x_s Δs + S_w Δw).
    pub predicted_compensated: f64,
    /// Re-solved change of the stretch alone (widths unchanged).
    pub resolved_uncompensated: f64,
    /// Re-solved change of the returned design; never above `resolved_uncompensated`.
    pub resolved_compensated: f64,
    /// Largest relative width change |Δw|/w of the returned design.
    pub max_relative_width_change: f64,
    /// Widths of the returned design held at a `width_bounds` limit.
    pub clamped: usize,
    /// Accepted compensation steps: candidates that became the best, and Gauss-Newton steps
    /// on the re-solved change.
    pub iterations: u32,
    /// Equilibrium solves.
    pub solves: u32,
    /// Wall time of the call (s).
    pub seconds: f64,
    /// KPS_OK when the compensation converged (the re-solved change stopped decreasing, at
    /// least 5 % below `resolved_uncompensated`; also when the returned design is the
    /// continuation's last one on its branch, tried after Gauss-Newton stopped, which the
    /// message then says); KPS_ERROR_NOT_CONVERGED at the iteration
    /// limit, or when no width change lowered the re-solved change by 5 % (the design is then
    /// the stretch alone, and the message says what the candidates did).
    pub status: KpsStatus,
}

/// Stretch increase with width compensation (paper §5.1): a new design (`*out_design`, owned by
/// the caller) with pre-stretch `stretch` and widths (within `width_bounds`) chosen so that the
/// re-solved deployed shape changes least — RMS per vertex after the best rigid alignment onto
/// the current equilibrium. Candidates are the first-order compensation (least squares of
/// x_s Δs + S_w Δw) and a continuation raising the stretch in steps of at most 0.02, each with
/// the first-order compensation at the previous step's equilibrium; Gauss-Newton steps on the
/// re-solved change polish the best, each trial an equilibrium solve, keeping the best. Where
/// the continuation leaves the current shape's branch (the compensated designs meet a fold:
/// the smallest Hessian eigenvalue falls to 0 and the shape jumps to another state), its last
/// design on the branch, at the new stretch, is a candidate too, and the message says between
/// which stretches it left. The returned design is never worse than the stretch alone (it is
/// the stretch alone if no width change helps). Apply it with
/// `kps_scene_set_design` and re-solve. The scene ends at the state it started in.
/// `*out_design` is set on KPS_OK and on KPS_ERROR_NOT_CONVERGED with a report (the iteration
/// limit: the best design so far; or no width change helped: the stretch alone; the message
/// says which, and what the trials re-solved to), and left untouched
/// otherwise: initialize it to NULL and free it when set. `report` (may be NULL) is written
/// whenever a design is returned. Errors: KPS_ERROR_NOT_CONVERGED (not at a converged, stable
/// equilibrium, or the stretched design does not re-solve — no design then), KPS_ERROR_INVALID_ARGUMENT
/// (stretch not finite or ≤ 0, rod-only scene, `tension` film), KPS_ERROR_NUMERICAL.
#[no_mangle]
pub extern "C" fn kps_scene_compensate_stretch(
    scene: *mut KpsScene,
    stretch: f64,
    out_design: *mut *mut super::design::KpsDesign,
    report: *mut KpsStretchReport,
) -> KpsStatus {
    let mut rep_copy: Option<KpsStretchReport> = None;
    let status = guard("kps_scene_compensate_stretch", || {
        let o = out(out_design, "out_design")?;
        if !report.is_null() {
            out(report, "report")?;
        }
        let set = crate::inverse::stretch::CompensationSettings::default();
        let (rep, design, res) = with_scene(scene, |s| {
            Ok(crate::inverse::stretch::compensate(s, stretch, &set))
        })?;
        let status = match &res {
            Ok(()) => KpsStatus::KPS_OK,
            Err(e) => FfiError::from(e.clone()).status,
        };
        if design.is_some() {
            rep_copy = Some(KpsStretchReport {
                predicted_uncompensated: rep.predicted_uncompensated,
                predicted_compensated: rep.predicted_compensated,
                resolved_uncompensated: rep.resolved_uncompensated,
                resolved_compensated: rep.resolved_compensated,
                max_relative_width_change: rep.max_relative_width_change,
                clamped: rep.clamped,
                iterations: rep.iterations,
                solves: rep.solves,
                seconds: rep.seconds,
                status,
            });
        }
        if let Some(d) = design {
            *o = super::design::design_handle(d);
        }
        res.map_err(|e| FfiError::new(FfiError::from(e).status, rep.message.clone()))
    });
    // SAFETY: a non-NULL `report` points to writable storage (API contract; checked above).
    if let (Some(r), Some(o)) = (rep_copy, unsafe { report.as_mut() }) {
        *o = r;
    }
    status
}
