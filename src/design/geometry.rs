//! Geometric validation of a design: the sampled rod polylines (exactly what the mesh and the
//! mechanics use) must not cross or overlap except at shared control points, and (with a
//! membrane) every rod must border fabric.

use super::spline;
use super::Design;
use crate::error::{Error, Num, Result};

/// A rod polyline vertex: its layout position and identity (knots of the same control point are
/// one vertex, so touching there is allowed).
#[derive(Clone, Copy)]
struct PVert {
    p: [f64; 2],
    id: usize,
}

/// Sampled polylines of all rods (ghost included), with vertex identities as the scene uses.
fn polylines(d: &Design) -> Vec<Vec<PVert>> {
    let q = d.control_points.len();
    let mut next_id = q; // ids 0..q are the knots
    d.rods
        .iter()
        .map(|rod| {
            let counts = spline::samples_for(
                &d.control_points,
                &rod.points,
                rod.closed,
                d.resolution.rod_edge,
            );
            let mut out = Vec::new();
            for (k, &c) in counts.iter().enumerate() {
                for s in 0..c {
                    let r = spline::row(&rod.points, rod.closed, k, s as f64 / c as f64);
                    let id = if s == 0 {
                        rod.points[k]
                    } else {
                        next_id += 1;
                        next_id - 1
                    };
                    out.push(PVert {
                        p: r.eval2(&d.control_points),
                        id,
                    });
                }
            }
            let last = if rod.closed {
                rod.points[0]
            } else {
                rod.points[rod.points.len() - 1]
            };
            out.push(PVert {
                p: d.control_points[last],
                id: last,
            });
            out
        })
        .collect()
}

