//! Other stable states through the C ABI (`kps_scene_find_states`, `kps_scene_found_state`,
//! `kps_scene_adopt_state`): each reported state must be what the test measures itself after
//! adopting it — an equilibrium (a re-solve takes no iteration), stable, with the reported
//! energy, at the reported distance (the test's own rigid alignment: Horn's quaternion
//! method, independent of the library's SVD-based one).

mod common;
use common::abi::{last_error, scene, CScene};
use common::aligned_rms;
use kps::ffi::*;
use nalgebra::Vector3;

/// The design report (`kps_scene_design_report`) parsed.
fn design_report(s: &CScene) -> serde_json::Value {
    let mut len = 0usize;
    assert_eq!(
        kps_scene_design_report(s.0, std::ptr::null_mut(), 0, &mut len),
        KpsStatus::KPS_OK
    );
    let mut buf = vec![0u8; len];
    assert_eq!(
        kps_scene_design_report(s.0, buf.as_mut_ptr() as *mut _, len, &mut len),
        KpsStatus::KPS_OK
    );
    serde_json::from_slice(&buf[..len - 1]).unwrap()
}

fn options(probes: u32) -> KpsStateSearchOptions {
    let mut o = std::mem::MaybeUninit::<KpsStateSearchOptions>::uninit();
    assert_eq!(
        kps_state_search_options_default(o.as_mut_ptr()),
        KpsStatus::KPS_OK
    );
    // SAFETY: initialized by kps_state_search_options_default.
    let mut o = unsafe { o.assume_init() };
    o.probes = probes;
    o
}

fn found(s: &CScene, i: u32) -> KpsFoundState {
    let mut f = KpsFoundState::default();
    assert_eq!(kps_scene_found_state(s.0, i, &mut f), KpsStatus::KPS_OK);
    f
}

/// Control-point positions (reported) of `s`.
fn control_points(s: &CScene, n: usize) -> Vec<Vector3<f64>> {
    let x = s.positions();
    (0..n).map(|i| x[s.cp_vertex(i)]).collect()
}

/// Fig. 2's frame has thin rods that snap between states: a control point moved by 1e-6 mm
/// deploys it to another stable state (docs/DESIGN.md §5). Two probes must find at least one
/// other state, and every reported state must check out when adopted.
#[test]
fn found_states_are_stable_equilibria_at_the_reported_energy_and_distance() {
    let d = common::load("square-frame-fig2");
    let n = d.control_points.len();
    let s = scene(&d);
    let base = s.solve();
    let x0 = control_points(&s, n);
    let p0 = s.positions();
    assert!(design_report(&s)["other_stable_states"].is_null());
    let o = options(2);
    let mut rep = KpsStateSearchReport::default();
    assert_eq!(
        kps_scene_find_states(s.0, &o, &mut rep),
        KpsStatus::KPS_OK,
        "{}",
        last_error()
    );
    assert_eq!(rep.probes, 2);
    assert!(rep.states >= 1, "Fig. 2's frame must show another state");
    assert!(rep.solved >= rep.current + rep.states);
    // The scene is left where it was.
    assert!(s.positions() == p0);
    let again = s.solve();
    assert_eq!(again.iterations, 0);
    assert!((rep.current_energy - base.energy).abs() <= 1e-12 * base.energy.abs());
    // The design report lists the same states; a lower energy comes with `adopt_state`.
    let dr = design_report(&s);
    let listed = dr["other_stable_states"]["states"].as_array().unwrap();
    assert_eq!(listed.len(), rep.states as usize);
    for (i, v) in listed.iter().enumerate() {
        let f = found(&s, i as u32);
        assert_eq!(v["energy"].as_f64().unwrap(), f.energy);
        assert_eq!(v["rms_mm"].as_f64().unwrap(), f.rms);
        let adopt = v["suggestions"][0]["action"] == "adopt_state";
        assert_eq!(adopt, f.energy < rep.current_energy, "{v}");
    }
    for i in 0..rep.states {
        let f = found(&s, i);
        assert!(
            f.rms > o.distinct
                && (f.energy - base.energy).abs() > o.same_energy * base.energy.abs(),
            "state {i} must be distinct: {f:?}"
        );
        assert!(f.max >= f.rms && f.min_eigenvalue > 0.0 && f.hits >= 1);
        assert_eq!(kps_scene_adopt_state(s.0, i), KpsStatus::KPS_OK);
        // An equilibrium: the re-solve takes no iteration, is stable, has the reported energy.
        let r = s.solve();
        assert_eq!(r.iterations, 0, "state {i}");
        // The energy the solve reports is assembled the same way: equal to round-off.
        assert!(
            (r.energy - f.energy).abs() <= 1e-12 * f.energy.abs(),
            "state {i}: energy {} reported {}",
            r.energy,
            f.energy
        );
        // The distance, measured by the test on the reported positions. Reported positions
        // are the state in the output frame (a rigid motion of the solver's), so after
        // alignment they agree with the library's to round-off of the alignment (≪ 1e-9 mm).
        let xi = control_points(&s, n);
        let rms = aligned_rms(&x0, &xi);
        assert!(
            (rms - f.rms).abs() <= 1e-6 * f.rms.max(1.0),
            "state {i}: rms {rms} reported {}",
            f.rms
        );
        // The replaced state took its place: adopting it again goes back, bit for bit.
        let back = found(&s, i);
        assert!((back.energy - base.energy).abs() <= 1e-12 * base.energy.abs());
        assert!((back.rms - f.rms).abs() <= 1e-9 * f.rms.max(1.0));
        assert_eq!(kps_scene_adopt_state(s.0, i), KpsStatus::KPS_OK);
        assert!(
            s.positions() == p0,
            "state {i}: adopting again must go back"
        );
    }
    // A change of the state clears the list and the report's entry.
    s.set_design(&d);
    assert!(design_report(&s)["other_stable_states"].is_null());
    let mut f = KpsFoundState::default();
    assert_eq!(
        kps_scene_found_state(s.0, 0, &mut f),
        KpsStatus::KPS_ERROR_INVALID_ARGUMENT
    );
}

