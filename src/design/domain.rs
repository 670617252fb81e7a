//! The fabric domain, a property of the design checked when it is validated, on a constrained
//! Delaunay triangulation of the rods (which the mesh then refines): the region inside the
//! outer boundary of the rod graph (ghost rods included) minus holes, found by flood fill from
//! the convex hull across non-rod edges (spade's own outer-face exclusion uses winding parity,
//! which treats interior loops as holes, so we select the domain ourselves).

use crate::design::topology::Sampling;
use crate::design::Design;
use crate::error::{Error, Result};
use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};

pub type Cdt = ConstrainedDelaunayTriangulation<Point2<f64>>;

/// Insert the rod vertices (in order, so spade index = rod vertex index) and the rod edges
/// (all chains, ghost included) as constraints.
pub fn build_cdt(s: &Sampling, pos: &[[f64; 2]]) -> Result<Cdt> {
    let mut cdt = Cdt::new();
    for (v, p) in pos.iter().enumerate() {
        // spade rejects non-zero magnitudes below ~1e-19; such offsets are far below any
        // meaningful length in mm, so they are meshed as 0.
        let snap = |x: f64| if x.abs() < 1e-15 { 0.0 } else { x };
        let h = cdt
            .insert(Point2::new(snap(p[0]), snap(p[1])))
            .map_err(|e| {
                Error::invalid_design(format!(
                    "rod vertex at ({:e}, {:e}) cannot be meshed: {e:?}",
                    p[0], p[1]
                ))
            })?;
        if h.index() != v {
            let rod = owner(s, v).or(owner(s, h.index())).unwrap_or(0);
            return Err(Error::invalid_design(format!(
                "rods[{rod}]: two rod vertices coincide at ({:.6}, {:.6})",
                p[0], p[1]
            )));
        }
    }
    let (lo, hi) = hull_box(pos);
    for (bx, by) in [
        (lo[0], lo[1]),
        (hi[0], lo[1]),
        (hi[0], hi[1]),
        (lo[0], hi[1]),
    ] {
        cdt.insert(Point2::new(bx, by)).map_err(|e| {
            Error::invalid_design(format!("control_points: the layout cannot be meshed ({e:?}: coordinates beyond ±1e7 mm or degenerate)"))
        })?;
    }
    let handles: Vec<_> = cdt.fixed_vertices().collect();
    for (r, ch) in s.chains.iter().enumerate() {
        for (a, b) in chain_edges(&ch.vertices, ch.closed) {
            let (ha, hb) = (handles[a], handles[b]);
            if cdt.exists_constraint(ha, hb) {
                continue;
            }
            if !cdt.can_add_constraint(ha, hb) {
                let p = pos[a];
                return Err(Error::invalid_design(format!(
                    "rods[{r}]: edge at ({:.6}, {:.6}) crosses another rod",
                    p[0], p[1]
                )));
            }
            cdt.add_constraint(ha, hb);
        }
    }
    Ok(cdt)
}

/// The triangulation's box (the convex hull), a little outside the rods: nearly collinear rod
/// samples on the outer boundary (rounding of straight splines) then form no zero-area hull
/// slivers that the refinement would chase forever. The margin is a tenth of the extent (at
/// least 1 mm): independent of the resolution fields, so absurd edge lengths cannot push the
/// box beyond spade's coordinate range.
pub fn hull_box(pos: &[[f64; 2]]) -> ([f64; 2], [f64; 2]) {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in pos {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]);
    let margin = (0.1 * extent).max(1.0);
    (
        [lo[0] - margin, lo[1] - margin],
        [hi[0] + margin, hi[1] + margin],
    )
}

/// The design rod owning rod vertex v (first found).
fn owner(s: &Sampling, v: usize) -> Option<usize> {
    s.chains.iter().position(|c| c.vertices.contains(&v))
}

/// Consecutive vertex pairs of a chain (closing pair included for closed chains).
pub fn chain_edges(v: &[usize], closed: bool) -> impl Iterator<Item = (usize, usize)> + '_ {
    let n = v.len();
    let m = if closed && n >= 2 {
        n
    } else {
        n.saturating_sub(1)
    };
    (0..m).map(move |i| (v[i], v[(i + 1) % n]))
}

fn key(a: usize, b: usize) -> (usize, usize) {
    (a.min(b), a.max(b))
}

/// Triangles of a CDT with vertex positions and the set of constrained edges.
pub struct Tris {
    pub pos: Vec<[f64; 2]>,
    pub tris: Vec<[usize; 3]>,
    /// Sorted undirected constraint edges.
    pub constraints: Vec<(usize, usize)>,
}

pub fn extract(cdt: &Cdt) -> Tris {
    let pos = cdt
        .vertices()
        .map(|v| [v.position().x, v.position().y])
        .collect();
    let tris = cdt
        .inner_faces()
        .map(|f| f.vertices().map(|v| v.fix().index()))
        .collect();
    let mut constraints: Vec<(usize, usize)> = cdt
        .undirected_edges()
        .filter(|e| e.is_constraint_edge())
        .map(|e| {
            let [a, b] = e.vertices();
            key(a.fix().index(), b.fix().index())
        })
        .collect();
    constraints.sort_unstable();
    Tris {
        pos,
        tris,
        constraints,
    }
}

