//! An orthotropic fabric spelled two ways is one material: with its axes swapped
//! (E1 ↔ E2, ν12 → ν21 = ν12 E2/E1, direction + 90°) or its axis reversed (direction + 180°)
//! it has the same plane-stress stiffness and the same weak bending stiffness, so it must give
//! the same equilibrium. Reference: the equilibrium of the original spelling; a respelled
//! design applied to it (`set_design`, warm) must already be in equilibrium.

mod common;
use kps::solve::newton::{no_progress, NewtonSettings};
use kps::Scene;

/// disk-cross with an orthotropic fabric of the given spelling.
fn orthotropic(e: [f64; 2], nu12: f64, direction: f64) -> kps::Design {
    let text = std::fs::read_to_string(common::root().join("designs/disk-cross.json")).unwrap();
    let mut j: serde_json::Value = serde_json::from_str(&text).unwrap();
    j["membrane"]["material"] = serde_json::json!({
        "model": "stvk",
        "young": e,
        "poisson": nu12,
        "shear": 0.012,
        "direction": direction,
    });
    kps::design::from_json(&j.to_string()).unwrap()
}

/// Original: E1 = 0.0472, E2 = 0.025 MPa, ν12 = 0.3, axis 1 at 30°. Respelled: swapped axes at
/// 120°, the original at 210°. After the cold solve of the original, each respelling applied
/// warm must need no Newton iteration (the residual is the original's, ≤ tolerance, up to the
/// round-off of cos/sin of the shifted angle, ~1e-16 relative) and so moves no vertex. With the
/// weak bending term taking ν12 instead of the axis-invariant √(ν12 ν21), the swapped spelling
/// was a different material (its equilibrium 0.02 mm away, several iterations).
#[test]
fn respelled_orthotropic_fabric_gives_the_same_equilibrium() {
    let (e1, e2, nu12) = (0.0472, 0.025, 0.3);
    let original = orthotropic([e1, e2], nu12, 30.0);
    let mut s = Scene::new(&original).unwrap();
    let (rep, res) = s.solve(&NewtonSettings::default(), &mut no_progress);
    res.unwrap();
    assert!(rep.stable);
    let x0 = s.positions.clone();
    for (label, d) in [
        ("axes swapped", orthotropic([e2, e1], nu12 * e2 / e1, 120.0)),
        ("direction + 180°", orthotropic([e1, e2], nu12, 210.0)),
    ] {
        // Sequential on one scene: each respelling starts from the original's equilibrium as
        // long as the previous one moved nothing (which is asserted).
        s.set_design(&d).unwrap();
        let (r, res) = s.solve(&NewtonSettings::default(), &mut no_progress);
        res.unwrap();
        let moved = x0
            .iter()
            .zip(&s.positions)
            .map(|(a, b)| (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt())
            .fold(0.0, f64::max);
        eprintln!(
            "{label}: {} iterations, energy {:.12} vs {:.12}, max move {moved:.2e} mm",
            r.iterations, r.energy, rep.energy
        );
        assert_eq!(r.iterations, 0, "{label}: {}", r.message);
        assert!(r.stable);
        assert!(moved < 1e-9, "{label}: moved {moved} mm");
        assert!((r.energy / rep.energy - 1.0).abs() < 1e-12);
    }
}
