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

/// Pinned-pinned elastica (docs/DESIGN.md §9): a 100 mm rod, both ends anchored, one end moved so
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
    // Per-iterate times account for the solve: each positive, together within the total and
    // most of it (outside the iterates only the mirror's refactorization, ≈ one iterate).
    let per: f64 = rep.history.iter().map(|h| h.seconds).sum();
    assert!(rep.history.iter().all(|h| h.seconds > 0.0));
    assert!(
        per <= rep.seconds && per >= 0.5 * rep.seconds,
        "{per} vs {}",
        rep.seconds
    );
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

/// A solve depends on its model, start and settings only, not on what earlier calls on the
/// scene left behind (inverse design runs many trial solves on one scene and restores the
/// best state between them). Scene a first runs 3 capped iterations off the flat layout,
/// which regularize (μ > 0) and find a negative-curvature direction; both scenes are then
/// put back at the flat layout and solved. Bit-for-bit equality is the reference: the same
/// arithmetic from the same inputs.
#[test]
fn a_solve_does_not_depend_on_what_earlier_calls_left_behind() {
    let d = common::load("disk-cross");
    let mut a = Scene::new(&d).unwrap();
    let flat = a.state.clone();
    let capped = NewtonSettings {
        max_iterations: 3,
        ..Default::default()
    };
    let (rep, _) = a.solve(&capped, &mut no_progress);
    assert!(
        rep.history.iter().any(|h| h.regularization > 0.0),
        "the capped iterations must leave a regularization level behind"
    );
    a.restore(&d, flat.clone(), false).unwrap();
    let ra = solve(&mut a);
    let mut b = Scene::new(&d).unwrap();
    b.restore(&d, flat, false).unwrap();
    let rb = solve(&mut b);
    assert_eq!(ra.iterations, rb.iterations);
    assert!(a.positions == b.positions && a.state == b.state);
}

/// Skipping the factorizations that the last negative-curvature direction certifies to fail
/// (`skip_certified_failures`) must leave every iterate bit for bit as it is without the skip,
/// and must save failed factorizations where indefinite iterations follow each other: the
/// elastica's continuation does (measured 96 → 20; the catenoid's, 18 → 18, no longer has
/// such runs since its intermediate stages stop at residual 1e-4, but it checks the identity).
#[test]
fn skipping_certified_failures_keeps_every_iterate_and_saves_factorizations() {
    for name in ["elastica", "catenoid"] {
        let d = common::load(name);
        let run = |skip: bool| {
            let mut s = Scene::new(&d).unwrap();
            let set = NewtonSettings {
                skip_certified_failures: skip,
                ..Default::default()
            };
            let (rep, res) = s.solve(&set, &mut no_progress);
            res.unwrap_or_else(|e| panic!("{name}: {e}"));
            let counts = s.solver.as_ref().unwrap().factor_counts();
            (rep, s.positions.clone(), s.state.clone(), counts)
        };
        let (with, pos_with, st_with, c_with) = run(true);
        let (without, pos_without, st_without, c_without) = run(false);
        assert_eq!(with.history.len(), without.history.len(), "{name}");
        for (k, (a, b)) in with.history.iter().zip(&without.history).enumerate() {
            assert!(
                a.energy.to_bits() == b.energy.to_bits()
                    && a.residual.to_bits() == b.residual.to_bits()
                    && a.regularization.to_bits() == b.regularization.to_bits(),
                "{name}: iterate {k} differs"
            );
        }
        assert!(pos_with == pos_without && st_with == st_without, "{name}");
        assert!(with.stable && without.stable, "{name}");
        println!(
            "{name}: failed factorizations {} with the skip, {} without ({} / {} in all)",
            c_with.failed, c_without.failed, c_with.calls, c_without.calls
        );
        assert!(c_with.failed <= c_without.failed, "{name}");
        if name == "elastica" {
            assert!(c_with.failed < c_without.failed, "{name}");
        }
        assert_eq!(
            c_without.calls - c_with.calls,
            c_without.failed - c_with.failed,
            "{name}: only failing factorizations may be skipped"
        );
    }
}

