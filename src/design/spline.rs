//! Uniform Catmull-Rom sampling of rods (docs/DESIGN.md §4, paper §4.2).
//!
//! A rod through control points P₀ … P_{n−1} is the uniform Catmull-Rom spline; on segment k
//! (between P_k and P_{k+1}) with local parameter u ∈ [0, 1]:
//! p(u) = ½ [2P_k + (−P_{k−1} + P_{k+1}) u + (2P_{k−1} − 5P_k + 4P_{k+1} − P_{k+2}) u²
//!        + (−P_{k−1} + 3P_k − 3P_{k+1} + P_{k+2}) u³],
//! with phantom points P_{−1} = 2P₀ − P₁ and P_n = 2P_{n−1} − P_{n−2} for open rods and
//! cyclic indices for closed rods. The spline is linear in the control points, so every sample
//! is a fixed combination of at most 4 control points: one sparse row of H.

/// Basis weights of (P_{k−1}, P_k, P_{k+1}, P_{k+2}) at local parameter u.
pub fn basis(u: f64) -> [f64; 4] {
    let (u2, u3) = (u * u, u * u * u);
    [
        0.5 * (-u + 2.0 * u2 - u3),
        0.5 * (2.0 - 5.0 * u2 + 3.0 * u3),
        0.5 * (u + 4.0 * u2 - 3.0 * u3),
        0.5 * (-u2 + u3),
    ]
}

/// A sparse row of H: weights on control point indices (at most 4 distinct entries).
#[derive(Clone, Debug, PartialEq)]
pub struct Row(pub Vec<(usize, f64)>);

impl Row {
    /// Apply to per-control-point 2D positions.
    pub fn eval2(&self, q: &[[f64; 2]]) -> [f64; 2] {
        let mut p = [0.0; 2];
        for &(i, w) in &self.0 {
            p[0] += w * q[i][0];
            p[1] += w * q[i][1];
        }
        p
    }
    /// Apply to per-control-point scalars (widths, initial z).
    pub fn eval1(&self, v: &[f64]) -> f64 {
        self.0.iter().map(|&(i, w)| w * v[i]).sum()
    }
    /// (1 − λ) a + λ b: the row of a point on the straight edge between two sampled vertices.
    pub fn lerp(a: &Row, b: &Row, lambda: f64) -> Row {
        let mut out = a.clone();
        out.0.iter_mut().for_each(|e| e.1 *= 1.0 - lambda);
        for &(i, w) in &b.0 {
            add(&mut out.0, i, lambda * w);
        }
        out
    }
}

fn add(row: &mut Vec<(usize, f64)>, i: usize, w: f64) {
    if w == 0.0 {
        return;
    }
    match row.iter_mut().find(|e| e.0 == i) {
        Some(e) => e.1 += w,
        None => row.push((i, w)),
    }
}

/// The H row of segment `k` of a rod through `pts` at local parameter `u`, with phantom ends.
pub fn row(pts: &[usize], closed: bool, k: usize, u: f64) -> Row {
    let n = pts.len();
    let b = basis(u);
    let mut r = Vec::with_capacity(4);
    for (j, &w) in b.iter().enumerate() {
        let idx = k as isize + j as isize - 1;
        if closed {
            let i = idx.rem_euclid(n as isize) as usize;
            add(&mut r, pts[i], w);
        } else if idx < 0 {
            // P₋₁ = 2P₀ − P₁
            add(&mut r, pts[0], 2.0 * w);
            add(&mut r, pts[1], -w);
        } else if idx as usize >= n {
            // P_n = 2P_{n−1} − P_{n−2}
            add(&mut r, pts[n - 1], 2.0 * w);
            add(&mut r, pts[n - 2], -w);
        } else {
            add(&mut r, pts[idx as usize], w);
        }
    }
    // At a knot the spline interpolates exactly: keep that exact in floating point.
    if u == 0.0 {
        return Row(vec![(pts[k % n], 1.0)]);
    }
    Row(r)
}

/// Number of segments of a rod (n − 1 open, n closed).
pub fn segment_count(n_points: usize, closed: bool) -> usize {
    if closed {
        n_points
    } else {
        n_points - 1
    }
}

/// Arc length of segment k, by 64-point Gauss-free midpoint quadrature of |p'| (good to ~1e-4
/// relative, used only to choose the sample count).
pub fn segment_length(q: &[[f64; 2]], pts: &[usize], closed: bool, k: usize) -> f64 {
    let m = 64;
    let mut prev = row(pts, closed, k, 0.0).eval2(q);
    let mut len = 0.0;
    for s in 1..=m {
        let p = row(pts, closed, k, s as f64 / m as f64).eval2(q);
        len += (p[0] - prev[0]).hypot(p[1] - prev[1]);
        prev = p;
    }
    len
}

