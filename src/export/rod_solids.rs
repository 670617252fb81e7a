//! Rod solids: each printed (non-ghost) rod as a closed surface, its rectangular cross-section
//! swept along the deployed centreline in the rod's material frame (paper §3: the discrete
//! elastic rod's frame). Per edge e the material frame is m₁ = cos θₑ a₁ + sin θₑ (t × a₁),
//! m₂ = t × m₁ (a₁ the reference director, θₑ the twist DOF); at rest m₁ = ẑ × t lies in the
//! fabric plane and m₂ = ẑ is the fabric normal, so the binormal width w_b spans m₁ and the
//! normal width w_n spans m₂ (docs/DESIGN_FORMAT.md, `widths`). At a vertex the frame is the
//! mean of its edges' m₁, made orthogonal to the vertex tangent. The section is centred on the
//! centreline (the model's rod axis). Output-frame positions, like the mesh's.

use super::outline::neighbours;
use crate::scene::Scene;
use nalgebra::Vector3;
use std::collections::HashMap;

/// One rod's solid: 4 corners per centreline vertex, quads with outward normals (counter-
/// clockwise seen from outside), and end caps for open rods.
#[derive(Clone, Debug, PartialEq)]
pub struct RodSolid {
    /// Design rod index.
    pub rod: usize,
    pub corners: Vec<[f64; 3]>,
    /// Indices into `corners`.
    pub quads: Vec<[usize; 4]>,
}

/// The solids of every non-ghost rod at the scene's current state.
pub fn rod_solids(scene: &Scene) -> Vec<RodSolid> {
    let model = &scene.model;
    let st = &scene.state;
    let x = scene.reported_positions();
    let rot = scene.reported_rotations();
    let (wn, wb) = scene.rod_vertex_widths();
    let edge_of: HashMap<[usize; 2], usize> = model
        .edge_v
        .iter()
        .enumerate()
        .flat_map(|(e, &[a, b])| [([a, b], e), ([b, a], e)])
        .collect();
    let p = |v: usize| Vector3::from(x[v]);
    // m₁ of edge e in the output frame (`rot` of its first vertex: one rigid part per edge).
    let m1 = |e: usize| -> Vector3<f64> {
        let [a, b] = model.edge_v[e];
        let za = Vector3::new(st.z[3 * a], st.z[3 * a + 1], st.z[3 * a + 2]);
        let zb = Vector3::new(st.z[3 * b], st.z[3 * b + 1], st.z[3 * b + 2]);
        let t = (zb - za).normalize();
        let th = st.z[model.twist(e)];
        let a1 = st.a1[e];
        rot[a] * (th.cos() * a1 + th.sin() * t.cross(&a1))
    };
    let mut out = Vec::new();
    for (r, rod) in scene.design.rods.iter().enumerate() {
        let Some(vs) = scene.rod_vertices(r) else {
            continue;
        };
        let n = vs.len();
        if rod.ghost || n < 2 {
            continue;
        }
        let closed = rod.closed && n > 2;
        let nb = |k: usize| neighbours(k, n, closed);
        // The edge from vertex k to the next one (None past an open end).
        let edges: Vec<Option<usize>> = (0..n)
            .map(|k| nb(k).1.and_then(|j| edge_of.get(&[vs[k], vs[j]]).copied()))
            .collect();
        let mut corners = Vec::with_capacity(4 * n);
        for k in 0..n {
            let (prev, next) = nb(k);
            let (before, after) = (prev.and_then(|j| edges[j]), edges[k]);
            let (ia, ib) = (vs[prev.unwrap_or(k)], vs[next.unwrap_or(k)]);
            let t = (p(ib) - p(ia)).normalize();
            let mut d1 = before.map_or(Vector3::zeros(), m1) + after.map_or(Vector3::zeros(), m1);
            d1 -= t * t.dot(&d1);
            let d1 = d1.normalize();
            let d2 = t.cross(&d1);
            let (h1, h2) = (0.5 * wb[vs[k]], 0.5 * wn[vs[k]]);
            let c = p(vs[k]);
            for (s1, s2) in [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)] {
                let q = c + d1 * (s1 * h1) + d2 * (s2 * h2);
                corners.push([q.x, q.y, q.z]);
            }
        }
        if corners.iter().flatten().any(|v| !v.is_finite()) {
            continue; // a degenerate edge (zero length): no frame to sweep
        }
        let rings = if closed { n } else { n - 1 };
        let mut quads = Vec::with_capacity(4 * rings + 2);
        for k in 0..rings {
            let (a, b) = (4 * k, 4 * ((k + 1) % n));
            for j in 0..4 {
                let jn = (j + 1) % 4;
                quads.push([a + j, a + jn, b + jn, b + j]);
            }
        }
        if !closed {
            let e = 4 * (n - 1);
            quads.push([3, 2, 1, 0]);
            quads.push([e, e + 1, e + 2, e + 3]);
        }
        out.push(RodSolid {
            rod: r,
            corners,
            quads,
        });
    }
    out
}