fn orient(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// Intersection of closed segments ab and cd: None if disjoint, else a point of contact.
fn intersect(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> Option<[f64; 2]> {
    let scale = [a, b, c, d]
        .iter()
        .fold(1.0f64, |m, p| m.max(p[0].abs()).max(p[1].abs()));
    let eps = 1e-12 * scale * scale;
    let (d1, d2) = (orient(c, d, a), orient(c, d, b));
    let (d3, d4) = (orient(a, b, c), orient(a, b, d));
    let on = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
        r[0] >= p[0].min(q[0]) - 1e-12 * scale
            && r[0] <= p[0].max(q[0]) + 1e-12 * scale
            && r[1] >= p[1].min(q[1]) - 1e-12 * scale
            && r[1] <= p[1].max(q[1]) + 1e-12 * scale
    };
    if ((d1 > eps && d2 < -eps) || (d1 < -eps && d2 > eps))
        && ((d3 > eps && d4 < -eps) || (d3 < -eps && d4 > eps))
    {
        let t = d1 / (d1 - d2);
        return Some([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
    }
    for (v, p, q, r) in [(d1, c, d, a), (d2, c, d, b), (d3, a, b, c), (d4, a, b, d)] {
        if v.abs() <= eps && on(p, q, r) {
            return Some(r);
        }
    }
    None
}

/// Rods must not cross or overlap without a shared control point.
fn check_crossings(lines: &[Vec<PVert>]) -> Result<()> {
    // Segments: (rod, a, b)
    let mut segs = Vec::new();
    for (r, l) in lines.iter().enumerate() {
        for w in l.windows(2) {
            segs.push((r, w[0], w[1]));
        }
    }
    if segs.is_empty() {
        return Ok(());
    }
    // Uniform grid with cell ≈ mean segment length; deterministic (Vec buckets, sorted order).
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    let mut total = 0.0;
    for (_, a, b) in &segs {
        for p in [a.p, b.p] {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        total += (b.p[0] - a.p[0]).hypot(b.p[1] - a.p[1]);
    }
    let cell = (total / segs.len() as f64).max(1e-9 * (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-9));
    let nx = (((hi[0] - lo[0]) / cell) as usize + 1).min(4096);
    let ny = (((hi[1] - lo[1]) / cell) as usize + 1).min(4096);
    let cx = (hi[0] - lo[0]).max(1e-300) / nx as f64;
    let cy = (hi[1] - lo[1]).max(1e-300) / ny as f64;
    let cell_of = |p: [f64; 2]| {
        (
            (((p[0] - lo[0]) / cx) as usize).min(nx - 1),
            (((p[1] - lo[1]) / cy) as usize).min(ny - 1),
        )
    };
    let mut grid: Vec<Vec<usize>> = vec![Vec::new(); nx * ny];
    for (s, (_, a, b)) in segs.iter().enumerate() {
        let (i0, j0) = cell_of([a.p[0].min(b.p[0]), a.p[1].min(b.p[1])]);
        let (i1, j1) = cell_of([a.p[0].max(b.p[0]), a.p[1].max(b.p[1])]);
        for i in i0..=i1 {
            for j in j0..=j1 {
                grid[i * ny + j].push(s);
            }
        }
    }
    let mut cand = Vec::new();
    for s in 0..segs.len() {
        let (ra, a, b) = segs[s];
        let (i0, j0) = cell_of([a.p[0].min(b.p[0]), a.p[1].min(b.p[1])]);
        let (i1, j1) = cell_of([a.p[0].max(b.p[0]), a.p[1].max(b.p[1])]);
        cand.clear();
        for i in i0..=i1 {
            for j in j0..=j1 {
                cand.extend(grid[i * ny + j].iter().copied().filter(|&t| t > s));
            }
        }
        cand.sort_unstable();
        cand.dedup();
        for &t in &cand {
            let (rb, c, e) = segs[t];
            let Some(x) = intersect(a.p, b.p, c.p, e.p) else {
                continue;
            };
            // Contact only at a shared vertex (same identity) is fine, unless the segments
            // overlap (collinear and running along each other).
            let shared = [a.id, b.id].iter().any(|i| *i == c.id || *i == e.id);
            if shared {
                let s_id = if a.id == c.id || a.id == e.id { a } else { b };
                let far_a = if s_id.id == a.id { b } else { a };
                let far_c = if s_id.id == c.id { e } else { c };
                let u = [far_a.p[0] - s_id.p[0], far_a.p[1] - s_id.p[1]];
                let v = [far_c.p[0] - s_id.p[0], far_c.p[1] - s_id.p[1]];
                let cross = u[0] * v[1] - u[1] * v[0];
                let dot = u[0] * v[0] + u[1] * v[1];
                let overlap =
                    cross.abs() <= 1e-12 * (u[0].hypot(u[1]) * v[0].hypot(v[1])) && dot > 0.0;
                if !overlap {
                    continue;
                }
            }
            // Collinear contact is an overlap (a stretch of layout claimed twice), not a
            // crossing: say so, it calls for a different fix (remove a duplicate rod).
            let scale = [a.p, b.p, c.p, e.p]
                .iter()
                .fold(1.0f64, |m, p| m.max(p[0].abs()).max(p[1].abs()));
            let collinear = orient(a.p, b.p, c.p).abs() <= 1e-12 * scale * scale
                && orient(a.p, b.p, e.p).abs() <= 1e-12 * scale * scale;
            let msg = if collinear && ra == rb {
                format!(
                    "rods[{ra}]: runs back over itself near ({:.6}, {:.6}) (overlapping segments)",
                    x[0], x[1]
                )
            } else if collinear {
                format!(
                    "rods[{ra}] and rods[{rb}] overlap near ({:.6}, {:.6}): the same stretch of layout \
                     belongs to both (remove the duplicate, or let them meet at a control point)",
                    x[0], x[1]
                )
            } else if ra == rb {
                format!(
                    "rods[{ra}]: crosses itself at ({:.6}, {:.6}) without a shared control point",
                    x[0], x[1]
                )
            } else {
                format!(
                    "rods[{ra}] and rods[{rb}] cross at ({:.6}, {:.6}) without a shared control point",
                    x[0], x[1]
                )
            };
            return Err(Error::invalid_design(msg));
        }
    }
    Ok(())
}

/// Documented size limits: designs whose resolution would exceed them are rejected up front,
/// before any sampling or meshing work.
pub const MAX_ROD_VERTICES: usize = 200_000;
/// Why 400 000: a scene's peak memory is ≈ 35 KB per fabric vertex (bench/REPORT.md scaling:
/// 3.6 GB at 105 k vertices, the sparse Cholesky factor dominating), so the limit keeps a
/// solve at ≈ 14 GB, inside a 24 GB machine; one factorization there takes ≈ 25 s
/// (V^1.5 from 3.3 s at 105 k). The previous 2 000 000 admitted designs that would exhaust
/// memory in the first factorization.
pub const MAX_FABRIC_VERTICES: usize = 400_000;

fn check_size(d: &Design) -> Result<()> {
    let q = &d.control_points;
    let mut est = 0.0;
    for rod in &d.rods {
        let n = rod.points.len();
        let m = if rod.closed { n } else { n - 1 };
        for k in 0..m {
            let (a, b) = (q[rod.points[k]], q[rod.points[(k + 1) % n]]);
            // The sampling's count rule (`spline::samples_for`) on the chord.
            est += ((a[0] - b[0]).hypot(a[1] - b[1]) / d.resolution.rod_edge
                - super::spline::COUNT_SLACK)
                .ceil()
                .max(1.0);
        }
    }
    if est > MAX_ROD_VERTICES as f64 {
        return Err(Error::invalid_design(format!(
            "resolution.rod_edge: {} mm gives about {} rod vertices, above the limit of {MAX_ROD_VERTICES}",
            Num(d.resolution.rod_edge),
            Num(est.round())
        )));
    }
    if d.membrane.is_some() {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in q {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let h = d.resolution.membrane_edge;
        let fabric = (hi[0] - lo[0]) * (hi[1] - lo[1]) / (0.25 * 3f64.sqrt() * h * h) / 2.0;
        if fabric > MAX_FABRIC_VERTICES as f64 {
            return Err(Error::invalid_design(format!(
                "resolution.membrane_edge: {} mm gives about {} fabric vertices, above the limit of {MAX_FABRIC_VERTICES}",
                Num(h),
                Num(fabric.round())
            )));
        }
    }
    Ok(())
}

pub(super) fn validate_geometry(d: &Design) -> Result<()> {
    check_size(d)?;
    let lines = polylines(d);
    check_crossings(&lines)?;
    if d.membrane.is_some() {
        super::domain::check_design_domain(d)?;
    }
    Ok(())
}

/// Layouts whose extent is implausible for millimetres (the design format's unit): smaller
/// than this, or larger than `MAX_PLAUSIBLE_EXTENT`.
const MIN_PLAUSIBLE_EXTENT: f64 = 1.0;
/// 10 m: no printer bed and no fabric sheet is larger.
const MAX_PLAUSIBLE_EXTENT: f64 = 1e4;

/// A warning when the layout's extent (bounding-box diagonal of the control points) is
/// implausible in millimetres, e.g. a design drawn in metres: such a design is valid but its
/// rods are stiff beyond any fabric's pull and its solve fails without a hint otherwise.
pub fn units_warning(d: &Design) -> Option<String> {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in &d.control_points {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let extent = (hi[0] - lo[0]).hypot(hi[1] - lo[1]);
    if !extent.is_finite() {
        return None;
    }
    let shown = if (1e-4..1e9).contains(&extent) {
        format!("{extent:.4}")
    } else {
        format!("{extent:.3e}")
    };
    if extent < MIN_PLAUSIBLE_EXTENT {
        Some(format!(
            "the layout spans {shown} mm: coordinates are millimetres (a design drawn in metres needs scaling by 1000)"
        ))
    } else if extent > MAX_PLAUSIBLE_EXTENT {
        Some(format!(
            "the layout spans {shown} mm: coordinates are millimetres (a design drawn in micrometres needs scaling by 0.001)"
        ))
    } else {
        None
    }
}
