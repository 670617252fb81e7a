//! Fabric mesh: conformity with the rods, quality, domain, and the harmonic rest map.

mod common;
use kps::mesh;
use kps::Scene;

fn edge_set(tris: &[[usize; 3]]) -> Vec<(usize, usize)> {
    let mut e: Vec<(usize, usize)> = tris
        .iter()
        .flat_map(|t| (0..3).map(move |k| (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3]))))
        .collect();
    e.sort_unstable();
    e.dedup();
    e
}

#[test]
fn every_rod_vertex_and_edge_is_in_the_mesh_for_every_bundled_design() {
    for (name, text) in common::bundled() {
        let d = kps::design::from_json(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        let s = Scene::new(&d).unwrap_or_else(|e| panic!("{name}: {e}"));
        if d.membrane.is_none() {
            assert!(s.triangles().is_empty());
            continue;
        }
        let edges = edge_set(s.triangles());
        let mut used = vec![false; s.layout.len()];
        for t in s.triangles() {
            for &v in t {
                used[v] = true;
            }
        }
        for (r, rod) in d.rods.iter().enumerate() {
            let vs = s.rod_vertices(r).unwrap();
            assert!(vs.len() >= 2, "{name}: rod {r} has {} vertices", vs.len());
            for &v in vs {
                assert!(used[v], "{name}: rod {r} vertex {v} is in no triangle");
            }
            let n = vs.len();
            let m = if rod.closed { n } else { n - 1 };
            for k in 0..m {
                let (a, b) = (vs[k], vs[(k + 1) % n]);
                assert!(
                    edges.binary_search(&(a.min(b), a.max(b))).is_ok(),
                    "{name}: rod {r} edge {a}-{b} is not a mesh edge"
                );
            }
        }
        // Every vertex is used (no stray outside vertices) and rod vertices come first.
        assert!(used.iter().all(|&u| u), "{name}: unused vertex");
        // Control point knots are exactly at the control points.
        for (i, c) in d.control_points.iter().enumerate() {
            let v = s.control_point_vertex(i).unwrap();
            assert!(v < s.rod_vertex_count());
            assert_eq!(s.layout[v], *c, "{name}: control point {i}");
        }
    }
}

#[test]
fn mesh_quality_and_orientation_on_bundled_designs() {
    for (name, text) in common::bundled() {
        let d = kps::design::from_json(&text).unwrap();
        if d.membrane.is_none() {
            continue;
        }
        let s = Scene::new(&d).unwrap();
        let h = d.resolution.membrane_edge;
        let mut min_angle = f64::INFINITY;
        let mut max_edge: f64 = 0.0;
        for t in s.triangles() {
            assert!(
                mesh::signed_area(&s.layout, t) > 0.0,
                "{name}: triangle not counter-clockwise"
            );
            for a in mesh::angles(&s.layout, t) {
                min_angle = min_angle.min(a.to_degrees());
            }
            for k in 0..3 {
                let (p, q) = (s.layout[t[k]], s.layout[t[(k + 1) % 3]]);
                max_edge = max_edge.max((p[0] - q[0]).hypot(p[1] - q[1]));
            }
        }
        // Rod junction angles in the bundled designs are ≥ 30°, so the refinement's limit is
        // reachable everywhere (spade's Ruppert refinement guarantees it away from small input
        // angles): 25°, or 20° where the lattice seeds the interior (src/mesh/lattice.rs).
        let limit = mesh::refinement_min_angle(&mesh::MeshSettings::default());
        assert_eq!(limit, 20.0);
        assert!(
            min_angle >= limit - 1e-9,
            "{name}: min angle {min_angle}° (limit {limit}°)"
        );
        // Area-bounded refinement with a 25° minimum angle keeps edges within ~2× the target.
        assert!(
            max_edge <= 2.5 * h,
            "{name}: longest edge {max_edge} mm vs target {h} mm"
        );
        let total: f64 = s
            .triangles()
            .iter()
            .map(|t| mesh::signed_area(&s.layout, t))
            .sum();
        assert!(total > 0.0);
    }
}

/// `MeshSettings::lattice = false` refines from the rod vertices alone: still conforming
/// (every rod edge a mesh edge), counter-clockwise, at its own 25° bound, with a vertex count
/// near the lattice mesh's (the lattice spacing √(2/3)·membrane_edge was chosen to match the
/// plain refinement's density: measured, the plain meshes have 2.2–5.8 % more vertices on
/// the bundled designs; the bounds allow a third either way).
#[test]
fn plain_refinement_without_the_lattice_is_conforming_at_25_degrees() {
    let plain = mesh::MeshSettings {
        lattice: false,
        ..Default::default()
    };
    assert_eq!(mesh::refinement_min_angle(&plain), 25.0);
    for (name, text) in common::bundled() {
        let d = kps::design::from_json(&text).unwrap();
        if d.membrane.is_none() {
            continue;
        }
        let s = Scene::with_settings(&d, &plain).unwrap();
        let edges = edge_set(s.triangles());
        for c in &s.sampling.chains {
            for w in c.vertices.windows(2) {
                let e = (w[0].min(w[1]), w[0].max(w[1]));
                assert!(
                    edges.binary_search(&e).is_ok(),
                    "{name}: rod edge {e:?} missing"
                );
            }
        }
        let mut min_angle = f64::INFINITY;
        for t in s.triangles() {
            assert!(mesh::signed_area(&s.layout, t) > 0.0, "{name}");
            for a in mesh::angles(&s.layout, t) {
                min_angle = min_angle.min(a.to_degrees());
            }
        }
        assert!(min_angle >= 25.0 - 1e-9, "{name}: min angle {min_angle}°");
        let lattice = Scene::new(&d).unwrap().layout.len() as f64;
        let ratio = s.layout.len() as f64 / lattice;
        assert!(
            (0.75..1.33).contains(&ratio),
            "{name}: {} vertices plain, {lattice} with the lattice",
            s.layout.len()
        );
    }
}

#[test]
fn holes_and_parts_are_respected() {
    let d = common::load("square-with-hole");
    let s = Scene::new(&d).unwrap();
    let area: f64 = s
        .triangles()
        .iter()
        .map(|t| mesh::signed_area(&s.layout, t))
        .sum();
    // 100×100 minus the 30×30 hole; all rods are straight (2-point splines).
    assert!((area - (10000.0 - 900.0)).abs() < 1e-6, "area {area}");
    let d = common::load("two-disks");
    let s = Scene::new(&d).unwrap();
    let area: f64 = s
        .triangles()
        .iter()
        .map(|t| mesh::signed_area(&s.layout, t))
        .sum();
    // Two Catmull-Rom discs of radius 40 sampled polygonally: within 0.5% of 2πr².
    let disc = 2.0 * std::f64::consts::PI * 1600.0;
    assert!((area / disc - 1.0).abs() < 5e-3, "area {area} vs {disc}");
    // No triangle bridges the two parts (gap between x = -10 and x = 10).
    for t in s.triangles() {
        let xs: Vec<f64> = t.iter().map(|&v| s.layout[v][0]).collect();
        assert!(xs.iter().all(|&x| x <= -9.0) || xs.iter().all(|&x| x >= 9.0));
    }
}

#[test]
fn harmonic_rest_map_reproduces_the_mesh_at_p0() {
    for (name, text) in common::bundled() {
        let d = kps::design::from_json(&text).unwrap();
        if d.membrane.is_none() {
            continue;
        }
        let mut s = Scene::new(&d).unwrap();
        let rest = s.rest_layout(&d).unwrap();
        let scale = s
            .layout
            .iter()
            .fold(0.0f64, |m, p| m.max(p[0].abs()).max(p[1].abs()));
        let err = rest
            .iter()
            .zip(&s.layout)
            .map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]))
            .fold(0.0, f64::max);
        assert!(
            err <= 1e-10 * scale,
            "{name}: harmonic map off by {err} (scale {scale})"
        );
    }
}

