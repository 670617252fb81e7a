//! Design file v1: round trip, every validation error names its JSON path and reason, and
//! the loader's topology (junctions, split pins, pieces) is what docs/DESIGN.md §3 says.

mod common;
use kps::design::{self, topology};
use kps::ErrorKind;

const BASE: &str = r#"{
  "kps": 1, "name": "t",
  "control_points": [[0,0],[100,0],[100,100],[0,100]],
  "widths": {"normal": 0.2, "binormal": 0.4},
  "width_bounds": [0.1, 3.0],
  "rods": [ {"points": [0,1,2,3], "closed": true} ],
  "rod_material": {"young": 3310.0, "poisson": 0.36},
  "membrane": {"stretch": 1.3, "thickness": 0.5,
               "material": {"model": "stvk", "young": 0.0472, "poisson": 0.30}},
  "resolution": {"rod_edge": 4.0, "membrane_edge": 8.0}
}"#;

fn with(edit: impl FnOnce(&mut serde_json::Value)) -> String {
    let mut v: serde_json::Value = serde_json::from_str(BASE).unwrap();
    edit(&mut v);
    v.to_string()
}

fn expect_err(text: &str, kind: ErrorKind, fragments: &[&str]) {
    match design::from_json(text) {
        Ok(_) => panic!("accepted invalid design: {text}"),
        Err(e) => {
            assert_eq!(e.kind, kind, "{}", e.message);
            for f in fragments {
                assert!(
                    e.message.contains(f),
                    "message {:?} lacks {:?}",
                    e.message,
                    f
                );
            }
        }
    }
}

