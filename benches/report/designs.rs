//! Procedural designs for the benchmark: the paper's Table 1 sizes and a resolution ladder.

use kps::design::topology::Sampling;
use kps::mesh::{self, MeshSettings};
use kps::Design;
use serde_json::{json, Value};
use std::f64::consts::PI;

/// One row of the paper's Table 1: name, control points, rod nodes, membrane nodes, statics (ms),
/// target (ms), result (s).
pub struct PaperRow {
    pub name: &'static str,
    pub control_points: usize,
    pub rod_nodes: usize,
    pub membrane_nodes: usize,
    pub statics_ms: f64,
    pub target_ms: f64,
    pub result_s: f64,
}

pub const TABLE1: [PaperRow; 4] = [
    PaperRow {
        name: "car",
        control_points: 81,
        rod_nodes: 3292,
        membrane_nodes: 4803,
        statics_ms: 746.0,
        target_ms: 140.0,
        result_s: 7.28,
    },
    PaperRow {
        name: "mask",
        control_points: 72,
        rod_nodes: 2417,
        membrane_nodes: 3223,
        statics_ms: 602.0,
        target_ms: 146.0,
        result_s: 8.10,
    },
    PaperRow {
        name: "flower",
        control_points: 52,
        rod_nodes: 1127,
        membrane_nodes: 2172,
        statics_ms: 418.0,
        target_ms: 46.0,
        result_s: 4.32,
    },
    PaperRow {
        name: "butterfly",
        control_points: 50,
        rod_nodes: 2351,
        membrane_nodes: 2505,
        statics_ms: 226.0,
        target_ms: 42.0,
        result_s: 6.22,
    },
];

fn base(
    name: &str,
    pts: &[[f64; 2]],
    rods: Vec<Value>,
    rod_edge: f64,
    membrane_edge: f64,
) -> Value {
    json!({
        "kps": 1, "name": name,
        "control_points": pts,
        "widths": {"normal": 0.6, "binormal": 3.0}, "width_bounds": [0.1, 5.0],
        "rods": rods, "splits": [],
        "rod_material": {"young": 3310.0, "poisson": 0.36},
        "membrane": {"stretch": 1.3, "thickness": 0.5,
                     "material": {"model": "stvk", "young": 0.0472, "poisson": 0.30},
                     "bending": 1.0, "holes": []},
        "resolution": {"rod_edge": rod_edge, "membrane_edge": membrane_edge},
        "anchors": [], "constraints": [], "initial": {"buckle": "up"}
    })
}

/// A Table-1-sized design: a wavy outer loop of n control points, an inner loop of m, and m
/// radial spokes between them (every spoke end a T junction), Q = n + m.
pub fn ring_network(
    name: &str,
    q: usize,
    lobes: usize,
    rod_edge: f64,
    membrane_edge: f64,
) -> Value {
    ring_network_sized(name, q, lobes, (150.0, 70.0), rod_edge, membrane_edge)
}

/// A Fig. 3-style disk: a 60 mm boundary circle (16 points), a 30 mm inner ring (8 points)
/// and 8 spokes.
pub fn disk_ring() -> Value {
    ring_network_sized("disk-ring", 24, 0, (60.0, 30.0), 2.0, 4.0)
}

fn ring_network_sized(
    name: &str,
    q: usize,
    lobes: usize,
    (big, small): (f64, f64),
    rod_edge: f64,
    membrane_edge: f64,
) -> Value {
    let m = q / 3;
    let n = q - m;
    let mut pts = Vec::new();
    for k in 0..n {
        let t = 2.0 * PI * k as f64 / n as f64;
        let r = big * (1.0 + 0.12 * (lobes as f64 * t).cos());
        pts.push([r * t.cos(), r * t.sin()]);
    }
    for k in 0..m {
        let t = 2.0 * PI * k as f64 / m as f64;
        let r = small * (1.0 + 0.08 * (lobes as f64 * t).cos());
        pts.push([r * t.cos(), r * t.sin()]);
    }
    let pts: Vec<[f64; 2]> = pts
        .iter()
        .map(|p| [(p[0] * 1e6).round() / 1e6, (p[1] * 1e6).round() / 1e6])
        .collect();
    let mut rods = vec![
        json!({"points": (0..n).collect::<Vec<_>>(), "closed": true}),
        json!({"points": (n..n + m).collect::<Vec<_>>(), "closed": true}),
    ];
    for k in 0..m {
        // Outer point at the same angle (n is a multiple of m up to rounding).
        let j = ((k as f64) * n as f64 / m as f64).round() as usize % n;
        rods.push(json!({"points": [n + k, j]}));
    }
    base(name, &pts, rods, rod_edge, membrane_edge)
}

