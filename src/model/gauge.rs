//! Fixed DOFs: anchors (DESIGN.md §3, deformed = layout + offset) and the gauge that removes
//! the rigid motions anchors leave free, per connected component (DESIGN.md §5: 3-2-1 rule).
//!
//! The 3-2-1 rule is applied in its general form: the component's rigid modes (3 translations,
//! 3 rotations, rotations including δθ = ω·t on rod edges and δω = ω on junctions, DER sheet
//! §2.8) restricted to the DOFs anchors do not hold are computed, and coordinates are picked
//! greedily — all of a first vertex, then of the vertex farthest from it, then of the vertex
//! farthest from their line — keeping each coordinate that removes a new mode. With no anchors
//! this is exactly 3-2-1; with anchors it fixes only what they leave free; a straight rod's
//! spin about its own axis (which moves no vertex) is removed by one twist DOF.

use super::system::Model;
use crate::design::topology::Sampling;
use crate::design::{Design, Selection};

/// Vertices selected by a design selection.
pub fn select(d: &Design, s: &Sampling, layout: &[[f64; 2]], sel: &Selection) -> Vec<usize> {
    let mut v: Vec<usize> = match sel {
        Selection::Points(p) => p.iter().filter_map(|&i| s.knot_vertex[i]).collect(),
        Selection::Rods(r) => r
            .iter()
            .flat_map(|&i| s.chains[i].vertices.iter().copied())
            .collect(),
        Selection::Region(poly) => (0..layout.len())
            .filter(|&i| inside(poly, layout[i]))
            .collect(),
    };
    let _ = d;
    v.sort_unstable();
    v.dedup();
    v
}

fn inside(poly: &[[f64; 2]], p: [f64; 2]) -> bool {
    let mut c = false;
    let n = poly.len();
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + n - 1) % n]);
        if (a[1] > p[1]) != (b[1] > p[1])
            && p[0] < (b[0] - a[0]) * (p[1] - a[1]) / (b[1] - a[1]) + a[0]
        {
            c = !c;
        }
    }
    c
}

/// Anchored vertices with their target positions (later anchors override earlier ones).
pub fn anchors(d: &Design, s: &Sampling, layout: &[[f64; 2]]) -> Vec<(usize, [f64; 3])> {
    let mut target: std::collections::BTreeMap<usize, [f64; 3]> = Default::default();
    for a in &d.anchors {
        for v in select(d, s, layout, &a.selection) {
            target.insert(
                v,
                [
                    layout[v][0] + a.offset[0],
                    layout[v][1] + a.offset[1],
                    a.offset[2],
                ],
            );
        }
    }
    target.into_iter().collect()
}

/// Every fixed DOF, sorted: all three coordinates of the anchored vertices (`anchors`, as
/// returned by [`anchors`]) plus the gauge DOFs picked at positions `x`.
pub fn fixed_dofs(m: &Model, x: &[[f64; 3]], anchors: &[(usize, [f64; 3])]) -> Vec<usize> {
    let anchored: Vec<usize> = anchors.iter().map(|a| a.0).collect();
    let mut fixed: Vec<usize> = anchored
        .iter()
        .flat_map(|&v| [3 * v, 3 * v + 1, 3 * v + 2])
        .collect();
    fixed.extend(gauge_dofs(m, x, &anchored));
    fixed.sort_unstable();
    fixed.dedup();
    fixed
}

