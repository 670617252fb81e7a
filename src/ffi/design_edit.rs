//! C API: forward design edits (paper §5.1; docs/DESIGN.md §1 step 4). Each call validates the
//! edited design completely before it replaces the handle's design: on any error the design
//! is unchanged. Apply an edited design to a scene with `kps_scene_set_design` (same topology:
//! warm start on the same mesh; otherwise a new mesh seeded with the current deployed shape),
//! then re-solve with `kps_scene_solve`. Moving control points and changing widths go through
//! `kps_design_set_parameters`.

use super::design::{with_design, KpsDesign};
use super::guard::{guard, out, slice, FfiError};
use super::status::KpsStatus;
use crate::design::edit::{self, RodPoint};

/// One point of a rod added with `kps_design_add_rod`: an existing control point
/// (`control_point` ≥ 0) or, with `control_point` = −1, a new one at `xy` (mm; its widths are
/// the mean widths of the design).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct KpsRodPoint {
    /// Index of an existing control point, or −1 for a new point at `xy`.
    pub control_point: i64,
    /// Layout position (mm) of a new point; ignored for an existing one.
    pub xy: [f64; 2],
}

/// Set the membrane pre-stretch s (> 0). Errors: KPS_ERROR_INVALID_ARGUMENT (not finite or
/// ≤ 0, a rod-only design, a `tension` film), KPS_ERROR_INVALID_DESIGN.
#[no_mangle]
pub extern "C" fn kps_design_set_stretch(design: *mut KpsDesign, stretch: f64) -> KpsStatus {
    guard("kps_design_set_stretch", || {
        with_design(design, |d| {
            *d = edit::set_stretch(d, stretch)?;
            Ok(())
        })
    })
}

/// Make rod `rod` a ghost rod (`ghost` = true: membrane boundary and control geometry only,
/// no rod mechanics — paper §5.1 rod removal) or a simulated rod again.
#[no_mangle]
pub extern "C" fn kps_design_set_rod_ghost(
    design: *mut KpsDesign,
    rod: usize,
    ghost: bool,
) -> KpsStatus {
    guard("kps_design_set_rod_ghost", || {
        with_design(design, |d| {
            *d = edit::set_ghost(d, rod, ghost)?;
            Ok(())
        })
    })
}

/// Add (`split` = true) or remove a split pin at control point `point`: rods meeting there
/// share the position only, no moment (paper §5.1 rod splitting). Asking for the current
/// state is not an error.
#[no_mangle]
pub extern "C" fn kps_design_set_split(
    design: *mut KpsDesign,
    point: usize,
    split: bool,
) -> KpsStatus {
    guard("kps_design_set_split", || {
        with_design(design, |d| {
            *d = edit::set_split(d, point, split)?;
            Ok(())
        })
    })
}

/// Insert a new control point into rod `rod` at spline parameter `t` (0 < t < segments;
/// segment ⌊t⌋ from the rod's point ⌊t⌋ to the next, local parameter t − ⌊t⌋), at the curve
/// point, with widths from the same spline basis. The curve is re-interpolated through it, so
/// the two adjacent segments change slightly. `*out_point` receives its index (the last).
#[no_mangle]
pub extern "C" fn kps_design_insert_control_point(
    design: *mut KpsDesign,
    rod: usize,
    t: f64,
    out_point: *mut usize,
) -> KpsStatus {
    guard("kps_design_insert_control_point", || {
        let o = out(out_point, "out_point")?;
        let i = with_design(design, |d| {
            let (e, i) = edit::insert_point(d, rod, t)?;
            *d = e;
            Ok(i)
        })?;
        *o = i;
        Ok(())
    })
}

/// Split rod `rod` at spline parameter `t`: `kps_design_insert_control_point` followed by a
/// split pin there. To split at an existing control point use `kps_design_set_split`.
#[no_mangle]
pub extern "C" fn kps_design_split_rod(
    design: *mut KpsDesign,
    rod: usize,
    t: f64,
    out_point: *mut usize,
) -> KpsStatus {
    guard("kps_design_split_rod", || {
        let o = out(out_point, "out_point")?;
        let i = with_design(design, |d| {
            let (e, i) = edit::split_rod_at(d, rod, t)?;
            *d = e;
            Ok(i)
        })?;
        *o = i;
        Ok(())
    })
}

/// Remove control point `point` from every rod through it and from the splits; later control
/// points shift down by one (widths, anchors, constraints and `initial.z` follow). Errors
/// name a rod left with too few points or an anchor/constraint selecting the point.
#[no_mangle]
pub extern "C" fn kps_design_remove_control_point(
    design: *mut KpsDesign,
    point: usize,
) -> KpsStatus {
    guard("kps_design_remove_control_point", || {
        with_design(design, |d| {
            *d = edit::remove_point(d, point)?;
            Ok(())
        })
    })
}

/// Add a rod through the `n` points (≥ 2; ≥ 3 when `closed`). `*out_rod` receives its index
/// (the last); new control points are appended in the order given.
#[no_mangle]
pub extern "C" fn kps_design_add_rod(
    design: *mut KpsDesign,
    points: *const KpsRodPoint,
    n: usize,
    closed: bool,
    out_rod: *mut usize,
) -> KpsStatus {
    guard("kps_design_add_rod", || {
        let pts = slice(points, n, "points")?;
        let o = out(out_rod, "out_rod")?;
        // Points are converted inside the lookup, so a bad handle is reported first.
        let r = with_design(design, |d| {
            let mut list = Vec::with_capacity(n);
            for (k, p) in pts.iter().enumerate() {
                list.push(match p.control_point {
                    -1 => RodPoint::New(p.xy),
                    c if c >= 0 => RodPoint::Existing(c as usize),
                    c => {
                        return Err(FfiError::invalid(format!(
                            "points[{k}].control_point: {c} is neither an index nor -1 (new point)"
                        )))
                    }
                });
            }
            let (e, r) = edit::add_rod(d, &list, closed)?;
            *d = e;
            Ok(r)
        })?;
        *o = r;
        Ok(())
    })
}

/// Remove rod `rod`, with the control points only it used; later rods shift down by one.
/// Errors name an anchor or constraint that selects the rod.
#[no_mangle]
pub extern "C" fn kps_design_remove_rod(design: *mut KpsDesign, rod: usize) -> KpsStatus {
    guard("kps_design_remove_rod", || {
        with_design(design, |d| {
            *d = edit::remove_rod(d, rod)?;
            Ok(())
        })
    })
}
