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
//! lattice, where needed. A fabric edge several rod edges long gets nested lattices that
//! coarsen with the distance from the rods (`graded_points`).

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

/// Lattice points in the box `lo..hi` (at least the clearance `CLEARANCE·a` inside it) at
/// least that clearance from every segment `(pos[a], pos[b])` of `edges`, in lattice order.
/// The lattice has spacing `a`, origin `origin` and first axis `axis` (unit).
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
    // Lattice index ranges that cover the box.
    let ([smin, smax], [tmin, tmax]) = box_extent(lo, hi, origin, u, v);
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

/// Growth of the graded lattice's target spacing with the distance from the rods: the
/// spacing wanted at distance d is `a0 + GROWTH·d` (`graded_points`). At 0.7 the Table 1
/// meshes have 4–7 % more vertices than the plain 25° refinement gave (0.5: +30 %, and 1.0
/// leaves more to the refinement).
pub(crate) const GROWTH: f64 = 0.7;

/// Finest graded spacing wanted, in rod edges: a lattice point then stays outside every rod
/// edge's diametral circle (0.45 × 1.5 > 0.5), so the refinement does not split rod edges.
pub(crate) const FINEST_IN_ROD_EDGES: f64 = 1.5;

/// How the interior is seeded (`seeding`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Seeding {
    /// One lattice of this spacing (`points`).
    Uniform { spacing: f64 },
    /// Nested lattices of spacings `finest·2^k`, k = 0..=levels (`graded_points`).
    Graded { finest: f64, levels: u32 },
}

impl Seeding {
    /// The largest spacing used.
    pub fn coarsest(&self) -> f64 {
        match *self {
            Seeding::Uniform { spacing } => spacing,
            Seeding::Graded { finest, levels } => finest * f64::from(1u32 << levels),
        }
    }
}

/// The seeding for a fabric edge `membrane_edge` and rod edge `rod_edge`: the coarsest spacing
/// is `SPACING·membrane_edge`, halved k times to come nearest (in ratio) to
/// `FINEST_IN_ROD_EDGES` rod edges; k = 0 is the uniform lattice (the bundled designs), k ≥ 1
/// grades from the rods (Table 1: k = 4–5).
pub fn seeding(membrane_edge: f64, rod_edge: f64) -> Seeding {
    let spacing = SPACING * membrane_edge;
    let k = (spacing / (FINEST_IN_ROD_EDGES * rod_edge))
        .log2()
        .round()
        .clamp(0.0, 20.0) as u32;
    if k == 0 {
        Seeding::Uniform { spacing }
    } else {
        Seeding::Graded {
            finest: spacing / f64::from(1u32 << k),
            levels: k,
        }
    }
}

/// A graded lattice for fabric edges many rod edges long: the levels `a0·2^k`, k = 0..=levels,
/// are nested sublattices of the finest one (both skew indices divisible by 2^k), and a point
/// of coarsest level k is kept where the spacing wanted there, `a0 + GROWTH·d` (d its distance
/// from the rods), is below `a0·2^(k+1)` — the coarsest levels far from the rods, the finest
/// next to them — and at least `CLEARANCE` times that spacing from every rod edge. Every
/// decision compares a distance with a threshold, so it flips only for a point within
/// round-off of one. Same frame and box rules as `points`.
#[allow(clippy::too_many_arguments)]
pub fn graded_points(
    pos: &[[f64; 2]],
    edges: &[(usize, usize)],
    lo: [f64; 2],
    hi: [f64; 2],
    origin: [f64; 2],
    axis: [f64; 2],
    a0: f64,
    levels: u32,
) -> Vec<[f64; 2]> {
    let grid = SegmentGrid::new(pos, edges, lo, hi, 2.0 * a0);
    let (u, v) = (axis, [-axis[1], axis[0]]);
    // Skew basis: e1 = a0·u, e2 = a0·(u/2 + √3/2 v).
    let row = a0 * 3f64.sqrt() / 2.0;
    // Lattice index ranges that cover the box.
    let ([smin, smax], [tmin, tmax]) = box_extent(lo, hi, origin, u, v);
    let (j0, j1) = ((tmin / row).floor() as i64, (tmax / row).ceil() as i64);
    let spacing = |k: u32| a0 * f64::from(1u32 << k);
    let coarsest = spacing(levels);
    let mut out = Vec::new();
    for j in j0..=j1 {
        let t = j as f64 * row;
        // s = (i + j/2)·a0 must cover smin..smax.
        let i0 = (smin / a0 - 0.5 * j as f64).floor() as i64 - 1;
        let i1 = (smax / a0 - 0.5 * j as f64).ceil() as i64 + 1;
        for i in i0..=i1 {
            let k = level_of(i, j, levels);
            // A fixed offset per lattice index breaks the exact cocircularity of the regular
            // hexagons around points dropped at level transitions, whose Delaunay
            // triangulation round-off would otherwise decide.
            let (ju, jv) = jitter(i, j);
            let s = (i as f64 + 0.5 * j as f64 + JITTER * ju) * a0;
            let t = t + JITTER * jv * a0;
            let p = [
                origin[0] + s * u[0] + t * v[0],
                origin[1] + s * u[1] + t * v[1],
            ];
            let margin = CLEARANCE * spacing(k);
            if !(p[0] > lo[0] + margin
                && p[0] < hi[0] - margin
                && p[1] > lo[1] + margin
                && p[1] < hi[1] - margin)
            {
                continue;
            }
            // Kept at level k iff the wanted spacing a0 + GROWTH·d < spacing(k + 1), i.e.
            // d < reach; the coarsest level is kept anywhere.
            let reach = if k == levels {
                f64::INFINITY
            } else {
                (spacing(k + 1) - a0) / GROWTH
            };
            let d = grid.nearest_within(
                p,
                if k == levels {
                    CLEARANCE * coarsest
                } else {
                    reach
                },
            );
            if d >= reach {
                continue;
            }
            // The level wanted at p and its clearance.
            let want = a0 + GROWTH * d;
            let jw = ((want / a0).log2().floor().max(0.0) as u32).min(levels);
            if d >= CLEARANCE * spacing(jw) {
                out.push(p);
            }
        }
    }
    out
}