/// For each triangle, its neighbour across each edge (edge k is opposite corner k), if any.
pub fn neighbours(tris: &[[usize; 3]]) -> Vec<[Option<usize>; 3]> {
    let mut edges: Vec<((usize, usize), usize, usize)> = Vec::with_capacity(3 * tris.len());
    for (t, tri) in tris.iter().enumerate() {
        for k in 0..3 {
            edges.push((key(tri[(k + 1) % 3], tri[(k + 2) % 3]), t, k));
        }
    }
    edges.sort_unstable();
    let mut nb = vec![[None; 3]; tris.len()];
    for w in edges.windows(2) {
        if w[0].0 == w[1].0 {
            nb[w[0].1][w[0].2] = Some(w[1].1);
            nb[w[1].1][w[1].2] = Some(w[0].1);
        }
    }
    nb
}

fn contains(pos: &[[f64; 2]], t: &[usize; 3], p: [f64; 2]) -> bool {
    let o =
        |a: [f64; 2], b: [f64; 2]| (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
    let (a, b, c) = (pos[t[0]], pos[t[1]], pos[t[2]]);
    let (d1, d2, d3) = (o(a, b), o(b, c), o(c, a));
    (d1 >= 0.0 && d2 >= 0.0 && d3 >= 0.0) || (d1 <= 0.0 && d2 <= 0.0 && d3 <= 0.0)
}

/// Inside flags per triangle: reachable from the hull without crossing a rod = outside; then
/// each hole seed's region is removed.
pub fn classify(tr: &Tris, holes: &[[f64; 2]]) -> Result<Vec<bool>> {
    let nb = neighbours(&tr.tris);
    let is_c = |a: usize, b: usize| tr.constraints.binary_search(&key(a, b)).is_ok();
    let mut inside = vec![true; tr.tris.len()];
    let mut stack = Vec::new();
    for (t, tri) in tr.tris.iter().enumerate() {
        for k in 0..3 {
            if nb[t][k].is_none() && !is_c(tri[(k + 1) % 3], tri[(k + 2) % 3]) && inside[t] {
                inside[t] = false;
                stack.push(t);
            }
        }
    }
    let flood = |inside: &mut Vec<bool>, stack: &mut Vec<usize>| {
        while let Some(t) = stack.pop() {
            let tri = tr.tris[t];
            for k in 0..3 {
                if let Some(u) = nb[t][k] {
                    if inside[u] && !is_c(tri[(k + 1) % 3], tri[(k + 2) % 3]) {
                        inside[u] = false;
                        stack.push(u);
                    }
                }
            }
        }
    };
    flood(&mut inside, &mut stack);
    for (k, h) in holes.iter().enumerate() {
        let t = tr.tris.iter().position(|t| contains(&tr.pos, t, *h));
        match t {
            Some(t) if inside[t] => {
                inside[t] = false;
                stack.push(t);
                flood(&mut inside, &mut stack);
            }
            _ => {
                return Err(Error::invalid_design(format!(
                    "membrane.holes[{k}]: seed point ({}, {}) is not inside the fabric",
                    h[0], h[1]
                )))
            }
        }
    }
    Ok(inside)
}

/// Every rod edge (ghost rods included) must border at least one fabric triangle.
pub fn check_rods_border_fabric(s: &Sampling, tr: &Tris, inside: &[bool]) -> Result<()> {
    let mut fabric_edges: Vec<(usize, usize)> = Vec::new();
    for (t, tri) in tr.tris.iter().enumerate() {
        if inside[t] {
            for k in 0..3 {
                fabric_edges.push(key(tri[k], tri[(k + 1) % 3]));
            }
        }
    }
    fabric_edges.sort_unstable();
    for (r, ch) in s.chains.iter().enumerate() {
        for (a, b) in chain_edges(&ch.vertices, ch.closed) {
            if fabric_edges.binary_search(&key(a, b)).is_err() {
                let p = tr.pos[a];
                return Err(Error::invalid_design(format!(
                    "rods[{r}]: lies outside the fabric domain near ({:.6}, {:.6}) (fabric exists only inside closed rod loops, minus holes)",
                    p[0], p[1]
                )));
            }
        }
    }
    Ok(())
}

/// Design-time check (no refinement): every rod borders fabric and every hole is in fabric.
pub fn check_design_domain(d: &Design) -> Result<()> {
    let s = Sampling::new(d, true);
    let pos = s.positions(&d.control_points);
    let cdt = build_cdt(&s, &pos)?;
    let tr = extract(&cdt);
    let holes = &d.membrane.as_ref().expect("membrane").holes;
    let inside = classify(&tr, holes)?;
    if !inside.iter().any(|&i| i) {
        return Err(Error::invalid_design(
            "membrane: the rods enclose no fabric (the fabric domain is the inside of closed rod loops)",
        ));
    }
    check_rods_border_fabric(&s, &tr, &inside)
}
