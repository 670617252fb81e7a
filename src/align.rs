//! Rigid alignment of two point sets (positions 3 per point) and the basis of linearized rigid
//! motions: the inverse design's objective and the stretch compensation ignore rigid motion,
//! and tests and benchmarks compare shapes whose gauges differ. A low-level module: the
//! sensitivity and inverse layers both use it.

/// The best rotation R and translation (centroids ca → cb) with R(x − ca) + cb ≈ t (Kabsch).
pub fn kabsch(x: &[f64], t: &[f64]) -> (nalgebra::Matrix3<f64>, [f64; 3], [f64; 3]) {
    use nalgebra::{Matrix3, Vector3};
    let n = x.len() / 3;
    let (mut ca, mut cb) = ([0.0; 3], [0.0; 3]);
    for v in 0..n {
        for k in 0..3 {
            ca[k] += x[3 * v + k] / n as f64;
            cb[k] += t[3 * v + k] / n as f64;
        }
    }
    let mut h = Matrix3::zeros();
    for v in 0..n {
        let a = Vector3::new(x[3 * v] - ca[0], x[3 * v + 1] - ca[1], x[3 * v + 2] - ca[2]);
        let b = Vector3::new(t[3 * v] - cb[0], t[3 * v + 1] - cb[1], t[3 * v + 2] - cb[2]);
        h += a * b.transpose();
    }
    let svd = h.svd(true, true);
    let (u, vt) = (svd.u.unwrap(), svd.v_t.unwrap());
    let mut d = Matrix3::identity();
    if (vt.transpose() * u.transpose()).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    (vt.transpose() * d * u.transpose(), ca, cb)
}

/// `x` rigidly moved onto `t` by the rotation and translation of [`kabsch`].
pub fn aligned(x: &[f64], t: &[f64]) -> Vec<f64> {
    let (r, ca, cb) = kabsch(x, t);
    x.chunks_exact(3)
        .flat_map(|p| {
            let d = nalgebra::Vector3::new(p[0] - ca[0], p[1] - ca[1], p[2] - ca[2]);
            let y = r * d;
            [y.x + cb[0], y.y + cb[1], y.z + cb[2]]
        })
        .collect()
}

/// Orthonormal basis (3V × 6) of the linearized rigid motions of the positions x (translations,
/// rotations about the centroid), by modified Gram-Schmidt.
pub(crate) fn rigid_modes(x: &[f64]) -> faer::Mat<f64> {
    let nv = x.len() / 3;
    let mut c = [0.0; 3];
    for v in 0..nv {
        for k in 0..3 {
            c[k] += x[3 * v + k] / nv as f64;
        }
    }
    let mut t = faer::Mat::<f64>::from_fn(3 * nv, 6, |r, m| {
        let (v, k) = (r / 3, r % 3);
        let p = [x[3 * v] - c[0], x[3 * v + 1] - c[1], x[3 * v + 2] - c[2]];
        match m {
            0..=2 => {
                if k == m {
                    1.0
                } else {
                    0.0
                }
            }
            // (e_{m−3} × p)_k
            3 => [0.0, -p[2], p[1]][k],
            4 => [p[2], 0.0, -p[0]][k],
            _ => [-p[1], p[0], 0.0][k],
        }
    });
    for m in 0..6 {
        let n0: f64 = (0..3 * nv)
            .map(|r| t[(r, m)] * t[(r, m)])
            .sum::<f64>()
            .sqrt();
        for prev in 0..m {
            let d: f64 = (0..3 * nv).map(|r| t[(r, m)] * t[(r, prev)]).sum();
            for r in 0..3 * nv {
                let a = t[(r, prev)];
                t[(r, m)] -= d * a;
            }
        }
        let n: f64 = (0..3 * nv)
            .map(|r| t[(r, m)] * t[(r, m)])
            .sum::<f64>()
            .sqrt();
        // A degenerate mode (e.g. the spin of a straight rod moves no vertex) is dropped.
        let inv = if n > 1e-8 * n0 { 1.0 / n } else { 0.0 };
        for r in 0..3 * nv {
            t[(r, m)] *= inv;
        }
    }
    t
}

