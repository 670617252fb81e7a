//! C API: designs (load, write, parameters).

use super::guard::{cstr, guard, out, out_slice, slice, write_string, FfiError};
use super::handles::Registry;
use super::status::KpsStatus;
use crate::design::{self, Design};
use std::os::raw::c_char;

/// Opaque design handle: a validated design (docs/DESIGN.md §3). Create with
/// `kps_design_from_json` / `kps_design_from_file`, release with `kps_design_free`.
pub struct KpsDesign {
    _private: [u8; 0],
}

pub(crate) static DESIGNS: Registry<Design> = Registry::new("KpsDesign");

pub(crate) fn design_handle(d: Design) -> *mut KpsDesign {
    DESIGNS.insert(d) as *mut KpsDesign
}

pub(crate) fn with_design<R>(
    h: *const KpsDesign,
    f: impl FnOnce(&mut Design) -> Result<R, FfiError>,
) -> Result<R, FfiError> {
    DESIGNS.with(h as usize, "design", f)
}

/// Parse and validate a design from `len` bytes of UTF-8 JSON at `json` (no NUL needed; one
/// trailing NUL within `len` is accepted, so the length `kps_design_to_json` reports, which
/// counts its NUL, can be passed back as is).
/// On success `*out_design` receives a new handle owned by the caller (free it with
/// `kps_design_free`).
/// Errors: KPS_ERROR_NULL_ARGUMENT, KPS_ERROR_PARSE (invalid UTF-8 or JSON, with line and
/// column), KPS_ERROR_INVALID_DESIGN (the message names the JSON path and the reason).
/// Thread-safe.
#[no_mangle]
pub extern "C" fn kps_design_from_json(
    json: *const c_char,
    len: usize,
    out_design: *mut *mut KpsDesign,
) -> KpsStatus {
    guard("kps_design_from_json", || {
        let bytes = slice(json as *const u8, len, "json")?;
        let bytes = bytes.strip_suffix(&[0u8]).unwrap_or(bytes);
        let o = out(out_design, "out_design")?;
        let text = std::str::from_utf8(bytes).map_err(|e| {
            FfiError::new(
                KpsStatus::KPS_ERROR_PARSE,
                format!("json: not valid UTF-8 at byte {}", e.valid_up_to()),
            )
        })?;
        let d = design::from_json(text)?;
        *o = design_handle(d);
        Ok(())
    })
}

/// Load a design from the JSON file at the NUL-terminated UTF-8 `path`.
/// Errors: as `kps_design_from_json`, plus KPS_ERROR_IO when the file cannot be read.
#[no_mangle]
pub extern "C" fn kps_design_from_file(
    path: *const c_char,
    out_design: *mut *mut KpsDesign,
) -> KpsStatus {
    guard("kps_design_from_file", || {
        let p = cstr(path, "path")?;
        let o = out(out_design, "out_design")?;
        let text = std::fs::read(p)
            .map_err(|e| FfiError::new(KpsStatus::KPS_ERROR_IO, format!("{p}: {e}")))?;
        let text = String::from_utf8(text).map_err(|e| {
            FfiError::new(
                KpsStatus::KPS_ERROR_PARSE,
                format!(
                    "{p}: not valid UTF-8 at byte {}",
                    e.utf8_error().valid_up_to()
                ),
            )
        })?;
        let d = design::from_json(&text).map_err(|e| {
            FfiError::from(crate::Error::new(e.kind, format!("{p}: {}", e.message)))
        })?;
        *o = design_handle(d);
        Ok(())
    })
}

/// Write the design as canonical JSON (all fields explicit) into `buf` (capacity `cap`
/// bytes, NUL-terminated). `*len` receives the needed size including the NUL; call with
/// `(NULL, 0, &len)` to query it. A short buffer returns KPS_ERROR_BUFFER_TOO_SMALL (and
/// still sets `*len`). Round trip: loading the output gives an equal design.
#[no_mangle]
pub extern "C" fn kps_design_to_json(
    design: *const KpsDesign,
    buf: *mut c_char,
    cap: usize,
    len: *mut usize,
) -> KpsStatus {
    guard("kps_design_to_json", || {
        let text = with_design(design, |d| Ok(design::to_json(d)))?;
        write_string(&text, buf, cap, len, "buf")
    })
}

/// Release a design. NULL is a no-op (KPS_OK); a freed or foreign handle returns
/// KPS_ERROR_INVALID_HANDLE; a design in use by another thread returns KPS_ERROR_BUSY and stays
/// valid. Scenes made from the design keep their own copy.
#[no_mangle]
pub extern "C" fn kps_design_free(design: *mut KpsDesign) -> KpsStatus {
    guard("kps_design_free", || DESIGNS.remove(design as usize))
}

