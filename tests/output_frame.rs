//! The output frame through the C ABI (`kps_scene_positions`, its documented rule): a part
//! without anchors is placed where its rod network best overlays its flat layout, whichever
//! vertices the solver's gauge holds. References are computed here from what the ABI returns:
//! the rule's optimality conditions, a rotated layout, a best rigid alignment, a finer mesh.

mod common;
use common::abi::*;
use kps::ffi::*;
use nalgebra::{Matrix3, Vector3};

/// Rod weights of the documented rule (rest rod length per vertex: half of each incident
/// simulated rod edge, in the layout) and the connected parts (rod edges and triangles).
fn weights_and_parts(s: &CScene, d: &kps::Design) -> (Vec<f64>, Vec<Vec<usize>>) {
    let l = s.layout();
    let n = l.len();
    let mut w = vec![0.0; n];
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], a: usize) -> usize {
        let mut r = a;
        while p[r] != r {
            r = p[r];
        }
        p[a] = r;
        r
    }
    let join = |a: usize, b: usize, p: &mut [usize]| {
        let (ra, rb) = (find(p, a), find(p, b));
        p[ra] = rb;
    };
    for (r, rod) in d.rods.iter().enumerate() {
        let c = s.rod_chain(r);
        let m = if rod.closed { c.len() } else { c.len() - 1 };
        for k in 0..m {
            let (a, b) = (c[k], c[(k + 1) % c.len()]);
            join(a, b, &mut parent);
            if !rod.ghost {
                let e = (l[a] - l[b]).norm();
                w[a] += 0.5 * e;
                w[b] += 0.5 * e;
            }
        }
    }
    for t in s.triangles() {
        join(t[0], t[1], &mut parent);
        join(t[1], t[2], &mut parent);
    }
    let mut parts: Vec<Vec<usize>> = Vec::new();
    let mut id = vec![usize::MAX; n];
    for v in 0..n {
        let r = find(&mut parent, v);
        if id[r] == usize::MAX {
            id[r] = parts.len();
            parts.push(Vec::new());
        }
        parts[id[r]].push(v);
    }
    (w, parts)
}

/// The design with its layout (control points and hole seeds) turned by 90° about z, exactly:
/// (x, y) → (−y, x), so the mesh is the same up to the rotation.
fn rotate_90(d: &kps::Design) -> kps::Design {
    let mut r = d.clone();
    let turn = |p: &mut [f64; 2]| *p = [-p[1], p[0]];
    r.control_points.iter_mut().for_each(turn);
    if let Some(m) = r.membrane.as_mut() {
        m.holes.iter_mut().for_each(turn);
    }
    assert!(r.anchors.is_empty());
    r
}

fn max_dist(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p - q).norm())
        .fold(0.0, f64::max)
}

/// The documented rule, checked by its optimality conditions on the reported positions X of
/// each part: the rod-length-weighted centroid over the layout's (at z = 0), and zero net
/// moment Σ w (X − c) × (L − c) (the derivative of Σ w |X − L|² along a rotation). Bounds:
/// 1e-9 of the design diameter and of Σ w |X − c| |L − c|, far below any placement error a
/// gauge would leave (the gauge frame was tilted up to 47°). Two-disks has two parts, each
/// placed on its own.
#[test]
fn unanchored_parts_overlay_their_layout() {
    for name in ["square-frame", "disk-cross", "two-disks"] {
        let d = common::load(name);
        let s = scene(&d);
        s.solve();
        let (x, l) = (s.positions(), s.layout());
        let (w, parts) = weights_and_parts(&s, &d);
        let diam = l.iter().map(|p| p.norm()).fold(0.0, f64::max) * 2.0;
        for (k, part) in parts.iter().enumerate() {
            let ws: f64 = part.iter().map(|&v| w[v]).sum();
            let cx = part.iter().map(|&v| x[v] * w[v]).sum::<Vector3<f64>>() / ws;
            let cl = part.iter().map(|&v| l[v] * w[v]).sum::<Vector3<f64>>() / ws;
            let (mut m, mut scale) = (Vector3::zeros(), 0.0);
            let mut cov = Matrix3::zeros();
            for &v in part {
                m += w[v] * (x[v] - cx).cross(&(l[v] - cl));
                scale += w[v] * (x[v] - cx).norm() * (l[v] - cl).norm();
                cov += w[v] * (x[v] - cx) * (x[v] - cx).transpose();
            }
            // The best-fit plane of the rod network (for the report, not the rule).
            let eig = cov.symmetric_eigen();
            let kmin = (0..3).min_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
            let n = eig.eigenvectors.column(kmin.unwrap()).into_owned();
            let z: Vec<f64> = part.iter().map(|&v| x[v].z).collect();
            let (zlo, zhi) = z
                .iter()
                .fold((f64::MAX, f64::MIN), |a, &b| (a.0.min(b), a.1.max(b)));
            eprintln!(
                "{name} part {k}: centroid {:.2e} from the layout's, net moment {:.2e} of {scale:.2e}, best-fit plane {:.2}° from level, height {:.3} mm",
                (cx - cl).norm(),
                m.norm(),
                n.z.abs().min(1.0).acos().to_degrees(),
                zhi - zlo
            );
            assert!(
                (cx - cl).norm() <= 1e-9 * diam,
                "{name}: centroid {cx} vs {cl}"
            );
            assert!(m.norm() <= 1e-9 * scale, "{name}: net moment {m}");
        }
    }
}

