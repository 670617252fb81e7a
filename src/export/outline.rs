//! In-plane offsets of a rod centreline, shared by the print sheet (filled rod outlines) and
//! the print paths (parallel passes across a wide rod).
//!
//! At every vertex the offset direction is the *mitre* direction m̂: the normalized mean of the
//! unit left normals of the two adjacent edges (the single edge's normal at the ends of an open
//! rod). An offset o (mm, signed, positive to the left of the rod direction) places the point at
//! `p + o · scale · m̂` with `scale = 1 / cos(θ/2) = 1 / (m̂ · n_edge)`, θ the turning angle, so
//! the point lies at perpendicular distance |o| from *both* adjacent edge lines: a rod of width w
//! keeps width w measured perpendicular to each edge. At sharp turns the scale is capped at
//! [`MITRE_LIMIT`] (as SVG's default stroke-miterlimit), which shortens the mitre spike there.

/// Largest mitre scale 1/cos(θ/2): reached at a turning angle θ ≈ 151°. Beyond it the offset
/// points stay at `MITRE_LIMIT · |o|` from the centreline and the perpendicular width shrinks.
pub(crate) const MITRE_LIMIT: f64 = 4.0;

/// Offset direction at one centreline vertex.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mitre {
    /// Unit mitre direction m̂ (layout coordinates).
    pub dir: [f64; 2],
    /// Length multiplier 1/cos(θ/2), in [1, MITRE_LIMIT].
    pub scale: f64,
}

impl Mitre {
    /// The point at signed perpendicular offset `o` (mm) from centreline point `p`.
    pub fn offset(&self, p: [f64; 2], o: f64) -> [f64; 2] {
        let k = o * self.scale;
        [p[0] + k * self.dir[0], p[1] + k * self.dir[1]]
    }
}

/// Unit left normal (−t_y, t_x) of the edge a → b, or None for a zero-length edge.
fn edge_normal(a: [f64; 2], b: [f64; 2]) -> Option<[f64; 2]> {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l = dx.hypot(dy);
    (l > 0.0 && l.is_finite()).then(|| [-dy / l, dx / l])
}

/// Indices of the vertices before and after vertex `i` of a polyline of `n` vertices (a loop
/// when `closed`): None past an open end.
pub fn neighbours(i: usize, n: usize, closed: bool) -> (Option<usize>, Option<usize>) {
    let prev = if i > 0 {
        Some(i - 1)
    } else if closed && n > 1 {
        Some(n - 1)
    } else {
        None
    };
    let next = if i + 1 < n {
        Some(i + 1)
    } else if closed && n > 1 {
        Some(0)
    } else {
        None
    };
    (prev, next)
}

/// Mitre of every vertex of the polyline `p` (a loop when `closed`). Zero-length edges are
/// skipped; a polyline with no usable edge gets the +y direction with scale 1.
pub fn mitres(p: &[[f64; 2]], closed: bool) -> Vec<Mitre> {
    let n = p.len();
    let edge = |k: usize| -> Option<[f64; 2]> {
        if n < 2 || (!closed && k + 1 >= n) {
            None
        } else {
            edge_normal(p[k], p[(k + 1) % n])
        }
    };
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let prev = neighbours(i, n, closed).0.and_then(edge);
        let next = edge(i);
        let m = match (prev, next) {
            (Some(a), Some(b)) => mitre_of(a, b),
            (Some(a), None) | (None, Some(a)) => Mitre { dir: a, scale: 1.0 },
            (None, None) => Mitre {
                dir: [0.0, 1.0],
                scale: 1.0,
            },
        };
        out.push(m);
    }
    out
}

/// Mitre between unit edge normals `a` (incoming) and `b` (outgoing).
fn mitre_of(a: [f64; 2], b: [f64; 2]) -> Mitre {
    let s = [a[0] + b[0], a[1] + b[1]];
    let l = s[0].hypot(s[1]);
    if l < 1e-12 {
        // A full reversal: no mitre exists; offset along the outgoing normal, capped.
        return Mitre {
            dir: b,
            scale: MITRE_LIMIT,
        };
    }
    let dir = [s[0] / l, s[1] / l];
    let cos = dir[0] * b[0] + dir[1] * b[1];
    Mitre {
        dir,
        scale: (1.0 / cos).min(MITRE_LIMIT),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_right_angle_keeps_the_width_perpendicular_to_both_edges() {
        let p = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]];
        let m = mitres(&p, false);
        assert_eq!(m[0].dir, [0.0, 1.0]);
        let q = m[1].offset(p[1], 0.5);
        // 0.5 from the line y = 0 and from the line x = 10, inside the turn.
        assert!((q[1] - 0.5).abs() < 1e-15 && (10.0 - q[0] - 0.5).abs() < 1e-15);
        assert!((m[1].scale - 2f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn a_hairpin_is_capped() {
        let p = [[0.0, 0.0], [10.0, 0.0], [0.0, 1e-14]];
        let m = mitres(&p, false);
        assert!(m[1].scale <= MITRE_LIMIT);
    }
}
