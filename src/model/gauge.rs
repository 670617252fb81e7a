//! Fixed DOFs: anchors (docs/DESIGN.md §3, deformed = layout + offset) and the gauge that removes
//! the rigid motions anchors leave free, per connected component (docs/DESIGN.md §5: 3-2-1 rule).
//!
//! The 3-2-1 rule is applied in its general form: the component's rigid modes (3 translations,
//! 3 rotations, rotations including δθ = ω·t on rod edges and δω = ω on junctions, DER sheet
//! §2.8) restricted to the DOFs anchors do not hold are computed, and coordinates are picked
//! greedily — all of a first vertex, then of the vertex farthest from it, then of the vertex
//! farthest from their line — keeping each coordinate that removes a new mode. With no anchors
//! this is exactly 3-2-1; with anchors it fixes only what they leave free; a straight rod's
//! spin about its own axis (which moves no vertex) is removed by one twist DOF.

use super::system::{Model, State};
use crate::design::topology::Sampling;
use crate::design::{Design, Selection};
use nalgebra::{Matrix6, Rotation3, Vector3, Vector6};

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

/// How the gauge coordinates are chosen among the head vertices' coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pick {
    /// First fit in coordinate order (the classical 3-2-1 of docs/DESIGN.md §5): used at the flat
    /// layout, where it gives every solve from flat its gauge.
    FirstFit,
    /// Pivoted: each pick the coordinate that the still-free modes move most. Used when the
    /// gauge is re-picked at a deployed shape (remesh seeding), where first fit can hold a
    /// rotation by a few per cent of its lever arm (see `gauge_dofs`).
    Pivoted,
}

/// Every fixed DOF, sorted: all three coordinates of the anchored vertices (`anchors`, as
/// returned by [`anchors`]) plus the gauge DOFs picked at positions `x`.
pub fn fixed_dofs(
    m: &Model,
    x: &[[f64; 3]],
    anchors: &[(usize, [f64; 3])],
    pick: Pick,
) -> Vec<usize> {
    let anchored: Vec<usize> = anchors.iter().map(|a| a.0).collect();
    let mut fixed: Vec<usize> = anchored
        .iter()
        .flat_map(|&v| [3 * v, 3 * v + 1, 3 * v + 2])
        .collect();
    fixed.extend(gauge_dofs(m, x, &anchored, pick));
    fixed.sort_unstable();
    fixed.dedup();
    fixed
}

/// Gauge DOFs to fix at positions `x` (global DOF indices), given the anchored vertices.
pub fn gauge_dofs(m: &Model, x: &[[f64; 3]], anchored: &[usize], pick: Pick) -> Vec<usize> {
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
        let modes = RigidModes::new(m, x, &verts);
        let mode_row = |dof: usize| modes.row(dof);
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
        // Each candidate's mode row in the coordinates of the remaining basis. A DOF the
        // remaining rigid modes do not move (to round-off) fixes nothing: without this test a
        // round-off-sized projection normalizes into a spurious direction (a rod vertex next
        // to a point anchor was picked for the rotation about the anchor, leaving it free).
        let projected = |dof: usize| -> Option<[f64; 6]> {
            let r = mode_row(dof);
            let mut padded = [0.0; 6];
            for (k, b) in basis.iter().enumerate() {
                padded[k] = b.iter().zip(&r).map(|(p, q)| p * q).sum();
            }
            let rn = r.iter().map(|a| a * a).sum::<f64>().sqrt();
            let pn = padded.iter().map(|a| a * a).sum::<f64>().sqrt();
            (pn > 1e-9 * rn).then_some(padded)
        };
        let mut picked_rows: Vec<[f64; 6]> = Vec::new();
        let mut picked = Vec::new();
        // First the coordinates of the three chosen vertices, by pivoting: each pick is the
        // coordinate that moves most under the modes still free (largest residual against the
        // picks so far), so every mode is held with the longest lever available. A first-fit
        // pick takes any coordinate with a residual above round-off and can hold a rotation
        // by a few per cent of its lever arm: a near-singular Hessian whose almost-rigid mode
        // Newton then creeps along (measured: 130 extra iterations on a seeded square frame).
        let head: Vec<usize> = match pick {
            Pick::Pivoted => cand.iter().copied().take(9).filter(|&d| d < nd).collect(),
            Pick::FirstFit => Vec::new(),
        };
        while picked.len() < need {
            let mut best: Option<(f64, usize, [f64; 6])> = None;
            for &dof in &head {
                if picked.contains(&dof) || out.contains(&dof) {
                    continue;
                }
                let Some(mut v) = projected(dof) else {
                    continue;
                };
                for _ in 0..2 {
                    for r in &picked_rows {
                        let d: f64 = r.iter().zip(&v).map(|(a, b)| a * b).sum();
                        for k in 0..6 {
                            v[k] -= d * r[k];
                        }
                    }
                }
                let n = v.iter().map(|a| a * a).sum::<f64>().sqrt();
                if best.is_none_or(|b| n > b.0 * (1.0 + 1e-12)) {
                    best = Some((n, dof, v));
                }
            }
            match best {
                Some((n, dof, v)) if n > 1e-6 => {
                    picked_rows.push(v.map(|a| a / n));
                    picked.push(dof);
                }
                _ => break,
            }
        }
        // Then (a collinear or point-like head, a straight rod's spin) first fit over the rest.
        for dof in cand {
            if picked.len() == need || picked.contains(&dof) || out.contains(&dof) || dof >= nd {
                continue;
            }
            if let Some(padded) = projected(dof) {
                if add_independent(&mut picked_rows, padded) {
                    picked.push(dof);
                }
            }
        }
        out.extend(picked);
    }
    out.sort_unstable();
    out
}

