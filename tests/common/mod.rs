#![allow(dead_code)]
use std::path::PathBuf;

pub mod abi;
pub mod cdylib;
pub mod process;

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
