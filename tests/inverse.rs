//! Inverse design through the library (docs/DESIGN.md §7): first-order target and SQP result.
//! The ABI-level checks are in ffi_tests/test_inverse.c.

mod common;
use kps::inverse::edit::Edit;
use kps::inverse::result::{optimize, ResultSettings};
use kps::solve::newton::{no_progress, NewtonSettings};
use kps::Scene;

fn solved(d: &kps::Design) -> Scene {
    let mut s = Scene::new(d).unwrap();
    let (rep, res) = s.solve(&NewtonSettings::default(), &mut no_progress);
    res.unwrap();
    assert!(rep.stable);
    s
}

/// The reported positions (output frame: where goals and targets live).
fn flat(s: &Scene) -> Vec<f64> {
    s.reported_positions().iter().flatten().copied().collect()
}

/// 2D points (x, y, …) as 3D (z = 0).
fn lift(p: &[f64]) -> Vec<f64> {
    p.chunks(2).flat_map(|c| [c[0], c[1], 0.0]).collect()
}

fn norm(v: impl Iterator<Item = f64>) -> f64 {
    v.map(|x| x * x).sum::<f64>().sqrt()
}

#[test]
fn feasible_goal_is_recovered() {
    feasible(false);
}

#[test]
fn feasible_goal_is_recovered_with_an_anchor() {
    feasible(true);
}

fn feasible(anchored: bool) {
    let mut d0 = common::load("square-frame");
    if anchored {
        let mut v: serde_json::Value = serde_json::from_str(&kps::design::to_json(&d0)).unwrap();
        v["anchors"] = serde_json::json!([{"points": [0]}]);
        d0 = kps::design::from_json(&v.to_string()).unwrap();
    }
    let mut p1 = d0.parameters();
    let nq = d0.control_points.len();
    p1[4] += 2.0; // control point 2: (+2, −1.5) mm
    p1[5] -= 1.5;
    p1[2 * nq + 1] += 0.05; // w_n of control point 1
    let d1 = d0.with_parameters(&p1).unwrap();
    // The perturbed equilibrium on the same mesh (a forward edit of the same topology).
    let mut s1 = solved(&d0);
    assert!(s1.set_design(&d1).unwrap());
    s1.solve(&NewtonSettings::default(), &mut no_progress)
        .1
        .unwrap();
    let x1 = flat(&s1);
    let mut s = solved(&d0);
    let x0 = flat(&s);
    let mut e = Edit::new(&mut s).unwrap();
    let nv = s.layout.len();
    let vs: Vec<u32> = (0..nv as u32).collect();
    e.set_goal(&vs, &x1, &vec![1.0; nv]).unwrap();
    let t = e.target(&mut s).unwrap();
    let dist = norm(x1.iter().zip(&x0).map(|(a, b)| a - b));
    eprintln!(
        "target: predicted error {:.3e} (edit {dist:.3e}), force {:.3e} N (residual {:.2e}), {:.1} ms + {:.1} ms",
        t.predicted_error, t.force_norm, t.force_residual, 1e3 * t.seconds, 1e3 * t.force_seconds
    );
    let set = ResultSettings {
        goal_blend: 1.0,
        ..Default::default()
    };
    let (rep, res) = optimize(&e, &mut s, &t.x_star, &set, &mut |_, _| false);
    eprintln!(
        "result: {} iterations, {} solves, F {:.3e} → {:.3e}, {:.2} s: {}",
        rep.iterations, rep.solves, rep.initial_objective, rep.objective, rep.seconds, rep.message
    );
    res.unwrap();
    // Without anchors the shape is defined up to a rigid motion: compare after alignment.
    let x = common::aligned(&flat(&s), &x1);
    let err = norm(x.iter().zip(&x1).map(|(a, b)| a - b));
    eprintln!("shape error {err:.3e} relative {:.3e}", err / dist);
    assert!(
        err <= 1e-6 * dist,
        "shape error {err:.3e} vs edit {dist:.3e}"
    );
    // Parameters: positions are identifiable up to an in-plane rigid motion of q, widths fully.
    let p = s.design.parameters();
    let q: Vec<f64> = common::aligned(&lift(&p[..2 * nq]), &lift(&p1[..2 * nq]));
    for i in 0..nq {
        for c in 0..2 {
            let e = (q[3 * i + c] - p1[2 * i + c]).abs();
            assert!(e <= 1e-4, "control point {i}: off by {e:.2e} mm");
        }
    }
    for j in 2 * nq..4 * nq {
        assert!(
            (p[j] - p1[j]).abs() <= 1e-4,
            "width parameter {j}: {} vs {}",
            p[j],
            p1[j]
        );
    }
    // The objective decreases strictly and every accepted iterate respects the width bounds.
    for w in rep.objectives.windows(2) {
        assert!(w[1] < w[0]);
    }
    let [lo, hi] = d0.width_bounds;
    for p in &rep.parameters {
        assert!(p[2 * nq..].iter().all(|&w| w >= lo && w <= hi));
    }
}

/// The force indicator grows with the drag while the target takes the full first-order step;
/// past the target's trust region the step is shortened instead (`limits`), so the force stays
/// where the trust region holds it (steps on the trust boundary: within 10 % of the first
/// limited one) and the fraction of the step taken falls as the drag grows.
#[test]
fn force_indicator_grows_with_an_infeasible_drag() {
    let d0 = common::load("disk-cross");
    let mut s = solved(&d0);
    let mut e = Edit::new(&mut s).unwrap();
    let v = s.control_point_vertex(0).unwrap();
    let x0 = flat(&s);
    let (mut last, mut last_step, mut limited) = (0.0, 1.0, None);
    for dz in [0.05, 0.2, 0.5, 2.0, 5.0, 10.0] {
        let target = [x0[3 * v], x0[3 * v + 1], x0[3 * v + 2] + dz];
        e.set_goal(&[v as u32], &target, &[1.0]).unwrap();
        let t = e.target(&mut s).unwrap();
        eprintln!(
            "drag {dz}: force {:.3e} residual {:.3e} predicted error {:.3e}, step {:.3} (limits {}) ({:.2} ms)",
            t.force_norm,
            t.force_residual,
            t.predicted_error,
            t.step_fraction,
            t.limits,
            1e3 * t.seconds
        );
        if t.limits == 0 {
            assert!(limited.is_none() && t.step_fraction == 1.0);
            assert!(t.force_norm > last);
        } else {
            let first: f64 = *limited.get_or_insert(t.force_norm);
            assert!((t.force_norm - first).abs() <= 0.1 * first);
            assert!(t.step_fraction < last_step);
        }
        last = t.force_norm;
        last_step = t.step_fraction;
    }
    assert!(
        limited.is_some(),
        "a 10 mm drag of a disk-cross control point is beyond the trust region"
    );
}