#[test]
fn round_trip_of_every_bundled_design_and_the_base() {
    let mut all = common::bundled();
    all.push(("base".into(), BASE.into()));
    for (name, text) in all {
        let d = design::from_json(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        let j = design::to_json(&d);
        let d2 = design::from_json(&j).unwrap();
        assert_eq!(d, d2, "{name}");
        assert_eq!(j, design::to_json(&d2), "{name}: writing is not idempotent");
    }
}

#[test]
fn round_trip_preserves_awkward_floats_and_per_point_widths() {
    let text = with(|v| {
        v["control_points"][1] = serde_json::json!([100.00000000000001, 1e-300]);
        v["widths"]["normal"] = serde_json::json!([0.2, 0.21, 0.2000000000000001, 0.3]);
    });
    let d = design::from_json(&text).unwrap();
    assert_eq!(d, design::from_json(&design::to_json(&d)).unwrap());
}

#[test]
fn defaults_are_materialized() {
    let d = design::from_json(BASE).unwrap();
    assert!(!d.rods[0].ghost && d.splits.is_empty() && d.anchors.is_empty());
    assert_eq!(d.initial, design::Initial::Up);
    assert_eq!(d.membrane.as_ref().unwrap().bending, 1.0);
}

#[test]
fn syntax_errors_carry_line_and_column() {
    expect_err(
        "{\n  \"kps\": 1,\n  oops\n}",
        ErrorKind::Parse,
        &["line 3", "column"],
    );
    expect_err("", ErrorKind::Parse, &["line 1"]);
}

#[test]
fn duplicate_keys_are_rejected_with_their_path() {
    // serde_json keeps the last of repeated keys; the loader must not (docs/DESIGN.md §3).
    let text = with(|_| {});
    let dup_top = text.replacen("\"name\"", "\"name\": \"first\", \"name\"", 1);
    assert_ne!(dup_top, text);
    expect_err(&dup_top, ErrorKind::InvalidDesign, &["name: duplicate key"]);
    let dup_nested = text.replacen("\"stretch\"", "\"stretch\": 1.1, \"stretch\"", 1);
    assert_ne!(dup_nested, text);
    expect_err(
        &dup_nested,
        ErrorKind::InvalidDesign,
        &["membrane.stretch: duplicate key"],
    );
    let dup_in_array = text.replacen("\"closed\"", "\"closed\": false, \"closed\"", 1);
    assert_ne!(dup_in_array, text);
    expect_err(
        &dup_in_array,
        ErrorKind::InvalidDesign,
        &["rods[0].closed: duplicate key"],
    );
}

#[test]
fn structural_errors_name_the_path() {
    expect_err(
        &with(|v| v["rodz"] = serde_json::json!(1)),
        ErrorKind::InvalidDesign,
        &["rodz", "unknown key"],
    );
    expect_err(
        &with(|v| v["rods"][0]["closd"] = serde_json::json!(true)),
        ErrorKind::InvalidDesign,
        &["rods[0].closd", "unknown key"],
    );
    expect_err(
        &with(|v| v["membrane"]["material"]["yung"] = serde_json::json!(1)),
        ErrorKind::InvalidDesign,
        &["membrane.material.yung"],
    );
    expect_err(
        &with(|v| v["rods"][0]["closed"] = serde_json::json!("yes")),
        ErrorKind::InvalidDesign,
        &["rods[0].closed", "boolean", "a string"],
    );
    expect_err(
        &with(|v| v["control_points"][2] = serde_json::json!("x")),
        ErrorKind::InvalidDesign,
        &["control_points[2]", "array"],
    );
    expect_err(
        &with(|v| {
            v.as_object_mut().unwrap().remove("rod_material");
        }),
        ErrorKind::InvalidDesign,
        &["rod_material", "missing"],
    );
    expect_err(
        &with(|v| {
            v["membrane"].as_object_mut().unwrap().remove("stretch");
        }),
        ErrorKind::InvalidDesign,
        &["membrane.stretch", "missing"],
    );
    expect_err(
        &with(|v| v["kps"] = serde_json::json!(2)),
        ErrorKind::InvalidDesign,
        &["kps", "unsupported format version 2"],
    );
    expect_err(
        &with(|v| v["rods"][0]["points"][2] = serde_json::json!(17)),
        ErrorKind::InvalidDesign,
        &[
            "rods[0].points[2]",
            "control point 17 does not exist (4 control points)",
        ],
    );
    expect_err(
        &with(|v| v["rods"][0]["points"][1] = serde_json::json!(-1)),
        ErrorKind::InvalidDesign,
        &["rods[0].points[1]", "non-negative integer"],
    );
    expect_err(
        &with(|v| v["rods"][0]["points"][1] = serde_json::json!(1.5)),
        ErrorKind::InvalidDesign,
        &["rods[0].points[1]"],
    );
}

#[test]
fn value_errors_name_the_path() {
    expect_err(
        &with(|v| v["widths"]["normal"] = serde_json::json!(-0.2)),
        ErrorKind::InvalidDesign,
        &["widths.normal", "positive"],
    );
    expect_err(
        &with(|v| v["widths"]["binormal"] = serde_json::json!([0.4, 0.4])),
        ErrorKind::InvalidDesign,
        &["widths.binormal", "2 values", "4 control points"],
    );
    expect_err(
        &with(|v| v["widths"]["binormal"] = serde_json::json!([0.4, 0.4, 0.0, 0.4])),
        ErrorKind::InvalidDesign,
        &["widths.binormal[2]", "positive"],
    );
    expect_err(
        &with(|v| v["widths"]["normal"] = serde_json::json!(5.0)),
        ErrorKind::InvalidDesign,
        &["widths.normal", "width_bounds"],
    );
    expect_err(
        &with(|v| v["membrane"]["stretch"] = serde_json::json!(0)),
        ErrorKind::InvalidDesign,
        &["membrane.stretch", "positive"],
    );
    expect_err(
        &with(|v| v["resolution"]["rod_edge"] = serde_json::json!(-1)),
        ErrorKind::InvalidDesign,
        &["resolution.rod_edge", "positive"],
    );
    expect_err(
        &with(|v| v["rod_material"]["poisson"] = serde_json::json!(0.7)),
        ErrorKind::InvalidDesign,
        &["rod_material.poisson"],
    );
    // Numbers beyond f64 are rejected by the JSON reader.
    expect_err(
        &with(|v| v["membrane"]["stretch"] = serde_json::json!(1.0))
            .replace("\"stretch\":1.0", "\"stretch\":1e400"),
        ErrorKind::Parse,
        &["line"],
    );
    expect_err(
        &with(|v| {
            v["membrane"]["material"] =
                serde_json::json!({"model": "stvk", "young": [1.0, 0.5], "poisson": 0.3})
        }),
        ErrorKind::InvalidDesign,
        &["membrane.material.shear", "missing"],
    );
    expect_err(
        &with(|v| v["membrane"]["material"] = serde_json::json!({"model": "foam"})),
        ErrorKind::InvalidDesign,
        &["membrane.material.model", "foam"],
    );
    expect_err(
        &with(|v| v["initial"] = serde_json::json!({"z": [1.0]})),
        ErrorKind::InvalidDesign,
        &["initial.z", "1 values"],
    );
    expect_err(
        &with(|v| v["splits"] = serde_json::json!([1, 1])),
        ErrorKind::InvalidDesign,
        &["splits[1]", "twice"],
    );
    expect_err(
        &with(|v| v["anchors"] = serde_json::json!([{"points": [9]}])),
        ErrorKind::InvalidDesign,
        &["anchors[0].points[0]", "does not exist"],
    );
    expect_err(
        &with(|v| v["anchors"] = serde_json::json!([{"points": [0], "rods": [0]}])),
        ErrorKind::InvalidDesign,
        &["anchors[0]", "exactly one"],
    );
}

#[test]
fn rod_geometry_errors() {
    expect_err(
        &with(|v| v["rods"][0] = serde_json::json!({"points": [0]})),
        ErrorKind::InvalidDesign,
        &["rods[0].points", "at least 2"],
    );
    expect_err(
        &with(|v| v["rods"][0] = serde_json::json!({"points": [0, 1], "closed": true})),
        ErrorKind::InvalidDesign,
        &["rods[0].points", "closed", "at least 3"],
    );
    expect_err(
        &with(|v| v["control_points"][2] = serde_json::json!([100, 0])),
        ErrorKind::InvalidDesign,
        &["rods[0].points[2]", "coincide"],
    );
    // Two diagonals crossing at (50, 50) without a shared control point.
    let crossing = with(|v| {
        v["rods"] = serde_json::json!([{"points": [0, 1, 2, 3], "closed": true}, {"points": [0, 2]}, {"points": [1, 3]}]);
    });
    expect_err(
        &crossing,
        ErrorKind::InvalidDesign,
        &["rods[1] and rods[2] cross at (50.000000, 50.000000)"],
    );
    // A rod that duplicates a segment of another overlaps it (not a crossing).
    let duplicate = with(|v| {
        v["rods"] = serde_json::json!([{"points": [0, 1]}, {"points": [1, 2]}, {"points": [2, 3]},
                                        {"points": [3, 0]}, {"points": [0, 1]}]);
    });
    expect_err(
        &duplicate,
        ErrorKind::InvalidDesign,
        &["rods[0] and rods[4] overlap", "remove the duplicate"],
    );
    // A rod dangling outside the fabric.
    let dangling = with(|v| {
        v["control_points"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!([150, 50]));
        v["rods"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!({"points": [1, 4]}));
    });
    expect_err(
        &dangling,
        ErrorKind::InvalidDesign,
        &["rods[1]", "outside the fabric"],
    );
    // The same rod is fine without fabric.
    let rod_only = with(|v| {
        v["control_points"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!([150, 50]));
        v["rods"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!({"points": [1, 4]}));
        v["membrane"] = serde_json::Value::Null;
    });
    design::from_json(&rod_only).unwrap();
    // A figure-eight closed rod crosses itself.
    let eight = with(|v| {
        v["control_points"] = serde_json::json!([[0, 0], [100, 100], [100, 0], [0, 100]]);
    });
    expect_err(
        &eight,
        ErrorKind::InvalidDesign,
        &["rods[0]", "crosses itself"],
    );
    expect_err(
        &with(|v| v["membrane"]["holes"] = serde_json::json!([[500, 500]])),
        ErrorKind::InvalidDesign,
        &["membrane.holes[0]", "not inside the fabric"],
    );
    expect_err(
        &with(|v| {
            v["control_points"]
                .as_array_mut()
                .unwrap()
                .push(serde_json::json!([5, 5]))
        }),
        ErrorKind::InvalidDesign,
        &["control_points[4]", "not used"],
    );
}

#[test]
fn parameters_round_trip_and_invalid_sets_change_nothing() {
    let d = design::from_json(BASE).unwrap();
    let p = d.parameters();
    assert_eq!(p.len(), d.parameter_count());
    assert_eq!(p[2..4], [100.0, 0.0]);
    assert_eq!(p[8], 0.2);
    assert_eq!(p[12], 0.4);
    let d2 = d.with_parameters(&p).unwrap();
    assert_eq!(d2.parameters(), p);
    let mut bad = p.clone();
    bad[3] = f64::NAN;
    assert!(d
        .with_parameters(&bad)
        .unwrap_err()
        .message
        .contains("parameters[3]"));
    let mut bad = p.clone();
    bad[9] = -1.0;
    assert!(d
        .with_parameters(&bad)
        .unwrap_err()
        .message
        .contains("widths.normal[1]"));
    assert!(d
        .with_parameters(&p[..5])
        .unwrap_err()
        .message
        .contains("expected 16"));
}

#[test]
fn loader_derives_junctions_pins_and_pieces() {
    // Disk with two crossing diameters: X junction at the centre (4 ends), T junctions at the
    // four boundary points (3 ends: the ring is cut there), so 5 junctions.
    let d = common::load("disk-cross");
    let s = topology::Sampling::new(&d, true);
    let n = topology::network(&d, &s);
    assert_eq!(n.junctions.len(), 5);
    let centre = n.junctions.iter().find(|j| j.control_point == 16).unwrap();
    assert_eq!(centre.ends.len(), 4);
    for j in n.junctions.iter().filter(|j| j.control_point != 16) {
        assert_eq!(
            j.ends.len(),
            3,
            "T junction at control point {}",
            j.control_point
        );
    }
    // Ring in 4 pieces, each diameter in 2.
    assert_eq!(n.pieces.len(), 8);
    // Six spokes: one junction of 6 rods.
    let d = common::load("disk-spokes");
    let s = topology::Sampling::new(&d, true);
    let n = topology::network(&d, &s);
    assert_eq!(
        n.junctions
            .iter()
            .find(|j| j.control_point == 12)
            .unwrap()
            .ends
            .len(),
        6
    );
    // Split pin at corner 1: no junction there; ghost diagonal simulated nowhere.
    let d = common::load("square-ghost-split");
    let s = topology::Sampling::new(&d, true);
    let n = topology::network(&d, &s);
    assert_eq!(n.pins, vec![1]);
    assert!(n.junctions.iter().all(|j| j.control_point != 1));
    assert_eq!(n.junctions.len(), 3);
    assert!(n.pieces.iter().all(|p| p.rod != 4));
    // Pieces are contiguous sub-chains whose ends are the junction vertices.
    for j in &n.junctions {
        for &(p, end) in &j.ends {
            let v = &n.pieces[p].vertices;
            let at = if end == topology::End::First {
                v[0]
            } else {
                *v.last().unwrap()
            };
            assert_eq!(at, j.vertex);
        }
    }
}

#[test]
fn sampling_matches_direct_spline_evaluation_at_knots() {
    let d = common::load("disk-cross");
    let s = topology::Sampling::new(&d, true);
    let pos = s.positions(&d.control_points);
    for (i, c) in d.control_points.iter().enumerate() {
        assert_eq!(pos[s.knot_vertex[i].unwrap()], *c);
    }
    // Rod edges are close to rod_edge (counts from arc length): within [0.5, 1.05] × target.
    for ch in &s.chains {
        let n = ch.vertices.len();
        for k in 0..(if ch.closed { n } else { n - 1 }) {
            let (a, b) = (pos[ch.vertices[k]], pos[ch.vertices[(k + 1) % n]]);
            let l = (a[0] - b[0]).hypot(a[1] - b[1]);
            assert!(
                l <= 1.05 * d.resolution.rod_edge && l >= 0.5 * d.resolution.rod_edge,
                "edge {l}"
            );
        }
    }
}

/// The fabric size limit (≈ 35 KB of solver memory per fabric vertex, so 400 000 vertices ≈ 14
/// GB): the loader estimates the vertex count of the 100 × 100 mm base as half the layout
/// box area over the area of an equilateral triangle of side `membrane_edge`, 10⁴ / (2 ·
/// (√3/4) h²), and rejects the design up front above `MAX_FABRIC_VERTICES`, naming the field.
#[test]
fn fabric_size_limit_rejects_memory_exhausting_resolutions_up_front() {
    assert_eq!(design::MAX_FABRIC_VERTICES, 400_000);
    let estimate = |h: f64| 1e4 / (2.0 * 0.25 * 3f64.sqrt() * h * h);
    // h = 0.17 mm: ≈ 399 500 estimated vertices (accepted); 0.169 mm: ≈ 404 000 (rejected).
    let (ok_h, bad_h) = (0.17, 0.169);
    assert!(estimate(ok_h) < 400_000.0 && estimate(bad_h) > 400_000.0);
    let at = |h: f64| {
        with(|v| {
            v["resolution"] = serde_json::json!({"rod_edge": 4.0, "membrane_edge": h});
        })
    };
    design::from_json(&at(ok_h)).unwrap();
    expect_err(
        &at(bad_h),
        ErrorKind::InvalidDesign,
        &[
            "resolution.membrane_edge",
            "fabric vertices",
            "limit of 400000",
        ],
    );
}
