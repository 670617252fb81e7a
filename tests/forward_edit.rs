//! Forward design tools (issue 8, paper §5.1): design edits, remeshing with a seeded warm
//! start, and the paper's qualitative effects of rod removal (ghost rods) and rod splitting.

mod common;

use kps::design::edit::{self, RodPoint};
use kps::design::{self, Design, Selection};
use kps::export::fields;
use kps::scene::Scene;
use kps::solve::newton::NewtonSettings;

fn solve(s: &mut Scene) -> (u32, bool) {
    let (r, res) = s.solve(&NewtonSettings::default(), &mut |_, _, _| false);
    (r.iterations, res.is_ok() && r.stable)
}

/// A wheel: `n` spokes from an inner ring (radius 25 mm) to an outer boundary (60 mm) made of
/// `n` separate arcs (rods n … 2n−1), so one boundary arc can be removed (paper Fig. 4).
fn wheel(n: usize, stretch: f64, wn: f64) -> Design {
    let mut cps = Vec::new();
    let at = |r: f64, a: f64| [r * a.cos(), r * a.sin()];
    let step = std::f64::consts::TAU / n as f64;
    for k in 0..n {
        cps.push(at(60.0, step * k as f64));
    }
    for k in 0..n {
        cps.push(at(60.0, step * (k as f64 + 0.5)));
    }
    for k in 0..n {
        cps.push(at(25.0, step * k as f64));
    }
    let mut rods: Vec<String> = (0..n)
        .map(|k| format!(r#"{{"points": [{k}, {}]}}"#, 2 * n + k))
        .collect();
    rods.extend((0..n).map(|k| format!(r#"{{"points": [{k}, {}, {}]}}"#, n + k, (k + 1) % n)));
    let ring: Vec<String> = (0..n).map(|k| (2 * n + k).to_string()).collect();
    rods.push(format!(
        r#"{{"points": [{}], "closed": true}}"#,
        ring.join(", ")
    ));
    // Pick the saddle branch (z ∝ r² cos 2θ): the 8-fold symmetric wheel's buckling modes are
    // degenerate, so the flat start's branch would hang on round-off.
    let z: Vec<String> = cps
        .iter()
        .map(|p| {
            let (r, th) = (p[0].hypot(p[1]), p[1].atan2(p[0]));
            format!("{:.6}", 8.0 * (r / 60.0).powi(2) * (2.0 * th).cos())
        })
        .collect();
    let pts: Vec<String> = cps
        .iter()
        .map(|p| format!("[{:.12}, {:.12}]", p[0], p[1]))
        .collect();
    let text = format!(
        r#"{{"kps": 1, "name": "wheel", "control_points": [{}],
        "widths": {{"normal": {wn}, "binormal": 3.0}}, "width_bounds": [0.1, 5.0],
        "rods": [{}], "rod_material": {{"young": 3310.0, "poisson": 0.36}},
        "membrane": {{"stretch": {stretch}, "thickness": 0.5,
                      "material": {{"model": "stvk", "young": 0.0472, "poisson": 0.3}}}},
        "resolution": {{"rod_edge": 3.0, "membrane_edge": 5.0}},
        "initial": {{"z": [{}]}}}}"#,
        pts.join(", "),
        rods.join(", "),
        z.join(", ")
    );
    design::from_json(&text).unwrap()
}

/// Every rod edge is a mesh (triangle) edge: collocation of rods and fabric (docs/DESIGN.md §4).
fn assert_collocated(s: &Scene) {
    let mut edges = std::collections::HashSet::new();
    for t in s.triangles() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            edges.insert((a.min(b), a.max(b)));
        }
    }
    for (r, rod) in s.design.rods.iter().enumerate() {
        let vs = s.rod_vertices(r).unwrap();
        let m = if rod.closed { vs.len() } else { vs.len() - 1 };
        for k in 0..m {
            let (a, b) = (vs[k], vs[(k + 1) % vs.len()]);
            assert!(
                edges.contains(&(a.min(b), a.max(b))),
                "rod {r} edge {k} ({a}, {b}) is not a mesh edge"
            );
        }
    }
}

/// Turning angle (rad) of the deformed rod `r` at mesh vertex `v` (an interior vertex of the
/// rod's chain, or the closing vertex of a closed/pinned loop).
fn turning_angle(s: &Scene, r: usize, v: usize) -> f64 {
    let vs = s.rod_vertices(r).unwrap();
    let n = vs.len();
    let i = vs.iter().position(|&u| u == v).expect("vertex on rod");
    let closed = s.design.rods[r].closed;
    let (prev, next) = if closed {
        (vs[(i + n - 1) % n], vs[(i + 1) % n])
    } else {
        assert!(i > 0 && i + 1 < n, "interior vertex");
        (vs[i - 1], vs[i + 1])
    };
    let x = &s.positions;
    let d = |a: usize, b: usize| {
        let e = [x[b][0] - x[a][0], x[b][1] - x[a][1], x[b][2] - x[a][2]];
        let l = (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt();
        [e[0] / l, e[1] / l, e[2] / l]
    };
    let (t0, t1) = (d(prev, v), d(v, next));
    (t0[0] * t1[0] + t0[1] * t1[1] + t0[2] * t1[2])
        .clamp(-1.0, 1.0)
        .acos()
}

#[test]
fn removing_a_compressed_boundary_rod_relaxes_its_incident_rods() {
    // Paper Fig. 4 (ii). Measured: the two spokes at the removed arc go from mean strain
    // −1.85e−4 to −1.46e−4 (−21 %); require a clear relaxation (≥ 10 %) of both.
    let d = wheel(8, 1.6, 0.3);
    let mut s = Scene::new(&d).unwrap();
    assert!(solve(&mut s).1, "wheel deploys stably");
    let before = fields::rod_strains(&s);
    for (r, b) in before.iter().take(8).enumerate() {
        assert!(b.unwrap().mean < 0.0, "spoke {r} is compressed");
    }
    let e = edit::set_ghost(&d, 8, true).unwrap(); // arc between spokes 0 and 1
    assert!(
        !s.set_design(&e).unwrap(),
        "a ghost toggle changes the topology"
    );
    assert!(solve(&mut s).1);
    let after = fields::rod_strains(&s);
    assert!(after[8].is_none(), "a ghost rod has no strain");
    // Measured: spokes 0 and 1 together 3.89e−4 → 3.28e−4 of compression (−16 %; arc 9
    // instead: −18 %). Individual spokes relax by 11–21 %; require ≥ 10 % of the sum.
    let sum = |v: &[Option<fields::RodStrain>]| v[0].unwrap().mean + v[1].unwrap().mean;
    let (b, a) = (sum(&before), sum(&after));
    println!("incident spokes' strain sum {b:.4e} → {a:.4e}");
    assert!(
        a.abs() < 0.9 * b.abs(),
        "incident spokes' compression {b:.3e} → {a:.3e} did not relax"
    );
    assert_collocated(&s);
}

#[test]
fn splitting_a_bent_rod_increases_the_curvature_at_the_split() {
    // Paper Fig. 6: a pin lets the membrane kink the rod. The closed boundary of two-disks is
    // bent everywhere; split it at control point 3 (an interior point of the loop).
    let d = common::load("two-disks");
    let mut s = Scene::new(&d).unwrap();
    assert!(solve(&mut s).1);
    let v0 = s.control_point_vertex(3).unwrap();
    let before = turning_angle(&s, 0, v0);
    let e = edit::set_split(&d, 3, true).unwrap();
    s.set_design(&e).unwrap();
    assert!(solve(&mut s).1);
    let v1 = s.control_point_vertex(3).unwrap();
    let after = turning_angle(&s, 0, v1);
    // Rest turning angle at a vertex of a 2 mm-sampled circle is ≈ 0.03 rad; a kink is a
    // clear multiple of the smooth value.
    assert!(
        after > 2.0 * before,
        "turning angle at the split: {before:.4} → {after:.4} rad"
    );
    assert_collocated(&s);
}

#[test]
fn a_remesh_starts_from_the_previous_deployed_shape() {
    // Rod splitting at a corner of square-ghost-split changes the topology: the new mesh is
    // seeded with the deployed shape (not flat) and reaches an equilibrium of the new design.
    let d = common::load("square-ghost-split");
    let mut s = Scene::new(&d).unwrap();
    let (cold_it, ok) = solve(&mut s);
    assert!(ok);
    let e = edit::set_split(&d, 0, true).unwrap();
    assert!(!s.set_design(&e).unwrap());
    // Seeded: the interpolated shape, within the old shape's bounding box, not flat.
    let zmax = s.positions.iter().map(|p| p[2].abs()).fold(0.0, f64::max);
    assert!(zmax > 1.0, "seeded shape is not flat (max |z| {zmax})");
    assert_collocated(&s);
    let (seeded_it, ok) = solve(&mut s);
    assert!(ok);
    let mut c = Scene::new(&e).unwrap();
    let (fresh_it, ok) = solve(&mut c);
    assert!(ok);
    println!(
        "iterations: first solve {cold_it}, seeded re-solve {seeded_it}, flat start {fresh_it}"
    );
    // Measured 63 vs 251: the seed must save Newton iterations here.
    assert!(
        seeded_it < fresh_it,
        "seeded {seeded_it} vs flat {fresh_it}"
    );
    // The same mesh in both scenes (same design): compare the re-solved equilibrium with a
    // re-solve from the seeded one's own result (it is an equilibrium of `e`).
    assert_eq!(s.positions.len(), c.positions.len());
    let (again, _) = solve(&mut s);
    assert_eq!(again, 0, "already converged");
}

#[test]
fn a_ghost_toggle_on_the_same_geometry_reproduces_the_shape_exactly() {
    // Ghost → simulated → ghost keeps the mesh geometry; the seed interpolates vertex for
    // vertex (barycentric weights 1/0), so the positions carry over to round-off.
    let d = common::load("square-ghost-split");
    let mut s = Scene::new(&d).unwrap();
    assert!(solve(&mut s).1);
    let x0 = s.positions.clone();
    let e = edit::set_ghost(&d, 4, false).unwrap();
    s.set_design(&e).unwrap();
    assert_eq!(s.positions.len(), x0.len());
    let worst = s
        .positions
        .iter()
        .zip(&x0)
        .map(|(a, b)| (0..3).map(|k| (a[k] - b[k]).abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max);
    assert!(worst < 1e-9, "seed moved a vertex by {worst:.3e} mm");
}

#[test]
fn stretch_edit_keeps_the_mesh_and_re_solves_warm() {
    // Same topology: mesh and DOFs are kept, the rest state follows s (fabric rest = layout/s).
    let d = common::load("square-frame");
    let mut s = Scene::new(&d).unwrap();
    let (cold, ok) = solve(&mut s);
    assert!(ok);
    let n = s.positions.len();
    let e = edit::set_stretch(&d, 1.4).unwrap();
    assert!(s.set_design(&e).unwrap(), "a stretch edit keeps the mesh");
    assert_eq!(s.positions.len(), n);
    let (warm, ok) = solve(&mut s);
    assert!(ok);
    println!("stretch 1.3 → 1.4: warm re-solve {warm} iterations (first solve {cold})");
    assert!(warm < cold);
    // The warm result is an equilibrium of the edited design: a rebuilt scene put at the
    // same positions has zero force (up to the solver tolerance).
    let z = s.state.z.clone();
    let (_, rel) = s.force_at(&e, &z).unwrap();
    assert!(rel < 1e-8, "relative residual {rel:.3e}");
}

#[test]
fn edits_renumber_indices_and_round_trip() {
    let d = common::load("disk-cross");
    // Insert a control point on the boundary (rod 0) at t = 2.5: it lies on the old curve.
    let (e, i) = edit::insert_point(&d, 0, 2.5).unwrap();
    assert_eq!(i, d.control_points.len());
    let row = kps::design::spline::row(&d.rods[0].points, true, 2, 0.5);
    let p = row.eval2(&d.control_points);
    assert_eq!(e.control_points[i], p);
    assert_eq!(e.rods[0].points[3], i);
    assert_eq!(design::from_json(&design::to_json(&e)).unwrap(), e);
    // Remove it again: back to the original design exactly (widths stay uniform).
    let back = edit::remove_point(&e, i).unwrap();
    assert_eq!(back, d);
    // Split at a parameter = insert + pin.
    let (f, k) = edit::split_rod_at(&d, 0, 0.25).unwrap();
    assert!(f.splits.contains(&k));
    // Add a rod through a new point and an existing one, then remove it: original again.
    let (g, r) = edit::add_rod(
        &d,
        &[RodPoint::Existing(16), RodPoint::New([30.0, 30.0])],
        false,
    )
    .unwrap();
    assert_eq!(r, 3);
    assert_eq!(g.control_points.len(), 18);
    assert_eq!(edit::remove_rod(&g, 3).unwrap(), d);
    // Removing the cross rod 1 drops its unshared control points and renumbers.
    let h = edit::remove_rod(&d, 1).unwrap();
    assert_eq!(h.rods.len(), 2);
    assert!(h
        .rods
        .iter()
        .all(|r| r.points.iter().all(|&c| c < h.control_points.len())));
    // An anchor on a removed point is named, not dropped.
    let mut a = d.clone();
    a.anchors.push(kps::design::Anchor {
        selection: Selection::Points(vec![16]),
        offset: [0.0; 3],
    });
    let err = edit::remove_point(&a, 16).unwrap_err();
    assert!(err.message.contains("anchors[0]"), "{}", err.message);
}

#[test]
fn rejected_edits_name_the_problem() {
    let d = common::load("square-ghost-split");
    let msg = |r: kps::Result<Design>| r.unwrap_err().message;
    assert!(msg(edit::set_ghost(&d, 9, true)).contains("rod: 9 does not exist"));
    assert!(msg(edit::set_stretch(&d, -1.0)).contains("stretch"));
    assert!(msg(edit::set_stretch(&common::load("catenoid"), 1.2)).contains("tension"));
    assert!(msg(edit::set_split(&d, 7, true)).contains("control point 7"));
    assert!(edit::insert_point(&d, 0, 1.0)
        .unwrap_err()
        .message
        .contains("outside"));
    // Removing a corner would leave rods 0 and 3 with one point.
    assert!(msg(edit::remove_point(&d, 0)).contains("rod 0"));
    // A new rod crossing the boundary: the design validation names the crossing.
    let err = edit::add_rod(
        &d,
        &[RodPoint::New([60.0, 60.0]), RodPoint::New([200.0, 60.0])],
        false,
    )
    .unwrap_err();
    assert!(err.message.contains("adding rod 5"), "{}", err.message);
}

/// RMS per vertex of x − x0 after the best rigid alignment of x onto x0 (Kabsch).
fn aligned_rms(x: &[[f64; 3]], x0: &[[f64; 3]]) -> f64 {
    let flat = |p: &[[f64; 3]]| p.iter().flatten().copied().collect::<Vec<f64>>();
    let (a, t) = (common::aligned(&flat(x), &flat(x0)), flat(x0));
    let sum: f64 = a.iter().zip(&t).map(|(u, v)| (u - v) * (u - v)).sum();
    (sum / x.len() as f64).sqrt()
}

#[test]
fn stretch_derivative_matches_re_solved_equilibria() {
    // x_s = dz/ds against a fourth-order central difference of warm re-solves (h = 1e-3 in s,
    // Newton tolerance 1e-11, the solver's floor). The layout does not depend on s, so the fixed DOFs stay and the
    // re-solves are path-independent.
    let d = common::load("square-frame");
    let mut s = Scene::new(&d).unwrap();
    let tight = NewtonSettings {
        tolerance: 1e-11,
        ..NewtonSettings::default()
    };
    let (_, res) = s.solve(&tight, &mut |_, _, _| false);
    res.unwrap();
    let xs = s.stretch_derivative().unwrap();
    let s0 = d.membrane.as_ref().unwrap().stretch;
    let h = 1e-3;
    let mut at = |k: f64| {
        s.set_design(&edit::set_stretch(&d, s0 + k * h).unwrap())
            .unwrap();
        let (_, res) = s.solve(&tight, &mut |_, _, _| false);
        res.unwrap();
        s.state.z.clone()
    };
    let (p1, p2, m1, m2) = (at(1.0), at(2.0), at(-1.0), at(-2.0));
    let n = 3 * s.positions.len();
    let (mut err, mut norm) = (0.0f64, 0.0f64);
    for i in 0..n {
        let fd = (-p2[i] + 8.0 * p1[i] - 8.0 * m1[i] + m2[i]) / (12.0 * h);
        err = err.max((fd - xs[i]).abs());
        norm = norm.max(xs[i].abs());
    }
    println!(
        "dz/ds: max |x_s| {norm:.4e} mm, max error {:.3e} relative",
        err / norm
    );
    assert!(norm > 1.0, "the shape responds to the stretch");
    assert!(
        err <= 1e-5 * norm,
        "dz/ds error {:.3e} relative",
        err / norm
    );
}

#[test]
fn width_compensation_keeps_the_shape_closer_than_stretch_alone() {
    // Paper §5.1: raise s 1.3 → 1.36 on disk-cross (34 width parameters). Both designs are
    // re-solved warm from the same equilibrium; the compensated one must change the deployed
    // shape (rigidly aligned RMS per vertex) clearly less.
    let d = common::load("disk-cross");
    let mut s = Scene::new(&d).unwrap();
    assert!(solve(&mut s).1);
    let x0 = s.positions.clone();
    let c = kps::inverse::stretch::first_order(&mut s, 1.36).unwrap();
    println!(
        "predicted change: {:.3} mm uncompensated, {:.3} mm compensated; max |Δw|/w {:.3}, {} clamped, {:.3} s",
        c.predicted_uncompensated,
        c.predicted_compensated,
        c.max_relative_width_change,
        c.clamped,
        c.seconds
    );
    assert!(c.predicted_compensated < c.predicted_uncompensated);
    assert_eq!(c.design.membrane.as_ref().unwrap().stretch, 1.36);
    let change = |e: &Design| {
        let mut t = Scene::new(&d).unwrap();
        assert!(solve(&mut t).1);
        t.set_design(e).unwrap();
        assert!(solve(&mut t).1);
        aligned_rms(&t.positions, &x0)
    };
    let plain = change(&edit::set_stretch(&d, 1.36).unwrap());
    let comp = change(&c.design);
    println!("re-solved change: {plain:.3} mm stretch only, {comp:.3} mm compensated");
    // Measured 0.017 vs 0.341 mm (20×); the linearization is good to O(Δs²), so require 5×.
    assert!(
        comp < 0.2 * plain,
        "compensated {comp:.3} vs plain {plain:.3} mm"
    );
}

#[test]
fn the_design_report_finds_sagging_fabric_and_compressed_rods() {
    // The report is a function of the state. Shrink square-frame's flat layout uniformly by
    // 0.7: relative to the fabric rest (layout / 1.3) every triangle has both principal
    // stretches exactly 1.3 · 0.7 = 0.91 < 1 — one sagging region covering the whole fabric,
    // and the suggested stretch must make it tense: ≥ 1.3 / 0.91. Unscaled (λ = 1.3): none.
    let d = common::load("square-frame");
    let mut s = Scene::new(&d).unwrap();
    assert!(kps::export::report::sagging_regions(&s).is_empty());
    let mut z = s.state.z.clone();
    for v in 0..s.positions.len() {
        z[3 * v] *= 0.7;
        z[3 * v + 1] *= 0.7;
    }
    s.state = s.model.accept(&s.state, &z);
    s.positions = s.model.positions(&s.state);
    let regions = kps::export::report::sagging_regions(&s);
    assert_eq!(regions.len(), 1);
    let g = &regions[0];
    assert_eq!(g.triangles, s.triangles().len());
    assert!(
        (g.min_stretch - 0.91).abs() < 1e-12,
        "λ_min {}",
        g.min_stretch
    );
    let layout_area: f64 = s
        .triangles()
        .iter()
        .map(|t| kps::mesh::signed_area(&s.layout, t))
        .sum();
    assert!((g.area - layout_area).abs() < 1e-9 * layout_area);
    assert!((g.centroid[0] - 60.0).abs() < 1e-6 && (g.centroid[1] - 60.0).abs() < 1e-6);
    let rep: serde_json::Value =
        serde_json::from_str(&kps::export::report::design_report(&s)).unwrap();
    let sug = &rep["sagging_regions"][0]["suggestions"][0];
    assert_eq!(sug["action"], "increase_stretch");
    assert!(sug["stretch"].as_f64().unwrap() >= 1.3 / 0.91);
    // Shrunk rods are compressed by exactly 0.3 (every edge scales by 0.7).
    let rods = rep["most_compressed_rods"].as_array().unwrap();
    assert_eq!(rods.len(), d.rods.len());
    for r in rods {
        assert!((r["mean_strain"].as_f64().unwrap() + 0.3).abs() < 1e-12);
        assert_eq!(r["suggestions"][0]["action"], "ghost_rod");
    }
}
