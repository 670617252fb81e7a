//! C API: fabrication output — print paths (G-code or polylines) for a filament printer.
//! The print sheet SVG is `kps_scene_write_svg_layout` (scene.rs).

use super::guard::{cstr, guard, out, FfiError};
use super::scene::{with_scene, KpsScene};
use super::status::KpsStatus;
use crate::export::print_path::{PrintFormat, PrintSettings};
use std::os::raw::c_char;

/// `KpsPrintOptions.format`: RepRap/Marlin G-code (G21, G90, M82; E restarts at 0 every layer).
pub const KPS_PRINT_GCODE: u32 = 0;
/// `KpsPrintOptions.format`: plain-text polylines. Grammar: a line `kps-print-paths 1`, `#`
/// comment lines, `units mm`, `layer_height H`, `layers L`, `paths P`, then per path a line
/// `path rod=R pass=J passes=N layer=K z=Z closed=0|1 points=M`, the start point `X Y`, M−1
/// lines `X Y W H` (end point, width and height of the segment to it; mm) and `endpath`; the
/// file ends with `end`. X, Y are bed coordinates (layout + origin).
pub const KPS_PRINT_POLYLINES: u32 = 1;

/// Settings of `kps_scene_write_print_paths`; fill with `kps_print_options_default`. Lengths mm,
/// speeds mm/s, temperatures °C. Each rod segment is printed in max(1, round(w_n / layer_height))
/// layers and each rod in N = ceil(max w_b / max_line_width) parallel passes of width w_b / N,
/// symmetric about the centreline; ghost rods are not printed.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct KpsPrintOptions {
    /// Widest line one pass deposits (≈ nozzle diameter); default 0.4. Must be > 0.
    pub max_line_width: f64,
    /// Layer height; default 0.1. Must be > 0.
    pub layer_height: f64,
    /// Filament diameter; default 1.75. Must be > 0.
    pub filament_diameter: f64,
    /// Speed of extruding moves; default 30 (paper §6.2). Must be > 0.
    pub print_speed: f64,
    /// Speed of travel moves; default 120. Must be > 0.
    pub travel_speed: f64,
    /// Nozzle temperature; default 210 (paper §6.2); 0 emits no nozzle heating. In [0, 500].
    pub nozzle_temperature: f64,
    /// Bed temperature; default 60 (paper §6.2); 0 emits no bed heating. In [0, 500].
    pub bed_temperature: f64,
    /// Height of the print surface above the bed (before adding the fabric); default 0.
    pub z_offset: f64,
    /// Bed X of layout x = 0; default 0.
    pub origin_x: f64,
    /// Bed Y of layout y = 0; default 0.
    pub origin_y: f64,
    /// Lift for travel moves above the current layer; default 1.0; ≥ 0.
    pub z_hop: f64,
    /// Part-cooling fan from layer 2 on, percent; default 100; in [0, 100].
    pub fan_speed: f64,
    /// Add the design's fabric thickness to z_offset, because the stretched fabric lies on the
    /// bed and the first layer (at z = base + layer_height) starts at its surface; default true.
    pub on_fabric: bool,
    /// Home all axes (G28) before printing; default true.
    pub home: bool,
    /// KPS_PRINT_GCODE (default) or KPS_PRINT_POLYLINES.
    pub format: u32,
}

fn options_of(s: &PrintSettings) -> KpsPrintOptions {
    KpsPrintOptions {
        max_line_width: s.max_line_width,
        layer_height: s.layer_height,
        filament_diameter: s.filament_diameter,
        print_speed: s.print_speed,
        travel_speed: s.travel_speed,
        nozzle_temperature: s.nozzle_temperature,
        bed_temperature: s.bed_temperature,
        z_offset: s.z_offset,
        origin_x: s.origin[0],
        origin_y: s.origin[1],
        z_hop: s.z_hop,
        fan_speed: s.fan_speed,
        on_fabric: s.on_fabric,
        home: s.home,
        format: match s.format {
            PrintFormat::Gcode => KPS_PRINT_GCODE,
            PrintFormat::Polylines => KPS_PRINT_POLYLINES,
        },
    }
}

