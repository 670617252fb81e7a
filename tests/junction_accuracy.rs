//! Rigid junctions are as accurate as the rods they cut: a rod cut by a junction, solved through
//! the library API, keeps the uncut rod's bending and twist stiffness, so its error against the
//! classical result is the rod's own discretization error (second order), not the junction's.
//!
//! Every case solves the same centreline twice, once as one rod and once cut by a junction at a
//! control point (same sampling: collinear, equally spaced control points give a uniform
//! Catmull-Rom parametrization either way), and compares both with a closed-form solution.

mod common;
use kps::solve::newton::{no_progress, NewtonSettings};
use kps::Scene;
use serde_json::json;

const E_PLA: f64 = 3310.0;
/// Out-of-plane thickness w_n and in-plane width w_b of the test rods (mm).
const WN: f64 = 0.3;
const WB: f64 = 1.5;

/// Out-of-plane bending stiffness E w_b w_n³/12 (N·mm²), the one the anchors' offsets load.
fn ei() -> f64 {
    E_PLA * WB * WN.powi(3) / 12.0
}

/// A rod-only design: control points on the x axis (plus `extra` points), `rods` through them,
/// `anchors` as design-file JSON.
fn rod_design(
    xs: &[f64],
    extra: &[[f64; 2]],
    rods: &[&[usize]],
    anchors: serde_json::Value,
    rod_edge: f64,
) -> kps::Design {
    let mut cps: Vec<[f64; 2]> = xs.iter().map(|&x| [x, 0.0]).collect();
    cps.extend_from_slice(extra);
    let rods: Vec<_> = rods.iter().map(|r| json!({ "points": r })).collect();
    let j = json!({
        "kps": 1,
        "name": "junction-accuracy",
        "control_points": cps,
        "widths": { "normal": WN, "binormal": WB },
        "width_bounds": [0.1, 5.0],
        "rods": rods,
        "rod_material": { "young": E_PLA, "poisson": 0.36 },
        "membrane": null,
        "resolution": { "rod_edge": rod_edge, "membrane_edge": 2.0 * rod_edge },
        "anchors": anchors,
        "initial": { "buckle": "up" }
    });
    kps::design::from_json(&j.to_string()).unwrap()
}

fn solved(d: &kps::Design) -> Scene {
    let mut s = Scene::new(d).unwrap();
    let (rep, res) = s.solve(&NewtonSettings::default(), &mut no_progress);
    res.unwrap();
    assert!(rep.stable, "not stable: {}", rep.message);
    s
}

/// The anchor's reaction at vertex `v`: the energy gradient there (a fixed DOF).
fn reaction(s: &Scene, v: usize) -> [f64; 3] {
    let nd = s.model.n_dofs();
    let (mut g, mut gabs) = (vec![0.0; nd], vec![0.0; nd]);
    s.model.assemble(&s.state, &mut g, &mut gabs, None);
    [g[3 * v], g[3 * v + 1], g[3 * v + 2]]
}

/// Pinned-pinned elastica, L = 100 mm, chord 70 mm: midspan deflection δ = L k/K(k) with
/// chord/L = 2E(k)/K(k) − 1 (the classical elastica), δ = 31.431261 mm (m = k² = 0.2878078).
fn elastica_midspan(rods: &[&[usize]], rod_edge: f64) -> f64 {
    let anchors = json!([{ "points": [0] }, { "points": [2], "offset": [-30.0, 0.0, 0.0] }]);
    let d = rod_design(&[0.0, 50.0, 100.0], &[], rods, anchors, rod_edge);
    let s = solved(&d);
    off_axis(&s, 1)
}

/// Distance of control point `i`'s vertex from the x axis, the line through the pins: the pins
/// leave a rotation about it free (the solve may stop turned), so the deflection is this
/// distance, not z.
fn off_axis(s: &Scene, i: usize) -> f64 {
    let p = s.positions[s.control_point_vertex(i).unwrap()];
    p[1].hypot(p[2])
}

const ELASTICA_DELTA: f64 = 31.431261296;

