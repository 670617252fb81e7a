//! The sheet furniture of the print SVG: page frame (layout → sheet transform), registration
//! marks, a 10 mm scale bar and the information block (design, pre-stretch, materials, widths,
//! "print at 100 %"). All lengths in mm; the sheet is 1:1.

use crate::design::{FabricMaterial, StvkYoung};
use crate::scene::Scene;
use std::fmt::Write;

/// Distance (x and y) from a corner of the content box to the centre of its registration mark.
const MARK_OFFSET: f64 = 8.0;
/// Half length of a registration mark's crosshair arms.
const MARK_ARM: f64 = 5.0;
/// Radius of a registration mark's circle.
const MARK_RADIUS: f64 = 3.0;
/// Sheet margin around the content box: the marks plus 4 mm of white.
const SHEET_MARGIN: f64 = MARK_OFFSET + MARK_ARM + 4.0;
/// Height of the footer under the bottom margin (scale bar and information block).
const FOOTER: f64 = 50.0;
/// Narrowest sheet, so that the information block fits.
const MIN_WIDTH: f64 = 160.0;
/// Length of the scale bar.
const SCALE_BAR_MM: f64 = 10.0;
/// Font size of the information block (mm) and its line pitch.
const FONT: f64 = 2.8;
const LINE: f64 = 4.2;

/// Where the content goes on the sheet: layout (x, y) ↦ (x + tx, ty − y).
pub(crate) struct Frame {
    pub width: f64,
    pub height: f64,
    pub tx: f64,
    pub ty: f64,
    /// Content box on the sheet: [x0, y0, x1, y1] (y down).
    pub content: [f64; 4],
}

impl Frame {
    /// The frame for a content box [lo, hi] in layout mm (rod outlines included).
    pub fn new(lo: [f64; 2], hi: [f64; 2]) -> Frame {
        let (cw, ch) = (hi[0] - lo[0], hi[1] - lo[1]);
        Frame {
            width: (cw + 2.0 * SHEET_MARGIN).max(MIN_WIDTH),
            height: ch + 2.0 * SHEET_MARGIN + FOOTER,
            tx: SHEET_MARGIN - lo[0],
            ty: hi[1] + SHEET_MARGIN,
            content: [
                SHEET_MARGIN,
                SHEET_MARGIN,
                SHEET_MARGIN + cw,
                SHEET_MARGIN + ch,
            ],
        }
    }
    /// Sheet coordinates of a layout point.
    pub fn map(&self, p: [f64; 2]) -> [f64; 2] {
        [p[0] + self.tx, self.ty - p[1]]
    }
}

/// Four registration marks (crosshair + circle), one diagonally outside each content corner,
/// clear of the content box by `MARK_OFFSET − MARK_ARM` = 3 mm in x and y.
pub(crate) fn registration_marks(s: &mut String, f: &Frame) {
    let [x0, y0, x1, y1] = f.content;
    let corners = [
        ("tl", x0 - MARK_OFFSET, y0 - MARK_OFFSET),
        ("tr", x1 + MARK_OFFSET, y0 - MARK_OFFSET),
        ("br", x1 + MARK_OFFSET, y1 + MARK_OFFSET),
        ("bl", x0 - MARK_OFFSET, y1 + MARK_OFFSET),
    ];
    for (id, cx, cy) in corners {
        let _ = writeln!(
            s,
            r##"<g id="reg-{id}" class="registration-mark" data-x="{cx:.7}" data-y="{cy:.7}" fill="none" stroke="#000000" stroke-width="0.15"><circle cx="{cx:.7}" cy="{cy:.7}" r="{MARK_RADIUS}"/><path d="M{:.7} {cy:.7}H{:.7}M{cx:.7} {:.7}V{:.7}"/></g>"##,
            cx - MARK_ARM,
            cx + MARK_ARM,
            cy - MARK_ARM,
            cy + MARK_ARM
        );
    }
}

/// A 10 mm scale bar with 1 mm ticks (0, 5 and 10 mm longer) and its label, in the footer.
pub(crate) fn scale_bar(s: &mut String, f: &Frame) {
    let x = f.content[0];
    let y = f.content[3] + SHEET_MARGIN + 6.0;
    let _ = write!(
        s,
        r##"<g id="scale-bar" data-length-mm="{SCALE_BAR_MM}" data-x="{x:.7}" data-y="{y:.7}" stroke="#000000" stroke-width="0.15" fill="none"><path d="M{x:.7} {y:.7}H{:.7}"##,
        x + SCALE_BAR_MM
    );
    for k in 0..=(SCALE_BAR_MM as usize) {
        let h = if k % 5 == 0 { 2.0 } else { 1.0 };
        let _ = write!(s, "M{:.7} {y:.7}V{:.7}", x + k as f64, y - h);
    }
    let _ = writeln!(
        s,
        r##""/><text x="{:.7}" y="{:.7}" font-family="sans-serif" font-size="{FONT}" fill="#000000" stroke="none">{SCALE_BAR_MM} mm</text></g>"##,
        x + SCALE_BAR_MM + 2.0,
        y
    );
}

