//! Design JSON through the C ABI: the length `kps_design_to_json` reports (it counts the
//! terminating NUL) can be passed back to `kps_design_from_json` (DESIGN §8: one trailing NUL
//! within the length is accepted), and a syntax error states its position once.

mod common;
use common::abi::last_error;
use kps::ffi::*;
use std::ffi::CString;

#[test]
fn to_json_length_round_trips_and_errors_say_the_position_once() {
    let path = CString::new(
        common::root()
            .join("designs/disk-cross.json")
            .to_str()
            .unwrap(),
    )
    .unwrap();
    let mut d: *mut KpsDesign = std::ptr::null_mut();
    assert_eq!(
        kps_design_from_file(path.as_ptr(), &mut d),
        KpsStatus::KPS_OK
    );
    let mut len = 0usize;
    assert_eq!(
        kps_design_to_json(d, std::ptr::null_mut(), 0, &mut len),
        KpsStatus::KPS_OK
    );
    let mut buf = vec![0u8; len];
    assert_eq!(
        kps_design_to_json(d, buf.as_mut_ptr() as *mut _, len, &mut len),
        KpsStatus::KPS_OK
    );
    assert_eq!(buf[len - 1], 0, "the reported length counts the NUL");
    // Passed back with that length (NUL included): the same design.
    let mut d2: *mut KpsDesign = std::ptr::null_mut();
    assert_eq!(
        kps_design_from_json(buf.as_ptr() as *const _, len, &mut d2),
        KpsStatus::KPS_OK,
        "{}",
        last_error()
    );
    let mut len2 = 0usize;
    assert_eq!(
        kps_design_to_json(d2, std::ptr::null_mut(), 0, &mut len2),
        KpsStatus::KPS_OK
    );
    let mut buf2 = vec![0u8; len2];
    assert_eq!(
        kps_design_to_json(d2, buf2.as_mut_ptr() as *mut _, len2, &mut len2),
        KpsStatus::KPS_OK
    );
    assert_eq!(buf, buf2);
    // Only one NUL is forgiven: two are trailing characters, an error.
    let mut two = buf.clone();
    two.push(0);
    let mut d3: *mut KpsDesign = std::ptr::null_mut();
    assert_eq!(
        kps_design_from_json(two.as_ptr() as *const _, two.len(), &mut d3),
        KpsStatus::KPS_ERROR_PARSE
    );
    let msg = last_error();
    eprintln!("{msg}");
    assert_eq!(
        msg.matches("line").count(),
        1,
        "position stated once: {msg}"
    );
    assert!(msg.contains("trailing characters"), "{msg}");
    assert_eq!(kps_design_free(d), KpsStatus::KPS_OK);
    assert_eq!(kps_design_free(d2), KpsStatus::KPS_OK);
}