/// One rod vs two rods meeting in a junction at midspan, rod_edge 2, 1, 0.5 mm. The one-rod
/// error is O(h²) (1.1e-4 at 2 mm) down to a floor set by the rod's axial strain (P/EA ≈ 1e-5,
/// the exact value is inextensible). With the junction's bending length twice the end edge
/// (the old bug) the error was first order: 1.2e-2, 6.0e-3, 3.0e-3, i.e. 100–1000× the rod's;
/// now 1.37e-4, 2.36e-5, −2.9e-6 against the one rod's 1.20e-4, 2.15e-5, −3.2e-6.
/// Asserted: the junction solve agrees with the one-rod solve to ≤ 2× the one-rod error (plus
/// 1e-6, ten times the solve's resolution of δ/L, so a one-rod error passing through zero
/// between resolutions cannot fail the test), and the junction's error against the exact value
/// shrinks at second order between 2 and 1 mm (observed order ≥ 1.7; first order gives 1.0).
#[test]
fn elastica_through_a_midspan_junction_has_the_one_rod_error() {
    let mut errors = Vec::new();
    for h in [2.0, 1.0, 0.5] {
        let one = elastica_midspan(&[&[0, 1, 2]], h);
        let cut = elastica_midspan(&[&[0, 1], &[1, 2]], h);
        let e_one = one / ELASTICA_DELTA - 1.0;
        let e_cut = cut / ELASTICA_DELTA - 1.0;
        eprintln!("elastica rod_edge {h}: one rod {e_one:+.3e}, junction {e_cut:+.3e}");
        assert!(
            (cut - one).abs() / ELASTICA_DELTA <= 2.0 * e_one.abs() + 1e-6,
            "rod_edge {h}: junction {e_cut:+.3e} vs one rod {e_one:+.3e}"
        );
        errors.push(e_cut);
    }
    let order = (errors[0].abs() / errors[1].abs()).log2();
    assert!(order >= 1.7, "junction convergence order {order:.2}");
}

/// Small-deflection cantilever with a tip load, δ = P L³/(3 EI), by symmetry: a simply
/// supported rod of span 2L = 200 mm with its midspan pushed up by δ is two cantilevers of
/// length L clamped at midspan (zero slope by symmetry) with tip load P/2 each, so the midspan
/// reaction is P = 48 EI δ/(2L)³. The pins carry no moment exactly (a rod end vertex has no
/// bending term). The junction sits at x = 50, halfway along one cantilever, where the moment
/// is half its maximum. δ = 1e-3 mm keeps the geometric terms small: the axial tension the
/// fixed pins add stiffens by ≈ (EA/EI)(δ/2L)²(2L)²/10 ≈ 2e-5. The rod's own error is the
/// discrete point load spread over neighbouring vertices, O(h²): measured −1.68e-4 / −1.80e-5
/// at 2 / 1 mm. Asserted: junction and one rod agree to ≤ 2× the one-rod error plus 1e-6 (the
/// old bending length gave −7.6e-3 at 2 mm), and the one-rod error is below 5e-4 (3× the
/// measured one at 2 mm) and shrinks by ≥ 3× per halving (second order gives 4).
#[test]
fn cantilever_cut_by_a_junction_keeps_the_beam_stiffness() {
    let delta = 1e-3;
    let exact = 48.0 * ei() * delta / 200f64.powi(3);
    let mut one_rod = Vec::new();
    for h in [2.0, 1.0] {
        let mut p = Vec::new();
        for rods in [&[&[0usize, 1, 2, 3, 4][..]][..], &[&[0, 1], &[1, 2, 3, 4]]] {
            let anchors = json!([
                { "points": [0] },
                { "points": [4] },
                { "points": [2], "offset": [0.0, 0.0, delta] }
            ]);
            let d = rod_design(&[0.0, 50.0, 100.0, 150.0, 200.0], &[], rods, anchors, h);
            let s = solved(&d);
            let r = reaction(&s, s.control_point_vertex(2).unwrap());
            p.push(r[2] / exact - 1.0);
        }
        eprintln!(
            "cantilever rod_edge {h}: one rod {:+.3e}, junction {:+.3e}",
            p[0], p[1]
        );
        assert!(
            (p[1] - p[0]).abs() <= 2.0 * p[0].abs() + 1e-6,
            "rod_edge {h}: {p:?}"
        );
        assert!(p[0].abs() < 5e-4, "rod_edge {h}: one rod {:+.3e}", p[0]);
        one_rod.push(p[0]);
    }
    assert!(one_rod[0].abs() >= 3.0 * one_rod[1].abs(), "{one_rod:?}");
}

