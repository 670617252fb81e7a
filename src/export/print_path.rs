//! Print paths for a filament printer that deposits the rods onto the stretched fabric
//! (paper §6.2: PLA on an Ultimaker 2, 210 °C / 60 °C, 30 mm/s). Pure numerics: settings, the
//! planned passes, and the volume they deposit; the writers are [`super::print_gcode`] and
//! [`super::print_polylines`].
//!
//! Planning, per simulated (non-ghost) design rod, on the flat layout (mm):
//! * segment k between rod vertices k and k+1 has thickness w_n,k and width w_b,k = the means
//!   of its two vertices' widths (the rod's cross-section is rectangular w_b × w_n);
//! * it is printed in L_k = max(1, round(w_n,k / layer_height)) layers, so the printed
//!   thickness is L_k · layer_height (w_n quantized to the layer height);
//! * the rod is printed in N = max(1, ceil(max_vertex w_b / max_line_width)) parallel passes
//!   (ratios within 1e-9 of an integer count as that integer), pass j ∈ 0…N−1 at signed offset
//!   ((j + ½)/N − ½) · w_b across the rod (symmetric about the centreline, mitred as
//!   [`super::outline`]), each depositing a line of width w_b,k / N. A single pass follows the
//!   layout centreline exactly;
//! * layer ℓ (1-based) is deposited with the nozzle at z = base_z + ℓ · layer_height, base_z =
//!   z_offset (+ the fabric thickness when `on_fabric`): the fabric lies on the bed and the
//!   first layer starts at its surface. In layer ℓ a rod prints the runs of consecutive
//!   segments with L_k ≥ ℓ;
//! * order: layer by layer, rods in design order, passes 0…N−1; odd passes of open rods run
//!   backwards (less travel). Bed coordinates = layout + origin.
//!
//! Deposited volume per segment = width × layer_height × length (the length of that pass's
//! segment); a G-code writer turns it into filament length by dividing by π d²/4.

use super::outline::mitres;
use crate::error::{Error, Result};
use crate::scene::Scene;

/// Most layers or passes one rod may need (guards against absurd settings, e.g. a 1 nm layer).
const MAX_PER_ROD: usize = 10_000;
/// Most path points a plan may hold (about 1 GB of output).
const MAX_POINTS: usize = 20_000_000;

/// Output format of [`crate::export::print_gcode`] / [`crate::export::print_polylines`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PrintFormat {
    /// RepRap/Marlin G-code.
    Gcode,
    /// The plain-text polylines of [`super::print_polylines`].
    Polylines,
}

/// Printer settings. Lengths mm, speeds mm/s, temperatures °C.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PrintSettings {
    /// Widest line one pass may deposit (≈ nozzle diameter); default 0.4.
    pub max_line_width: f64,
    /// Layer height; default 0.1.
    pub layer_height: f64,
    /// Filament diameter d; default 1.75.
    pub filament_diameter: f64,
    /// Extruding move speed; default 30 (paper §6.2).
    pub print_speed: f64,
    /// Travel speed; default 120.
    pub travel_speed: f64,
    /// Nozzle temperature; default 210 (paper §6.2); 0 = emit no nozzle heating command.
    pub nozzle_temperature: f64,
    /// Bed temperature; default 60 (paper §6.2); 0 = emit no bed heating command.
    pub bed_temperature: f64,
    /// Height of the print surface above the bed before the fabric; default 0.
    pub z_offset: f64,
    /// Add the design's fabric thickness (`membrane.thickness`; 0 without fabric) to
    /// `z_offset`, since the fabric lies on the bed; default true.
    pub on_fabric: bool,
    /// Bed position of layout (0, 0); default (0, 0).
    pub origin: [f64; 2],
    /// Lift above the layer height for travel moves; default 1.0 (0 = no lift).
    pub z_hop: f64,
    /// Part-cooling fan from layer 2 on, percent; default 100 (0 = fan off throughout).
    pub fan_speed: f64,
    /// Home all axes (G28) before printing; default true.
    pub home: bool,
    /// Output format; default G-code.
    pub format: PrintFormat,
}

impl Default for PrintSettings {
    fn default() -> Self {
        PrintSettings {
            max_line_width: 0.4,
            layer_height: 0.1,
            filament_diameter: 1.75,
            print_speed: 30.0,
            travel_speed: 120.0,
            nozzle_temperature: 210.0,
            bed_temperature: 60.0,
            z_offset: 0.0,
            on_fabric: true,
            origin: [0.0, 0.0],
            z_hop: 1.0,
            fan_speed: 100.0,
            home: true,
            format: PrintFormat::Gcode,
        }
    }
}

