//! Print-ready SVG sheet of the flat layout at 1:1 mm (docs/DESIGN.md §1 step 7).
//!
//! Contents, each machine-checkable through `id` / `class` / `data-*` attributes:
//! * rods as filled outlines of their in-plane width w_b (varying along the rod): one
//!   `<path id="rod-R" class="rod-outline open|closed" data-vertices="v0 v1 …">` per simulated
//!   design rod R. An open rod is one closed polygon `a_0 … a_{n−1} b_{n−1} … b_0` (point k and
//!   point 2n−1−k belong to vertex k); a closed rod is an outer ring `a_0 … a_{n−1}` and an inner
//!   ring `b_0 … b_{n−1}` filled with `fill-rule="evenodd"`. `a_k, b_k = p_k ± (w_b,k / 2)·scale·m̂`
//!   with the mitre of [`super::outline`]: the midpoint of a_k and b_k is the layout vertex p_k
//!   and their separation, measured perpendicular to either adjacent edge, is w_b,k (exactly
//!   |a_k − b_k| = w_b,k on straight parts) unless the mitre is capped at a turn sharper than 151°;
//! * the fabric cut line (`id="fabric-outline"`: mesh edges with one incident triangle);
//! * ghost rods dashed (`class="ghost"`, `data-print="no"`: membrane boundary only, not printed);
//! * junctions (circles) and split pins (diamonds);
//! * registration marks, a scale bar and an information block ([`super::svg_sheet`]).
//!
//! The SVG y axis points down, so layout y is flipped: the root element's
//! `data-layout-to-sheet="1 0 0 -1 tx ty"` is the SVG `matrix(a b c d e f)` from layout mm to
//! sheet mm: (x, y) ↦ (x + tx, ty − y). Coordinates carry 7 decimals (≤ 5e-8 mm rounding).

use super::outline::mitres;
use super::svg_sheet::{self, Frame};
use crate::design::topology::End;
use crate::scene::Scene;
use std::fmt::Write;

/// One rod outline in layout coordinates: the `+w/2` side `a` and the `−w/2` side `b`.
struct Outline {
    rod: usize,
    closed: bool,
    vertices: Vec<usize>,
    a: Vec<[f64; 2]>,
    b: Vec<[f64; 2]>,
}

fn rod_outlines(scene: &Scene) -> Vec<Outline> {
    let (_, wb) = scene.rod_vertex_widths();
    let mut out = Vec::new();
    for (r, rod) in scene.design.rods.iter().enumerate() {
        let Some(vs) = scene.rod_vertices(r) else {
            continue;
        };
        if rod.ghost || vs.is_empty() {
            continue;
        }
        let pts: Vec<[f64; 2]> = vs.iter().map(|&v| scene.layout[v]).collect();
        let m = mitres(&pts, rod.closed);
        let half = |k: usize| 0.5 * wb[vs[k]];
        out.push(Outline {
            rod: r,
            closed: rod.closed,
            vertices: vs.to_vec(),
            a: (0..pts.len())
                .map(|k| m[k].offset(pts[k], half(k)))
                .collect(),
            b: (0..pts.len())
                .map(|k| m[k].offset(pts[k], -half(k)))
                .collect(),
        });
    }
    out
}