/// A T junction whose stem carries no load leaves the through-rod where it was: the elastica
/// above with a 20 mm stem at x = 25 (a free end, in-plane, along y) against the plain one-rod
/// elastica at the same resolution. The through-rod is cut at the T into two attachments, so a
/// wrong junction length shows in full (the old one: −3.7e-3 at 2 mm; now −1.9e-6). The stem
/// rotates rigidly with the junction (at x = 25 the through-rod's tangent tilts), so it is not
/// a spectator. Bound: 2× the one-rod error plus 1e-6 (as above).
#[test]
fn unloaded_t_junction_stem_leaves_the_through_rod_unchanged() {
    for h in [2.0, 1.0] {
        let anchors = json!([{ "points": [0] }, { "points": [4], "offset": [-30.0, 0.0, 0.0] }]);
        let xs = [0.0, 25.0, 50.0, 75.0, 100.0];
        let plain = solved(&rod_design(
            &xs,
            &[],
            &[&[0, 1, 2, 3, 4]],
            anchors.clone(),
            h,
        ));
        let t = solved(&rod_design(
            &xs,
            &[[25.0, 20.0]],
            &[&[0, 1, 2, 3, 4], &[1, 5]],
            anchors,
            h,
        ));
        assert_eq!(t.info().junctions, 1);
        let mid = |s: &Scene| off_axis(s, 2);
        let e_one = mid(&plain) / ELASTICA_DELTA - 1.0;
        let diff = (mid(&t) - mid(&plain)) / ELASTICA_DELTA;
        // The stem stays straight and rigidly attached: its tip is where the junction frame
        // carries it (distance from the junction vertex unchanged to the rod's axial strain).
        let (j, tip) = (
            t.positions[t.control_point_vertex(1).unwrap()],
            t.positions[t.control_point_vertex(5).unwrap()],
        );
        let len =
            ((tip[0] - j[0]).powi(2) + (tip[1] - j[1]).powi(2) + (tip[2] - j[2]).powi(2)).sqrt();
        eprintln!(
            "T junction rod_edge {h}: one rod {e_one:+.3e}, T − one rod {diff:+.3e}, stem {len:.9} mm"
        );
        assert!(
            diff.abs() <= 2.0 * e_one.abs() + 1e-6,
            "rod_edge {h}: {diff:+.3e}"
        );
        assert!((len - 20.0).abs() < 1e-6, "stem length {len}");
    }
}

/// A straight rod under uniform twist τ (θ_e = τ s_e at edge midpoints s_e, the junction turned
/// by τ s_J about the rod axis): cut by a junction at x = 50 it stores exactly the uncut rod's
/// twist energy Σ β (τ ℓ)²/(ℓ + ℓ) = ½ β τ² (L − ℓ) over its N − 1 inner vertices, i.e. it has
/// the uncut twist stiffness (the old length gave the junction vertex half of it). The energy is
/// quadratic in the twist, so the match is to round-off (the old length: −5.1e-3).
#[test]
fn twisted_rod_cut_by_a_junction_has_the_uncut_twist_stiffness() {
    let tau = 0.01; // rad/mm
    let mut energies = Vec::new();
    for rods in [&[&[0usize, 1, 2][..]][..], &[&[0, 1], &[1, 2]]] {
        let d = rod_design(&[0.0, 50.0, 100.0], &[], rods, json!([]), 1.0);
        let s = Scene::new(&d).unwrap();
        let m = &s.model;
        let mut z = s.state.z.clone();
        for (e, v) in m.edge_v.iter().enumerate() {
            z[m.twist(e)] = tau * 0.5 * (s.layout[v[0]][0] + s.layout[v[1]][0]);
        }
        for a in &m.attachments {
            let xj = if a.att.first_end {
                s.layout[a.xa][0]
            } else {
                s.layout[a.xb][0]
            };
            let o = m.omega(a.junction);
            z[o] = tau * xj; // rotation about x̂, the rest tangent (the state's R_prev = I)
            z[o + 1] = 0.0;
            z[o + 2] = 0.0;
        }
        // energy_trial honours ω (R = exp([ω]×) R_prev) and is the energy's full sum.
        let e = m.energy_trial(&s.state, &z);
        let beta = m.stencils[0].rest.beta;
        let ell = 100.0 / m.edge_v.len() as f64;
        let closed = 0.5 * beta * tau * tau * (100.0 - ell);
        eprintln!(
            "uniform twist: {} junction(s), energy {e:.15e}, closed form {closed:.15e}",
            m.n_junctions
        );
        assert!((e / closed - 1.0).abs() < 1e-12, "{e} vs {closed}");
        energies.push(e);
    }
    assert_eq!(energies.len(), 2);
}
