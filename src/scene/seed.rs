//! Warm start of a rebuilt scene from the previous one (issue 8: an edit that remeshes starts
//! its re-solve from the previous deployed shape, interpolated, not from the flat layout).
//!
//! Each new vertex takes the old deformed position at its layout point: the old fabric
//! triangle containing it maps it affinely (exact piecewise-linear interpolation of the old
//! shape); a point outside the old fabric (rod-only scenes, a domain that grew) follows the
//! nearest old vertex through that vertex's deformation map F (`deformation_maps`). Junction
//! frames start at the rotation nearest to [F | n] (polar decomposition), twists at 0 about
//! the transported reference frames; the gauge is re-picked at the seeded shape (a 3-2-1 set
//! chosen on the flat layout could over-constrain a deployed one).

use super::Scene;
use crate::mesh::locate::{self, Locator};
use crate::model::gauge;
use nalgebra::{Matrix2, Matrix3, Matrix3x2, Vector2, Vector3};

/// Fraction of the new layout's vertices the old layout must cover for a seeded start.
const MIN_COVERED: f64 = 0.9;

impl Scene {
    /// Carry `old`'s deformed shape over to this freshly built scene (same design units, any
    /// mesh). Nothing happens when `old` is still flat (the flat start and its branch rule
    /// stay in charge) or when the new layout is mostly outside the old one (a different
    /// design rather than an edit: fewer than `MIN_COVERED` of its vertices covered).
    /// Returns whether it seeded.
    pub fn seed_from(&mut self, old: &Scene) -> bool {
        if old.is_flat() {
            return false;
        }
        let maps = old.deformation_maps();
        let tris = old.triangles();
        let locator = Locator::new(&old.layout, tris);
        let n = self.layout.len();
        // An edit, not a different design: most new vertices lie on the old layout (inside
        // an old triangle or within 5 % of the diameter of an old vertex), else a flat start.
        let reach = 0.05 * old.diameter();
        let covered = self
            .layout
            .iter()
            .filter(|&&p| {
                locator.locate(p).is_some()
                    || locate::nearest(&old.layout, p).is_some_and(|u| {
                        (old.layout[u][0] - p[0]).hypot(old.layout[u][1] - p[1]) <= reach
                    })
            })
            .count();
        if (covered as f64) < MIN_COVERED * n as f64 {
            return false;
        }
        let mut x = vec![[0.0; 3]; n];
        let mut f: Vec<Option<Matrix3x2<f64>>> = vec![None; n];
        for v in 0..n {
            let p = self.layout[v];
            if let Some((t, b)) = locator.locate(p) {
                let tri = tris[t];
                for k in 0..3 {
                    x[v][k] = (0..3).map(|i| b[i] * old.positions[tri[i]][k]).sum();
                }
                f[v] = triangle_map(&old.layout, &old.positions, &tri);
            } else if let Some(u) = locate::nearest(&old.layout, p) {
                let d = Vector2::new(p[0] - old.layout[u][0], p[1] - old.layout[u][1]);
                let dx = maps[u].map_or(Vector3::new(d.x, d.y, 0.0), |m| m * d);
                for k in 0..3 {
                    x[v][k] = old.positions[u][k] + dx[k];
                }
                f[v] = maps[u];
            }
        }
        self.smooth_rod_seed(old, &mut x);
        // Supports at the old continuation progress (the old shape has them there).
        for (v, t) in &self.anchors {
            for k in 0..3 {
                let base = if k < 2 { self.layout[*v][k] } else { 0.0 };
                x[*v][k] = base + old.anchor_progress * (t[k] - base);
            }
        }
        let mut z = self.state.z.clone();
        for (v, p) in x.iter().enumerate() {
            z[3 * v..3 * v + 3].copy_from_slice(p);
        }
        // Junction frames: the old scene's junction rotation where the old scene has the same
        // junction (same design network), else the rotation nearest to [F | n].
        let same_junctions = old.network.junctions.len() == self.network.junctions.len();
        let old_rotation = |j: usize| {
            same_junctions
                .then(|| old.model.attachments.iter().position(|a| a.junction == j))
                .flatten()
                .map(|i| old.state.att[i].r_prev)
        };
        for (j, junction) in self.network.junctions.iter().enumerate() {
            let o = self.model.omega(j);
            let w = match old_rotation(j) {
                Some(r) => nalgebra::Rotation3::from_matrix_unchecked(r).scaled_axis(),
                None => f[junction.vertex].map_or(Vector3::zeros(), |m| rotation_vector(&m)),
            };
            z[o..o + 3].copy_from_slice(w.as_slice());
        }
        self.state = self.model.accept(&self.state, &z);
        if same_junctions {
            self.seed_twists(old);
        }
        self.positions = self.model.positions(&self.state);
        self.from_flat = false;
        self.stage_start = None;
        self.anchor_progress = if self.anchors.is_empty() {
            1.0
        } else {
            old.anchor_progress
        };
        self.fixed = gauge::fixed_dofs(
            &self.model,
            &self.positions,
            &self.anchors,
            gauge::Pick::Pivoted,
        );
        self.solver = None;
        self.at_equilibrium = false;
        true
    }
}