/// A new, independent copy of a design.
#[no_mangle]
pub extern "C" fn kps_design_clone(
    design: *const KpsDesign,
    out_design: *mut *mut KpsDesign,
) -> KpsStatus {
    guard("kps_design_clone", || {
        let o = out(out_design, "out_design")?;
        let d = with_design(design, |d| Ok(d.clone()))?;
        *o = design_handle(d);
        Ok(())
    })
}

/// Number of design parameters n = 4 Q (Q control points): positions then widths, ordered
/// (q₁x, q₁y, …, q_Qx, q_Qy, w_n₁ … w_nQ, w_b₁ … w_bQ), millimetres.
#[no_mangle]
pub extern "C" fn kps_design_parameter_count(design: *const KpsDesign, n: *mut usize) -> KpsStatus {
    guard("kps_design_parameter_count", || {
        let o = out(n, "n")?;
        *o = with_design(design, |d| Ok(d.parameter_count()))?;
        Ok(())
    })
}

/// Copy the parameters into `p` (length `n` ≥ the parameter count, else
/// KPS_ERROR_BUFFER_TOO_SMALL).
#[no_mangle]
pub extern "C" fn kps_design_get_parameters(
    design: *const KpsDesign,
    p: *mut f64,
    n: usize,
) -> KpsStatus {
    guard("kps_design_get_parameters", || {
        let v = with_design(design, |d| Ok(d.parameters()))?;
        out_slice(p, n, v.len(), "p")?.copy_from_slice(&v);
        Ok(())
    })
}

/// The number of control points Q (the parameter count is 4Q).
#[no_mangle]
pub extern "C" fn kps_design_control_point_count(
    design: *const KpsDesign,
    n: *mut usize,
) -> KpsStatus {
    guard("kps_design_control_point_count", || {
        let o = out(n, "n")?;
        *o = with_design(design, |d| Ok(d.control_points.len()))?;
        Ok(())
    })
}

/// Control point `i`'s layout position (mm) into `xy[0..2]`. Errors:
/// KPS_ERROR_INVALID_ARGUMENT (`i` out of range).
#[no_mangle]
pub extern "C" fn kps_design_get_control_point(
    design: *const KpsDesign,
    i: usize,
    xy: *mut f64,
) -> KpsStatus {
    guard("kps_design_get_control_point", || {
        let o = super::guard::out_slice(xy, 2, 2, "xy")?;
        let p = with_design(design, |d| {
            d.control_points.get(i).copied().ok_or_else(|| {
                FfiError::invalid(format!(
                    "i: control point {i} does not exist ({} control points)",
                    d.control_points.len()
                ))
            })
        })?;
        o.copy_from_slice(&p);
        Ok(())
    })
}

/// Move control point `i` to layout position (`x`, `y`) (mm). The new design is fully
/// validated as by `kps_design_set_parameters`; on any error the design is unchanged. Errors:
/// KPS_ERROR_INVALID_ARGUMENT (`i` out of range, a coordinate not finite),
/// KPS_ERROR_INVALID_DESIGN (e.g. rods would cross; the message names them).
#[no_mangle]
pub extern "C" fn kps_design_set_control_point(
    design: *mut KpsDesign,
    i: usize,
    x: f64,
    y: f64,
) -> KpsStatus {
    guard("kps_design_set_control_point", || {
        with_design(design, |d| {
            let q = d.control_points.len();
            if i >= q {
                return Err(FfiError::invalid(format!(
                    "i: control point {i} does not exist ({q} control points)"
                )));
            }
            if !(x.is_finite() && y.is_finite()) {
                return Err(FfiError::invalid(format!(
                    "x, y: not finite numbers ({x}, {y})"
                )));
            }
            let mut p = d.parameters();
            p[2 * i] = x;
            p[2 * i + 1] = y;
            let nd = d.with_parameters(&p)?;
            *d = nd;
            Ok(())
        })
    })
}

/// Replace the parameters (`n` must equal the parameter count). The new design is fully
/// validated (finite values, widths within width_bounds, no crossings, rods inside the
/// fabric); on any error the design is unchanged. Widths become per-control-point arrays.
/// Errors: KPS_ERROR_INVALID_ARGUMENT (`n` differs from the parameter count, a value is not
/// finite),
/// KPS_ERROR_INVALID_DESIGN (the new design does not validate; the message names the field).
#[no_mangle]
pub extern "C" fn kps_design_set_parameters(
    design: *mut KpsDesign,
    p: *const f64,
    n: usize,
) -> KpsStatus {
    guard("kps_design_set_parameters", || {
        let v = slice(p, n, "p")?;
        with_design(design, |d| {
            let nd = d.with_parameters(v)?;
            *d = nd;
            Ok(())
        })
    })
}
