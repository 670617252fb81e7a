//! SVG of the flat print layout at 1:1 mm (DESIGN.md §1 step 7): rod centrelines drawn with
//! their in-plane width w_b, the fabric outline (cut line), ghost rods dashed, junctions and
//! split pins marked. The SVG y axis points down, so layout y is flipped about the sheet.

use crate::design::topology::End;
use crate::scene::Scene;
use std::fmt::Write;

const MARGIN_MM: f64 = 10.0;

/// Render the layout as an SVG document.
pub fn layout_svg(scene: &Scene) -> String {
    let p = &scene.layout;
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for v in p {
        for k in 0..2 {
            lo[k] = lo[k].min(v[k]);
            hi[k] = hi[k].max(v[k]);
        }
    }
    let w = hi[0] - lo[0] + 2.0 * MARGIN_MM;
    let h = hi[1] - lo[1] + 2.0 * MARGIN_MM;
    let x = |v: [f64; 2]| v[0] - lo[0] + MARGIN_MM;
    let y = |v: [f64; 2]| hi[1] - v[1] + MARGIN_MM;
    let mut s = String::new();
    let _ = writeln!(s, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.4}mm" height="{h:.4}mm" viewBox="0 0 {w:.4} {h:.4}">"#
    );
    let _ = writeln!(
        s,
        "<title>{} — layout 1:1 mm</title>",
        xml_escape(&scene.design.name)
    );

    // Fabric outline: mesh edges with exactly one incident triangle.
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
            r##"<path id="fabric-outline" fill="none" stroke="#1f77b4" stroke-width="0.2" d=""##
        );
        let mut i = 0;
        while i < edges.len() {
            let mut j = i;
            while j < edges.len() && edges[j] == edges[i] {
                j += 1;
            }
            if j - i == 1 {
                let (a, b) = edges[i];
                let _ = write!(
                    s,
                    "M{:.4} {:.4}L{:.4} {:.4}",
                    x(p[a]),
                    y(p[a]),
                    x(p[b]),
                    y(p[b])
                );
            }
            i = j;
        }
        let _ = writeln!(s, r#""/>"#);
    }

    // Rods: one line per edge with stroke width = edge width (mean of its two vertices).
    let (_, wb) = scene.rod_vertex_widths();
    for (r, rod) in scene.design.rods.iter().enumerate() {
        let Some(vs) = scene.rod_vertices(r) else {
            continue;
        };
        if vs.is_empty() {
            continue;
        }
        let n = vs.len();
        let m = if rod.closed { n } else { n - 1 };
        if rod.ghost {
            let _ = write!(
                s,
                r##"<polyline id="rod-{r}" class="ghost" fill="none" stroke="#888888" stroke-width="0.3" stroke-dasharray="2 1.5" points=""##
            );
            for k in 0..=m {
                let v = p[vs[k % n]];
                let _ = write!(s, "{:.4},{:.4} ", x(v), y(v));
            }
            let _ = writeln!(s, r#""/>"#);
            continue;
        }
        let _ = writeln!(
            s,
            r##"<g id="rod-{r}" class="rod" stroke="#d62728" stroke-linecap="round">"##
        );
        for k in 0..m {
            let (a, b) = (vs[k], vs[(k + 1) % n]);
            let width = 0.5 * (wb[a] + wb[b]);
            let _ = writeln!(
                s,
                r#"<line x1="{:.4}" y1="{:.4}" x2="{:.4}" y2="{:.4}" stroke-width="{:.4}"/>"#,
                x(p[a]),
                y(p[a]),
                x(p[b]),
                y(p[b]),
                width
            );
        }
        let _ = writeln!(s, "</g>");
    }
    // Junctions (filled circles) and split pins (open diamonds).
    for j in &scene.network.junctions {
        let v = p[j.vertex];
        let arms = j
            .ends
            .iter()
            .filter(|e| matches!(e.1, End::First | End::Last))
            .count();
        let _ = writeln!(
            s,
            r##"<circle class="junction" data-ends="{arms}" cx="{:.4}" cy="{:.4}" r="1.2" fill="#2ca02c"/>"##,
            x(v),
            y(v)
        );
    }
    for &c in &scene.network.pins {
        if let Some(vi) = scene.control_point_vertex(c) {
            let v = p[vi];
            let (cx, cy) = (x(v), y(v));
            let _ = writeln!(
                s,
                r##"<path class="split-pin" d="M{:.4} {:.4}L{:.4} {:.4}L{:.4} {:.4}L{:.4} {:.4}Z" fill="none" stroke="#9467bd" stroke-width="0.3"/>"##,
                cx - 1.5,
                cy,
                cx,
                cy - 1.5,
                cx + 1.5,
                cy,
                cx,
                cy + 1.5
            );
        }
    }
    let _ = writeln!(s, "</svg>");
    s
}

fn xml_escape(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}
