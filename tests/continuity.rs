//! Cold deploys follow the design continuously where the physics does (docs/DESIGN.md §4):
//! a control point moved by far less than any printer resolves, or the whole layout rotated,
//! gives the same mesh (same triangles, vertices moved by about the move) and the same
//! deployed shape. The reference is the default deploy, compared at the control points after
//! the test's own rigid alignment (Horn's quaternion method).
use common::aligned_rms;
use kps::design::Design;
use kps::solve::newton::{no_progress, NewtonSettings};
use kps::Scene;
use nalgebra::Vector3;

mod common;

fn moved(d: &Design, cp: usize, dx: f64) -> Design {
    let mut p = d.parameters();
    p[2 * cp] += dx;
    d.with_parameters(&p).unwrap()
}

/// The design turned by `deg` about the origin in the layout plane (control points and hole
/// seeds; the bundled designs used here have no regions or offsets).
fn rotated(d: &Design, deg: f64) -> Design {
    let (s, c) = deg.to_radians().sin_cos();
    let r = |p: [f64; 2]| [c * p[0] - s * p[1], s * p[0] + c * p[1]];
    let mut e = d.clone();
    for p in &mut e.control_points {
        *p = r(*p);
    }
    for h in &mut e.membrane.as_mut().unwrap().holes {
        *h = r(*h);
    }
    e
}

/// Deployed control points of a cold default solve, and the scene.
fn deploy(d: &Design) -> (Vec<Vector3<f64>>, Scene) {
    let mut s = Scene::new(d).unwrap();
    let (r, res) = s.solve(&NewtonSettings::default(), &mut no_progress);
    assert!(res.is_ok() && r.stable, "{}: {}", d.name, r.message);
    let x = s.reported_positions();
    let cps = (0..d.control_points.len())
        .map(|i| Vector3::from(x[s.control_point_vertex(i).unwrap()]))
        .collect();
    (cps, s)
}

/// The mesh of five bundled designs (one uniform lattice) and three Table 1 designs (graded
/// lattices) is the same under control-point moves of ±1e-9 and 1e-6 mm (the same triangles,
/// vertices moved by at most a few times the move) and under a rotation of the layout (the
/// same triangles, vertices rotated to round-off). Before the lattice a 1e-9 mm move changed
/// the vertex count on 10 of 12 designs.
#[test]
fn the_mesh_follows_small_moves_and_rotations_of_the_layout() {
    let uniform = [
        "square-frame",
        "disk-cross",
        "square-with-hole",
        "two-disks",
        "catenoid",
    ];
    let graded = [
        "../bench/designs/butterfly",
        "../bench/designs/mask",
        "../bench/designs/car",
    ];
    for name in uniform.into_iter().chain(graded) {
        let d = common::load(name);
        let s0 = Scene::new(&d).unwrap();
        for (cp, dx) in [(0, 1e-9), (0, -1e-9), (d.control_points.len() / 2, 1e-6)] {
            let s = Scene::new(&moved(&d, cp, dx)).unwrap();
            assert_eq!(
                s.triangles(),
                s0.triangles(),
                "{name}: cp {cp} moved by {dx:e}"
            );
            let far = s
                .layout
                .iter()
                .zip(&s0.layout)
                .map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]))
                .fold(0.0, f64::max);
            // A vertex moves with the rods near it: by the move times the spline weights
            // (≤ 1) and the lattice frame's turn over the design's size (≈ 2×).
            assert!(
                far <= 4.0 * dx.abs(),
                "{name}: a vertex moved {far:e} mm for {dx:e}"
            );
        }
        let deg: f64 = 30.0;
        let s = Scene::new(&rotated(&d, deg)).unwrap();
        assert_eq!(s.triangles(), s0.triangles(), "{name}: rotated by {deg}°");
        let (sn, cs) = deg.to_radians().sin_cos();
        for (a, b) in s.layout.iter().zip(&s0.layout) {
            let rb = [cs * b[0] - sn * b[1], sn * b[0] + cs * b[1]];
            assert!(
                (a[0] - rb[0]).hypot(a[1] - rb[1]) < 1e-9,
                "{name}: rotated vertex"
            );
        }
    }
}

/// Cold deploys of square-with-hole and disk-cross reach the same shape under ±1e-9 mm moves
/// and rotations by 30°, 45° and 90°: to 1e-6 mm, far below the 0.1 mm discretization level
/// the issue asks for (measured: ≤ 3e-7 mm; rotations 0.000 mm).
#[test]
fn cold_deploys_keep_their_state_under_tiny_moves_and_rotations() {
    for name in ["square-with-hole", "disk-cross"] {
        let d = common::load(name);
        let (x0, _) = deploy(&d);
        let mut variants = vec![moved(&d, 0, 1e-9), moved(&d, 0, -1e-9)];
        variants.extend([30.0, 45.0, 90.0].map(|a| rotated(&d, a)));
        for (k, v) in variants.iter().enumerate() {
            let (x, _) = deploy(v);
            let rms = aligned_rms(&x0, &x);
            assert!(rms < 1e-6, "{name}: variant {k} deployed {rms:e} mm away");
        }
    }
}