/// Offset of a graded lattice point, in finest spacings per unit of `jitter`.
const JITTER: f64 = 0.02;

/// Two numbers in [−1, 1) fixed by the skew index (i, j) (splitmix64 of both).
fn jitter(i: i64, j: i64) -> (f64, f64) {
    let mut z = (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (j as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    let mut next = || {
        z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut x = z;
        x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        x ^= x >> 31;
        (x >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    };
    (next(), next())
}

/// The coarsest level (≤ `levels`) whose sublattice holds skew index (i, j): the smaller
/// number of trailing zero bits.
fn level_of(i: i64, j: i64, levels: u32) -> u32 {
    let tz = |x: i64| if x == 0 { u32::MAX } else { x.trailing_zeros() };
    tz(i).min(tz(j)).min(levels)
}

/// The box `lo..hi` projected onto the lattice axes `u`, `v` from `origin`: the ranges of
/// its corners' coordinates.
fn box_extent(
    lo: [f64; 2],
    hi: [f64; 2],
    origin: [f64; 2],
    u: [f64; 2],
    v: [f64; 2],
) -> ([f64; 2], [f64; 2]) {
    let (mut s_range, mut t_range) = ([f64::MAX, f64::MIN], [f64::MAX, f64::MIN]);
    for c in [
        [lo[0], lo[1]],
        [hi[0], lo[1]],
        [hi[0], hi[1]],
        [lo[0], hi[1]],
    ] {
        let d = [c[0] - origin[0], c[1] - origin[1]];
        let (s, t) = (d[0] * u[0] + d[1] * u[1], d[0] * v[0] + d[1] * v[1]);
        s_range = [s_range[0].min(s), s_range[1].max(s)];
        t_range = [t_range[0].min(t), t_range[1].max(t)];
    }
    (s_range, t_range)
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

    /// Distance from p to the nearest segment, or `radius` if none is nearer: every cell
    /// that the square of half-side `radius` around p touches.
    fn nearest_within(&self, p: [f64; 2], radius: f64) -> f64 {
        let c0 = self.cell_of([p[0] - radius, p[1] - radius]);
        let c1 = self.cell_of([p[0] + radius, p[1] + radius]);
        let mut best = radius;
        for cy in c0[1]..=c1[1] {
            for cx in c0[0]..=c1[0] {
                let k = cy * self.dims[0] + cx;
                for &e in &self.items[self.start[k]..self.start[k + 1]] {
                    let (a, b) = self.edges[e];
                    best = best.min(segment_distance(p, self.pos[a], self.pos[b]));
                }
            }
        }
        best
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
    /// `seeding`: the coarsest spacing is always `SPACING·membrane_edge`; one lattice where
    /// that is within √2 of `FINEST_IN_ROD_EDGES` rod edges (or finer), else nested levels
    /// whose finest spacing is within √2 of it (each halving moves the ratio by 2, so the
    /// nearest power of two lands in [1/√2, √2]).
    #[test]
    fn seeding_halves_the_fabric_spacing_down_to_the_rod_scale() {
        let r2 = 2f64.sqrt() * (1.0 + 1e-12);
        for (me, re) in [
            (4.0, 2.0),
            (2.0, 2.0),
            (20.0, 1.0),
            (37.0, 0.8),
            (100.0, 0.5),
        ] {
            let sd = seeding(me, re);
            assert!(
                (sd.coarsest() - SPACING * me).abs() <= 1e-12 * me,
                "{me}/{re}"
            );
            match sd {
                Seeding::Uniform { spacing } => {
                    assert!(
                        spacing / (FINEST_IN_ROD_EDGES * re) < r2,
                        "{me}/{re}: {sd:?}"
                    )
                }
                Seeding::Graded { finest, levels } => {
                    let ratio = finest / (FINEST_IN_ROD_EDGES * re);
                    assert!(
                        levels >= 1 && ratio < r2 && ratio > 1.0 / r2,
                        "{me}/{re}: {sd:?}"
                    );
                }
            }
        }
        // The bundled designs' 4 mm fabric over 2 mm rod edges is one lattice.
        assert_eq!(
            seeding(4.0, 2.0),
            Seeding::Uniform {
                spacing: SPACING * 4.0
            }
        );
    }

    /// Nearest-neighbour distance of each point of `pts` (brute force).
    fn nearest_neighbour(pts: &[[f64; 2]]) -> Vec<f64> {
        pts.iter()
            .enumerate()
            .map(|(k, p)| {
                pts.iter()
                    .enumerate()
                    .filter(|&(m, _)| m != k)
                    .map(|(_, q)| (p[0] - q[0]).hypot(p[1] - q[1]))
                    .fold(f64::INFINITY, f64::min)
            })
            .collect()
    }

    /// `graded_points` around one segment, finest spacing 1, 4 levels, in a 160 × 160 box:
    /// every point is inside the box and at least `CLEARANCE` finest spacings from the
    /// segment; the spacing grades with the distance d — where the wanted spacing
    /// w = 1 + GROWTH·d lies in [2^m, 2^(m+1)), the levels kept around a point are m and m − 1,
    /// so its nearest neighbour is within [2^(m−1), 2^m] ⊂ (w/4, w], up to the jitter (2 % of
    /// the finest spacing per coordinate); and moving the segment by 1e-9 moves every point by
    /// the same 1e-9 (the lattice's origin is the segment's first end) and keeps the count.
    #[test]
    fn graded_points_grade_with_the_distance_and_follow_the_design() {
        let pos: [[f64; 2]; 2] = [[40.0, 70.0], [110.0, 95.0]];
        let edges = [(0, 1)];
        let (lo, hi) = ([0.0, 0.0], [160.0, 160.0]);
        let len = (pos[1][0] - pos[0][0]).hypot(pos[1][1] - pos[0][1]);
        let axis = [(pos[1][0] - pos[0][0]) / len, (pos[1][1] - pos[0][1]) / len];
        let levels = 4;
        let pts = graded_points(&pos, &edges, lo, hi, pos[0], axis, 1.0, levels);
        assert!(pts.len() > 100, "{} points", pts.len());
        let jit = 2.0 * JITTER * 2f64.sqrt();
        let coarsest = f64::from(1u32 << levels);
        for (p, nn) in pts.iter().zip(nearest_neighbour(&pts)) {
            assert!(p[0] > lo[0] && p[0] < hi[0] && p[1] > lo[1] && p[1] < hi[1]);
            let d = segment_distance(*p, pos[0], pos[1]);
            assert!(d >= CLEARANCE, "{p:?}: {d} from the segment");
            // Away from the box edges, whose margin drops points of every level.
            let margin = (p[0] - lo[0])
                .min(hi[0] - p[0])
                .min(p[1] - lo[1])
                .min(hi[1] - p[1]);
            if margin < 2.0 * coarsest {
                continue;
            }
            let w = (1.0 + GROWTH * d).min(coarsest);
            assert!(
                nn > w / 4.0 - jit && nn <= w + jit,
                "{p:?}: nearest neighbour {nn} at distance {d} (wanted spacing {w})"
            );
        }
        let moved = [[pos[0][0] + 1e-9, pos[0][1]], [pos[1][0] + 1e-9, pos[1][1]]];
        let again = graded_points(&moved, &edges, lo, hi, moved[0], axis, 1.0, levels);
        assert_eq!(again.len(), pts.len());
        for (a, b) in again.iter().zip(&pts) {
            assert!((a[0] - b[0] - 1e-9).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12);
        }
    }
}
