//! G-code (RepRap/Marlin dialect) of a [`PrintPlan`].
//!
//! Layout of the file: `;` comment header (design, pre-stretch, fabric, settings, totals,
//! bounds); `G21` (mm), `G90` (absolute XYZ), `M82` (absolute E), `M107` (fan off); heating
//! `M140`/`M104`, optional `G28` homing, waits `M190`/`M109` (a temperature of 0 emits neither
//! its set nor its wait command); then per layer a `; layer ℓ z=…` comment, `G92 E0` (E restarts
//! at 0 every layer, so E is absolute and non-decreasing within a layer), `M106` at layer 2;
//! per path: `G0 Z(z + z_hop)`, `G0 X Y` to its start, `G0 Z z`, then one `G1 X Y E` per segment
//! (`F` on the first), where each segment adds E = width × layer_height × length / (π d²/4) mm
//! of filament. No retraction: travel only lifts by z_hop. End: lift 10 mm above the top layer,
//! heaters and fan off, `M84` (motors off).
//!
//! Every command line is `LETTER+DIGITS` followed by words `[A-Z]-?[0-9]+(\.[0-9]+)?`
//! (no exponents); X, Y, Z carry 7 decimals, E 9 (rounding ≤ 5e-10 mm of filament).

use super::print_path::{PrintPlan, PrintSettings};
use crate::scene::Scene;
use std::fmt::Write;

/// `x` with `d` decimals, never "-0.000…".
pub(crate) fn num(x: f64, d: usize) -> String {
    let s = format!("{x:.d$}");
    if s.starts_with('-') && s[1..].bytes().all(|c| c == b'0' || c == b'.') {
        s[1..].to_string()
    } else {
        s
    }
}

/// The settings and design summary as comment lines starting with `c` (shared by both formats).
pub(crate) fn header_comments(
    c: &str,
    scene: &Scene,
    s: &PrintSettings,
    plan: &PrintPlan,
) -> String {
    let d = &scene.design;
    let mut o = String::new();
    let _ = writeln!(
        o,
        "{c} kps {} print paths for \"{}\" (mm, mm/s, °C)",
        env!("CARGO_PKG_VERSION"),
        d.name
    );
    match &d.membrane {
        Some(m) => {
            let _ = writeln!(
                o,
                "{c} pre-stretch s = {}: print onto the fabric stretched by s, isotropically; fabric thickness {} mm",
                m.stretch, m.thickness
            );
        }
        None => {
            let _ = writeln!(o, "{c} rod-only design (no fabric)");
        }
    }
    let _ = writeln!(
        o,
        "{c} rod material E = {} MPa, nu = {}; ghost rods are not printed",
        d.rod_material.young, d.rod_material.poisson
    );
    let _ = writeln!(
        o,
        "{c} max_line_width {} layer_height {} filament_diameter {} print_speed {} travel_speed {}",
        s.max_line_width, s.layer_height, s.filament_diameter, s.print_speed, s.travel_speed
    );
    let _ = writeln!(
        o,
        "{c} nozzle_temperature {} bed_temperature {} fan_speed {} home {}",
        s.nozzle_temperature, s.bed_temperature, s.fan_speed, s.home
    );
    let _ = writeln!(
        o,
        "{c} z_offset {} on_fabric {} base_z {} z_hop {} origin {} {} (bed = layout + origin)",
        s.z_offset, s.on_fabric, plan.base_z, s.z_hop, s.origin[0], s.origin[1]
    );
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for q in plan.paths.iter().flat_map(|p| &p.points) {
        for k in 0..2 {
            lo[k] = lo[k].min(q[k]);
            hi[k] = hi[k].max(q[k]);
        }
    }
    let area = std::f64::consts::PI * s.filament_diameter * s.filament_diameter / 4.0;
    let _ = writeln!(
        o,
        "{c} layers {} paths {} volume {:.6} mm^3 filament {:.6} mm",
        plan.layers,
        plan.paths.len(),
        plan.volume(),
        plan.volume() / area
    );
    if lo[0].is_finite() {
        let _ = writeln!(
            o,
            "{c} bounds X {:.4} .. {:.4} Y {:.4} .. {:.4}",
            lo[0], hi[0], lo[1], hi[1]
        );
    }
    o
}

/// The G-code text of `plan` (made from `scene` with settings `s`).
pub fn gcode(scene: &Scene, s: &PrintSettings, plan: &PrintPlan) -> String {
    let area = std::f64::consts::PI * s.filament_diameter * s.filament_diameter / 4.0;
    let fp = num(60.0 * s.print_speed, 3);
    let ft = num(60.0 * s.travel_speed, 3);
    let mut o = header_comments(";", scene, s, plan);
    o.push_str("G21\nG90\nM82\nM107\n");
    let (tn, tb) = (num(s.nozzle_temperature, 1), num(s.bed_temperature, 1));
    if s.bed_temperature > 0.0 {
        let _ = writeln!(o, "M140 S{tb}");
    }
    if s.nozzle_temperature > 0.0 {
        let _ = writeln!(o, "M104 S{tn}");
    }
    if s.home {
        o.push_str("G28\n");
    }
    if s.bed_temperature > 0.0 {
        let _ = writeln!(o, "M190 S{tb}");
    }
    if s.nozzle_temperature > 0.0 {
        let _ = writeln!(o, "M109 S{tn}");
    }
    let mut layer = 0;
    let mut e = 0.0;
    for p in &plan.paths {
        if p.layer != layer {
            layer = p.layer;
            e = 0.0;
            let _ = writeln!(o, "; layer {layer} z={}", num(p.z, 7));
            o.push_str("G92 E0\n");
            if layer == 2 && s.fan_speed > 0.0 {
                let _ = writeln!(o, "M106 S{}", (2.55 * s.fan_speed).round() as u32);
            }
        }
        let _ = writeln!(
            o,
            "; rod {} pass {}/{}{}",
            p.rod,
            p.pass + 1,
            p.passes,
            if p.closed { " closed" } else { "" }
        );
        let z = num(p.z, 7);
        let _ = writeln!(o, "G0 Z{} F{ft}", num(p.z + s.z_hop, 7));
        let _ = writeln!(
            o,
            "G0 X{} Y{}",
            num(p.points[0][0], 7),
            num(p.points[0][1], 7)
        );
        let _ = writeln!(o, "G0 Z{z}");
        for k in 0..p.widths.len() {
            e += p.widths[k] * plan.layer_height * p.segment_length(k) / area;
            let q = p.points[k + 1];
            let _ = write!(o, "G1 X{} Y{} E{}", num(q[0], 7), num(q[1], 7), num(e, 9));
            if k == 0 {
                let _ = write!(o, " F{fp}");
            }
            o.push('\n');
        }
    }
    let top = plan.base_z + plan.layers as f64 * plan.layer_height + 10.0;
    o.push_str("; end\n");
    let _ = writeln!(o, "G0 Z{} F{ft}", num(top, 7));
    o.push_str("M104 S0\nM140 S0\nM107\nM84\n");
    o
}