/// Rotating the whole layout by 90° about z (exactly: (x, y) → (−y, x), so the mesh is the same)
/// rotates the reported shape by 90° about z, to solver tolerance. Bound 1e-6 mm (the solves
/// reach residual 1e-9 relative; positions agree to ≈ 1e-8 mm in the warm re-solves of
/// test_sensitivity.c). Note: an exact 90° turn keeps the vertex numbering, and the gauge picks
/// its vertices by index and distance, so the gauge frame passed this too; it is a regression
/// check of equivariance. The tests that would have failed in the gauge frame are the rule's
/// optimality, the two resolutions and the pinned rod.
#[test]
fn a_rotated_layout_gives_the_rotated_shape() {
    for name in ["disk-cross", "square-with-hole"] {
        let d = common::load(name);
        let a = scene(&d);
        let b = scene(&rotate_90(&d));
        a.solve();
        b.solve();
        let rz = Matrix3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
        let xa: Vec<Vector3<f64>> = a.positions().iter().map(|p| rz * p).collect();
        let dev = max_dist(&xa, &b.positions());
        eprintln!("{name}: rotated by 90°, max deviation {dev:.2e} mm");
        assert!(dev < 1e-6, "{name}: {dev} mm");
    }
}

/// Frame continuity: after a 1 mm control-point move and a warm re-solve, no vertex moves by
/// more than twice what the best rigid alignment of the two shapes leaves (the rule uses rod
/// weights, the alignment all vertices equally, so they differ a little; a rigid jump of the
/// frame would not be bounded at all).
#[test]
fn a_small_edit_moves_the_shape_only_by_the_edit() {
    for (name, cp) in [("disk-cross", 3usize), ("square-frame", 2)] {
        let d = common::load(name);
        let s = scene(&d);
        s.solve();
        let x0 = s.positions();
        let mut e = d.clone();
        e.control_points[cp][0] += 1.0;
        s.set_design(&e);
        s.solve();
        let x1 = s.positions();
        let flat = |x: &[Vector3<f64>]| x.iter().flat_map(|p| [p.x, p.y, p.z]).collect::<Vec<_>>();
        let al = common::aligned(&flat(&x1), &flat(&x0));
        let al: Vec<Vector3<f64>> = al
            .chunks_exact(3)
            .map(|p| Vector3::new(p[0], p[1], p[2]))
            .collect();
        let (moved, aligned) = (max_dist(&x1, &x0), max_dist(&al, &x0));
        eprintln!("{name}: 1 mm edit of control point {cp}: max move {moved:.4} mm, after best alignment {aligned:.4} mm");
        assert!(
            moved <= 2.0 * aligned + 1e-6,
            "{name}: {moved} vs {aligned}"
        );
    }
}

/// Two resolutions of one design that reach the same state are placed alike: without any
/// alignment, the control-point vertices (present at both resolutions) of disk-cross with one
/// control point pulled out by 12 mm (no symmetry left to make this easy), at rod edge 2 /
/// membrane edge 4 mm and at 1.5 / 3 mm, agree to the discretization error: within 1.5× of what
/// their best rigid alignment leaves, plus 1e-3 of the diameter (the shape error between such
/// resolutions, bench/REPORT.md speed against error: 1e-3–3e-3 at these edges).
#[test]
fn two_resolutions_give_the_same_frame() {
    let mut d = common::load("disk-cross");
    d.control_points[0][0] += 12.0;
    let mut cps = Vec::new();
    let mut diam = 0.0f64;
    for (rod, mem) in [(2.0, 4.0), (1.5, 3.0)] {
        let mut e = d.clone();
        e.resolution.rod_edge = rod;
        e.resolution.membrane_edge = mem;
        let s = scene(&e);
        s.solve();
        let x = s.positions();
        diam = diam.max(s.layout().iter().map(|p| p.norm()).fold(0.0, f64::max) * 2.0);
        let pts: Vec<Vector3<f64>> = (0..d.control_points.len())
            .map(|i| {
                let mut v = 0u32;
                assert_eq!(
                    kps_scene_control_point_vertex(s.0, i, &mut v),
                    KpsStatus::KPS_OK
                );
                x[v as usize]
            })
            .collect();
        eprintln!("disk-cross (pulled) {rod}/{mem}: {} vertices", x.len());
        cps.push(pts);
    }
    let flat = |x: &[Vector3<f64>]| x.iter().flat_map(|p| [p.x, p.y, p.z]).collect::<Vec<_>>();
    let al = common::aligned(&flat(&cps[1]), &flat(&cps[0]));
    let al: Vec<Vector3<f64>> = al
        .chunks_exact(3)
        .map(|p| Vector3::new(p[0], p[1], p[2]))
        .collect();
    let (raw, aligned) = (max_dist(&cps[1], &cps[0]), max_dist(&al, &cps[0]));
    eprintln!("control points: {raw:.4} mm apart as reported, {aligned:.4} mm after best alignment (diameter {diam:.0} mm)");
    assert!(raw <= 1.5 * aligned + 1e-3 * diam, "{raw} vs {aligned}");
}

