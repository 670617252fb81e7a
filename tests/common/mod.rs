#![allow(dead_code)]
use std::path::PathBuf;

pub mod cdylib;

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// All bundled designs: (file stem, JSON text).
pub fn bundled() -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = std::fs::read_dir(root().join("designs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().map(|x| x == "json").unwrap_or(false))
        .map(|p| {
            (
                p.file_stem().unwrap().to_string_lossy().into_owned(),
                std::fs::read_to_string(&p).unwrap(),
            )
        })
        .collect();
    out.sort();
    out
}

pub fn load(name: &str) -> kps::Design {
    let text =
        std::fs::read_to_string(root().join("designs").join(format!("{name}.json"))).unwrap();
    kps::design::from_json(&text).unwrap()
}

/// `x` rigidly aligned onto `t` (Kabsch; both 3 per point).
pub fn aligned(x: &[f64], t: &[f64]) -> Vec<f64> {
    use nalgebra::{Matrix3, Vector3};
    let n = x.len() / 3;
    let pt = |a: &[f64], i: usize| Vector3::new(a[3 * i], a[3 * i + 1], a[3 * i + 2]);
    let ca = (0..n).map(|i| pt(x, i)).sum::<Vector3<f64>>() / n as f64;
    let cb = (0..n).map(|i| pt(t, i)).sum::<Vector3<f64>>() / n as f64;
    let mut h = Matrix3::zeros();
    for i in 0..n {
        h += (pt(x, i) - ca) * (pt(t, i) - cb).transpose();
    }
    let svd = h.svd(true, true);
    let (u, vt) = (svd.u.unwrap(), svd.v_t.unwrap());
    let mut d = Matrix3::identity();
    if (vt.transpose() * u.transpose()).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    let r = vt.transpose() * d * u.transpose();
    (0..n)
        .flat_map(|i| {
            let y = r * (pt(x, i) - ca) + cb;
            [y.x, y.y, y.z]
        })
        .collect()
}
