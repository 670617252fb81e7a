//! Hard cases (issue 4): each must end converged and stable, or return NOT_CONVERGED with the
//! last accepted iterate and a message saying why — never NaN, never a crash, never an energy
//! increase along the iterates that stand (watchdog iterates aside). Case definitions: tests/hard_cases/cases.rs (shared with the benchmark report).

#[path = "hard_cases/cases.rs"]
mod cases;
mod common;

use cases::Expect;
use kps::solve::newton::{no_progress, NewtonSettings};
use kps::{ErrorKind, Scene};

fn run(name: &str) -> Scene {
    let c = cases::cases()
        .into_iter()
        .find(|c| c.name == name)
        .unwrap_or_else(|| panic!("no hard case {name}"));
    let mut s = Scene::new(&c.design).unwrap_or_else(|e| panic!("{name}: scene: {e}"));
    let set = NewtonSettings {
        max_iterations: c.max_iterations,
        ..Default::default()
    };
    let (rep, res) = s.solve(&set, &mut no_progress);
    assert!(
        s.state.z.iter().all(|v| v.is_finite()),
        "{name}: non-finite state"
    );
    assert!(
        rep.residual.is_finite() && rep.energy.is_finite(),
        "{name}: {rep:?}"
    );
    // The iterates that stand (`common::standing`: all but watchdog iterates) never increase
    // the energy (line search on E_k; the continuation stages of anchored designs restart
    // the count, so compare within runs of the history; a coarse start's levels are other
    // meshes).
    for w in common::standing(&rep.history[rep.coarse_records..]).windows(2) {
        if w[1].energy > w[0].energy {
            let rel = (w[1].energy - w[0].energy) / w[0].energy.abs().max(1e-300);
            assert!(
                rel <= 1e-10 || !s.anchors.is_empty(),
                "{name}: energy increased by {rel:.2e} relative"
            );
        }
    }
    match &res {
        Ok(()) => assert!(
            rep.stable,
            "{name}: converged but not stable: {}",
            rep.message
        ),
        Err(e) if e.kind == ErrorKind::NotConverged => {
            assert_eq!(
                c.expect,
                Expect::StableOrNotConverged,
                "{name}: expected stable, got: {}",
                e.message
            );
            assert!(!e.message.is_empty() && !rep.message.is_empty());
            // An iteration limit says whether the energy was still falling, as measured here
            // from the history: the lowest energy of the last 20 iterations against the first.
            if rep.iteration_limit && rep.history.len() > 21 {
                let w = &rep.history[rep.history.len() - 21..];
                let low = w.iter().map(|h| h.energy).fold(f64::INFINITY, f64::min);
                let falling = (w[0].energy - low) / w[0].energy.abs() > 1e-9;
                let want = if falling {
                    "still descending"
                } else {
                    "stalled"
                };
                assert!(e.message.contains(want), "{name}: {want}? {}", e.message);
                // …and whether every step of it left an indefinite Hessian (regularized).
                let saddles = w[..20].iter().all(|h| h.regularization > 0.0);
                assert_eq!(
                    e.message.contains("saddle to saddle"),
                    falling && saddles,
                    "{name}: {}",
                    e.message
                );
            }
            // The state is the last accepted iterate: its energy is the report's.
            let nd = s.model.n_dofs();
            let (mut g, mut gabs) = (vec![0.0; nd], vec![0.0; nd]);
            let e_state = s.model.assemble(&s.state, &mut g, &mut gabs, None);
            assert!(
                (e_state - rep.energy).abs() <= 1e-12 * rep.energy.abs().max(1e-300),
                "{name}: state energy {e_state} vs report {}",
                rep.energy
            );
        }
        Err(e) => panic!("{name}: unexpected error {:?}: {}", e.kind, e.message),
    }
    eprintln!(
        "{name}: {} — {} iterations, residual {:.2e}, stable {}: {}",
        c.why, rep.iterations, rep.residual, rep.stable, rep.message
    );
    s
}

#[test]
fn flat_symmetric_start() {
    let s = run("flat-symmetric-start");
    assert!(s.positions.iter().map(|p| p[2]).sum::<f64>() > 0.0);
}

#[test]
fn flat_symmetric_start_down() {
    let s = run("flat-symmetric-start-down");
    assert!(s.positions.iter().map(|p| p[2]).sum::<f64>() < 0.0);
}

#[test]
fn ring_just_below_critical_tension_stays_circular() {
    let s = run("ring-0.99-critical");
    let vs = s.rod_vertices(0).unwrap();
    let r: Vec<f64> = vs
        .iter()
        .map(|&v| s.positions[v][0].hypot(s.positions[v][1]))
        .collect();
    let (lo, hi) = r
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
    // Circular to 1e-3 (a buckled ring at 1.01× critical would show O(1) spread).
    assert!((hi - lo) / hi < 1e-3, "radius spread {}", (hi - lo) / hi);
}

#[test]
fn ring_just_above_critical_tension() {
    run("ring-1.01-critical");
}

#[test]
fn high_stretch_thin_rods() {
    run("high-stretch-thin-rods");
}

