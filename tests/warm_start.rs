//! The warm start of a same-topology edit without a cached S: one gradient of the edited
//! model and one solve with the previous equilibrium's factorization. Checked against the
//! independent first-order predictor z + S Δp (S from the sensitivity module), and against
//! a cold solve of the edited design.
mod common;
use kps::solve::newton::{no_progress, NewtonSettings};
use kps::Scene;

fn solved(d: &kps::Design) -> Scene {
    let mut s = Scene::new(d).unwrap();
    let (rep, res) = s.solve(&NewtonSettings::default(), &mut no_progress);
    res.unwrap();
    assert!(rep.stable);
    s
}

fn max_diff(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    a.iter()
        .zip(b)
        .flat_map(|(p, q)| (0..3).map(move |k| (p[k] - q[k]).abs()))
        .fold(0.0, f64::max)
}

/// The central-difference step is z₀ + S Δp up to O(Δp³): halving the edit divides their
/// difference by ≈ 8 while the predicted move halves; after the warm solves both land on the
/// same equilibrium (to the solver's tolerance, ≪ 1e-6 mm).
#[test]
fn first_order_step_agrees_with_s_dp_to_third_order() {
    let d = common::load("disk-cross");
    let base = solved(&d);
    let x0 = base.positions.clone();
    let mut rows = Vec::new();
    for h in [0.4, 0.2, 0.1] {
        let mut p = d.parameters();
        p[2 * 16] += h; // the centre junction, off the gauge vertices
        p[2 * 5 + 1] -= 0.5 * h;
        let d2 = d.with_parameters(&p).unwrap();
        let mut with_s = solved(&d);
        with_s.sensitivity().unwrap();
        assert!(with_s.set_design(&d2).unwrap());
        let mut without = solved(&d);
        assert!(without.set_design(&d2).unwrap());
        let moved = max_diff(&with_s.positions, &x0);
        let diff = max_diff(&with_s.positions, &without.positions);
        let (x_s, x_f) = (with_s.positions.clone(), without.positions.clone());
        for s in [&mut with_s, &mut without] {
            let (rep, res) = s.solve(&NewtonSettings::default(), &mut no_progress);
            res.unwrap();
            assert!(rep.stable);
        }
        println!(
            "h {h}: S Δp moves {moved:.3e} mm, first-order step differs by {diff:.3e} mm; \
             errors against the equilibrium {:.3e} / {:.3e} mm; equilibria differ by {:.3e}",
            max_diff(&x_s, &with_s.positions),
            max_diff(&x_f, &with_s.positions),
            max_diff(&with_s.positions, &without.positions)
        );
        assert!(max_diff(&with_s.positions, &without.positions) < 1e-6);
        rows.push((moved, diff));
    }
    for w in rows.windows(2) {
        let (m_ratio, d_ratio) = (w[0].0 / w[1].0, w[0].1 / w[1].1);
        assert!((1.8..2.2).contains(&m_ratio), "move ratio {m_ratio}");
        assert!((6.4..9.6).contains(&d_ratio), "difference ratio {d_ratio}");
    }
}