/// `text` of bundled disk-cross with its layout and resolution scaled by `s`.
fn scaled_disk_cross(s: f64) -> String {
    let text = std::fs::read_to_string(common::root().join("designs/disk-cross.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    for p in v["control_points"].as_array_mut().unwrap() {
        let (x, y) = (p[0].as_f64().unwrap(), p[1].as_f64().unwrap());
        *p = serde_json::json!([x * s, y * s]);
    }
    for k in ["rod_edge", "membrane_edge"] {
        let e = v["resolution"][k].as_f64().unwrap();
        v["resolution"][k] = serde_json::json!(e * s);
    }
    v.to_string()
}

fn from_json(text: &str) -> (KpsStatus, *mut KpsDesign) {
    let mut d: *mut KpsDesign = std::ptr::null_mut();
    let st = kps_design_from_json(text.as_ptr() as *const _, text.len(), &mut d);
    (st, d)
}

/// Numbers in messages are readable (a tiny edge length printed in full was a 300-digit
/// decimal), and a design drawn in metres (or far too large for millimetres) gets a hint
/// naming the unit in its design report.
#[test]
fn messages_print_numbers_readably_and_hint_at_units() {
    let text = std::fs::read_to_string(common::root().join("designs/disk-cross.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["resolution"]["membrane_edge"] = serde_json::json!(1e-300);
    let (st, _) = from_json(&v.to_string());
    assert_eq!(st, KpsStatus::KPS_ERROR_INVALID_DESIGN);
    let msg = last_error();
    assert!(
        msg.contains("membrane_edge: 1e-300 mm") && msg.len() < 200,
        "{msg}"
    );

    // Drawn in metres (layout and resolution ÷ 1000): the scene builds (the lattice mesh does
    // not refine the triangulation's 1 mm margin, which once hit the mesh limit here), and
    // its report names the unit.
    for (scale, hint) in [(1e-3, "scaling by 1000"), (200.0, "scaling by 0.001")] {
        let (st, d) = from_json(&scaled_disk_cross(scale));
        assert_eq!(st, KpsStatus::KPS_OK, "{}", last_error());
        let mut s: *mut KpsScene = std::ptr::null_mut();
        assert_eq!(
            kps_scene_new(d, &mut s),
            KpsStatus::KPS_OK,
            "{}",
            last_error()
        );
        let w = report_warnings(s);
        assert!(
            w.len() == 1 && w[0].contains("millimetres") && w[0].contains(hint),
            "scale {scale}: {w:?}"
        );
        assert_eq!(kps_scene_free(s), KpsStatus::KPS_OK);
        assert_eq!(kps_design_free(d), KpsStatus::KPS_OK);
    }
    // A design of ordinary size has no warning.
    let (_, d) = from_json(&text);
    let mut s: *mut KpsScene = std::ptr::null_mut();
    assert_eq!(kps_scene_new(d, &mut s), KpsStatus::KPS_OK);
    assert!(report_warnings(s).is_empty());
    assert_eq!(kps_scene_free(s), KpsStatus::KPS_OK);
    assert_eq!(kps_design_free(d), KpsStatus::KPS_OK);
}

/// The `warnings` of a scene's design report (`kps_scene_design_report`, sized by a first
/// call with no buffer).
fn report_warnings(s: *mut KpsScene) -> Vec<String> {
    let mut len = 0usize;
    assert_eq!(
        kps_scene_design_report(s, std::ptr::null_mut(), 0, &mut len),
        KpsStatus::KPS_OK
    );
    let mut buf = vec![0u8; len];
    assert_eq!(
        kps_scene_design_report(s, buf.as_mut_ptr() as *mut _, len, &mut len),
        KpsStatus::KPS_OK
    );
    let report: serde_json::Value =
        serde_json::from_slice(&buf[..len - 1]).expect("the report is JSON");
    report["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_str().unwrap().to_string())
        .collect()
}

/// Control points by index: the count, get and set agree with the parameter vector; a bad
/// index or a non-finite coordinate is refused, naming it, with the design unchanged.
#[test]
fn control_points_by_index() {
    let text = std::fs::read_to_string(common::root().join("designs/disk-cross.json")).unwrap();
    let (st, d) = from_json(&text);
    assert_eq!(st, KpsStatus::KPS_OK);
    let (mut q, mut np) = (0usize, 0usize);
    assert_eq!(kps_design_control_point_count(d, &mut q), KpsStatus::KPS_OK);
    assert_eq!(kps_design_parameter_count(d, &mut np), KpsStatus::KPS_OK);
    assert_eq!(4 * q, np);
    let params = |d: *mut KpsDesign| {
        let mut p = vec![0.0; np];
        assert_eq!(
            kps_design_get_parameters(d, p.as_mut_ptr(), np),
            KpsStatus::KPS_OK
        );
        p
    };
    let p0 = params(d);
    let mut xy = [0.0; 2];
    for i in 0..q {
        assert_eq!(
            kps_design_get_control_point(d, i, xy.as_mut_ptr()),
            KpsStatus::KPS_OK
        );
        assert_eq!(xy, [p0[2 * i], p0[2 * i + 1]]);
    }
    assert_eq!(
        kps_design_set_control_point(d, 1, p0[2] + 0.5, p0[3] - 0.25),
        KpsStatus::KPS_OK,
        "{}",
        last_error()
    );
    let p1 = params(d);
    assert_eq!((p1[2], p1[3]), (p0[2] + 0.5, p0[3] - 0.25));
    assert_eq!(p1[..2], p0[..2]);
    assert_eq!(p1[4..], p0[4..]);
    assert_eq!(
        kps_design_get_control_point(d, q, xy.as_mut_ptr()),
        KpsStatus::KPS_ERROR_INVALID_ARGUMENT
    );
    assert!(last_error().contains(&format!("control point {q} does not exist")));
    assert_eq!(
        kps_design_set_control_point(d, 0, f64::NAN, 0.0),
        KpsStatus::KPS_ERROR_INVALID_ARGUMENT
    );
    assert!(last_error().contains("not finite"));
    assert_eq!(params(d), p1, "a refused call leaves the design unchanged");
    assert_eq!(
        kps_design_get_control_point(d, 0, std::ptr::null_mut()),
        KpsStatus::KPS_ERROR_NULL_ARGUMENT
    );
    assert_eq!(kps_design_free(d), KpsStatus::KPS_OK);
}
