//! Rigid alignment of two point sets (positions 3 per point): the inverse design's objective
//! ignores rigid motion, and tests and benchmarks compare shapes whose gauges differ.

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
