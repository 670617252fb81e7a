//! Conforming fabric mesh (docs/DESIGN.md §4): the constrained Delaunay triangulation of the
//! rod vertices (every rod edge a constraint; `design::domain`), seeded with the design-fixed
//! lattice (`lattice`), refined with spade to the target edge length and a minimum angle,
//! restricted to the fabric domain; plus the harmonic rest interpolation.

pub mod harmonic;
pub mod lattice;
pub mod locate;

use crate::design::domain;
use crate::design::spline::Row;
use crate::design::topology::Sampling;
use crate::design::Design;
use crate::error::{Error, Result};
use spade::{AngleLimit, RefinementParameters, Triangulation};

/// Mesh settings with documented defaults.
#[derive(Clone, Debug)]
pub struct MeshSettings {
    /// Minimum-angle target of the refinement, degrees. Default 25 (at most
    /// `lattice::MIN_ANGLE_DEG` where the lattice seeds the interior).
    pub min_angle_deg: f64,
    /// Refinement vertex cap; hitting it is an error, never a silent stop. Default
    /// `MAX_FABRIC_VERTICES` (400 000; the design check only estimates the count).
    pub max_vertices: usize,
    /// Seed the interior with the design-fixed lattice (`lattice`: uniform or graded from the
    /// rods, `lattice::seeding`) before refining, so the mesh moves continuously with the
    /// design. Default true; false refines from the rod vertices alone.
    pub lattice: bool,
}

impl Default for MeshSettings {
    fn default() -> Self {
        MeshSettings {
            min_angle_deg: 25.0,
            max_vertices: crate::design::MAX_FABRIC_VERTICES,
            lattice: true,
        }
    }
}

/// The fabric mesh. Vertices `0..sampling.rows.len()` are rod vertices (rest layout = H q; they
/// come first and keep the sampling's numbering, split rod edges appended), the rest are
/// interior fabric vertices.
#[derive(Clone, Debug)]
pub struct FabricMesh {
    /// Counter-clockwise triangles in the layout.
    pub triangles: Vec<[usize; 3]>,
    /// Layout positions of all vertices for the design the mesh was built from.
    pub layout: Vec<[f64; 2]>,
    /// Number of rod vertices (a prefix of the vertex list).
    pub n_rod: usize,
}

impl FabricMesh {
    pub fn vertex_count(&self) -> usize {
        self.layout.len()
    }
}