/// `st` moved rigidly, per anchor-free component, until its gauge DOFs take the values
/// `want` (pairs of DOF and value): Gauss–Newton on the component's six rigid parameters —
/// each step the least-squares combination of the linearized modes that closes the remaining
/// shifts, applied as the exact motion (`Model::rigid_motion`), so the energy stays what it
/// was. Components with anchors, or whose gauge DOFs already sit at `want`, are left alone.
/// Why: a warm start whose gauge coordinates follow a moved layout while their neighbours
/// stay put strains the stiff rods there (Car, control point 0 moved 1 mm: energy 153 →
/// 8 529 N·mm at the start); turning the whole component costs nothing. The linearized
/// motion t + ω × (x − c) was not enough: it stretches every edge by |ω|²/2 (square frame,
/// a 5 mm move of a gauge corner: 19 → 51–78 N·mm and 8 Newton iterations instead of 5).
pub fn follow(m: &Model, st: &State, anchored: &[usize], want: &[(usize, f64)]) -> State {
    let nv = m.n_vertices;
    let comp = dof_components(m);
    let has_anchor = anchored_components(m, anchored);
    let mut st = st.clone();
    for c in 0..m.n_components {
        let mine: Vec<(usize, f64)> = want
            .iter()
            .copied()
            .filter(|&(d, _)| comp[d] == c)
            .collect();
        if has_anchor[c] || mine.is_empty() {
            continue;
        }
        let verts: Vec<usize> = (0..nv).filter(|&v| m.component[v] == c).collect();
        // Quadratic convergence: the linearized modes are the exact motion's derivative at
        // the identity; 8 steps are far more than a warm edit's rotation needs.
        for _ in 0..8 {
            let x = m.positions(&st);
            let modes = RigidModes::new(m, &x, &verts);
            let (mut ata, mut atb) = (Matrix6::<f64>::zeros(), Vector6::<f64>::zeros());
            let mut largest: f64 = 0.0;
            // Positions only: the exact motion turns rod frames with the body, so it leaves
            // twist DOFs as they are (a twist gauge DOF, a straight rod's spin, gets its
            // value below; fitting it would spin the rod on every step).
            for &(d, w) in mine.iter().filter(|&&(d, _)| d < 3 * nv) {
                let sh = w - st.z[d];
                largest = largest.max(sh.abs());
                let r = Vector6::from(modes.row(d));
                ata += r * r.transpose();
                atb += r * sh;
            }
            if largest <= 1e-13 * modes.scale {
                break;
            }
            // Least squares by SVD: with fewer than six gauge DOFs (a straight rod) the
            // unconstrained modes get no motion.
            let Ok(coef) = ata
                .svd(true, true)
                .solve(&atb, 1e-12 * ata.norm().max(1e-300))
            else {
                break;
            };
            let t = Vector3::new(coef[0], coef[1], coef[2]);
            let w = Vector3::new(coef[3], coef[4], coef[5]) / modes.scale;
            let r = *Rotation3::new(w).matrix();
            st = m.rigid_motion(&st, c, &r, &Vector3::from(modes.centre), &t);
        }
        // Round-off: the gauge DOFs exactly at their values.
        for &(d, w) in &mine {
            st.z[d] = w;
        }
    }
    st
}