fn check(ok: bool, field: &str, rule: &str, got: f64) -> Result<()> {
    if ok {
        Ok(())
    } else {
        Err(Error::invalid_argument(format!(
            "{field}: must be {rule} (got {got})"
        )))
    }
}

impl PrintSettings {
    /// Check every field; the error message starts with the field name and states the rule.
    pub fn validate(&self) -> Result<()> {
        let pos = |v: f64| v.is_finite() && v > 0.0;
        let nonneg = |v: f64| v.is_finite() && v >= 0.0;
        let positive = "> 0 and finite";
        check(
            pos(self.max_line_width),
            "max_line_width",
            positive,
            self.max_line_width,
        )?;
        check(
            pos(self.layer_height),
            "layer_height",
            positive,
            self.layer_height,
        )?;
        check(
            pos(self.filament_diameter),
            "filament_diameter",
            positive,
            self.filament_diameter,
        )?;
        check(
            pos(self.print_speed),
            "print_speed",
            positive,
            self.print_speed,
        )?;
        check(
            pos(self.travel_speed),
            "travel_speed",
            positive,
            self.travel_speed,
        )?;
        for (v, name) in [
            (self.nozzle_temperature, "nozzle_temperature"),
            (self.bed_temperature, "bed_temperature"),
        ] {
            check(nonneg(v) && v <= 500.0, name, "in [0, 500] °C", v)?;
        }
        check(
            self.z_offset.is_finite(),
            "z_offset",
            "finite",
            self.z_offset,
        )?;
        check(
            self.origin[0].is_finite(),
            "origin_x",
            "finite",
            self.origin[0],
        )?;
        check(
            self.origin[1].is_finite(),
            "origin_y",
            "finite",
            self.origin[1],
        )?;
        check(nonneg(self.z_hop), "z_hop", ">= 0 and finite", self.z_hop)?;
        check(
            nonneg(self.fan_speed) && self.fan_speed <= 100.0,
            "fan_speed",
            "in [0, 100] %",
            self.fan_speed,
        )
    }
}

/// One continuous extrusion: a run of a rod pass in one layer.
#[derive(Clone, Debug, PartialEq)]
pub struct PrintPath {
    /// Design rod index.
    pub rod: usize,
    /// Pass index 0…passes−1 (across the rod, from the −w_b/2 side).
    pub pass: usize,
    /// Passes of this rod.
    pub passes: usize,
    /// Layer, 1-based.
    pub layer: usize,
    /// Nozzle height of this layer above the bed, mm.
    pub z: f64,
    /// The run is a whole closed rod and ends where it starts.
    pub closed: bool,
    /// Bed coordinates (layout + origin) of the run's points, mm; a closed run repeats its
    /// first point at the end.
    pub points: Vec<[f64; 2]>,
    /// Deposited line width of each segment (points.len() − 1 values), mm.
    pub widths: Vec<f64>,
}

impl PrintPath {
    /// Length of segment k, mm.
    pub fn segment_length(&self, k: usize) -> f64 {
        let (a, b) = (self.points[k], self.points[k + 1]);
        (b[0] - a[0]).hypot(b[1] - a[1])
    }
}

/// All paths of a scene, in print order.
#[derive(Clone, Debug, PartialEq)]
pub struct PrintPlan {
    pub paths: Vec<PrintPath>,
    /// Highest layer printed (0 when nothing is printed).
    pub layers: usize,
    /// Layer height (every segment's deposited height), mm.
    pub layer_height: f64,
    /// z of the print surface (layer ℓ is at base_z + ℓ · layer_height), mm.
    pub base_z: f64,
}

impl PrintPlan {
    /// Total deposited volume Σ width × layer_height × length, mm³.
    pub fn volume(&self) -> f64 {
        self.paths
            .iter()
            .map(|p| {
                (0..p.widths.len())
                    .map(|k| p.widths[k] * p.segment_length(k))
                    .sum::<f64>()
            })
            .sum::<f64>()
            * self.layer_height
    }
}

/// Passes for w/max rounded up, treating ratios within 1e-9 of an integer as that integer.
fn pass_count(w: f64, max: f64) -> usize {
    ((w / max) * (1.0 - 1e-9)).ceil().max(1.0) as usize
}