/// RMS and largest distance between point sets `x` and `t` (3 per point) after the best rigid
/// motion of each part of `x` onto `t` separately (`part[i]` labels point i): disconnected
/// parts of a scene move rigidly independently of each other, so their relative placement
/// says nothing about the shape. A part of fewer than 3 points is compared as it is.
pub fn aligned_distance_by_part(x: &[f64], t: &[f64], part: &[usize]) -> (f64, f64) {
    let n = part.len();
    let (mut sum, mut max) = (0.0, 0.0f64);
    let mut labels: Vec<usize> = part.to_vec();
    labels.sort_unstable();
    labels.dedup();
    for l in labels {
        let idx: Vec<usize> = (0..n).filter(|&i| part[i] == l).collect();
        let px: Vec<f64> = idx
            .iter()
            .flat_map(|&i| x[3 * i..3 * i + 3].to_vec())
            .collect();
        let pt: Vec<f64> = idx
            .iter()
            .flat_map(|&i| t[3 * i..3 * i + 3].to_vec())
            .collect();
        let px = if idx.len() >= 3 {
            aligned(&px, &pt)
        } else {
            px
        };
        for (p, q) in px.chunks_exact(3).zip(pt.chunks_exact(3)) {
            let d2: f64 = (0..3).map(|k| (p[k] - q[k]).powi(2)).sum();
            sum += d2;
            max = max.max(d2.sqrt());
        }
    }
    ((sum / n.max(1) as f64).sqrt(), max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Rotation3, Vector3};

    /// Two parts, each moved by its own rigid motion, are at distance 0 by part (to
    /// round-off) but not as one set; a known change of one point of a part (moved off a
    /// symmetric 4-point square along its normal by h) gives the closed-form optimal RMS.
    #[test]
    fn parts_align_separately() {
        let sq = [
            [0.0, 0.0, 0.0],
            [10.0, 0.0, 0.0],
            [10.0, 10.0, 0.0],
            [0.0, 10.0, 0.0],
        ];
        let mut t = Vec::new();
        for p in sq.iter().chain(sq.iter()) {
            t.extend_from_slice(p);
        }
        for v in 4..8 {
            t[3 * v] += 30.0;
        }
        let part = [0, 0, 0, 0, 1, 1, 1, 1];
        let r1 = Rotation3::from_scaled_axis(Vector3::new(0.3, -0.2, 0.5));
        let r2 = Rotation3::from_scaled_axis(Vector3::new(-0.1, 0.4, 0.2));
        let mut x = Vec::new();
        for v in 0..8 {
            let p = Vector3::new(t[3 * v], t[3 * v + 1], t[3 * v + 2]);
            let q = if v < 4 {
                r1 * p + Vector3::new(1.0, 2.0, 3.0)
            } else {
                r2 * p
            };
            x.extend([q.x, q.y, q.z]);
        }
        let (rms, max) = aligned_distance_by_part(&x, &t, &part);
        assert!(rms < 1e-12 && max < 1e-12, "{rms} {max}");
        let (one, _) = aligned_distance_by_part(&x, &t, &[0; 8]);
        assert!(one > 1.0, "one rigid motion cannot undo two: {one}");
        // Lift one corner of part 1 by h along its normal. To first order in h a rigid motion
        // adds a plane a + bx + cy to the normal offsets, and the least-squares plane through
        // (0, 0, h, 0) at a square's corners leaves the saddle ±h/4 at every corner.
        let h = 1e-4;
        let mut y = x.clone();
        let v = 6;
        let n = r2 * Vector3::new(0.0, 0.0, h);
        for k in 0..3 {
            y[3 * v + k] += n[k];
        }
        let (rms, max) = aligned_distance_by_part(&y, &t, &part);
        let want = (4.0 * (h / 4.0) * (h / 4.0) / 8.0f64).sqrt();
        assert!((rms - want).abs() < 1e-3 * want, "{rms} vs {want}");
        assert!((max - h / 4.0).abs() < 1e-3 * h, "{max}");
    }
}