/// Samples per segment so that sample spacing ≈ `edge` (at least 1): the length in edges
/// rounded up, except that lengths within `COUNT_SLACK` edges above a whole number round down.
/// Why: round-number layouts (120 mm at 2 mm edges) sit exactly on the step, where a control
/// point moved by 1e-9 mm would add a sample and change the whole mesh.
pub fn samples_for(q: &[[f64; 2]], pts: &[usize], closed: bool, edge: f64) -> Vec<usize> {
    (0..segment_count(pts.len(), closed))
        .map(|k| {
            ((segment_length(q, pts, closed, k) / edge - COUNT_SLACK).ceil() as usize)
                .clamp(1, 100_000)
        })
        .collect()
}

/// Slack of the sample count rule (`samples_for`), in edges: far above the round-off of a
/// length (1e-13 edges) and far below what changes the spacing (an edge is at most 1 + 1e-6
/// times `edge` longer for it).
pub(crate) const COUNT_SLACK: f64 = 1e-6;

/// H rows of a whole rod: knots at every control point, `counts[k]` equal parameter steps on
/// segment k. An open rod ends with the knot of its last point; a closed rod does not repeat
/// the first knot.
pub fn rod_rows(pts: &[usize], closed: bool, counts: &[usize]) -> Vec<Row> {
    let mut rows = Vec::new();
    for (k, &c) in counts.iter().enumerate() {
        for s in 0..c {
            rows.push(row(pts, closed, k, s as f64 / c as f64));
        }
    }
    if !closed {
        rows.push(Row(vec![(pts[pts.len() - 1], 1.0)]));
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::*;

    fn direct(p: [[f64; 2]; 4], u: f64) -> [f64; 2] {
        // Direct evaluation from the matrix form (independent of `basis`).
        let m = [
            [0.0, 2.0, 0.0, 0.0],
            [-1.0, 0.0, 1.0, 0.0],
            [2.0, -5.0, 4.0, -1.0],
            [-1.0, 3.0, -3.0, 1.0],
        ];
        let us = [1.0, u, u * u, u * u * u];
        let mut out = [0.0; 2];
        for (a, ua) in us.iter().enumerate() {
            for (j, pj) in p.iter().enumerate() {
                out[0] += 0.5 * ua * m[a][j] * pj[0];
                out[1] += 0.5 * ua * m[a][j] * pj[1];
            }
        }
        out
    }

    #[test]
    fn basis_partition_of_unity_and_knots() {
        for s in 0..=10 {
            let u = s as f64 / 10.0;
            let b = basis(u);
            assert!((b.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        }
        assert_eq!(basis(0.0), [0.0, 1.0, 0.0, 0.0]);
        let b1 = basis(1.0);
        assert!(b1[2] == 1.0 && b1[0].abs() < 1e-16 && b1[1].abs() < 1e-16 && b1[3].abs() < 1e-16);
    }

    #[test]
    fn open_rod_rows_match_direct_evaluation_with_phantoms() {
        let q = [[0.0, 0.0], [10.0, 3.0], [17.0, -2.0], [30.0, 5.0]];
        let pts = [0, 1, 2, 3];
        for k in 0..3 {
            let pm1 = if k == 0 {
                [2.0 * q[0][0] - q[1][0], 2.0 * q[0][1] - q[1][1]]
            } else {
                q[k - 1]
            };
            let pp2 = if k == 2 {
                [2.0 * q[3][0] - q[2][0], 2.0 * q[3][1] - q[2][1]]
            } else {
                q[k + 2]
            };
            for s in 0..=7 {
                let u = s as f64 / 7.0;
                let a = row(&pts, false, k, u).eval2(&q);
                let b = direct([pm1, q[k], q[k + 1], pp2], u);
                assert!(
                    (a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12,
                    "k={k} u={u}"
                );
            }
        }
    }

    #[test]
    fn closed_rod_is_cyclic_and_passes_through_knots() {
        let q = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]];
        let pts = [0, 1, 2, 3];
        let counts = [3, 3, 3, 3];
        let rows = rod_rows(&pts, true, &counts);
        assert_eq!(rows.len(), 12);
        for k in 0..4 {
            assert_eq!(rows[3 * k].eval2(&q), q[k]);
        }
        // Segment 3 runs from P3 to P0 using P2 and P1 as neighbours.
        let a = row(&pts, true, 3, 0.4).eval2(&q);
        let b = direct([q[2], q[3], q[0], q[1]], 0.4);
        assert!((a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12);
        // End of the last segment (u → 1) reaches the first knot.
        let e = row(&pts, true, 3, 1.0).eval2(&q);
        assert!((e[0] - q[0][0]).abs() < 1e-12 && (e[1] - q[0][1]).abs() < 1e-12);
    }

    #[test]
    fn two_point_open_rod_is_a_straight_line() {
        let q = [[1.0, 2.0], [11.0, 7.0]];
        for s in 0..=5 {
            let u = s as f64 / 5.0;
            let p = row(&[0, 1], false, 0, u).eval2(&q);
            // Phantoms make the 2-point spline the uniformly parametrized segment.
            assert!(
                (p[0] - (1.0 + 10.0 * u)).abs() < 1e-12 && (p[1] - (2.0 + 5.0 * u)).abs() < 1e-12
            );
        }
    }
}
