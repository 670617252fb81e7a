//! The assembled system: gradient and Hessian of the whole scene against central differences
//! of the trial energy E_k (frames transported from the base), at random 3D states.

mod common;
use common::rng::Rng;
use kps::linalg::sparse::Assembler;
use kps::model::system::Model;
use kps::Scene;

/// A random smooth 3D state reached from the flat layout through a few accepted steps.
fn deformed(s: &Scene, rng: &mut Rng, amp: f64) -> kps::model::system::State {
    let m = &s.model;
    let mut st = s.state.clone();
    let d = s.diameter();
    let (a, b) = (rng.next() * 3.0, rng.next() * 3.0);
    for step in 1..=4 {
        let f = step as f64 / 4.0;
        let mut z = s.state.z.clone();
        for v in 0..m.n_vertices {
            let (x, y) = (s.layout[v][0] / d, s.layout[v][1] / d);
            z[3 * v + 2] = f * amp * d * ((a * x).sin() * (b * y).cos() + 0.3 * x * y);
            z[3 * v] += f * 0.01 * d * (b * y).sin();
        }
        for e in 0..m.n_edges {
            z[m.twist(e)] = f * 0.3 * ((e as f64) * 0.37).sin();
        }
        for j in 0..m.n_junctions {
            for k in 0..3 {
                z[m.omega(j) + k] = 0.05 * f * rng.next();
            }
        }
        st = m.accept(&st, &z);
    }
    st
}

fn check_scene(name: &str, seed: u64) {
    let d = common::load(name);
    let s = Scene::new(&d).unwrap();
    let m: &Model = &s.model;
    let mut rng = Rng(seed);
    let st = deformed(&s, &mut rng, 0.15);
    let nd = m.n_dofs();
    let free: Vec<Option<usize>> = (0..nd).map(Some).collect();
    let mut asm = Assembler::new(&free, nd, &m.element_dofs());
    let (mut g, mut gabs) = (vec![0.0; nd], vec![0.0; nd]);
    let e0 = m.assemble(&st, &mut g, &mut gabs, Some(&mut asm));
    let ek = m.energy_trial(&st, &st.z);
    assert!(
        (e0 - ek).abs() <= 1e-12 * e0.abs(),
        "{name}: E_k(z_k) = {ek} != E(z_k) = {e0}"
    );
    // Random direction, scaled per DOF kind (positions mm, angles rad).
    for trial in 0..3 {
        let v: Vec<f64> = (0..nd)
            .map(|i| {
                if i < 3 * m.n_vertices {
                    rng.next()
                } else {
                    0.1 * rng.next()
                }
            })
            .collect();
        let gv: f64 = g.iter().zip(&v).map(|(a, b)| a * b).sum();
        let mut hv = vec![0.0; nd];
        asm.mul(&v, &mut hv);
        let vhv: f64 = v.iter().zip(&hv).map(|(a, b)| a * b).sum();
        let e_at = |h: f64| {
            let z: Vec<f64> = st.z.iter().zip(&v).map(|(a, b)| a + h * b).collect();
            m.energy_trial(&st, &z)
        };
        let mut best_g = f64::INFINITY;
        let mut best_h = f64::INFINITY;
        for h in [1e-3, 3e-4, 1e-4, 3e-5, 1e-5] {
            let (ep, em) = (e_at(h), e_at(-h));
            best_g = best_g.min(((ep - em) / (2.0 * h) - gv).abs() / gv.abs().max(1e-300));
            best_h =
                best_h.min(((ep - 2.0 * e0 + em) / (h * h) - vhv).abs() / vhv.abs().max(1e-300));
        }
        // Gradient: central differences reach ~1e-8 relative; the second difference of the
        // energy is limited by round-off (ε E / h² ≈ 1e-16·E/1e-8) to ~1e-5 relative here.
        assert!(
            best_g < 1e-6,
            "{name} trial {trial}: gradient rel. error {best_g:.2e}"
        );
        assert!(
            best_h < 1e-4,
            "{name} trial {trial}: Hessian (vᵀHv) rel. error {best_h:.2e}"
        );
        eprintln!("{name} trial {trial}: grad {best_g:.1e} vHv {best_h:.1e}");
    }
}

#[test]
fn square_frame_gradient_and_hessian_match_finite_differences() {
    check_scene("square-frame", 7);
}

#[test]
fn disk_with_junctions_gradient_and_hessian_match_finite_differences() {
    check_scene("disk-cross", 11);
    check_scene("disk-spokes", 13);
}

#[test]
fn ghost_split_hole_and_tension_scenes_match_finite_differences() {
    check_scene("square-ghost-split", 17);
    check_scene("square-with-hole", 19);
    check_scene("catenoid", 23);
    check_scene("elastica", 29);
}

#[test]
fn parallel_fabric_assembly_is_bit_identical_to_serial() {
    // A mesh above the parallel threshold (4000 CSTs + hinges), at a non-planar state so
    // that every term is active: energy, gradient, force magnitudes and Hessian values must
    // agree bit for bit for 1, 2 and 3 threads (two fixed halves of the elements, the
    // second added at the end), and agree with the element-order serial loops (threads 0)
    // to round-off: each value is a sum of at most a few dozen element terms, so regrouping
    // moves it by ≤ ~30·ε·Σ|terms|, below 1e-12 of the largest value of the array.
    let mut d = common::load("disk-cross");
    d.resolution.membrane_edge = 1.4;
    let mut s = kps::Scene::new(&d).unwrap();
    let (n_tri, n_hinge) = (s.triangles().len(), s.model.hinges.len());
    assert!(
        n_tri + n_hinge > 4000,
        "{n_tri} triangles, {n_hinge} hinges"
    );
    let mut z = s.state.z.clone();
    for v in 0..s.positions.len() {
        let p = s.layout[v];
        z[3 * v + 2] = 8.0 * (-(p[0] * p[0] + p[1] * p[1]) / 2000.0).exp() + 0.02 * p[1];
    }
    s.state = s.model.accept(&s.state, &z);
    s.ensure_solver_default().unwrap();
    let nd = s.model.n_dofs();
    let mut runs = Vec::new();
    for threads in [0, 1, 2, 3] {
        let (model, state) = (&s.model, &s.state);
        let solver = s.solver.as_mut().unwrap();
        let (mut g, mut gabs) = (vec![0.0; nd], vec![0.0; nd]);
        let e =
            model.assemble_with_threads(state, &mut g, &mut gabs, Some(&mut solver.asm), threads);
        runs.push((e, g, gabs, solver.asm.mat.val().to_vec()));
    }
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<u64>>();
    let key = |r: &(f64, Vec<f64>, Vec<f64>, Vec<f64>)| {
        (r.0.to_bits(), bits(&r.1), bits(&r.2), bits(&r.3))
    };
    assert!(runs[1].3.iter().any(|&v| v != 0.0));
    for r in &runs[2..] {
        assert!(
            key(r) == key(&runs[1]),
            "the two-part assembly depends on the thread count"
        );
    }
    let close = |a: &[f64], b: &[f64], what: &str| {
        let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let dev = a
            .iter()
            .zip(b)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        assert!(
            dev <= 1e-12 * scale,
            "{what}: max deviation {dev:e} of {scale:e}"
        );
    };
    let (serial, two) = (&runs[0], &runs[1]);
    close(&[serial.0], &[two.0], "energy");
    close(&serial.1, &two.1, "gradient");
    close(&serial.2, &two.2, "force magnitudes");
    close(&serial.3, &two.3, "Hessian values");
}