impl Scene {
    /// Rod vertices of a seed (`x`) placed on a Catmull–Rom curve through the old rod's
    /// deformed vertices, in the spline parameter both samplings share (interval k, u = s/c),
    /// instead of piecewise linearly through the old triangles. Why: the linear seed kinks the
    /// fine rods at every old vertex; at Car size its rod bending and twist energy was 45
    /// N·mm against 18.6 at equilibrium. Ghost rods (fabric edges only) keep the linear
    /// seed; nothing happens unless `old` samples the same rods with the same intervals.
    fn smooth_rod_seed(&self, old: &Scene, x: &mut [[f64; 3]]) {
        let (os, ns) = (&old.sampling, &self.sampling);
        if os.chains.len() != ns.chains.len()
            || os.counts.len() != ns.counts.len()
            || os
                .counts
                .iter()
                .zip(&ns.counts)
                .any(|(a, b)| a.len() != b.len())
        {
            return;
        }
        for (r, (oc, nc)) in os.chains.iter().zip(&ns.chains).enumerate() {
            if nc.ghost || oc.ghost || oc.closed != nc.closed {
                continue;
            }
            let (co, cn) = (&os.counts[r], &ns.counts[r]);
            let n_old = co.iter().sum::<usize>();
            let n_new = cn.iter().sum::<usize>();
            // Chain vertex lists: Σ counts samples (+ the last knot of an open rod).
            let extra = usize::from(!oc.closed);
            if oc.vertices.len() != n_old + extra || nc.vertices.len() != n_new + extra {
                continue;
            }
            let old_x = |i: isize| -> Vector3<f64> {
                let len = oc.vertices.len() as isize;
                let i = if oc.closed {
                    i.rem_euclid(n_old as isize)
                } else {
                    i.clamp(0, len - 1)
                };
                Vector3::from(old.positions[oc.vertices[i as usize]])
            };
            let (mut off_old, mut off_new) = (0usize, 0usize);
            for (&c_old, &c_new) in co.iter().zip(cn) {
                for s in 1..c_new {
                    // s = 0 is the knot (shared with the old chain's knot vertex).
                    let t = s as f64 * c_old as f64 / c_new as f64;
                    let j = (t.floor() as usize).min(c_old - 1);
                    let f = t - j as f64;
                    let i = (off_old + j) as isize;
                    let (p0, p1, p2, p3) = (old_x(i - 1), old_x(i), old_x(i + 1), old_x(i + 2));
                    let (f2, f3) = (f * f, f * f * f);
                    let p = 0.5
                        * (2.0 * p1
                            + (p2 - p0) * f
                            + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * f2
                            + (3.0 * p1 - p0 - 3.0 * p2 + p3) * f3);
                    // Only the part ⟂ the old chord: the linear seed's spacing along the rod
                    // is kept (uniform Catmull–Rom spacing across a knot, where the samples'
                    // parameter speed changes, would stretch the stiff rod edges).
                    let lin = Vector3::from(x[nc.vertices[off_new + s]]);
                    let chord = p2 - p1;
                    let d = p - lin;
                    let d = if chord.norm() > 0.0 {
                        let c = chord.normalize();
                        d - c * d.dot(&c)
                    } else {
                        d
                    };
                    let q = lin + d;
                    x[nc.vertices[off_new + s]] = [q.x, q.y, q.z];
                }
                off_old += c_old;
                off_new += c_new;
            }
        }
    }