/// Checked settings; errors name the field as `opts.<field>`.
fn settings_of(o: &KpsPrintOptions) -> Result<PrintSettings, FfiError> {
    let format = match o.format {
        KPS_PRINT_GCODE => PrintFormat::Gcode,
        KPS_PRINT_POLYLINES => PrintFormat::Polylines,
        f => {
            return Err(FfiError::invalid(format!(
                "opts.format: must be KPS_PRINT_GCODE (0) or KPS_PRINT_POLYLINES (1) (got {f})"
            )))
        }
    };
    let s = PrintSettings {
        max_line_width: o.max_line_width,
        layer_height: o.layer_height,
        filament_diameter: o.filament_diameter,
        print_speed: o.print_speed,
        travel_speed: o.travel_speed,
        nozzle_temperature: o.nozzle_temperature,
        bed_temperature: o.bed_temperature,
        z_offset: o.z_offset,
        on_fabric: o.on_fabric,
        origin: [o.origin_x, o.origin_y],
        z_hop: o.z_hop,
        fan_speed: o.fan_speed,
        home: o.home,
        format,
    };
    s.validate()
        .map_err(|e| FfiError::invalid(format!("opts.{}", e.message)))?;
    Ok(s)
}

/// Default print options: max_line_width 0.4, layer_height 0.1, filament_diameter 1.75,
/// print_speed 30, travel_speed 120, nozzle 210 °C, bed 60 °C, z_offset 0, on_fabric true,
/// origin (0, 0), z_hop 1, fan 100 %, home true, KPS_PRINT_GCODE.
#[no_mangle]
pub extern "C" fn kps_print_options_default(opts: *mut KpsPrintOptions) -> KpsStatus {
    guard("kps_print_options_default", || {
        let o = out(opts, "opts")?;
        *o = options_of(&PrintSettings::default());
        Ok(())
    })
}

/// Write the print paths of the scene's simulated rods on the flat layout to the NUL-terminated
/// UTF-8 `path`, as G-code or polylines (`opts->format`); `opts` may be NULL (defaults). Layer ℓ
/// is printed at z = z_offset (+ fabric thickness if on_fabric) + ℓ·layer_height; bed
/// coordinates = layout + origin. G-code: absolute E (M82) reset by G92 E0 at every layer, each
/// segment adding width·layer_height·length / (π d²/4) of filament; travel lifts by z_hop (no
/// retraction). Errors: KPS_ERROR_NULL_ARGUMENT (path), KPS_ERROR_INVALID_HANDLE,
/// KPS_ERROR_INVALID_ARGUMENT (a bad option, named as `opts.<field>`, or settings that would need
/// more than 10000 layers or passes per rod), KPS_ERROR_IO.
#[no_mangle]
pub extern "C" fn kps_scene_write_print_paths(
    scene: *const KpsScene,
    opts: *const KpsPrintOptions,
    path: *const c_char,
) -> KpsStatus {
    guard("kps_scene_write_print_paths", || {
        let p = cstr(path, "path")?;
        // SAFETY: a non-NULL `opts` points to a valid KpsPrintOptions (API contract).
        let s = match unsafe { opts.as_ref() } {
            Some(o) => settings_of(o)?,
            None => PrintSettings::default(),
        };
        let text = with_scene(scene, |sc| {
            crate::export::print_paths(sc, &s).map_err(|e| {
                let mut f = FfiError::from(e);
                f.message = format!("opts.{}", f.message);
                f
            })
        })?;
        std::fs::write(p, text)
            .map_err(|e| FfiError::new(KpsStatus::KPS_ERROR_IO, format!("{p}: {e}")))
    })
}