/// Plan the print of every simulated rod of `scene` (ghost rods are not printed).
pub fn plan(scene: &Scene, s: &PrintSettings) -> Result<PrintPlan> {
    s.validate()?;
    let (wn, wb) = scene.rod_vertex_widths();
    let h = s.layer_height;
    let thickness = match (&scene.design.membrane, s.on_fabric) {
        (Some(m), true) => m.thickness,
        _ => 0.0,
    };
    let base_z = s.z_offset + thickness;
    // Per rod: (rod, closed, pass points [pass][vertex], segment widths, segment layers).
    struct Rod {
        id: usize,
        closed: bool,
        passes: Vec<Vec<[f64; 2]>>,
        width: Vec<f64>,
        layers: Vec<usize>,
    }
    let mut rods = Vec::new();
    let mut points = 0usize;
    for (r, rod) in scene.design.rods.iter().enumerate() {
        let Some(vs) = scene.rod_vertices(r) else {
            continue;
        };
        if rod.ghost || vs.len() < 2 {
            continue;
        }
        let n = vs.len();
        let m = if rod.closed { n } else { n - 1 };
        let seg = |k: usize| (vs[k], vs[(k + 1) % n]);
        let mut layers = Vec::with_capacity(m);
        for k in 0..m {
            let (a, b) = seg(k);
            let l = (0.5 * (wn[a] + wn[b]) / h).round().max(1.0);
            if !(l <= MAX_PER_ROD as f64) {
                return Err(Error::invalid_argument(format!(
                    "layer_height: {h} mm needs {l} layers for rod {r} (w_n {} mm; at most {MAX_PER_ROD})",
                    0.5 * (wn[a] + wn[b])
                )));
            }
            layers.push(l as usize);
        }
        let wmax = vs.iter().map(|&v| wb[v]).fold(0.0, f64::max);
        let np = pass_count(wmax, s.max_line_width);
        if np > MAX_PER_ROD {
            return Err(Error::invalid_argument(format!(
                "max_line_width: {} mm needs {np} passes for rod {r} (w_b {wmax} mm; at most {MAX_PER_ROD})",
                s.max_line_width
            )));
        }
        let lmax = layers.iter().copied().max().unwrap_or(1);
        points = points.saturating_add((n + 1) * np * lmax);
        if points > MAX_POINTS {
            return Err(Error::invalid_argument(format!(
                "layer_height / max_line_width: the print would exceed {MAX_POINTS} path points"
            )));
        }
        let centre: Vec<[f64; 2]> = vs.iter().map(|&v| scene.layout[v]).collect();
        let mit = mitres(&centre, rod.closed);
        let passes = (0..np)
            .map(|j| {
                let frac = (j as f64 + 0.5) / np as f64 - 0.5;
                (0..n)
                    .map(|i| {
                        let q = if np == 1 {
                            centre[i]
                        } else {
                            mit[i].offset(centre[i], frac * wb[vs[i]])
                        };
                        [q[0] + s.origin[0], q[1] + s.origin[1]]
                    })
                    .collect()
            })
            .collect();
        let width = (0..m)
            .map(|k| {
                let (a, b) = seg(k);
                0.5 * (wb[a] + wb[b]) / np as f64
            })
            .collect();
        rods.push(Rod {
            id: r,
            closed: rod.closed,
            passes,
            width,
            layers,
        });
    }
    let top = rods
        .iter()
        .flat_map(|r| r.layers.iter().copied())
        .max()
        .unwrap_or(0);
    let mut paths = Vec::new();
    for layer in 1..=top {
        let z = base_z + layer as f64 * h;
        for rod in &rods {
            let m = rod.layers.len();
            let on = |k: usize| rod.layers[k] >= layer;
            for (j, pts) in rod.passes.iter().enumerate() {
                let n = pts.len();
                let mut runs: Vec<(usize, usize)> = Vec::new(); // (first segment, count)
                if rod.closed && (0..m).all(on) {
                    runs.push((0, m));
                } else {
                    // Start after an excluded segment on closed rods so no run wraps badly.
                    let start = if rod.closed {
                        (0..m).find(|&k| !on(k)).map_or(0, |k| k + 1)
                    } else {
                        0
                    };
                    let mut k = 0;
                    while k < m {
                        let s0 = (start + k) % m;
                        if !on(s0) {
                            k += 1;
                            continue;
                        }
                        let mut c = 0;
                        while k + c < m && on((start + k + c) % m) {
                            c += 1;
                        }
                        runs.push((s0, c));
                        k += c;
                    }
                }
                for (first, count) in runs {
                    let mut p: Vec<[f64; 2]> = (0..=count).map(|i| pts[(first + i) % n]).collect();
                    let mut w: Vec<f64> = (0..count).map(|i| rod.width[(first + i) % m]).collect();
                    if !rod.closed && j % 2 == 1 {
                        p.reverse();
                        w.reverse();
                    }
                    paths.push(PrintPath {
                        rod: rod.id,
                        pass: j,
                        passes: rod.passes.len(),
                        layer,
                        z,
                        closed: rod.closed && count == m,
                        points: p,
                        widths: w,
                    });
                }
            }
        }
    }
    Ok(PrintPlan {
        paths,
        layers: top,
        layer_height: h,
        base_z,
    })
}