/// `watchdog_max_rise` only refuses watchdog steps: on disk-spokes every refused step would
/// have been discarded at the next iterate (its energy rise above 3e4·|gᵀp|), so the bounded
/// solve visits the unbounded one's iterates minus those discarded ones, bit for bit.
#[test]
fn bounding_the_watchdog_rise_only_drops_discarded_iterates() {
    let d = common::load("disk-spokes");
    let run = |rise: f64| {
        let mut s = Scene::new(&d).unwrap();
        let set = NewtonSettings {
            watchdog_max_rise: rise,
            ..Default::default()
        };
        let (rep, res) = s.solve(&set, &mut no_progress);
        res.unwrap();
        (rep, s.positions.clone())
    };
    let (bounded, pos_b) = run(NewtonSettings::default().watchdog_max_rise);
    let (free, pos_f) = run(f64::INFINITY);
    let (mut i, mut dropped) = (0, 0);
    for (j, b) in bounded.history.iter().enumerate() {
        while i < free.history.len() && free.history[i].energy.to_bits() != b.energy.to_bits() {
            assert!(
                free.history[i].kind == kps::solve::newton::StepKind::Restored,
                "record {i} of the unbounded solve (bounded {j}) differs and was not discarded"
            );
            dropped += 1;
            i += 1;
        }
        let f = &free.history[i];
        assert!(
            f.residual.to_bits() == b.residual.to_bits()
                && f.regularization.to_bits() == b.regularization.to_bits(),
            "bounded record {j} differs from unbounded record {i}"
        );
        i += 1;
    }
    assert_eq!(i, free.history.len());
    println!(
        "disk-spokes: {} iterations bounded, {} unbounded ({dropped} discarded watchdog iterates dropped)",
        bounded.iterations, free.iterations
    );
    assert!(dropped > 0);
    assert_eq!(free.iterations - bounded.iterations, dropped as u32);
    assert!(pos_b == pos_f && bounded.stable && free.stable);
}