    /// Rod twists of a seeded state from `old`'s material frames: each rod edge takes the
    /// angle, about its tangent, from its reference director to the material director m₁ of
    /// the old edge nearest in the layout (projected ⟂ the new tangent), on the 2π branch
    /// that keeps every stencil's twist θ₁ − θ₀ + m_ref (rod stencils, and junction stencils
    /// against the junction frame) within ±π — assigned outward from the junctions. Why: with
    /// zero twists the material frames of a coarse start's seed were the flat frames carried
    /// along by the one-jump transport; at Car size the seed's junction energy was 3 400 N·mm
    /// (1.96 at equilibrium) and its rod bending and twist 149 (18.6).
    fn seed_twists(&mut self, old: &Scene) {
        use crate::model::frames::signed_angle;
        let v3 = |z: &[f64], v: usize| Vector3::new(z[3 * v], z[3 * v + 1], z[3 * v + 2]);
        let (om, nm) = (&old.model, &self.model);
        let lay = |l: &[[f64; 2]], v: usize| Vector2::new(l[v][0], l[v][1]);
        let old_m1: Vec<Vector3<f64>> = om
            .edge_v
            .iter()
            .enumerate()
            .map(|(e, &[a, b])| {
                let t = (v3(&old.state.z, b) - v3(&old.state.z, a)).normalize();
                let (s, c) = old.state.z[om.twist(e)].sin_cos();
                old.state.a1[e] * c + t.cross(&old.state.a1[e]) * s
            })
            .collect();
        // Target angle (mod 2π) of each new edge: nearest old edge in the layout that runs
        // roughly parallel (|cos| ≥ 0.5: at a junction the other rods' end edges are near).
        // Old edges bucketed by layout midpoint in cells of the longest old edge, so the
        // search looks at the few cells around a new midpoint (a brute-force search was
        // O(E_new·E_old): 2e10 pairs at the 200 000 rod-vertex limit).
        let segs: Vec<(Vector2<f64>, Vector2<f64>)> = om
            .edge_v
            .iter()
            .map(|&[c, d]| (lay(&old.layout, c), lay(&old.layout, d)))
            .collect();
        let cell = segs
            .iter()
            .map(|(a, b)| (b - a).norm())
            .fold(0.0f64, f64::max)
            .max(1e-9);
        let key = |p: &Vector2<f64>| ((p.x / cell).floor() as i64, (p.y / cell).floor() as i64);
        let mut grid: std::collections::HashMap<(i64, i64), Vec<usize>> = Default::default();
        for (k, (a, b)) in segs.iter().enumerate() {
            grid.entry(key(&(0.5 * (a + b)))).or_default().push(k);
        }
        // Distance from `mid` to old edge k if it runs roughly parallel to `dir`.
        let dist_to = |k: usize, mid: &Vector2<f64>, dir: &Vector2<f64>| {
            let (pc, pd) = segs[k];
            let seg = pd - pc;
            let len2 = seg.norm_squared();
            if len2 == 0.0 || seg.dot(dir).abs() < 0.5 * len2.sqrt() {
                return None;
            }
            let s = ((mid - pc).dot(&seg) / len2).clamp(0.0, 1.0);
            Some((pc + s * seg - mid).norm())
        };
        let target: Vec<Option<f64>> = nm
            .edge_v
            .iter()
            .enumerate()
            .map(|(e, &[a, b])| {
                let (pa, pb) = (lay(&self.layout, a), lay(&self.layout, b));
                let (mid, dir) = (0.5 * (pa + pb), (pb - pa).normalize());
                let mut best: Option<(f64, usize)> = None;
                let consider = |best: &mut Option<(f64, usize)>, k: usize| {
                    if let Some(d) = dist_to(k, &mid, &dir) {
                        if best.is_none_or(|(bd, bk)| d < bd || (d == bd && k < bk)) {
                            *best = Some((d, k));
                        }
                    }
                };
                // An old edge within `cell` of the midpoint has its own midpoint within 1.5
                // cells: ±2 cells hold it; beyond that, every old edge.
                let (i, j) = key(&mid);
                for di in -2..=2 {
                    for dj in -2..=2 {
                        for &k in grid.get(&(i + di, j + dj)).map_or(&[][..], |v| &v[..]) {
                            consider(&mut best, k);
                        }
                    }
                }
                if best.is_none_or(|(bd, _)| bd > cell) {
                    (0..segs.len()).for_each(|k| consider(&mut best, k));
                }
                let (_, k) = best?;
                let t = (v3(&self.state.z, b) - v3(&self.state.z, a)).normalize();
                let m1 = old_m1[k] - t * old_m1[k].dot(&t);
                (m1.norm() > 1e-9).then(|| signed_angle(&self.state.a1[e], &m1.normalize(), &t))
            })
            .collect();
        let ne = nm.edge_v.len();
        let mut theta: Vec<Option<f64>> = vec![None; ne];
        // The branch of `phi` nearest to `want`.
        let branch = |phi: f64, want: f64| {
            phi + (2.0 * std::f64::consts::PI)
                * ((want - phi) / (2.0 * std::f64::consts::PI)).round()
        };
        let mut queue = std::collections::VecDeque::new();
        // Junction stencils: twist = ±θ_real + m_ref against the junction frame (θ = 0).
        for (i, a) in nm.attachments.iter().enumerate() {
            let (e, mref) = (a.edge, self.state.att[i].m_ref);
            if let (None, Some(phi)) = (theta[e], target[e]) {
                let want = if a.att.first_end { -mref } else { mref };
                theta[e] = Some(branch(phi, want));
                queue.push_back(e);
            }
        }
        let mut by_edge: Vec<Vec<usize>> = vec![Vec::new(); ne];
        for (i, st) in nm.stencils.iter().enumerate() {
            by_edge[st.e[0]].push(i);
            by_edge[st.e[1]].push(i);
        }
        let mut next_root = 0;
        loop {
            while let Some(e) = queue.pop_front() {
                for &i in &by_edge[e] {
                    let st = &nm.stencils[i];
                    let mref = self.state.m_ref[i];
                    let (other, want) = if st.e[0] == e {
                        (st.e[1], theta[e].unwrap_or(0.0) - mref)
                    } else {
                        (st.e[0], theta[e].unwrap_or(0.0) + mref)
                    };
                    if theta[other].is_none() {
                        theta[other] = Some(target[other].map_or(want, |phi| branch(phi, want)));
                        queue.push_back(other);
                    }
                }
            }
            // Rods without junctions: start anywhere.
            while next_root < ne && theta[next_root].is_some() {
                next_root += 1;
            }
            if next_root == ne {
                break;
            }
            theta[next_root] = Some(target[next_root].unwrap_or(0.0));
            queue.push_back(next_root);
        }
        for (e, t) in theta.iter().enumerate() {
            self.state.z[nm.twist(e)] = t.unwrap_or(0.0);
        }
    }
}