#[test]
fn bad_state_search_input_names_the_argument() {
    let d = common::load("elastica");
    let s = scene(&d);
    let mut rep = KpsStateSearchReport::default();
    // Not at an equilibrium yet.
    assert_eq!(
        kps_scene_find_states(s.0, std::ptr::null(), &mut rep),
        KpsStatus::KPS_ERROR_NOT_CONVERGED
    );
    assert!(last_error().contains("solve it first"), "{}", last_error());
    s.solve();
    for (field, o) in [
        (
            "probes",
            KpsStateSearchOptions {
                probes: 0,
                ..options(1)
            },
        ),
        (
            "perturbation",
            KpsStateSearchOptions {
                perturbation: f64::NAN,
                ..options(1)
            },
        ),
        (
            "distinct",
            KpsStateSearchOptions {
                distinct: -1.0,
                ..options(1)
            },
        ),
        (
            "same_energy",
            KpsStateSearchOptions {
                same_energy: f64::INFINITY,
                ..options(1)
            },
        ),
    ] {
        assert_eq!(
            kps_scene_find_states(s.0, &o, &mut rep),
            KpsStatus::KPS_ERROR_INVALID_ARGUMENT
        );
        assert!(
            last_error().contains(&format!("options.{field}")),
            "{}",
            last_error()
        );
    }
    let mut f = KpsFoundState::default();
    assert_eq!(
        kps_scene_found_state(s.0, 0, &mut f),
        KpsStatus::KPS_ERROR_INVALID_ARGUMENT
    );
    assert!(last_error().contains("index"), "{}", last_error());
    assert_eq!(
        kps_scene_adopt_state(s.0, 3),
        KpsStatus::KPS_ERROR_INVALID_ARGUMENT
    );
    assert_eq!(
        kps_scene_found_state(s.0, 0, std::ptr::null_mut()),
        KpsStatus::KPS_ERROR_NULL_ARGUMENT
    );
    assert_eq!(
        kps_scene_adopt_state(std::ptr::null_mut(), 0),
        KpsStatus::KPS_ERROR_NULL_ARGUMENT
    );
    // The pinned elastica turns freely about the line through its pins: probes come back to
    // the same shape, at most a rigid turn away (spread at discretization level or below).
    assert_eq!(
        kps_scene_find_states(s.0, &options(2), &mut rep),
        KpsStatus::KPS_OK
    );
    assert_eq!((rep.solved, rep.current, rep.states), (2, 2, 0));
    assert!(rep.current_spread < 0.1, "{rep:?}");
}