/// `dz` (a DOF displacement from positions `x`) without its best-fit infinitesimal rigid
/// motion, per anchor-free component: the least-squares combination of the six modes over
/// all the component's vertex positions is subtracted from every DOF (positions, twists,
/// junction rotations). Why: a linear predictor (x + S Δp, the first-order step) holds the
/// gauge DOFs, so where an edit moves a gauge vertex it turns the whole shape, linearly —
/// stretching every edge by |ω|²/2 (square frame, a 5 mm move of a gauge corner: ω ≈ 0.1).
/// Without that part, the exact motion of `follow` supplies the rotation.
pub fn strip_rigid(m: &Model, x: &[[f64; 3]], anchored: &[usize], dz: &mut [f64]) {
    let nv = m.n_vertices;
    let comp = dof_components(m);
    let has_anchor = anchored_components(m, anchored);
    for c in (0..m.n_components).filter(|&c| !has_anchor[c]) {
        let verts: Vec<usize> = (0..nv).filter(|&v| m.component[v] == c).collect();
        if verts.is_empty() {
            continue;
        }
        let modes = RigidModes::new(m, x, &verts);
        let (mut ata, mut atb) = (Matrix6::<f64>::zeros(), Vector6::<f64>::zeros());
        for &v in &verts {
            for d in 3 * v..3 * v + 3 {
                let r = Vector6::from(modes.row(d));
                ata += r * r.transpose();
                atb += r * dz[d];
            }
        }
        let Ok(coef) = ata
            .svd(true, true)
            .solve(&atb, 1e-12 * ata.norm().max(1e-300))
        else {
            continue;
        };
        for (dof, v) in dz.iter_mut().enumerate() {
            if comp[dof] == c {
                *v -= Vector6::from(modes.row(dof)).dot(&coef);
            }
        }
    }
}

/// The connected component of every DOF: a position's vertex's, a twist's edge's, a junction
/// rotation's junction's (`usize::MAX` for a junction without attachments).
fn dof_components(m: &Model) -> Vec<usize> {
    let nv = m.n_vertices;
    let mut out: Vec<usize> = (0..3 * nv).map(|d| m.component[d / 3]).collect();
    out.extend(m.edge_v.iter().map(|&[a, _]| m.component[a]));
    let mut junction = vec![usize::MAX; m.n_junctions];
    for a in m.attachments.iter().rev() {
        junction[a.junction] = m.component[a.xa];
    }
    out.extend(junction.iter().flat_map(|&c| [c; 3]));
    out
}

/// Which components hold an anchored vertex.
fn anchored_components(m: &Model, anchored: &[usize]) -> Vec<bool> {
    let mut out = vec![false; m.n_components];
    for &v in anchored {
        out[m.component[v]] = true;
    }
    out
}

/// The rigid modes of one connected component as functions of a DOF: translation k → e_k on
/// positions; rotation k → (e_k × (x − c)) / scale on positions (c = the component's
/// centroid, scale = its largest distance from c), e_k·t̂ / scale on rod twists, e_k / scale
/// on junction ω (the rotation by ω = e_k / scale throughout).
struct RigidModes<'a> {
    m: &'a Model,
    x: &'a [[f64; 3]],
    centre: [f64; 3],
    scale: f64,
}