/// Render the layout as a print-ready SVG document.
pub fn layout_svg(scene: &Scene) -> String {
    let outlines = rod_outlines(scene);
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    let all = scene
        .layout
        .iter()
        .chain(outlines.iter().flat_map(|o| o.a.iter().chain(&o.b)));
    for v in all {
        for k in 0..2 {
            lo[k] = lo[k].min(v[k]);
            hi[k] = hi[k].max(v[k]);
        }
    }
    if !lo[0].is_finite() {
        (lo, hi) = ([0.0; 2], [0.0; 2]);
    }
    let f = Frame::new(lo, hi);
    let p = &scene.layout;
    let mut s = String::new();
    let _ = writeln!(s, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.7}mm" height="{h:.7}mm" viewBox="0 0 {w:.7} {h:.7}" data-layout-to-sheet="1 0 0 -1 {tx:.7} {ty:.7}">"#,
        w = f.width,
        h = f.height,
        tx = f.tx,
        ty = f.ty
    );
    let _ = writeln!(
        s,
        "<title>{} — print sheet 1:1 mm</title>",
        svg_sheet::xml_escape(&scene.design.name)
    );

    // Fabric cut line: mesh edges with exactly one incident triangle.
    if let Some(mesh) = &scene.mesh {
        let mut edges: Vec<(usize, usize)> = Vec::with_capacity(3 * mesh.triangles.len());
        for t in &mesh.triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                edges.push((a.min(b), a.max(b)));
            }
        }
        edges.sort_unstable();
        let _ = write!(
            s,
            r##"<path id="fabric-outline" class="cut-line" fill="none" stroke="#1f77b4" stroke-width="0.2" d=""##
        );
        let mut i = 0;
        while i < edges.len() {
            let mut j = i;
            while j < edges.len() && edges[j] == edges[i] {
                j += 1;
            }
            if j - i == 1 {
                let (a, b) = edges[i];
                let ([xa, ya], [xb, yb]) = (f.map(p[a]), f.map(p[b]));
                let _ = write!(s, "M{xa:.7} {ya:.7}L{xb:.7} {yb:.7}");
            }
            i = j;
        }
        let _ = writeln!(s, r#""/>"#);
    }

    // Ghost rods: dashed centrelines, not printed.
    for (r, rod) in scene.design.rods.iter().enumerate() {
        let Some(vs) = scene.rod_vertices(r) else {
            continue;
        };
        if !rod.ghost || vs.is_empty() {
            continue;
        }
        let n = vs.len();
        let m = if rod.closed { n } else { n - 1 };
        let _ = write!(
            s,
            r##"<polyline id="rod-{r}" class="ghost" data-print="no" fill="none" stroke="#888888" stroke-width="0.3" stroke-dasharray="2 1.5" points=""##
        );
        for k in 0..=m {
            let [x, y] = f.map(p[vs[k % n]]);
            let _ = write!(s, "{x:.7},{y:.7} ");
        }
        let _ = writeln!(
            s,
            r#""><title>ghost rod {r}: fabric boundary only, not printed</title></polyline>"#
        );
    }

    // Printed rods: filled outlines.
    for o in &outlines {
        let _ = write!(
            s,
            r##"<path id="rod-{}" class="rod-outline {}" data-print="yes" fill="#d62728" stroke="none" fill-rule="evenodd" data-vertices=""##,
            o.rod,
            if o.closed { "closed" } else { "open" }
        );
        for (k, v) in o.vertices.iter().enumerate() {
            let _ = write!(s, "{}{v}", if k > 0 { " " } else { "" });
        }
        let _ = write!(s, r#"" d=""#);
        let ring = |s: &mut String, pts: &mut dyn Iterator<Item = &[f64; 2]>| {
            for (k, &q) in pts.enumerate() {
                let [x, y] = f.map(q);
                let _ = write!(s, "{}{x:.7} {y:.7}", if k == 0 { "M" } else { "L" });
            }
            s.push('Z');
        };
        if o.closed {
            ring(&mut s, &mut o.a.iter());
            ring(&mut s, &mut o.b.iter());
        } else {
            ring(&mut s, &mut o.a.iter().chain(o.b.iter().rev()));
        }
        let _ = writeln!(s, r#""/>"#);
    }

    // Junctions (filled circles) and split pins (open diamonds).
    for j in &scene.network.junctions {
        let [cx, cy] = f.map(p[j.vertex]);
        let arms = j
            .ends
            .iter()
            .filter(|e| matches!(e.1, End::First | End::Last))
            .count();
        let _ = writeln!(
            s,
            r##"<circle class="junction" data-ends="{arms}" data-vertex="{}" cx="{cx:.7}" cy="{cy:.7}" r="1.2" fill="#2ca02c"/>"##,
            j.vertex
        );
    }
    for &c in &scene.network.pins {
        if let Some(vi) = scene.control_point_vertex(c) {
            let [cx, cy] = f.map(p[vi]);
            let _ = writeln!(
                s,
                r##"<path class="split-pin" data-vertex="{vi}" d="M{:.7} {cy:.7}L{cx:.7} {:.7}L{:.7} {cy:.7}L{cx:.7} {:.7}Z" fill="none" stroke="#9467bd" stroke-width="0.3"/>"##,
                cx - 1.5,
                cy - 1.5,
                cx + 1.5,
                cy + 1.5
            );
        }
    }
    svg_sheet::registration_marks(&mut s, &f);
    svg_sheet::scale_bar(&mut s, &f);
    svg_sheet::info_block(&mut s, &f, scene);
    let _ = writeln!(s, "</svg>");
    s
}
