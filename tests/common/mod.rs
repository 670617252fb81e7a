#![allow(dead_code)]
use std::path::PathBuf;

pub mod abi;
pub mod cdylib;
pub mod process;
pub mod rng;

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
    kps::align::aligned(x, t)
}

/// The iterates of a history run that stand: all but the watchdog iterates (those after a
/// watchdog step, `NewtonSettings::watchdog`), whose energy may exceed the point before;
/// along these the energy never increases (the iterate after a watchdog iterate is again
/// below the point the watchdog step left).
#[allow(dead_code)]
pub fn standing(
    part: &[kps::solve::newton::IterationRecord],
) -> Vec<&kps::solve::newton::IterationRecord> {
    part.iter()
        .enumerate()
        .filter(|(k, _)| *k == 0 || part[k - 1].kind != kps::solve::newton::StepKind::Watchdog)
        .map(|(_, r)| r)
        .collect()
}

/// RMS distance between point sets `a` and `b` after the best rigid motion of `b` (Horn 1987,
/// independent of the library's SVD-based alignment:
/// the optimal rotation is the unit quaternion of the largest eigenvalue of a 4×4 symmetric
/// matrix built from the cross-covariance).
pub fn aligned_rms(a: &[nalgebra::Vector3<f64>], b: &[nalgebra::Vector3<f64>]) -> f64 {
    let n = a.len() as f64;
    let ca = a.iter().sum::<nalgebra::Vector3<f64>>() / n;
    let cb = b.iter().sum::<nalgebra::Vector3<f64>>() / n;
    let mut m = nalgebra::Matrix3::zeros();
    for (p, q) in a.iter().zip(b) {
        m += (q - cb) * (p - ca).transpose();
    }
    let (sxx, sxy, sxz) = (m[(0, 0)], m[(0, 1)], m[(0, 2)]);
    let (syx, syy, syz) = (m[(1, 0)], m[(1, 1)], m[(1, 2)]);
    let (szx, szy, szz) = (m[(2, 0)], m[(2, 1)], m[(2, 2)]);
    let k = nalgebra::Matrix4::new(
        sxx + syy + szz,
        syz - szy,
        szx - sxz,
        sxy - syx,
        syz - szy,
        sxx - syy - szz,
        sxy + syx,
        szx + sxz,
        szx - sxz,
        sxy + syx,
        -sxx + syy - szz,
        syz + szy,
        sxy - syx,
        szx + sxz,
        syz + szy,
        -sxx - syy + szz,
    );
    let e = nalgebra::SymmetricEigen::new(k);
    let i = e.eigenvalues.imax();
    let q = e.eigenvectors.column(i);
    let r = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        q[0], q[1], q[2], q[3],
    ));
    let sum: f64 = a
        .iter()
        .zip(b)
        .map(|(p, q)| ((r * (q - cb)) - (p - ca)).norm_squared())
        .sum();
    (sum / n).sqrt()
}