/// Build the mesh; rod edges split by the refinement are inserted into `s` (chains and H rows,
/// the new vertex interpolated linearly on the straight edge, docs/DESIGN.md §4).
pub fn build(d: &Design, s: &mut Sampling, settings: &MeshSettings) -> Result<FabricMesh> {
    let m = d.membrane.as_ref().expect("build() needs a membrane");
    let pos = s.positions(&d.control_points);
    let n_input = pos.len();
    let mut cdt = domain::build_cdt(s, &pos)?;
    let h = d.resolution.membrane_edge;
    if settings.lattice {
        seed_lattice(
            &mut cdt,
            s,
            &pos,
            lattice::seeding(h, d.resolution.rod_edge),
        )?;
    }
    let min_angle = refinement_min_angle(settings);
    let params = RefinementParameters::<f64>::new()
        .with_angle_limit(AngleLimit::from_deg(min_angle))
        .with_max_allowed_area(0.25 * 3f64.sqrt() * h * h)
        .with_max_additional_vertices(settings.max_vertices);
    let res = cdt.refine(params);
    if !res.refinement_complete {
        return Err(Error::invalid_design(format!(
            "resolution.membrane_edge: {h} mm needs more than {} fabric vertices (the mesh limit)",
            settings.max_vertices
        )));
    }
    let tr = domain::extract(&cdt);
    let inside = domain::classify(&tr, &m.holes)?;

    // Rod edges split by refinement: walk the constrained sub-edges from a to b.
    let handles: Vec<_> = cdt.fixed_vertices().collect();
    let mut new_rows: Vec<(usize, Row)> = Vec::new(); // (cdt index, row)
    for ch in s.chains.iter_mut() {
        if ch.vertices.is_empty() {
            continue;
        }
        let old = std::mem::take(&mut ch.vertices);
        let n = old.len();
        let m_edges = if ch.closed { n } else { n - 1 };
        let mut out = Vec::with_capacity(n);
        for i in 0..m_edges {
            let (a, b) = (old[i], old[(i + 1) % n]);
            out.push(a);
            if cdt.exists_constraint(handles[a], handles[b]) {
                continue;
            }
            let (pa, pb) = (tr.pos[a], tr.pos[b]);
            let dir = [pb[0] - pa[0], pb[1] - pa[1]];
            let len2 = dir[0] * dir[0] + dir[1] * dir[1];
            // Constrained neighbours of a strictly between a and b, ordered along the edge.
            let mut cur = a;
            let mut guard = 0;
            while cur != b {
                guard += 1;
                if guard > 1_000_000 {
                    return Err(Error::numerical(
                        "mesh: lost a split rod edge during refinement",
                    ));
                }
                let pc = tr.pos[cur];
                let tc = ((pc[0] - pa[0]) * dir[0] + (pc[1] - pa[1]) * dir[1]) / len2;
                let next = cdt
                    .vertex(handles[cur])
                    .out_edges()
                    .filter(|e| e.as_undirected().is_constraint_edge())
                    .map(|e| e.to().fix().index())
                    .filter(|&v| {
                        let pv = tr.pos[v];
                        let t = ((pv[0] - pa[0]) * dir[0] + (pv[1] - pa[1]) * dir[1]) / len2;
                        let off = ((pv[0] - pa[0]) * dir[1] - (pv[1] - pa[1]) * dir[0]).abs()
                            / len2.sqrt();
                        t > tc + 1e-12 && t <= 1.0 + 1e-9 && off <= 1e-7 * len2.sqrt()
                    })
                    .min_by(|&u, &v| {
                        let tu = (tr.pos[u][0] - pa[0]) * dir[0] + (tr.pos[u][1] - pa[1]) * dir[1];
                        let tv = (tr.pos[v][0] - pa[0]) * dir[0] + (tr.pos[v][1] - pa[1]) * dir[1];
                        tu.total_cmp(&tv)
                    })
                    .ok_or_else(|| {
                        Error::numerical("mesh: a split rod edge has no continuation")
                    })?;
                if next != b {
                    let pv = tr.pos[next];
                    let lambda = ((pv[0] - pa[0]) * dir[0] + (pv[1] - pa[1]) * dir[1]) / len2;
                    new_rows.push((next, Row::lerp(&s.rows[a], &s.rows[b], lambda)));
                    out.push(next);
                }
                cur = next;
            }
        }
        if !ch.closed {
            out.push(old[n - 1]);
        }
        ch.vertices = out;
    }

    // Renumber: original rod vertices, split rod vertices, then interior fabric vertices.
    let total = tr.pos.len();
    let mut map = vec![usize::MAX; total];
    for (v, slot) in map.iter_mut().enumerate().take(n_input) {
        *slot = v;
    }
    let mut next = n_input;
    for (v, row) in &new_rows {
        if map[*v] == usize::MAX {
            map[*v] = next;
            next += 1;
            s.rows.push(row.clone());
        }
    }
    let n_rod = next;
    for ch in s.chains.iter_mut() {
        for v in ch.vertices.iter_mut() {
            *v = map[*v];
        }
    }
    // Interior vertices in insertion order (lattice order, then refinement order) and
    // triangles sorted by their vertices, so that the numbering does not depend on the
    // triangulation's internal face order (which round-off-level moves can change).
    let mut used = vec![false; total];
    for (t, tri) in tr.tris.iter().enumerate() {
        if inside[t] {
            for &v in tri {
                used[v] = true;
            }
        }
    }
    for v in 0..total {
        if used[v] && map[v] == usize::MAX {
            map[v] = next;
            next += 1;
        }
    }
    let mut triangles: Vec<[usize; 3]> = tr
        .tris
        .iter()
        .zip(&inside)
        .filter(|(_, &i)| i)
        .map(|(tri, _)| {
            let t = [map[tri[0]], map[tri[1]], map[tri[2]]];
            // Smallest index first, cyclic order kept.
            let k = (0..3).min_by_key(|&k| t[k]).unwrap_or(0);
            [t[k], t[(k + 1) % 3], t[(k + 2) % 3]]
        })
        .collect();
    triangles.sort_unstable();
    let mut layout = vec![[0.0; 2]; next];
    for (v, &mv) in map.iter().enumerate() {
        if mv != usize::MAX {
            layout[mv] = tr.pos[v];
        }
    }
    // Orientation: make every triangle counter-clockwise in the layout.
    for t in triangles.iter_mut() {
        if signed_area(&layout, t) < 0.0 {
            t.swap(1, 2);
        }
    }
    let mesh = FabricMesh {
        triangles,
        layout,
        n_rod,
    };
    let tr2 = domain::Tris {
        pos: mesh.layout.clone(),
        tris: mesh.triangles.clone(),
        constraints: Vec::new(),
    };
    domain::check_rods_border_fabric(s, &tr2, &vec![true; mesh.triangles.len()])?;
    Ok(mesh)
}

