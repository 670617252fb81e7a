//! Design report (paper §5.1 guidance; issue 8): the most compressed rods and the sagging
//! fabric regions of the current state, each with suggested actions, as JSON.
//!
//! - A rod is *compressed* when its length-weighted mean strain is negative; the report lists
//!   up to `MAX_RODS_LISTED`, most compressed first. Suggestions: make it a ghost rod (rod
//!   removal relaxes compression in the incident rods, Fig. 4) and split it at the control
//!   point nearest its most compressed edge (rod splitting, Fig. 6).
//! - A fabric triangle *sags* when its minimum principal stretch λ_min (relative to the rest
//!   = layout / s) is below 1: the fabric is slack in some direction and wrinkles (Fig. 2-iii).
//!   Sagging triangles sharing an edge form a region. λ scales with s at a fixed shape, so
//!   the suggested stretch is s / λ_min of the region plus 2 % (to be applied with width
//!   compensation, `kps_scene_compensate_stretch`).
//! - *Other stable states* (null until `kps_scene_find_states` searched the current state):
//!   the probes that came back and their spread, and each other state's energy and distance;
//!   a state of lower energy than the current one comes with the suggestion to adopt it.

use super::fields;
use crate::scene::Scene;
use serde_json::{json, Value};

/// Most compressed rods listed in the report.
const MAX_RODS_LISTED: usize = 8;

/// The report as a JSON document (see the module doc for its meaning).
pub fn design_report(scene: &Scene) -> String {
    let strains = fields::rod_strains(scene);
    let mut compressed: Vec<(usize, fields::RodStrain)> = strains
        .iter()
        .enumerate()
        .filter_map(|(r, s)| s.filter(|s| s.mean < 0.0).map(|s| (r, s)))
        .collect();
    compressed.sort_by(|a, b| a.1.mean.total_cmp(&b.1.mean).then(a.0.cmp(&b.0)));
    let rods: Vec<Value> = compressed
        .iter()
        .take(MAX_RODS_LISTED)
        .map(|(r, s)| {
            let at = scene.layout[s.min_vertex];
            let mut actions = vec![json!({"action": "ghost_rod", "rod": r})];
            if let Some(c) = nearest_rod_point(scene, *r, at) {
                actions.push(json!({"action": "split_rod", "rod": r, "control_point": c}));
            }
            json!({
                "rod": r,
                "mean_strain": s.mean,
                "min_strain": s.min,
                "max_strain": s.max,
                "most_compressed_at": at,
                "suggestions": actions,
            })
        })
        .collect();
    let stretch = scene.design.membrane.as_ref().map(|m| m.stretch);
    let regions: Vec<Value> = sagging_regions(scene)
        .iter()
        .map(|g| {
            let mut v = json!({
                "triangles": g.triangles,
                "area_mm2": g.area,
                "centroid": g.centroid,
                "min_stretch": g.min_stretch,
            });
            if let Some(s) = stretch {
                v["suggestions"] = json!([{
                    "action": "increase_stretch",
                    "stretch": s / g.min_stretch * 1.02,
                    "with": "width compensation (kps_scene_compensate_stretch)",
                }]);
            }
            v
        })
        .collect();
    // Other stable states, when `kps_scene_find_states` searched since the last change.
    let states = scene.state_search().map(|rep| {
        let list: Vec<Value> = scene
            .found_states()
            .iter()
            .enumerate()
            .map(|(i, f)| {
                let mut v = json!({
                    "index": i,
                    "energy": f.energy,
                    "rms_mm": f.rms,
                    "max_mm": f.max,
                    "hits": f.hits,
                });
                if f.energy < rep.current_energy {
                    v["suggestions"] = json!([{"action": "adopt_state", "index": i,
                        "why": "lower energy than the current state"}]);
                }
                v
            })
            .collect();
        json!({
            "probes": rep.probes,
            "back_to_current": rep.current,
            "spread_mm": rep.current_spread,
            "current_energy": rep.current_energy,
            "states": list,
        })
    });
    let r = scene.last_report.as_ref();
    let doc = json!({
        "design": scene.design.name,
        "stretch": stretch,
        "state": {
            "at_equilibrium": scene.at_equilibrium,
            "residual": r.map(|r| r.residual),
            "stable": r.map(|r| r.stable),
        },
        "compressed_rods": compressed.len(),
        "most_compressed_rods": rods,
        "sagging_regions": regions,
        "other_stable_states": states,
        "warnings": crate::design::units_warning(&scene.design).into_iter().collect::<Vec<_>>(),
    });
    serde_json::to_string_pretty(&doc).expect("a JSON value serializes")
}