/// Deformation gradient F (3×2, layout → deformed) of one triangle; None if degenerate.
fn triangle_map(layout: &[[f64; 2]], x: &[[f64; 3]], t: &[usize; 3]) -> Option<Matrix3x2<f64>> {
    let l = |i: usize| Vector2::new(layout[t[i]][0], layout[t[i]][1]);
    let p = |i: usize| Vector3::new(x[t[i]][0], x[t[i]][1], x[t[i]][2]);
    let dm = Matrix2::from_columns(&[l(1) - l(0), l(2) - l(0)]);
    let ds = Matrix3x2::from_columns(&[p(1) - p(0), p(2) - p(0)]);
    dm.try_inverse().map(|inv| ds * inv)
}

/// Rotation vector of the rotation nearest to [F e₁, F e₂, n] (n the unit normal F e₁ × F e₂):
/// the local rigid rotation of the layout frame, the junction's start frame.
fn rotation_vector(f: &Matrix3x2<f64>) -> Vector3<f64> {
    let (a, b) = (f.column(0).into_owned(), f.column(1).into_owned());
    let c = a.cross(&b);
    if c.norm() <= 1e-12 * (a.norm() * b.norm()).max(1e-300) {
        return Vector3::zeros();
    }
    let m = Matrix3::from_columns(&[a, b, c.normalize()]);
    let svd = m.svd(true, true);
    let (Some(u), Some(vt)) = (svd.u, svd.v_t) else {
        return Vector3::zeros();
    };
    let mut r = u * vt;
    if r.determinant() < 0.0 {
        let mut u2 = u;
        u2.column_mut(2).neg_mut();
        r = u2 * vt;
    }
    nalgebra::Rotation3::from_matrix_unchecked(r).scaled_axis()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_vector_recovers_a_rotated_stretched_frame() {
        let w = Vector3::new(0.3, -0.5, 0.8);
        let r = nalgebra::Rotation3::new(w);
        // Layout frame stretched in-plane (1.2, 0.9) and sheared a little, then rotated.
        let s = Matrix3x2::new(1.2, 0.05, 0.0, 0.9, 0.0, 0.0);
        let got = rotation_vector(&(r.matrix() * s));
        // The polar factor of a small in-plane shear is a small in-plane rotation: compare
        // against the rotation of the symmetric-part frame exactly via the 2D polar angle.
        let s2 = Matrix2::<f64>::new(1.2, 0.05, 0.0, 0.9);
        let th = (s2[(1, 0)] - s2[(0, 1)]).atan2(s2[(0, 0)] + s2[(1, 1)]);
        let expect = r * nalgebra::Rotation3::new(Vector3::new(0.0, 0.0, th));
        let back = nalgebra::Rotation3::new(got);
        assert!((back.matrix() - expect.matrix()).norm() < 1e-12);
    }
}