/// A part whose anchors leave one turn free (two pins: the pinned-pinned elastica) is turned
/// about the pin line so that its rod centroid lies straight above it (`initial: up`): the
/// midspan's y is 0 to the solve's resolution and its z is the full deflection, whatever turn the solve
/// stopped at (it used to stop turned: midspan y −1.9 or +4.2 mm at some resolutions). The pins
/// stay where they are. S of the reported positions against central differences of re-solved
/// equilibria (a control point and a width), to 1e-5 relative as in test_sensitivity.c: the
/// derivative includes the turn.
#[test]
fn pinned_rod_is_reported_upright_and_s_is_its_derivative() {
    for edge in [1.0, 1.7, 2.3] {
        let mut d = common::load("elastica");
        d.resolution.rod_edge = edge;
        let s = scene(&d);
        s.solve();
        let x = s.positions();
        let (mut mid, mut pins) = (0usize, (0u32, 0u32));
        assert_eq!(
            kps_scene_control_point_vertex(s.0, 1, &mut pins.0),
            KpsStatus::KPS_OK
        );
        mid = mid.max(pins.0 as usize);
        assert_eq!(
            kps_scene_control_point_vertex(s.0, 0, &mut pins.0),
            KpsStatus::KPS_OK
        );
        assert_eq!(
            kps_scene_control_point_vertex(s.0, 2, &mut pins.1),
            KpsStatus::KPS_OK
        );
        let (c, y_max) = (
            x.iter().fold(Vector3::zeros(), |a, p| a + p) / x.len() as f64,
            x.iter().map(|p| p.y.abs()).fold(0.0, f64::max),
        );
        eprintln!(
            "elastica rod_edge {edge}: midspan ({:.3e}, {:.6}) mm, max |y| {y_max:.2e}, centroid y {:.2e}",
            x[mid].y, x[mid].z, c.y
        );
        // y is the solve's own noise: at residual ≤ 1e-9 positions resolve to ~1e-9 mm
        // (measured up to 1.6e-9 mm at rod_edge 1.7), against a turned stop of 1.9–4.2 mm.
        assert!(y_max < 1e-8, "rod_edge {edge}: max |y| {y_max}");
        assert!(x[mid].z > 30.0);
        assert!((x[pins.0 as usize] - Vector3::zeros()).norm() < 1e-12);
        assert!((x[pins.1 as usize] - Vector3::new(50.0, 0.0, 0.0)).norm() < 1e-12);
    }
    // S against re-solved reported positions.
    let d = common::load("elastica");
    let s = scene(&d);
    s.solve_tight();
    let n = s.info().vertices;
    let np = s.info().parameters;
    let mut sm = vec![0.0; 3 * n * np];
    assert_eq!(
        kps_scene_sensitivity(s.0, sm.as_mut_ptr(), 3 * n, np),
        KpsStatus::KPS_OK
    );
    let p0 = d.parameters();
    for j in [3usize, 6 + 4] {
        // control point 1's y (moves the arch sideways in the layout), w_b of control point 1
        // Fourth-order central differences with h = 1e-2 (as test_sensitivity.c): truncation
        // ∝ h⁴ and solve noise ≈ 1e-9 mm / h both far below the bound.
        let h = 1e-2;
        let at = |dp: f64| {
            let mut p = p0.clone();
            p[j] += dp;
            let t = scene(&d);
            t.solve_tight();
            t.set_design(&d.with_parameters(&p).unwrap());
            t.solve_tight();
            t.positions()
        };
        let xs = [at(2.0 * h), at(h), at(-h), at(-2.0 * h)];
        let (mut err, mut scale) = (0.0f64, 0.0f64);
        for v in 0..n {
            for k in 0..3 {
                let fd = (-xs[0][v][k] + 8.0 * xs[1][v][k] - 8.0 * xs[2][v][k] + xs[3][v][k])
                    / (12.0 * h);
                err = err.max((fd - sm[3 * v + k + 3 * n * j]).abs());
                scale = scale.max(fd.abs());
            }
        }
        eprintln!("elastica S column {j}: max error {err:.2e} of {scale:.2e}");
        assert!(err <= 1e-5 * scale, "column {j}: {err} of {scale}");
    }
}