#[test]
fn moving_a_control_point_moves_interior_vertices_smoothly() {
    let d = common::load("disk-cross");
    let mut s = Scene::new(&d).unwrap();
    let mut p = d.parameters();
    // Move the centre junction (control point 16) by 6 mm (10% of the radius).
    p[2 * 16] += 6.0;
    p[2 * 16 + 1] -= 3.0;
    let d2 = d.with_parameters(&p).unwrap();
    let rest = s.rest_layout(&d2).unwrap();
    for t in s.triangles() {
        assert!(
            mesh::signed_area(&rest, t) > 0.0,
            "triangle inverted by a moderate move"
        );
    }
    // Smooth: interior displacement is bounded by the boundary displacement (maximum principle)
    // and varies gently between neighbours.
    let disp: Vec<[f64; 2]> = rest
        .iter()
        .zip(&s.layout)
        .map(|(a, b)| [a[0] - b[0], a[1] - b[1]])
        .collect();
    let maxd = disp.iter().map(|d| d[0].hypot(d[1])).fold(0.0, f64::max);
    assert!(maxd <= 6.0f64.hypot(3.0) + 1e-9);
    let rod_max = disp[..s.rod_vertex_count()]
        .iter()
        .map(|d| d[0].hypot(d[1]))
        .fold(0.0, f64::max);
    assert!(
        maxd <= rod_max + 1e-9,
        "maximum principle violated: {maxd} > {rod_max}"
    );
    for t in s.triangles() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let dd = (disp[a][0] - disp[b][0]).hypot(disp[a][1] - disp[b][1]);
            let el = (s.layout[a][0] - s.layout[b][0]).hypot(s.layout[a][1] - s.layout[b][1]);
            // Displacement gradient of order (move)/(distance to the rods) ≪ 1.
            assert!(dd <= 0.6 * el, "jump {dd} over an edge of {el}");
        }
    }
}