fn fabric_text(m: &FabricMaterial) -> String {
    match m {
        FabricMaterial::Stvk {
            young: StvkYoung::Isotropic(e),
            poisson,
            ..
        } => format!("St.Venant-Kirchhoff, E = {e} MPa, ν = {poisson}"),
        FabricMaterial::Stvk {
            young: StvkYoung::Orthotropic([e1, e2]),
            poisson,
            shear,
            direction,
        } => format!(
            "orthotropic St.Venant-Kirchhoff, E1 = {e1} MPa, E2 = {e2} MPa, ν12 = {poisson}, G12 = {} MPa, axis 1 at {}°",
            shear.unwrap_or(f64::NAN),
            direction.unwrap_or(0.0)
        ),
        FabricMaterial::Tension { tension } => {
            format!("soap film, tension σ = {tension} N/mm")
        }
    }
}

/// Range "min–max" (or one value) of `v`, 3 decimals; "—" when empty.
fn range(v: impl Iterator<Item = f64>) -> String {
    let (lo, hi) = v.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    if !lo.is_finite() {
        "—".into()
    } else if hi - lo < 5e-4 {
        format!("{lo:.3}")
    } else {
        format!("{lo:.3}–{hi:.3}")
    }
}

/// The information block: design, "print at 100 %", pre-stretch, fabric, rod material, width
/// ranges over the printed (non-ghost) rod vertices, legend.
pub(crate) fn info_block(s: &mut String, f: &Frame, scene: &Scene) {
    let d = &scene.design;
    let (wn, wb) = scene.rod_vertex_widths();
    let printed: Vec<usize> = (0..d.rods.len())
        .filter(|&r| !d.rods[r].ghost)
        .flat_map(|r| scene.rod_vertices(r).unwrap_or(&[]).iter().copied())
        .collect();
    let ghosts = d.rods.iter().filter(|r| r.ghost).count();
    let mut lines: Vec<(&str, String)> = vec![
        (
            "design",
            format!(
                "{} — kps {} print sheet",
                d.name,
                env!("CARGO_PKG_VERSION")
            ),
        ),
        (
            "scale",
            format!("PRINT AT 100 % (1:1 mm), do not fit to page: the scale bar measures {SCALE_BAR_MM} mm"),
        ),
    ];
    match &d.membrane {
        Some(m) => {
            lines.push((
                "stretch",
                format!(
                    "pre-stretch s = {} (layout = fabric as stretched; fabric rest = layout / s)",
                    m.stretch
                ),
            ));
            lines.push((
                "fabric",
                format!(
                    "fabric: {}, thickness {} mm",
                    fabric_text(&m.material),
                    m.thickness
                ),
            ));
        }
        None => lines.push(("fabric", "rod-only design: no fabric".into())),
    }
    lines.push((
        "rod-material",
        format!(
            "rod material: E = {} MPa, ν = {}",
            d.rod_material.young, d.rod_material.poisson
        ),
    ));
    lines.push((
        "widths",
        format!(
            "rod width w_b {} mm, thickness w_n {} mm ({} printed rods, {ghosts} ghost)",
            range(printed.iter().map(|&v| wb[v])),
            range(printed.iter().map(|&v| wn[v])),
            d.rods.len() - ghosts
        ),
    ));
    lines.push((
        "legend",
        "red fill: rod, drawn to its width w_b · blue: fabric cut line".into(),
    ));
    lines.push((
        "legend-2",
        "dashed grey: ghost rod, NOT printed · green dot: junction · purple diamond: split pin"
            .into(),
    ));
    let x = f.content[0];
    let mut y = f.content[3] + SHEET_MARGIN + 6.0 + 8.0;
    let _ = writeln!(
        s,
        r##"<g id="info" font-family="sans-serif" font-size="{FONT}" fill="#000000">"##
    );
    for (key, text) in lines {
        let _ = writeln!(
            s,
            r#"<text class="info" data-key="{key}" x="{x:.7}" y="{y:.7}">{}</text>"#,
            xml_escape(&text)
        );
        y += LINE;
    }
    let _ = writeln!(s, "</g>");
}

/// Escape text for XML content and attribute values.
pub(crate) fn xml_escape(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}