/// two-disks reaches residual 7e-10 at a point where H itself fails to factor but
/// H + 1e-12·|diag H| does (a soft mode at round-off): it converges there, stable to round-off
/// (such a point once stopped at residual 3.6e-9, "no step decreases the energy"). Reference:
/// solving again from the result is an equilibrium at once (no iteration, same positions).
/// (disk-spokes had this property on the mesh before the lattice, two-disks on this one.)
#[test]
fn a_hessian_positive_definite_to_round_off_converges_stable() {
    let d = common::load("two-disks");
    let mut s = Scene::new(&d).unwrap();
    let (rep, res) = s.solve(&NewtonSettings::default(), &mut no_progress);
    res.unwrap_or_else(|e| panic!("two-disks: {e}"));
    println!("{}", rep.message);
    assert!(rep.stable && rep.residual <= 1e-9, "{}", rep.message);
    assert!(rep.message.contains("round-off"), "{}", rep.message);
    let before = s.positions.clone();
    let (again, res) = s.solve(&NewtonSettings::default(), &mut no_progress);
    res.unwrap();
    assert!(again.iterations == 0 && again.stable && s.positions == before);
    // Refactoring at that state (as after a branch mirror) gives the solve's verdict, while H
    // itself still does not factor (the premise of the certificate).
    let solver = s.solver.as_mut().unwrap();
    assert!(solver.factor_at(&s.model, &s.state));
    assert!(solver.factored_at(&s.state.z));
    assert!(!solver.refactor());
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

/// `NewtonSettings::max_move`: a solve whose iterate moves some vertex farther than the limit
/// from where the call started stops NOT_CONVERGED and says so, at an iterate that did move
/// that far (measured here from the positions); a limit the solve stays within changes
/// nothing (the same iterates bit for bit as without a limit). Reference: the unlimited solve.
#[test]
fn a_solve_that_strays_beyond_max_move_stops_and_says_so() {
    let d = common::load("disk-cross");
    let moved_from = |s: &Scene, z0: &[f64]| {
        let n = s.positions.len();
        (0..n)
            .map(|v| {
                (0..3)
                    .map(|k| (s.state.z[3 * v + k] - z0[3 * v + k]).powi(2))
                    .sum::<f64>()
                    .sqrt()
            })
            .fold(0.0, f64::max)
    };
    // Warm after a 1 mm edit, without a limit: the reference.
    let edited = |s: &mut Scene| {
        let mut p = d.parameters();
        p[2 * 16] += 1.0;
        assert!(s.set_design(&d.with_parameters(&p).unwrap()).unwrap());
    };
    let mut a = Scene::new(&d).unwrap();
    solve(&mut a);
    let mut b = Scene::new(&d).unwrap();
    solve(&mut b);
    edited(&mut a);
    edited(&mut b);
    let z0 = a.state.z.clone();
    let free = solve(&mut a);
    let travel = moved_from(&a, &z0);
    assert!(travel > 0.0);
    // A limit twice the travel: bit-identical.
    let set = NewtonSettings {
        max_move: 2.0 * travel,
        ..Default::default()
    };
    let (limited, res) = b.solve(&set, &mut no_progress);
    res.unwrap();
    assert_eq!(limited.iterations, free.iterations);
    assert_eq!(b.state.z, a.state.z);
    // A cold solve limited to 1 mm: stops once an iterate went beyond it.
    let mut c = Scene::new(&d).unwrap();
    let z0 = c.state.z.clone();
    let set = NewtonSettings {
        max_move: 1.0,
        ..Default::default()
    };
    let (rep, res) = c.solve(&set, &mut no_progress);
    let e = res.unwrap_err();
    assert_eq!(e.kind, kps::error::ErrorKind::NotConverged);
    assert!(e.message.contains("max_move"), "{}", e.message);
    assert!(!rep.stable);
    assert!(rep.strayed, "the scene's report must say the solve strayed");
    assert!(!free.strayed && !limited.strayed);
    let moved = moved_from(&c, &z0);
    assert!(moved > 1.0, "stopped at a move of {moved} mm");
    eprintln!(
        "max_move: warm travel {travel:.4} mm in {} iterations; cold limited to 1 mm stopped after {} at {moved:.3} mm",
        free.iterations, rep.iterations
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

/// Catenoid (docs/DESIGN.md §9): a σ film between rings of layout radii 100 and 60 mm, the inner one
/// raised 30 mm. Analytic: r(z) = c cosh((z − z₀)/c), c = 46.0771, z₀ = 64.9741, area
/// 24 980.92 mm². Discretization: 4 mm triangles (area error O(h²/R²) ≈ 1e-4) and rings that
/// are Catmull-Rom curves through 24/16 points (radius error ≈ 1e-4 R); tolerances are 3× that.
#[test]
fn catenoid_matches_the_catenary() {
    let d = common::load("catenoid");
    let mut s = Scene::new(&d).unwrap();
    let rep = solve(&mut s);
    assert!(rep.stable);
    let p = &s.positions;
    let v = |i: usize| nalgebra::Vector3::from(p[i]);
    let area: f64 = s
        .triangles()
        .iter()
        .map(|t| 0.5 * (v(t[1]) - v(t[0])).cross(&(v(t[2]) - v(t[0]))).norm())
        .sum();
    assert!((area / 24980.92 - 1.0).abs() < 3e-4, "area {area}");
    let (c, z0) = (46.0771, 64.9741);
    let dev = (s.rod_vertex_count()..p.len())
        .map(|i| {
            ((p[i][0].powi(2) + p[i][1].powi(2)).sqrt() - c * ((p[i][2] - z0) / c).cosh()).abs()
        })
        .fold(0.0, f64::max);
    assert!(dev < 3e-4 * 100.0, "radial deviation {dev} mm");
    eprintln!(
        "catenoid: area {area:.3} (24980.92), max radial deviation {dev:.4} mm, {} iterations",
        rep.iterations
    );
}

/// Euler-Plateau (docs/DESIGN.md §9; Chen & Fried 2014): a free circular rod of radius R and
/// in-plane bending stiffness a spanning a σ film stays circular and stable for σR³/a < 3 and
/// buckles in-plane (mode 2) above. Out-of-plane bending is made 9× stiffer (w_n = 3 w_b) so
/// the in-plane mode comes first. At ±10% of the critical tension the discretization
/// (157 edges, O(h²/R²) ≈ 2e-4) and the film regularization (ε = 3e-3 of σ, shifting the
/// threshold by ≈ 1%) cannot move the verdict.
fn euler_plateau(ratio: f64) -> (Scene, kps::solve::newton::SolveReport) {
    let (r, wn, wb, e): (f64, f64, f64, f64) = (50.0, 3.0, 1.0, 3310.0);
    let a = e * wn * wb.powi(3) / 12.0;
    let sigma = ratio * 3.0 * a / r.powi(3);
    let pts: Vec<String> = (0..16)
        .map(|k| {
            let t = 2.0 * std::f64::consts::PI * k as f64 / 16.0;
            format!("[{:.12}, {:.12}]", r * t.cos(), r * t.sin())
        })
        .collect();
    let json = format!(
        r#"{{"kps": 1, "name": "euler-plateau", "control_points": [{}],
        "widths": {{"normal": {wn}, "binormal": {wb}}}, "width_bounds": [0.1, 5.0],
        "rods": [{{"points": [{}], "closed": true}}],
        "rod_material": {{"young": {e}, "poisson": 0.36}},
        "membrane": {{"stretch": 1.0, "material": {{"model": "tension", "tension": {sigma}}}, "bending": 0.0}},
        "resolution": {{"rod_edge": 2.0, "membrane_edge": 5.0}}}}"#,
        pts.join(", "),
        (0..16)
            .map(|k| k.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    let d = kps::design::from_json(&json).unwrap();
    let mut s = Scene::new(&d).unwrap();
    let rep = solve(&mut s);
    (s, rep)
}

fn radius_spread(s: &Scene) -> f64 {
    let vs = s.rod_vertices(0).unwrap();
    let c = vs.iter().fold([0.0; 2], |c, &v| {
        [c[0] + s.positions[v][0], c[1] + s.positions[v][1]]
    });
    let c = [c[0] / vs.len() as f64, c[1] / vs.len() as f64];
    let r: Vec<f64> = vs
        .iter()
        .map(|&v| (s.positions[v][0] - c[0]).hypot(s.positions[v][1] - c[1]))
        .collect();
    let (lo, hi) = r
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
    (hi - lo) / (0.5 * (hi + lo))
}

#[test]
fn euler_plateau_ring_below_critical_tension_stays_circular() {
    let (s, rep) = euler_plateau(0.9);
    assert!(rep.stable);
    let spread = radius_spread(&s);
    assert!(spread < 1e-3, "radius spread {spread}");
    assert!(s.positions.iter().all(|p| p[2].abs() < 1e-9));
}

/// `initial: up` applies to the result: the elastica ends on the positive-z branch, and the
/// mirror that puts it there is an exact equilibrium (a re-solve takes no iteration) with the
/// same energy as the branch the path found.
#[test]
fn up_branch_is_the_result_and_the_mirror_is_an_exact_equilibrium() {
    let d = common::load("elastica");
    let mut s = Scene::new(&d).unwrap();
    let rep = solve(&mut s);
    let zmax = s
        .positions
        .iter()
        .map(|p| p[2])
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(zmax > 30.0, "midspan not up: {zmax}");
    let again = solve(&mut s);
    assert_eq!(again.iterations, 0);
    assert!(again.stable);
    assert!((again.energy - rep.energy).abs() <= 1e-12 * rep.energy.abs());
    let mut down = d.clone();
    down.initial = kps::design::Initial::Down;
    let mut t = Scene::new(&down).unwrap();
    solve(&mut t);
    let zmin = t
        .positions
        .iter()
        .map(|p| p[2])
        .fold(f64::INFINITY, f64::min);
    assert!(zmin < -30.0, "midspan not down: {zmin}");
}

/// Single steps follow the anchor continuation as a solve does: the supports move on to the
/// next stage only from a state that converged the current one (residual ≤ 1e-4, the
/// intermediate stage tolerance), and the steps end at the solve's equilibrium. Before,
/// every step moved the supports one stage further whatever the residual (the pinned elastica
/// converged in 21 steps against 67 solve iterations, through energies of 1e4 N·mm).
/// Both run to residual 1e-12 and must agree within what their residuals leave open (the
/// two paths end at different last iterates of one equilibrium: 3.6e-6 mm apart with the
/// secant stage predictor, 1.4e-8 mm with the Shepard one).
#[test]
fn single_steps_finish_each_anchor_stage_before_the_next() {
    let d = common::load("elastica");
    let set = NewtonSettings {
        tolerance: 1e-12,
        ..Default::default()
    };
    let mut a = Scene::new(&d).unwrap();
    let (solved, res) = a.solve(&set, &mut no_progress);
    res.unwrap();
    let mut s = Scene::new(&d).unwrap();
    let mut residual = f64::INFINITY;
    let mut advances = 0;
    let mut steps = 0;
    while !s.at_equilibrium {
        steps += 1;
        assert!(steps <= 500, "no convergence in 500 steps");
        let before = s.anchor_progress;
        let (r, res) = s.step(&set);
        res.unwrap();
        if s.anchor_progress > before && before > 0.0 {
            advances += 1;
            assert!(
                residual <= 1e-4,
                "step {steps}: the supports moved on from residual {residual:.3e}"
            );
        }
        residual = r.residual;
    }
    let dx = s
        .positions
        .iter()
        .zip(&a.positions)
        .map(|(p, q)| (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f64>().sqrt())
        .fold(0.0, f64::max);
    println!(
        "{steps} steps ({advances} stage advances) vs {} solve iterations; max |Δx| {dx:.2e} mm",
        solved.iterations
    );
    // Two converged states of one equilibrium differ by at most ‖H⁻¹(g_a − g_b)‖ ≤
    // (‖g_a‖ + ‖g_b‖)/λ_min to first order (the elastica's softest mode is 4e-7 in DOF units,
    // so a residual that meets the tolerance still leaves µm along it); 2× for the rest.
    let free_gradient = |sc: &Scene| {
        let n = sc.model.n_dofs();
        let (mut g, mut ga) = (vec![0.0; n], vec![0.0; n]);
        sc.model.assemble(&sc.state, &mut g, &mut ga, None);
        let free = &sc.solver.as_ref().unwrap().free_dofs;
        free.iter().map(|&i| g[i] * g[i]).sum::<f64>().sqrt()
    };
    let lambda = solved.min_eigenvalue;
    assert!(lambda > 0.0, "stable: λ_min {lambda:.3e}");
    let bound = 2.0 * (free_gradient(&a) + free_gradient(&s)) / lambda;
    println!("bound {bound:.2e} mm (λ_min {lambda:.2e})");
    assert!(advances >= 8, "the continuation has 10 stages");
    assert!(
        dx <= bound.max(1e-9),
        "max |Δx| {dx:.2e} mm, bound {bound:.2e} mm"
    );
}

/// A converged solve names a nearly neutral softest mode exactly where its softness
/// ½·λ_min·D²/E (the energy of moving along the mode by one diameter, relative to the stored
/// energy) is below 1e-6: two-disks, two nearly axisymmetric disks whose saddle orientation
/// only the mesh pins (2.5e-8), has it; the square frame (5e-4) and disk-cross (1e-2) do not.
#[test]
fn a_nearly_neutral_softest_mode_is_reported() {
    for (name, neutral) in [
        ("two-disks", true),
        ("square-frame", false),
        ("disk-cross", false),
    ] {
        let mut s = Scene::new(&common::load(name)).unwrap();
        let rep = solve(&mut s);
        let softness = 0.5 * rep.min_eigenvalue * s.diameter().powi(2) / rep.energy;
        let noted = rep.message.contains("nearly neutral mode");
        println!("{name}: softness {softness:.2e}, noted {noted}");
        assert!(rep.stable && softness >= 0.0, "{name}: {}", rep.message);
        assert_eq!(
            noted,
            softness < 1e-6,
            "{name}: softness {softness:.2e}: {}",
            rep.message
        );
        assert_eq!(noted, neutral, "{name}: softness {softness:.2e}");
    }
}

/// `fallback_tolerance`: along two-disks' nearly neutral mode, 1e-11 is out of reach after an
/// edit (Newton creeps along the mode, driven by the gradient's round-off). With the fallback
/// the solve returns to its first stable iterate at 1e-9, which is exactly where a solve at
/// tolerance 1e-9 ends (the iterates before it are the same). Where 1e-11 is reachable
/// (disk-cross) the fallback changes nothing.
#[test]
fn an_unreachable_tolerance_falls_back_to_the_first_stable_iterate_at_the_looser_one() {
    let edited = |name: &str, frac: f64| {
        let d = common::load(name);
        let mut s = Scene::new(&d).unwrap();
        solve(&mut s);
        let nq = d.control_points.len();
        let mut p = d.parameters();
        p[2] += frac * s.diameter();
        p[2 * nq] *= 1.2;
        p[3 * nq + 1] *= 1.25;
        assert!(s.set_design(&d.with_parameters(&p).unwrap()).unwrap());
        s
    };
    let strict = NewtonSettings {
        tolerance: 1e-11,
        max_iterations: 60,
        ..Default::default()
    };
    let with_fallback = NewtonSettings {
        fallback_tolerance: 1e-9,
        ..strict.clone()
    };
    // two-disks, control point 1 moved by 1.5 % of the diameter, two widths +20/25 %.
    let mut a = edited("two-disks", 0.015);
    let (ra, res) = a.solve(&strict, &mut no_progress);
    assert!(res.is_err(), "1e-11 reached: {}", ra.message);
    // Stopped at a positive definite iterate, the iteration limit's message gives the softest
    // mode's eigenvalue (and says when it is nearly neutral).
    // (the last iterate of the strict run that stepped from a positive definite Hessian; a
    // solve depends only on its model, start and settings, so the shorter one stops there)
    let k = (0..ra.history.len() - 1)
        .rev()
        .find(|&i| ra.history[i].regularization == 0.0)
        .expect("a positive definite iterate");
    let mut early = edited("two-disks", 0.015);
    let set = NewtonSettings {
        max_iterations: k as u32,
        ..strict.clone()
    };
    let (re, _) = early.solve(&set, &mut no_progress);
    assert!(
        re.message.contains("Hessian positive definite"),
        "{}",
        re.message
    );
    assert!(re.min_eigenvalue > 0.0, "{}", re.min_eigenvalue);
    assert!(
        re.message
            .contains(&format!("eigenvalue {:.2e}", re.min_eigenvalue)),
        "{}",
        re.message
    );
    let mut b = edited("two-disks", 0.015);
    let (rb, res) = b.solve(&with_fallback, &mut no_progress);
    res.unwrap_or_else(|e| panic!("{e}"));
    assert!(rb.stable && rb.residual <= 1e-9, "{}", rb.message);
    assert!(rb.message.contains("fallback tolerance"), "{}", rb.message);
    let mut c = edited("two-disks", 0.015);
    let rc = solve(&mut c);
    assert_eq!(
        b.state.z, c.state.z,
        "not the 1e-9 solve's end: {}",
        rb.message
    );
    assert_eq!(rb.energy, rc.energy);
    assert!(
        rb.iterations <= rc.iterations + 5,
        "{} vs {}",
        rb.iterations,
        rc.iterations
    );
    println!(
        "two-disks: strict {} it ({}); fallback {} it, 1e-9 solve {} it",
        ra.iterations, ra.message, rb.iterations, rc.iterations
    );
    // disk-cross: 1e-11 is reached; the fallback leaves every iterate as it was.
    let mut a = edited("disk-cross", 0.015);
    let (ra, res) = a.solve(&strict, &mut no_progress);
    res.unwrap_or_else(|e| panic!("{e}"));
    let mut b = edited("disk-cross", 0.015);
    let (rb, res) = b.solve(&with_fallback, &mut no_progress);
    res.unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(ra.iterations, rb.iterations);
    assert_eq!(a.state.z, b.state.z);
    assert!(!rb.message.contains("fallback"), "{}", rb.message);
}
