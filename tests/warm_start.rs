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
