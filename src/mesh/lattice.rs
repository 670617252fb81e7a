//! Interior fabric points on an equilateral lattice fixed to the design (docs/DESIGN.md §4).
//!
//! Why: a Delaunay refinement from the rod vertices alone decides every insertion by
//! comparing nearly equal triangles, so a control point moved by 1e-9 mm changes the vertex
//! count and the whole interior mesh, and with it the discrete problem by the discretization
//! error. Lattice points move continuously with the design instead: the lattice's origin and
//! axis are the first rod's first vertex and edge (so a rotated or shifted layout gets the
//! rotated or shifted mesh), and a point is kept when it lies at least `clearance` from every
//! rod edge — a decision that flips only for a point within round-off of that distance. The
//! refinement that follows only repairs the band of triangles between the rods and the
//! lattice, where needed. Graded meshes (a fabric edge many rod edges long) are not seeded:
//! `MAX_SPACING_IN_ROD_EDGES`.

/// Lattice spacing relative to `resolution.membrane_edge`: √(2/3), so a lattice triangle has
/// 2/3 of the refinement's area limit (never refined) and the vertex density is about the one
/// the plain refinement reached (its triangles average ≈ 2/3 of the limit).
pub(crate) const SPACING: f64 = 0.816_496_580_927_726;

/// Smallest distance of a kept lattice point from a rod edge, in lattice spacings: closer
/// points would make slivers with the rod vertices, farther ones leave a band of tall
/// triangles. At 0.4–0.5 the band's smallest angle on the bundled designs is 21.9–25°, above
/// `MIN_ANGLE_DEG`, so the refinement adds nothing there.
pub(crate) const CLEARANCE: f64 = 0.45;

/// Minimum-angle target of the refinement after the lattice, degrees (the plain refinement's
/// is 25): the lattice itself is equilateral, and this bound keeps the refinement from
/// reworking the band between the rods and the lattice, whose every extra point would again
/// be a decision that round-off can flip.
pub(crate) const MIN_ANGLE_DEG: f64 = 20.0;

/// Largest lattice spacing, in rod edges, for which the lattice is used: beyond it the
/// fabric must be graded from the rod edges to the fabric edge, which the lattice does not
/// do, and the plain refinement meshes the design.
pub(crate) const MAX_SPACING_IN_ROD_EDGES: f64 = 4.0;

/// Lattice points in the box `lo..hi` (at least `clearance` inside it) farther than
/// `clearance` from every segment `(pos[a], pos[b])` of `edges`, in lattice order. The lattice
/// has spacing `a`, origin `origin` and first axis `axis` (unit).
pub fn points(
    pos: &[[f64; 2]],
    edges: &[(usize, usize)],
    lo: [f64; 2],
    hi: [f64; 2],
    origin: [f64; 2],
    axis: [f64; 2],
    a: f64,
) -> Vec<[f64; 2]> {
    let clearance = CLEARANCE * a;
    let grid = SegmentGrid::new(pos, edges, lo, hi, clearance);
    let (u, v) = (axis, [-axis[1], axis[0]]);
    let row = a * 3f64.sqrt() / 2.0;
    // Lattice index ranges that cover the box: project its corners onto the lattice axes.
    let (mut smin, mut smax, mut tmin, mut tmax) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for c in [
        [lo[0], lo[1]],
        [hi[0], lo[1]],
        [hi[0], hi[1]],
        [lo[0], hi[1]],
    ] {
        let d = [c[0] - origin[0], c[1] - origin[1]];
        let (s, t) = (d[0] * u[0] + d[1] * u[1], d[0] * v[0] + d[1] * v[1]);
        smin = smin.min(s);
        smax = smax.max(s);
        tmin = tmin.min(t);
        tmax = tmax.max(t);
    }
    let (j0, j1) = ((tmin / row).floor() as i64, (tmax / row).ceil() as i64);
    let (i0, i1) = ((smin / a).floor() as i64 - 1, (smax / a).ceil() as i64 + 1);
    let mut out = Vec::new();
    for j in j0..=j1 {
        let shift = 0.5 * (j.rem_euclid(2) as f64);
        let t = j as f64 * row;
        for i in i0..=i1 {
            let s = (i as f64 + shift) * a;
            let p = [
                origin[0] + s * u[0] + t * v[0],
                origin[1] + s * u[1] + t * v[1],
            ];
            let inside_box = p[0] > lo[0] + clearance
                && p[0] < hi[0] - clearance
                && p[1] > lo[1] + clearance
                && p[1] < hi[1] - clearance;
            if inside_box && grid.clear_of(p, clearance) {
                out.push(p);
            }
        }
    }
    out
}

/// Distance from p to the segment a–b.
fn segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (qx, qy) = (a[0] + t * dx - p[0], a[1] + t * dy - p[1]);
    (qx * qx + qy * qy).sqrt()
}

