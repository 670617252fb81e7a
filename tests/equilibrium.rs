//! Static equilibrium through the library API: classical results, stability verdicts,
//! determinism, cancellation and warm starts.

mod common;
use kps::solve::newton::{no_progress, NewtonSettings};
use kps::Scene;

fn solve(s: &mut Scene) -> kps::solve::newton::SolveReport {
    let (rep, res) = s.solve(&NewtonSettings::default(), &mut no_progress);
    res.unwrap_or_else(|e| panic!("{}: {e}", s.design.name));
    rep
}

/// Pinned-pinned elastica (DESIGN.md §9): a 100 mm rod, both ends anchored, one end moved so
/// the chord is L/2. Classical: δ/L = k/K(k) = 0.373306 and P L²/EI = 4K(k)² = 13.31853.
/// Tolerances: 100 edges give O(h²) ≈ 1e-4 discretization error; the rod's axial strain
/// (P/EA ≈ 2e-5) shifts δ by less than that. 2e-3 on δ/L and 1% on P leave a safety factor ≥ 5.
#[test]
fn pinned_pinned_elastica_matches_the_classical_solution() {
    let d = common::load("elastica");
    let mut s = Scene::new(&d).unwrap();
    let rep = solve(&mut s);
    assert!(rep.stable);
    let l = 100.0;
    let delta = s.positions.iter().map(|p| p[2].abs()).fold(0.0, f64::max);
    assert!((delta / l - 0.373306).abs() < 2e-3, "δ/L = {}", delta / l);
    // End force = the anchor's reaction: the energy gradient at the moved end (a fixed DOF).
    let m = &s.model;
    let nd = m.n_dofs();
    let (mut g, mut gabs) = (vec![0.0; nd], vec![0.0; nd]);
    m.assemble(&s.state, &mut g, &mut gabs, None);
    let end = s.control_point_vertex(2).unwrap();
    let p = (g[3 * end].powi(2) + g[3 * end + 1].powi(2) + g[3 * end + 2].powi(2)).sqrt();
    let (wn, wb) = (0.6, 3.0);
    let ei = d.rod_material.young * wb * wn * wn * wn / 12.0;
    let ratio = p * l * l / ei;
    assert!((ratio / 13.31853 - 1.0).abs() < 1e-2, "P L²/EI = {ratio}");
    assert_eq!(s.positions[end], [50.0, 0.0, 0.0]);
    eprintln!(
        "elastica: δ/L = {:.6} (0.373306), P L²/EI = {ratio:.5} (13.31853), {} iterations",
        delta / l,
        rep.iterations
    );
}

#[test]
fn disk_deploys_stably_and_a_resolve_from_equilibrium_takes_no_iteration() {
    let d = common::load("disk-cross");
    let mut s = Scene::new(&d).unwrap();
    let rep = solve(&mut s);
    assert!(rep.stable && rep.residual <= 1e-9);
    assert!(rep.min_eigenvalue > 0.0);
    let zmax = s.positions.iter().map(|p| p[2].abs()).fold(0.0, f64::max);
    assert!(zmax > 1.0, "stayed flat: {zmax}");
    let before = s.positions.clone();
    let rep2 = solve(&mut s);
    assert_eq!(rep2.iterations, 0);
    assert_eq!(before, s.positions);
}

#[test]
fn solves_are_bit_for_bit_deterministic() {
    let d = common::load("disk-cross");
    let mut a = Scene::new(&d).unwrap();
    let mut b = Scene::new(&d).unwrap();
    solve(&mut a);
    solve(&mut b);
    assert!(a.positions == b.positions && a.state == b.state);
}

#[test]
fn cancel_keeps_the_last_accepted_iterate_and_the_solve_can_continue() {
    let d = common::load("disk-cross");
    let mut s = Scene::new(&d).unwrap();
    let mut calls = 0;
    let mut cancel = |_: u32, _: f64, _: f64| {
        calls += 1;
        calls > 5
    };
    let (rep, res) = s.solve(&NewtonSettings::default(), &mut cancel);
    assert_eq!(res.unwrap_err().kind, kps::ErrorKind::Cancelled);
    assert_eq!(rep.iterations, 5);
    // The state is the 5th accepted iterate: equal to five single steps from the start.
    let mut t = Scene::new(&d).unwrap();
    for _ in 0..5 {
        let (_, r) = t.step(&NewtonSettings::default());
        r.unwrap();
    }
    assert!(s.positions == t.positions);
    let rep = solve(&mut s);
    assert!(rep.stable);
}

#[test]
fn warm_start_after_a_small_edit_is_cheaper_than_cold_and_reaches_equilibrium() {
    let d = common::load("disk-cross");
    let mut s = Scene::new(&d).unwrap();
    let cold = solve(&mut s);
    let mut p = d.parameters();
    p[2 * 16] += 1.0;
    let d2 = d.with_parameters(&p).unwrap();
    assert!(
        s.set_design(&d2).unwrap(),
        "same topology must take the warm path"
    );
    let warm = solve(&mut s);
    assert!(warm.stable);
    assert!(
        warm.iterations < cold.iterations / 2,
        "warm {} vs cold {}",
        warm.iterations,
        cold.iterations
    );
    // The warm scene's rest state is the edited design's: the centre knot moved by 1 mm.
    let v = s.control_point_vertex(16).unwrap();
    assert_eq!(s.layout[v], [p[32], p[33]]);
    eprintln!(
        "disk-cross: cold {} iterations, warm after a 1 mm move {}",
        cold.iterations, warm.iterations
    );
}

#[test]
fn a_flat_design_that_is_stable_stays_flat() {
    // Stiff rods hold the fabric flat: the flat state is a stable minimum, no escape.
    let mut d = common::load("two-disks");
    d.width_normal = kps::design::Widths::Uniform(1.5);
    d.width_binormal = kps::design::Widths::Uniform(4.0);
    let mut s = Scene::new(&d).unwrap();
    let rep = solve(&mut s);
    assert!(rep.stable && rep.escapes == 0);
    assert!(s.positions.iter().all(|p| p[2] == 0.0));
}