/// Gauge DOFs to fix at positions `x` (global DOF indices), given the anchored vertices.
pub fn gauge_dofs(m: &Model, x: &[[f64; 3]], anchored: &[usize]) -> Vec<usize> {
    let nd = m.n_dofs();
    let mut fixed_v = vec![false; m.n_vertices];
    for &v in anchored {
        fixed_v[v] = true;
    }
    let mut out = Vec::new();
    for c in 0..m.n_components {
        let verts: Vec<usize> = (0..m.n_vertices).filter(|&v| m.component[v] == c).collect();
        if verts.is_empty() {
            continue;
        }
        let centre = verts.iter().fold([0.0; 3], |a, &v| {
            [a[0] + x[v][0], a[1] + x[v][1], a[2] + x[v][2]]
        });
        let centre = centre.map(|s| s / verts.len() as f64);
        let scale = verts
            .iter()
            .map(|&v| {
                (0..3)
                    .map(|k| (x[v][k] - centre[k]).powi(2))
                    .sum::<f64>()
                    .sqrt()
            })
            .fold(1e-12, f64::max);
        // Rigid modes as functions of a DOF: translation k → e_k on positions; rotation k →
        // (e_k × (x − c)) / scale on positions, e_k·t on rod twists, e_k on junction ω.
        let mode_row = |dof: usize| -> [f64; 6] {
            let mut r = [0.0; 6];
            if dof < 3 * m.n_vertices {
                let (v, k) = (dof / 3, dof % 3);
                r[k] = 1.0;
                let p = [
                    (x[v][0] - centre[0]) / scale,
                    (x[v][1] - centre[1]) / scale,
                    (x[v][2] - centre[2]) / scale,
                ];
                // (e_j × p)_k for j = 0..3
                for j in 0..3 {
                    let mut e = [0.0; 3];
                    e[j] = 1.0;
                    let cr = [
                        e[1] * p[2] - e[2] * p[1],
                        e[2] * p[0] - e[0] * p[2],
                        e[0] * p[1] - e[1] * p[0],
                    ];
                    r[3 + j] = cr[k];
                }
            } else if dof < 3 * m.n_vertices + m.n_edges {
                let e = dof - 3 * m.n_vertices;
                let [a, b] = m.edge_v[e];
                let t = [x[b][0] - x[a][0], x[b][1] - x[a][1], x[b][2] - x[a][2]];
                let l = (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt();
                for j in 0..3 {
                    r[3 + j] = t[j] / l;
                }
            } else {
                let k = (dof - 3 * m.n_vertices - m.n_edges) % 3;
                r[3 + k] = 1.0;
            }
            r
        };
        // Remaining rigid motion space: modes that keep anchored DOFs fixed. Compute a basis of
        // the null space of the anchored rows, by Gram-Schmidt on the 6-dim coefficient space.
        let mut basis: Vec<[f64; 6]> = Vec::new();
        {
            let mut rows: Vec<[f64; 6]> = Vec::new();
            for &v in verts.iter().filter(|&&v| fixed_v[v]) {
                for k in 0..3 {
                    add_independent(&mut rows, mode_row(3 * v + k));
                    if rows.len() == 6 {
                        break;
                    }
                }
            }
            // Complement of span(rows) in R⁶.
            let mut all = rows.clone();
            for j in 0..6 {
                let mut e = [0.0; 6];
                e[j] = 1.0;
                if add_independent(&mut all, e) {
                    basis.push(*all.last().unwrap());
                }
            }
        }
        let need = basis.len();
        if need == 0 {
            continue;
        }
        // Candidate order: vertex 1 = lowest index; vertex 2 = farthest from it; vertex 3 =
        // farthest from their line; then all vertices; then twists and junction rotations.
        let free: Vec<usize> = verts.iter().copied().filter(|&v| !fixed_v[v]).collect();
        let mut order: Vec<usize> = Vec::new();
        if let Some(&v1) = free.first() {
            let d2 = |a: usize, b: usize| (0..3).map(|k| (x[a][k] - x[b][k]).powi(2)).sum::<f64>();
            let v2 = *free
                .iter()
                .max_by(|&&a, &&b| d2(a, v1).total_cmp(&d2(b, v1)).then(b.cmp(&a)))
                .unwrap();
            let line = |p: usize| {
                let u: Vec<f64> = (0..3).map(|k| x[v2][k] - x[v1][k]).collect();
                let w: Vec<f64> = (0..3).map(|k| x[p][k] - x[v1][k]).collect();
                let uu: f64 = u.iter().map(|a| a * a).sum::<f64>().max(1e-300);
                let uw: f64 = u.iter().zip(&w).map(|(a, b)| a * b).sum();
                w.iter().map(|a| a * a).sum::<f64>() - uw * uw / uu
            };
            let v3 = *free
                .iter()
                .max_by(|&&a, &&b| line(a).total_cmp(&line(b)).then(b.cmp(&a)))
                .unwrap();
            order.extend([v1, v2, v3]);
            order.extend(free.iter().copied());
        }
        let mut cand: Vec<usize> = order
            .iter()
            .flat_map(|&v| [3 * v, 3 * v + 1, 3 * v + 2])
            .collect();
        for (e, &[a, _]) in m.edge_v.iter().enumerate() {
            if m.component[a] == c {
                cand.push(3 * m.n_vertices + e);
            }
        }
        let mut picked_rows: Vec<[f64; 6]> = Vec::new();
        let mut picked = Vec::new();
        for dof in cand {
            if picked.len() == need || out.contains(&dof) || dof >= nd {
                continue;
            }
            // Project the DOF's mode row onto the remaining basis (coefficients in basis coords).
            let r = mode_row(dof);
            let proj: Vec<f64> = basis
                .iter()
                .map(|b| b.iter().zip(&r).map(|(p, q)| p * q).sum())
                .collect();
            // A DOF the remaining rigid modes do not move (to round-off) fixes nothing: without
            // this test a round-off-sized projection normalizes into a spurious direction (a
            // rod vertex next to a point anchor was picked for the rotation about the anchor,
            // leaving it free).
            let rn = r.iter().map(|a| a * a).sum::<f64>().sqrt();
            let pn = proj.iter().map(|a| a * a).sum::<f64>().sqrt();
            if pn <= 1e-9 * rn {
                continue;
            }
            let mut padded = [0.0; 6];
            padded[..need].copy_from_slice(&proj);
            if add_independent(&mut picked_rows, padded) {
                picked.push(dof);
            }
        }
        out.extend(picked);
    }
    out.sort_unstable();
    out
}

/// Gram-Schmidt: append `v` orthonormalized against `rows` if it is independent (relative
/// residual > 1e-6). Returns whether it was added.
fn add_independent(rows: &mut Vec<[f64; 6]>, mut v: [f64; 6]) -> bool {
    let n0 = v.iter().map(|a| a * a).sum::<f64>().sqrt();
    if n0 == 0.0 {
        return false;
    }
    for _ in 0..2 {
        for r in rows.iter() {
            let d: f64 = r.iter().zip(&v).map(|(a, b)| a * b).sum();
            for k in 0..6 {
                v[k] -= d * r[k];
            }
        }
    }
    let n = v.iter().map(|a| a * a).sum::<f64>().sqrt();
    if n <= 1e-6 * n0 {
        return false;
    }
    rows.push(v.map(|a| a / n));
    true
}