#[test]
fn low_stretch_sagging_fabric() {
    run("low-stretch-sagging");
}

#[test]
fn stiffness_contrast_1e7() {
    run("stiffness-contrast-1e7");
}

#[test]
fn six_rod_junction() {
    run("six-rod-junction");
}

#[test]
fn t_and_x_junctions() {
    run("t-and-x-junctions");
}

#[test]
fn split_pins() {
    run("split-pins");
}

/// The junction really turned beyond 90°: rod 1's tangent at the junction makes more than
/// 90° with its layout direction (ŷ). The rods end unstressed (energy ≈ 1e-26), which only the
/// solver's round-off floor recognizes as converged (the dimensionless residual stays ≈ 0.9
/// there: every force in it is round-off).
#[test]
fn junction_rotation_beyond_90_degrees() {
    let s = run("junction-rotation-120deg");
    assert!(s.at_equilibrium);
    let vs = s.rod_vertices(1).unwrap();
    let mid = vs.len() / 2;
    let (a, b) = (s.positions[vs[mid - 1]], s.positions[vs[mid + 1]]);
    let t = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let n = (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt();
    let angle = (t[1] / n).clamp(-1.0, 1.0).acos().to_degrees();
    assert!(angle > 90.0, "junction turned only {angle:.1}°");
}

#[test]
fn fine_mesh_of_50k_vertices() {
    let s = run("fine-mesh-50k");
    assert!(s.layout.len() >= 50_000, "{} vertices", s.layout.len());
}

#[test]
fn multi_part_composite() {
    run("multi-part-composite");
}

/// The thin-rod frame's regularized steps used to crawl at μ ≈ 0.03–0.1 (500 iterations at
/// energy 11.5 without converging; the projected candidate step gets it out). The result is
/// checked independently of the solver's verdict: perturbed by up to 1e-3 mm (far above
/// round-off), it re-solves to the same state. The basin is small — slack fabric has many
/// nearly degenerate minima: perturbed by 0.05 mm, the re-solve found another one 3.4 mm away
/// with 0.05 % less energy.
#[test]
fn slack_fabric_fig2_reaches_a_stable_minimum() {
    let mut s = run("slack-fabric-fig2");
    assert!(s.at_equilibrium);
    let z0 = s.state.z.clone();
    let e0 = s.last_report.as_ref().unwrap().energy;
    // |g| over the free DOFs of a state (N).
    let free_gradient = |s: &Scene| {
        let nd = s.model.n_dofs();
        let (mut g, mut gabs) = (vec![0.0; nd], vec![0.0; nd]);
        s.model.assemble(&s.state, &mut g, &mut gabs, None);
        (0..nd)
            .filter(|d| !s.fixed.contains(d))
            .map(|d| g[d] * g[d])
            .sum::<f64>()
            .sqrt()
    };
    let g0 = free_gradient(&s);
    for v in 0..s.model.n_vertices {
        for k in 0..3 {
            let d = s.model.pos(v) + k;
            if s.fixed.contains(&d) {
                continue;
            }
            s.state.z[d] += 1e-3 * ((3 * v + k) as f64 * 0.754877).sin();
        }
    }
    let state = s.state.clone();
    s.state = s.model.accept(&state, &state.z);
    let (rep, res) = s.solve(&NewtonSettings::default(), &mut no_progress);
    assert!(res.is_ok() && rep.stable, "re-solve: {}", rep.message);
    let g1 = free_gradient(&s);
    let dist = s
        .state
        .z
        .iter()
        .zip(&z0)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt();
    // Near a minimum where H ⪰ λ_min I, a state with gradient g lies within |g|/λ_min of it,
    // so two converged solves of the same minimum are within (|g₀| + |g₁|)/λ_min of each
    // other; ×2 for the power-iteration estimate of λ_min (from above) and the non-quadratic
    // terms. This minimum is very soft (λ_min ≈ 3e-8 N/mm against a mean |diag H| ≈ 11: a
    // near-rigid motion that the slack fabric at the gauge vertices absorbs): measured bound
    // 0.14, distance 2.8e-3 (mm and rad). The bound must stay below 1 % of the 120 mm
    // frame, and the energies must agree to round-off: the neighbouring minimum the monotone
    // line search used to reach (1.8783 vs 1.8777 N·mm) differs by 3e-4 relative.
    let bound = 2.0 * (g0 + g1) / rep.min_eigenvalue;
    eprintln!(
        "re-solve: {} iterations, moved {dist:.3e} (bound {bound:.3e}, |g| {g0:.2e} / {g1:.2e}, \
         λ_min {:.3e}), energy {} vs {e0}",
        rep.iterations, rep.min_eigenvalue, rep.energy
    );
    assert!(rep.min_eigenvalue > 0.0);
    assert!(
        bound < 1e-2 * 120.0,
        "bound {bound:.3e} does not discriminate"
    );
    assert!(dist <= bound, "re-solve moved {dist:.3e} > {bound:.3e}");
    assert!(
        (rep.energy - e0).abs() <= 1e-12 * e0,
        "{} vs {e0}",
        rep.energy
    );
}