/// The control point of rod `r` nearest to layout point `at` where a split is possible (any
/// of its points; the loader cuts the rod there).
fn nearest_rod_point(scene: &Scene, r: usize, at: [f64; 2]) -> Option<usize> {
    let q = &scene.design.control_points;
    scene.design.rods[r]
        .points
        .iter()
        .copied()
        .min_by(|&a, &b| {
            let d = |c: usize| (q[c][0] - at[0]).hypot(q[c][1] - at[1]);
            d(a).total_cmp(&d(b)).then(a.cmp(&b))
        })
}

/// One connected set of sagging triangles.
#[derive(Clone, Debug, PartialEq)]
pub struct SagRegion {
    pub triangles: usize,
    /// Rest-layout area (mm², of the layout triangles).
    pub area: f64,
    /// Area-weighted layout centroid.
    pub centroid: [f64; 2],
    pub min_stretch: f64,
}

/// Connected regions (shared edges) of triangles with λ_min < 1, largest area first.
pub fn sagging_regions(scene: &Scene) -> Vec<SagRegion> {
    let st = fields::triangle_stretches(&scene.model, &scene.positions);
    let tris = scene.triangles();
    if st.len() != tris.len() {
        return Vec::new();
    }
    let sag: Vec<bool> = st.iter().map(|s| s.1 < 1.0).collect();
    // Edge → triangles, for the flood fill.
    let mut edges: Vec<((usize, usize), usize)> = Vec::new();
    for (t, tri) in tris.iter().enumerate() {
        if sag[t] {
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                edges.push(((a.min(b), a.max(b)), t));
            }
        }
    }
    edges.sort_unstable();
    let mut nbr: Vec<Vec<usize>> = vec![Vec::new(); tris.len()];
    for w in edges.windows(2) {
        if w[0].0 == w[1].0 {
            nbr[w[0].1].push(w[1].1);
            nbr[w[1].1].push(w[0].1);
        }
    }
    let mut seen = vec![false; tris.len()];
    let mut out = Vec::new();
    for t0 in 0..tris.len() {
        if !sag[t0] || seen[t0] {
            continue;
        }
        let mut g = SagRegion {
            triangles: 0,
            area: 0.0,
            centroid: [0.0; 2],
            min_stretch: f64::INFINITY,
        };
        let mut stack = vec![t0];
        seen[t0] = true;
        while let Some(t) = stack.pop() {
            let a = crate::mesh::signed_area(&scene.layout, &tris[t]).abs();
            let c = tris[t].iter().fold([0.0; 2], |c, &v| {
                [
                    c[0] + scene.layout[v][0] / 3.0,
                    c[1] + scene.layout[v][1] / 3.0,
                ]
            });
            g.triangles += 1;
            g.area += a;
            g.centroid = [g.centroid[0] + a * c[0], g.centroid[1] + a * c[1]];
            g.min_stretch = g.min_stretch.min(st[t].1);
            for &u in &nbr[t] {
                if !seen[u] {
                    seen[u] = true;
                    stack.push(u);
                }
            }
        }
        g.centroid = [g.centroid[0] / g.area, g.centroid[1] / g.area];
        out.push(g);
    }
    out.sort_by(|a, b| b.area.total_cmp(&a.area));
    out
}