pub fn parse(v: &Value) -> Design {
    kps::design::from_json(&v.to_string()).expect("generated design is valid")
}

fn set_res(v: &mut Value, rod: f64, mem: f64) {
    v["resolution"] = json!({"rod_edge": rod, "membrane_edge": mem});
}

/// Rod vertices and total mesh vertices of a design (sampling and meshing only).
pub fn counts(v: &Value) -> (usize, usize) {
    let d = parse(v);
    let mut s = Sampling::new(&d, true);
    let m = mesh::build(&d, &mut s, &MeshSettings::default()).expect("mesh");
    (s.rows.len(), m.vertex_count())
}

/// Tune rod_edge (bisection on the log) to the rod-node target, then membrane_edge to the
/// total-vertex target rod nodes + membrane nodes (the paper's membrane nodes read as the fabric
/// vertices not on rods: a conforming 25° mesh of these networks cannot have fewer vertices
/// than ≈ 3× its rod nodes, so the paper's counts cannot include the rod nodes).
pub fn tuned(row: &PaperRow, lobes: usize) -> Value {
    let mut v = ring_network(row.name, row.control_points, lobes, 2.0, 8.0);
    let (mut lo, mut hi) = (0.05f64, 20.0f64);
    for _ in 0..30 {
        let mid = (lo * hi).sqrt();
        let d = parse(&{
            let mut w = v.clone();
            set_res(&mut w, mid, 1e3);
            w
        });
        let n = Sampling::new(&d, true).rows.len();
        if n > row.rod_nodes {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let rod = (lo * hi).sqrt();
    let (mut lo, mut hi) = (0.5 * rod, 60.0 * rod);
    for _ in 0..18 {
        let mid = (lo * hi).sqrt();
        let mut w = v.clone();
        set_res(&mut w, rod, mid);
        let (_, nv) = counts(&w);
        if nv > row.rod_nodes + row.membrane_nodes {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    set_res(&mut v, rod, (lo * hi).sqrt());
    v
}

/// The pinned-pinned elastica of the junction-accuracy tests (tests/junction_accuracy.rs):
/// L = 100 mm, w_n × w_b = 0.3 × 1.5 mm PLA, chord 70 mm (midspan δ = 31.431261 mm). `cut`
/// makes it two rods meeting in a rigid junction at midspan (same sampling).
pub fn elastica(cut: bool, rod_edge: f64) -> Value {
    let rods = if cut {
        json!([{ "points": [0, 1] }, { "points": [1, 2] }])
    } else {
        json!([{ "points": [0, 1, 2] }])
    };
    json!({
        "kps": 1,
        "name": if cut { "elastica-junction" } else { "elastica" },
        "control_points": [[0.0, 0.0], [50.0, 0.0], [100.0, 0.0]],
        "widths": { "normal": 0.3, "binormal": 1.5 },
        "width_bounds": [0.1, 5.0],
        "rods": rods,
        "rod_material": { "young": 3310.0, "poisson": 0.36 },
        "membrane": null,
        "resolution": { "rod_edge": rod_edge, "membrane_edge": 2.0 * rod_edge },
        "anchors": [{ "points": [0] }, { "points": [2], "offset": [-30.0, 0.0, 0.0] }],
        "initial": { "buckle": "up" }
    })
}

/// Exact midspan deflection of [`elastica`] (mm): δ = L k/K(k) with 2E(k)/K(k) − 1 = 0.7.
pub const ELASTICA_DELTA: f64 = 31.431261296;