/// The refinement's minimum-angle target, degrees: `settings.min_angle_deg`, or at most
/// `lattice::MIN_ANGLE_DEG` where the lattice seeds the interior.
pub fn refinement_min_angle(settings: &MeshSettings) -> f64 {
    if settings.lattice {
        lattice::MIN_ANGLE_DEG.min(settings.min_angle_deg)
    } else {
        settings.min_angle_deg
    }
}

/// Insert the lattice points (`lattice::points` or `lattice::graded_points`, as `seeding`
/// says) into the triangulation of the rods, and sample the box edges at the coarsest
/// spacing. The lattice's frame is the first rod's first vertex and edge direction.
fn seed_lattice(
    cdt: &mut domain::Cdt,
    s: &Sampling,
    pos: &[[f64; 2]],
    seeding: lattice::Seeding,
) -> Result<()> {
    let Some(first) = s.chains.iter().find(|c| c.vertices.len() >= 2) else {
        return Ok(());
    };
    let (o, p1) = (pos[first.vertices[0]], pos[first.vertices[1]]);
    let (dx, dy) = (p1[0] - o[0], p1[1] - o[1]);
    let len = (dx * dx + dy * dy).sqrt();
    if !(len > 0.0) {
        return Ok(());
    }
    let edges: Vec<(usize, usize)> = s
        .chains
        .iter()
        .flat_map(|c| domain::chain_edges(&c.vertices, c.closed))
        .collect();
    let (lo, hi) = domain::hull_box(pos);
    // The box edges sampled at about the lattice spacing (the corners are in already), so the
    // hull has no long edges next to lattice points for the refinement to split.
    let mut pts = Vec::new();
    for (c0, c1) in [
        ([lo[0], lo[1]], [hi[0], lo[1]]),
        ([hi[0], lo[1]], [hi[0], hi[1]]),
        ([hi[0], hi[1]], [lo[0], hi[1]]),
        ([lo[0], hi[1]], [lo[0], lo[1]]),
    ] {
        let l = ((c1[0] - c0[0]).powi(2) + (c1[1] - c0[1]).powi(2)).sqrt();
        let step = seeding.coarsest();
        let n = (l / step).ceil().max(1.0) as usize;
        for k in 1..n {
            let t = k as f64 / n as f64;
            pts.push([c0[0] + t * (c1[0] - c0[0]), c0[1] + t * (c1[1] - c0[1])]);
        }
    }
    let axis = [dx / len, dy / len];
    match seeding {
        lattice::Seeding::Uniform { spacing } => {
            pts.extend(lattice::points(pos, &edges, lo, hi, o, axis, spacing))
        }
        lattice::Seeding::Graded { finest, levels } => pts.extend(lattice::graded_points(
            pos, &edges, lo, hi, o, axis, finest, levels,
        )),
    }
    for p in pts {
        cdt.insert(spade::Point2::new(p[0], p[1])).map_err(|e| {
            Error::numerical(format!("mesh: lattice point ({}, {}): {e:?}", p[0], p[1]))
        })?;
    }
    Ok(())
}

/// Signed area of a layout triangle (positive = counter-clockwise).
pub fn signed_area(pos: &[[f64; 2]], t: &[usize; 3]) -> f64 {
    let (a, b, c) = (pos[t[0]], pos[t[1]], pos[t[2]]);
    0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))
}

/// The three interior angles of a layout triangle, radians.
pub fn angles(pos: &[[f64; 2]], t: &[usize; 3]) -> [f64; 3] {
    let mut out = [0.0; 3];
    for k in 0..3 {
        let (a, b, c) = (pos[t[k]], pos[t[(k + 1) % 3]], pos[t[(k + 2) % 3]]);
        let u = [b[0] - a[0], b[1] - a[1]];
        let v = [c[0] - a[0], c[1] - a[1]];
        out[k] = (u[0] * v[1] - u[1] * v[0])
            .abs()
            .atan2(u[0] * v[0] + u[1] * v[1]);
    }
    out
}
