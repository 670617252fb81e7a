//! The hard-case suite (issue 4): designs that stress the solver, shared by tests/hard_cases.rs
//! (which asserts their outcomes) and the benchmark report (which records their histories).

#![allow(dead_code)]
use kps::Design;
use serde_json::{json, Value};
use std::f64::consts::PI;

/// What a case must end with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Expect {
    /// Converged and stable.
    Stable,
    /// Stable, or KPS_ERROR_NOT_CONVERGED with the last good state and a message.
    StableOrNotConverged,
}

pub struct Case {
    pub name: &'static str,
    pub why: &'static str,
    pub design: Design,
    pub max_iterations: u32,
    pub expect: Expect,
}

fn root() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn bundled(name: &str) -> Value {
    let p = root().join("designs").join(format!("{name}.json"));
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

pub fn parse(v: &Value) -> Design {
    kps::design::from_json(&v.to_string()).unwrap_or_else(|e| panic!("hard case design: {e}"))
}

/// Euler-Plateau ring (R 50 mm, in-plane stiffness a, tension film σ = ratio · 3a/R³; docs/DESIGN.md
/// §9): out-of-plane stiffness 9× the in-plane one so the in-plane mode comes first.
pub fn euler_plateau(ratio: f64) -> Value {
    let (r, wn, wb, e): (f64, f64, f64, f64) = (50.0, 3.0, 1.0, 3310.0);
    let a = e * wn * wb.powi(3) / 12.0;
    let sigma = ratio * 3.0 * a / r.powi(3);
    let pts: Vec<[f64; 2]> = (0..16)
        .map(|k| {
            let t = 2.0 * PI * k as f64 / 16.0;
            [r * t.cos(), r * t.sin()]
        })
        .collect();
    json!({"kps": 1, "name": format!("euler-plateau-{ratio}"), "control_points": pts,
        "widths": {"normal": wn, "binormal": wb}, "width_bounds": [0.1, 5.0],
        "rods": [{"points": (0..16).collect::<Vec<_>>(), "closed": true}],
        "rod_material": {"young": e, "poisson": 0.36},
        "membrane": {"stretch": 1.0, "material": {"model": "tension", "tension": sigma}, "bending": 0.0},
        "resolution": {"rod_edge": 2.0, "membrane_edge": 5.0}})
}

/// A rod-only cross whose two free ends are carried 120° around the other rod's axis by
/// anchor offsets: the junction must rotate beyond 90°.
pub fn twisted_cross() -> Value {
    let t = 120f64.to_radians();
    let (c, s) = (t.cos(), t.sin());
    json!({"kps": 1, "name": "twisted-cross",
        "control_points": [[-50.0, 0.0], [0.0, 0.0], [50.0, 0.0], [0.0, -30.0], [0.0, 30.0]],
        "widths": {"normal": 1.0, "binormal": 1.5}, "width_bounds": [0.1, 5.0],
        "rods": [{"points": [0, 1, 2]}, {"points": [3, 1, 4]}],
        "rod_material": {"young": 3310.0, "poisson": 0.36},
        "membrane": null,
        "resolution": {"rod_edge": 2.0, "membrane_edge": 4.0},
        "anchors": [{"points": [0]}, {"points": [2]},
                    {"points": [3], "offset": [0.0, -30.0 * c + 30.0, -30.0 * s]},
                    {"points": [4], "offset": [0.0, 30.0 * c - 30.0, 30.0 * s]}]})
}

fn with(mut v: Value, f: impl FnOnce(&mut Value)) -> Value {
    f(&mut v);
    v
}

pub fn cases() -> Vec<Case> {
    let c = |name, why, v: Value, max_iterations, expect| Case {
        name,
        why,
        design: parse(&v),
        max_iterations,
        expect,
    };
    use Expect::*;
    vec![
        c(
            "flat-symmetric-start",
            "square frame from the exactly symmetric flat layout (a saddle; g_z = 0)",
            bundled("square-frame"),
            500,
            Stable,
        ),
        c(
            "flat-symmetric-start-down",
            "the same with `initial: down`",
            with(bundled("square-frame"), |v| {
                v["initial"] = json!({"buckle": "down"})
            }),
            500,
            Stable,
        ),
        c(
            "ring-0.99-critical",
            "Euler-Plateau ring at σR³/a = 0.99·3: must stay circular and stable",
            euler_plateau(0.99),
            500,
            Stable,
        ),
        c(
            "ring-1.01-critical",
            "Euler-Plateau ring at σR³/a = 1.01·3 (buckles in-plane)",
            euler_plateau(1.01),
            300,
            StableOrNotConverged,
        ),
        c(
            "high-stretch-thin-rods",
            "s = 2.0 with w_n = 0.1 mm rods",
            with(bundled("disk-cross"), |v| {
                v["membrane"]["stretch"] = json!(2.0);
                v["widths"]["normal"] = json!(0.1);
            }),
            300,
            StableOrNotConverged,
        ),
        c(
            "low-stretch-sagging",
            "s = 1.02: the fabric barely pulls and sags",
            with(bundled("disk-cross"), |v| {
                v["membrane"]["stretch"] = json!(1.02)
            }),
            300,
            StableOrNotConverged,
        ),
        c(
            "stiffness-contrast-1e7",
            "rod E / fabric E = 1e7",
            with(bundled("disk-cross"), |v| {
                v["membrane"]["material"]["young"] = json!(3310.0e-7)
            }),
            300,
            StableOrNotConverged,
        ),
        c(
            "six-rod-junction",
            "disk-spokes: one junction joining 6 rod ends",
            bundled("disk-spokes"),
            300,
            StableOrNotConverged,
        ),
        c(
            "t-and-x-junctions",
            "disk-cross: an X junction and four T junctions",
            bundled("disk-cross"),
            500,
            Stable,
        ),
        c(
            "split-pins",
            "square with a ghost diagonal and a moment-free split corner",
            bundled("square-ghost-split"),
            500,
            StableOrNotConverged,
        ),
        c(
            "junction-rotation-120deg",
            "rod-only cross, free ends carried 120° around the other rod",
            twisted_cross(),
            500,
            Stable,
        ),
        c(
            "fine-mesh-50k",
            "square frame meshed with ≥ 50k vertices (iteration-capped)",
            with(bundled("square-frame"), |v| {
                v["resolution"] = json!({"rod_edge": 0.35, "membrane_edge": 0.7})
            }),
            6,
            StableOrNotConverged,
        ),
        c(
            "slack-fabric-fig2",
            "the paper's Fig. 2 square frame with thin rods (0.2 × 0.4 mm): the fabric goes slack",
            bundled("square-frame-fig2"),
            1000,
            Stable,
        ),
        c(
            "multi-part-composite",
            "two disconnected disks in one scene",
            bundled("two-disks"),
            500,
            Stable,
        ),
    ]
}