/// Segments bucketed by the grid cells their bounding boxes (grown by the query radius) touch,
/// so a point's query looks at its own cell only.
struct SegmentGrid<'a> {
    pos: &'a [[f64; 2]],
    edges: &'a [(usize, usize)],
    lo: [f64; 2],
    cell: f64,
    dims: [usize; 2],
    start: Vec<usize>,
    items: Vec<usize>,
}

impl<'a> SegmentGrid<'a> {
    fn new(
        pos: &'a [[f64; 2]],
        edges: &'a [(usize, usize)],
        lo: [f64; 2],
        hi: [f64; 2],
        radius: f64,
    ) -> Self {
        let cell = (2.0 * radius).max(1e-9);
        let dims = [
            (((hi[0] - lo[0]) / cell).ceil() as usize).clamp(1, 4096),
            (((hi[1] - lo[1]) / cell).ceil() as usize).clamp(1, 4096),
        ];
        let cell = ((hi[0] - lo[0]) / dims[0] as f64).max((hi[1] - lo[1]) / dims[1] as f64);
        let mut g = SegmentGrid {
            pos,
            edges,
            lo,
            cell,
            dims,
            start: Vec::new(),
            items: Vec::new(),
        };
        // Counting sort of (cell, edge) pairs.
        let mut pairs: Vec<(usize, usize)> = Vec::new();
        for (e, &(a, b)) in edges.iter().enumerate() {
            let (pa, pb) = (pos[a], pos[b]);
            let c0 = g.cell_of([pa[0].min(pb[0]) - radius, pa[1].min(pb[1]) - radius]);
            let c1 = g.cell_of([pa[0].max(pb[0]) + radius, pa[1].max(pb[1]) + radius]);
            for cy in c0[1]..=c1[1] {
                for cx in c0[0]..=c1[0] {
                    pairs.push((cy * dims[0] + cx, e));
                }
            }
        }
        let n = dims[0] * dims[1];
        let mut start = vec![0usize; n + 1];
        for &(c, _) in &pairs {
            start[c + 1] += 1;
        }
        for c in 0..n {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut items = vec![0; pairs.len()];
        for &(c, e) in &pairs {
            items[fill[c]] = e;
            fill[c] += 1;
        }
        g.start = start;
        g.items = items;
        g
    }

    fn cell_of(&self, p: [f64; 2]) -> [usize; 2] {
        let f = |x: f64, k: usize| -> usize {
            (((x - self.lo[k]) / self.cell).floor().max(0.0) as usize).min(self.dims[k] - 1)
        };
        [f(p[0], 0), f(p[1], 1)]
    }

    /// Whether p is at least `radius` (the grid's query radius) from every segment.
    fn clear_of(&self, p: [f64; 2], radius: f64) -> bool {
        let c = self.cell_of(p);
        let k = c[1] * self.dims[0] + c[0];
        self.items[self.start[k]..self.start[k + 1]]
            .iter()
            .all(|&e| {
                let (a, b) = self.edges[e];
                segment_distance(p, self.pos[a], self.pos[b]) >= radius
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit-spaced lattice in a 10 × 10 box around one segment: every kept point is clear of
    /// the segment by the clearance, every dropped point inside the box is not, and the kept
    /// points are spaced exactly as the lattice says.
    #[test]
    fn kept_points_are_exactly_the_clear_ones() {
        let pos = [[2.0, 3.1], [7.5, 6.2]];
        let edges = [(0, 1)];
        let (lo, hi) = ([0.0, 0.0], [10.0, 10.0]);
        let axis = [0.6, 0.8];
        let kept = points(&pos, &edges, lo, hi, pos[0], axis, 1.0);
        let c = CLEARANCE;
        for p in &kept {
            assert!(segment_distance(*p, pos[0], pos[1]) >= c);
        }
        // Brute force over the same lattice.
        let v = [-axis[1], axis[0]];
        let mut expected = 0;
        for j in -30i64..30 {
            for i in -30i64..30 {
                let s = i as f64 + 0.5 * (j.rem_euclid(2) as f64);
                let t = j as f64 * 3f64.sqrt() / 2.0;
                let p = [
                    pos[0][0] + s * axis[0] + t * v[0],
                    pos[0][1] + s * axis[1] + t * v[1],
                ];
                let in_box = p[0] > c && p[0] < 10.0 - c && p[1] > c && p[1] < 10.0 - c;
                if in_box && segment_distance(p, pos[0], pos[1]) >= c {
                    expected += 1;
                }
            }
        }
        assert_eq!(kept.len(), expected);
        // Nearest-neighbour distance of the kept points is the spacing.
        let d = (1..kept.len())
            .map(|k| {
                let (a, b) = (kept[0], kept[k]);
                ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
            })
            .fold(f64::MAX, f64::min);
        assert!((d - 1.0).abs() < 1e-12, "{d}");
    }
}