impl<'a> RigidModes<'a> {
    fn new(m: &'a Model, x: &'a [[f64; 3]], verts: &[usize]) -> Self {
        let centre = verts.iter().fold([0.0; 3], |a, &v| {
            [a[0] + x[v][0], a[1] + x[v][1], a[2] + x[v][2]]
        });
        let centre = centre.map(|s| s / verts.len().max(1) as f64);
        let scale = verts
            .iter()
            .map(|&v| {
                (0..3)
                    .map(|k| (x[v][k] - centre[k]).powi(2))
                    .sum::<f64>()
                    .sqrt()
            })
            .fold(1e-12, f64::max);
        RigidModes {
            m,
            x,
            centre,
            scale,
        }
    }

    /// How the six modes move `dof`.
    fn row(&self, dof: usize) -> [f64; 6] {
        let (m, x) = (self.m, self.x);
        let mut r = [0.0; 6];
        if dof < 3 * m.n_vertices {
            let (v, k) = (dof / 3, dof % 3);
            r[k] = 1.0;
            let p = [0, 1, 2].map(|i| (x[v][i] - self.centre[i]) / self.scale);
            // (e_j × p)_k for j = 0..3
            let cross = [[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]];
            for j in 0..3 {
                r[3 + j] = cross[j][k];
            }
        } else if dof < 3 * m.n_vertices + m.n_edges {
            let e = dof - 3 * m.n_vertices;
            let [a, b] = m.edge_v[e];
            let t = [0, 1, 2].map(|i| x[b][i] - x[a][i]);
            let l = (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt();
            // Rotation coefficient c is ω = c / scale (as on positions): δθ = ω·t̂.
            for j in 0..3 {
                r[3 + j] = t[j] / (l * self.scale);
            }
        } else {
            let k = (dof - 3 * m.n_vertices - m.n_edges) % 3;
            r[3 + k] = 1.0 / self.scale;
        }
        r
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, Rotation3, SMatrix, Vector3};

    /// Smallest singular value of the modes' rows at `dofs`: how firmly the set holds the
    /// weakest-held rigid mode (1/σ scales the gauge's near-singular Hessian direction).
    fn hold(modes: &RigidModes, dofs: &[usize]) -> f64 {
        let mut a = SMatrix::<f64, 6, 6>::zeros();
        for (i, &d) in dofs.iter().enumerate() {
            let r = modes.row(d);
            for k in 0..6 {
                a[(i, k)] = r[k];
            }
        }
        a.singular_values().min()
    }

    /// `follow` moves a state rigidly onto given gauge values, checked against the model
    /// rather than its own mode rows: the gauge values come from a known finite rigid motion
    /// (0.3 rad, a few mm), which six gauge DOFs determine, so (a) every position lands where
    /// that motion puts it and (b) every energy term — rods, junctions, fabric — keeps its
    /// value to round-off at a deformed state that is off equilibrium in the frame DOFs too.
    /// (b) fails when a frame is not turned with the body (a1, the junction rotations) or
    /// when the motion is only linearized (edges stretched by |ω|²/2 ≈ 4 %).
    #[test]
    fn follow_is_the_exact_rigid_motion_onto_the_gauge() {
        let text = include_str!("../../designs/disk-cross.json");
        let mut scene = crate::Scene::new(&crate::design::from_json(text).unwrap()).unwrap();
        let set = crate::solve::newton::NewtonSettings {
            max_iterations: 12,
            ..Default::default()
        };
        let _ = scene.solve(&set, &mut crate::solve::newton::no_progress);
        let m = &scene.model;
        let nv = m.n_vertices;
        let mut z = scene.state.z.clone();
        for (k, v) in z[3 * nv..].iter_mut().enumerate() {
            *v += 0.05 * (0.7 * k as f64).sin();
        }
        let st = m.accept(&scene.state, &z);
        let x = m.positions(&st);
        assert!(
            x.iter().any(|p| p[2].abs() > 1.0),
            "the state should be deformed"
        );
        assert!(m.n_junctions > 0 && m.n_edges > 0);
        let r = *Rotation3::from_axis_angle(
            &nalgebra::Unit::new_normalize(Vector3::new(0.3, -0.5, 0.8)),
            0.3,
        )
        .matrix();
        let (c, t) = (Vector3::new(5.0, -3.0, 1.0), Vector3::new(2.0, -1.0, 0.5));
        let moved = |v: usize| c + r * (Vector3::from(x[v]) - c) + t;
        let gauge = gauge_dofs(m, &x, &[], Pick::Pivoted);
        let want: Vec<(usize, f64)> = gauge.iter().map(|&d| (d, moved(d / 3)[d % 3])).collect();
        let out = follow(m, &st, &[], &want);
        let pos_err = (0..3 * nv)
            .map(|d| (out.z[d] - moved(d / 3)[d % 3]).abs())
            .fold(0.0, f64::max);
        // Round-off of positions of O(100) mm after a converged Gauss–Newton fit.
        assert!(
            pos_err < 1e-9,
            "positions deviate from the motion by {pos_err:e}"
        );
        let (e0, e1) = (m.energy_terms(&st), m.energy_terms(&out));
        let total: f64 = e0.iter().map(|e| e.abs()).sum();
        for k in 0..5 {
            assert!(
                (e0[k] - e1[k]).abs() <= 1e-10 * total,
                "energy term {k}: {} → {}",
                e0[k],
                e1[k]
            );
        }
        // An anchored component is left alone.
        assert!(follow(m, &st, &[0], &want).z == st.z);
    }

    /// The pivoted 3-2-1 pick holds every rigid mode nearly as firmly as the best 6 of the
    /// head vertices' 9 coordinates (brute force over all 84 subsets), for the flat layout and
    /// for generic rigid placements of it (a deployed or seeded shape is not axis-aligned: a
    /// first-fit pick then held one rotation by a few per cent of its lever).
    #[test]
    fn gauge_holds_every_rigid_mode_firmly() {
        let text = include_str!("../../designs/square-frame.json");
        let mut d = crate::design::from_json(text).unwrap();
        d.resolution.rod_edge = 16.0;
        d.resolution.membrane_edge = 32.0;
        let scene = crate::Scene::new(&d).unwrap();
        let m = &scene.model;
        let flat: Vec<[f64; 3]> = scene.layout.iter().map(|p| [p[0], p[1], 0.0]).collect();
        let verts: Vec<usize> = (0..m.n_vertices).collect();
        let mut worst_ratio: f64 = f64::INFINITY;
        for (i, angle) in [0.0, 0.03, 0.4, 1.1, 2.5].into_iter().enumerate() {
            let axis = Vector3::new(0.3 + i as f64, -0.5, 0.8).normalize();
            let r: Matrix3<f64> =
                *Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), angle).matrix();
            let x: Vec<[f64; 3]> = flat
                .iter()
                .map(|p| {
                    let q = r * Vector3::new(p[0], p[1], p[2]) + Vector3::new(5.0, -7.0, 2.0);
                    [q[0], q[1], q[2]]
                })
                .collect();
            let picked = gauge_dofs(m, &x, &[], Pick::Pivoted);
            assert_eq!(picked.len(), 6, "a free component needs 6 gauge DOFs");
            let modes = RigidModes::new(m, &x, &verts);
            let got = hold(&modes, &picked);
            // The head: the picked DOFs' vertices (the pick uses three vertices' coordinates).
            let mut head: Vec<usize> = picked.iter().map(|d| d / 3).collect();
            head.dedup();
            assert!(head.len() <= 3, "picked {picked:?}");
            let coords: Vec<usize> = head
                .iter()
                .flat_map(|&v| [3 * v, 3 * v + 1, 3 * v + 2])
                .collect();
            let mut best: f64 = 0.0;
            let n = coords.len();
            for mask in 0u32..(1 << n) {
                if mask.count_ones() == 6 {
                    let set: Vec<usize> = (0..n)
                        .filter(|b| mask >> b & 1 == 1)
                        .map(|b| coords[b])
                        .collect();
                    best = best.max(hold(&modes, &set));
                }
            }
            assert!(got > 0.0 && best > 0.0);
            worst_ratio = worst_ratio.min(got / best);
        }
        // Greedy pivoting is within a modest factor of the best subset (measured 0.75); the
        // first-fit pick it replaces reached 0.008 here.
        assert!(
            worst_ratio >= 0.3,
            "weakest hold {worst_ratio:.3} of the best subset"
        );
    }
}
