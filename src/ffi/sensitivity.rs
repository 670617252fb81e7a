//! C API: sensitivity matrix and design-space modes (docs/DESIGN.md §6).

use super::guard::{guard, out, out_slice, FfiError};
use super::handles::Registry;
use super::scene::{with_scene, KpsScene};
use super::status::KpsStatus;
use crate::sensitivity::modes::Modes;

/// Opaque handle to a set of design-space modes (a copy: independent of its scene).
pub struct KpsModes {
    _private: [u8; 0],
}

pub(crate) static MODES: Registry<Modes> = Registry::new("KpsModes");

fn with_modes<R>(
    h: *const KpsModes,
    f: impl FnOnce(&mut Modes) -> Result<R, FfiError>,
) -> Result<R, FfiError> {
    MODES.with(h as usize, "modes", f)
}

/// S = dx/dp at the current equilibrium, dense column-major: `S[i + rows·j]` is the derivative
/// of position coordinate i (vertex i/3, axis i%3) by parameter j (docs/DESIGN.md §8 order). `rows`
/// must be 3·vertices and `cols` the parameter count. S is the derivative of the positions
/// `kps_scene_positions` reports (their frame: see there) after `kps_scene_set_design` +
/// `kps_scene_solve`; anchored coordinates follow their targets (x/y with the layout).
/// Computed on first use with one factorization and one multi-right-hand-side solve, cached
/// until the state changes.
/// Errors: KPS_ERROR_NOT_CONVERGED when the scene is not at a converged, stable equilibrium
/// (solve first); KPS_ERROR_INVALID_ARGUMENT for wrong `rows`/`cols`.
#[no_mangle]
pub extern "C" fn kps_scene_sensitivity(
    scene: *mut KpsScene,
    s: *mut f64,
    rows: usize,
    cols: usize,
) -> KpsStatus {
    guard("kps_scene_sensitivity", || {
        with_scene(scene, |sc| {
            let (nv, np) = (sc.layout.len(), sc.design.parameter_count());
            if rows != 3 * nv || cols != np {
                return Err(FfiError::invalid(format!(
                    "rows, cols: expected {} × {} (3·vertices × parameters), got {rows} × {cols}",
                    3 * nv,
                    np
                )));
            }
            if s.is_null() {
                return Err(FfiError::null("S"));
            }
            let o = out_slice(s, rows * cols, rows * cols, "S")?;
            sc.write_reported_sensitivity(o)?;
            Ok(())
        })
    })
}

/// The `k` dominant design-space modes at the current equilibrium: SVD of S P (P removes
/// parameter changes that move the design's `constraints` vertices and in-plane rigid motions
/// of the control points; position and width columns scaled to equal average norm). Fewer
/// than `k` modes are returned when the projected space is smaller (see `kps_modes_count`).
/// Errors: KPS_ERROR_INVALID_ARGUMENT (k = 0), KPS_ERROR_NOT_CONVERGED (not at equilibrium).
#[no_mangle]
pub extern "C" fn kps_scene_modes(
    scene: *mut KpsScene,
    k: usize,
    out_modes: *mut *mut KpsModes,
) -> KpsStatus {
    guard("kps_scene_modes", || {
        let o = out(out_modes, "out_modes")?;
        let m = with_scene(scene, |sc| Ok(sc.modes(k)?))?;
        *o = MODES.insert(m) as *mut KpsModes;
        Ok(())
    })
}

/// Number of modes held.
#[no_mangle]
pub extern "C" fn kps_modes_count(modes: *const KpsModes, k: *mut usize) -> KpsStatus {
    guard("kps_modes_count", || {
        let o = out(k, "k")?;
        *o = with_modes(modes, |m| Ok(m.singular_values.len()))?;
        Ok(())
    })
}

/// Singular values σ₀ ≥ σ₁ ≥ … into `s` (`k` ≥ count). Units: mm of shape change per unit of
/// the scaled parameter vector (columns scaled as described at `kps_scene_modes`).
#[no_mangle]
pub extern "C" fn kps_modes_singular_values(
    modes: *const KpsModes,
    s: *mut f64,
    k: usize,
) -> KpsStatus {
    guard("kps_modes_singular_values", || {
        with_modes(modes, |m| {
            let o = out_slice(s, k, m.singular_values.len(), "s")?;
            o.copy_from_slice(&m.singular_values);
            Ok(())
        })
    })
}

fn mode_index(m: &Modes, i: usize) -> Result<usize, FfiError> {
    if i >= m.singular_values.len() {
        return Err(FfiError::invalid(format!(
            "i: mode {i} does not exist ({} modes)",
            m.singular_values.len()
        )));
    }
    Ok(i)
}

/// Shape change of mode i, ΔX = S P Δp̃ (= σ_i u_i), 3 per vertex (`n` ≥ 3·vertices).
#[no_mangle]
pub extern "C" fn kps_modes_shape(
    modes: *const KpsModes,
    i: usize,
    dxyz: *mut f64,
    n: usize,
) -> KpsStatus {
    guard("kps_modes_shape", || {
        with_modes(modes, |m| {
            let i = mode_index(m, i)?;
            let o = out_slice(dxyz, n, m.shapes[i].len(), "dxyz")?;
            o.copy_from_slice(&m.shapes[i]);
            Ok(())
        })
    })
}

/// Parameter direction of mode i in parameter units (`n` ≥ parameter count): moving the
/// parameters by t·Δp changes the equilibrium by t·ΔX to first order.
#[no_mangle]
pub extern "C" fn kps_modes_parameters(
    modes: *const KpsModes,
    i: usize,
    dp: *mut f64,
    n: usize,
) -> KpsStatus {
    guard("kps_modes_parameters", || {
        with_modes(modes, |m| {
            let i = mode_index(m, i)?;
            let o = out_slice(dp, n, m.parameters[i].len(), "dp")?;
            o.copy_from_slice(&m.parameters[i]);
            Ok(())
        })
    })
}

/// Release a modes handle. NULL is a no-op; KPS_ERROR_BUSY (not freed) while it is in use.
#[no_mangle]
pub extern "C" fn kps_modes_free(modes: *mut KpsModes) -> KpsStatus {
    guard("kps_modes_free", || MODES.remove(modes as usize))
}