/// The square frame's corners are alike by its symmetry; only the 3-2-1 gauge tells them
/// apart (cp 0's vertex holds x, y, z, cp 2's x, z, cp 1's z, cp 3's none). Moving each corner
/// 1 mm outward along x is the same physical edit up to a mirror, so the warm starts must be
/// equally good and the re-solves cost alike — where a gauge coordinate moves with the
/// layout, the warm start turns the shape rigidly to follow it, and that must not strain it.
/// The energy excess of each warm start over its equilibrium is the measure (1.06–1.10e-4
/// N·mm for all four, the spread from the mesh, which is symmetric only to discretization);
/// a linearized rotation gave 6e-2 at control point 0, and a scale error in the frame part
/// of the rigid modes 1e4 (23–28 iterations against 3).
#[test]
fn warm_edits_of_gauge_vertices_cost_like_the_others() {
    let d = common::load("square-frame");
    let mut iterations = Vec::new();
    let mut excess = Vec::new();
    for (cp, dx) in [(0, -1.0), (1, 1.0), (2, 1.0), (3, -1.0)] {
        let mut p = d.parameters();
        p[2 * cp] += dx;
        let d2 = d.with_parameters(&p).unwrap();
        let mut s = solved(&d);
        assert!(s.set_design(&d2).unwrap());
        let (rep, res) = s.solve(&NewtonSettings::default(), &mut no_progress);
        res.unwrap();
        assert!(rep.stable);
        println!(
            "control point {cp}: {} iterations from {:.6} to {:.12} N·mm",
            rep.iterations, rep.history[0].energy, rep.energy
        );
        iterations.push(rep.iterations);
        excess.push(rep.history[0].energy - rep.energy);
    }
    let (lo, hi) = (
        iterations.iter().min().unwrap(),
        iterations.iter().max().unwrap(),
    );
    assert!(hi - lo <= 1, "warm iterations per corner {iterations:?}");
    let (emin, emax) = excess
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &e| (a.min(e), b.max(e)));
    assert!(
        emin > 0.0 && emax <= 2.0 * emin,
        "warm-start energy excess {excess:?}"
    );
}

/// An inverse-design trial: edit, then `restore` to the equilibrium the edit left. The
/// restored scene gets S back (it was computed there), so the next edit's warm start is again
/// z + S Δp: the same start bit for bit as the first time. Without it the second start was
/// the push-forward of the layout change: on Car's 2 % drag the later trials of an SQP
/// iteration took 9–18 Newton iterations, with S 3–8.
#[test]
fn a_restored_equilibrium_keeps_its_sensitivity_for_the_next_warm_start() {
    let d = common::load("disk-cross");
    let mut s = solved(&d);
    let (z0, st0) = (s.state.z.clone(), s.state.clone());
    let dz0 = s.sensitivity().unwrap().dz.clone();
    let mut p = d.parameters();
    p[2 * 3] += 0.5;
    p[2 * 16 + 1] -= 0.5;
    let d2 = d.with_parameters(&p).unwrap();
    assert!(s.set_design(&d2).unwrap());
    let first = s.state.z.clone();
    assert_ne!(first, z0);
    s.restore(&d, st0.clone(), true).unwrap();
    assert_eq!(s.state.z, z0);
    assert!(s.set_design(&d2).unwrap());
    assert_eq!(
        s.state.z, first,
        "the second warm start differs from the first"
    );
    // And S itself is the one computed at that equilibrium.
    s.restore(&d, st0, true).unwrap();
    assert_eq!(s.sensitivity().unwrap().dz, dz0);
}

/// With S cached, a same-topology edit that changes only control points and widths starts
/// from z + S Δp; one that also changes the pre-stretch (stretch compensation's candidates)
/// does not, since S has no stretch column and S Δp is then only part of the change (for a
/// compensated design, the opposite of the stretch's part). It starts from the first-order
/// step instead, exactly as in a scene without S. Reference: the same edit on a twin scene
/// that never computed S.
#[test]
fn a_stretch_edit_does_not_take_the_s_predictor() {
    let d = common::load("disk-cross");
    let mut with_s = solved(&d);
    with_s.sensitivity().unwrap();
    let mut without = solved(&d);
    let mut p = d.parameters();
    let nq = d.control_points.len();
    p[2 * nq] *= 1.1;
    let widths = d.with_parameters(&p).unwrap();
    let stretched = kps::design::edit::set_stretch(&widths, 1.35).unwrap();
    for (s, name) in [(&mut with_s, "with S"), (&mut without, "without S")] {
        assert!(s.set_design(&stretched).unwrap(), "{name}: warm path");
    }
    assert_eq!(with_s.state.z, without.state.z);
    // A pure width edit does take it (the two starts differ).
    let (mut a, mut b) = (solved(&d), solved(&d));
    a.sensitivity().unwrap();
    assert!(a.set_design(&widths).unwrap() && b.set_design(&widths).unwrap());
    assert_ne!(a.state.z, b.state.z);
}
