//! Sensitivity (docs/DESIGN.md §6) through the library: the assembled ∂g/∂p against central
//! differences of the gradient of rebuilt models, and S = dz/dp against central differences of
//! re-solved equilibria.

mod common;
use kps::model::system::{Model, State};
use kps::scene::rod_widths;
use kps::sensitivity::mixed::force_parameter_derivative;
use kps::solve::newton::{no_progress, NewtonSettings};
use kps::{Design, Scene};

/// A smooth non-planar state with non-trivial twists: the flat layout lifted by a few percent
/// of the diameter (frames from `initial_state`, so they are consistent), twists set.
fn bent_state(s: &Scene) -> State {
    let d = s.diameter();
    let x: Vec<[f64; 3]> = s
        .layout
        .iter()
        .map(|p| {
            let (u, v) = (p[0] / d, p[1] / d);
            [
                p[0] + 0.01 * d * (3.0 * v).sin(),
                p[1] - 0.01 * d * (2.0 * u).cos(),
                0.05 * d * (2.0 * u + 1.0).sin() * (3.0 * v + 0.5).cos(),
            ]
        })
        .collect();
    let mut st = s.model.initial_state(&x);
    for e in 0..s.model.n_edges {
        st.z[s.model.twist(e)] = 0.05 * ((e as f64) * 0.7).sin();
    }
    st
}

/// Gradient of the model rebuilt for design `d` (same topology) at the DOFs of `st`.
fn gradient_at(s: &mut Scene, d: &Design, st: &State) -> Vec<f64> {
    let layout = s.rest_layout(d).unwrap();
    let (wn, wb) = rod_widths(d, &s.sampling);
    let tris = s.triangles().to_vec();
    let m = Model::new(d, &s.network, &layout, &tris, &wn, &wb).unwrap();
    let mut st = st.clone();
    st.att = m
        .attachments
        .iter()
        .enumerate()
        .map(|(i, a)| st.att[i].with_body_frame(&a.att, &m.attach_y(&st.z, a)))
        .collect();
    let nd = m.n_dofs();
    let (mut g, mut gabs) = (vec![0.0; nd], vec![0.0; nd]);
    m.assemble(&st, &mut g, &mut gabs, None);
    g
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Every column of ∂g/∂p (position and width parameters, all element kinds the design has)
/// against central differences of the gradient. Steps: 1e-4 mm on positions (edges ≥ 2 mm, so
/// the O(h²) truncation is ~1e-9 relative) and 1e-6 mm on widths (≥ 0.3 mm). docs/DESIGN.md §9 asks
/// for ≤ 1e-6 relative; columns are compared in norm, relative to the column's own norm, with
/// a floor of 1e-9 of the largest column for columns that are (near) zero.
#[test]
fn force_parameter_derivative_matches_central_differences() {
    for name in [
        "square-frame",
        "disk-cross",
        "catenoid",
        "elastica",
        "square-ghost-split",
    ] {
        let d = common::load(name);
        let mut s = Scene::new(&d).unwrap();
        let st = bent_state(&s);
        s.ensure_rest_jacobian().unwrap();
        let (wn, wb) = rod_widths(&d, &s.sampling);
        // The first call builds the block pattern, the second fills it: bit-identical.
        let mut pattern = None;
        let mut g = None;
        for _ in 0..2 {
            let gi = force_parameter_derivative(
                &s.model,
                &st,
                &d,
                &s.layout,
                &wn,
                &wb,
                s.rest_jacobian().unwrap(),
                &mut pattern,
            );
            if let Some(g0) = &g {
                assert!(
                    *g0 == gi,
                    "{name}: the pattern fill differs from the build pass"
                );
            }
            g = Some(gi);
        }
        let g = g.unwrap();
        let p0 = d.parameters();
        let nq = d.control_points.len();
        let mut cols = Vec::new();
        for j in 0..p0.len() {
            let h = if j < 2 * nq { 1e-4 } else { 1e-6 };
            let mut pp = p0.clone();
            pp[j] += h;
            let gp = gradient_at(&mut s, &d.with_parameters(&pp).unwrap(), &st);
            pp[j] -= 2.0 * h;
            let gm = gradient_at(&mut s, &d.with_parameters(&pp).unwrap(), &st);
            let fd: Vec<f64> = gp
                .iter()
                .zip(&gm)
                .map(|(a, b)| (a - b) / (2.0 * h))
                .collect();
            let an: Vec<f64> = (0..fd.len()).map(|i| g[(i, j)]).collect();
            cols.push((j, an, fd));
        }
        let big = cols.iter().map(|c| norm(&c.2)).fold(0.0, f64::max);
        let mut worst: f64 = 0.0;
        for (j, an, fd) in &cols {
            let diff: Vec<f64> = an.iter().zip(fd).map(|(a, b)| a - b).collect();
            let rel = norm(&diff) / norm(fd).max(1e-9 * big);
            worst = worst.max(rel);
            assert!(rel <= 1e-6, "{name}: column {j}: relative error {rel:.3e}");
        }
        eprintln!(
            "{name}: ∂g/∂p worst column error {worst:.2e} over {} columns",
            cols.len()
        );
    }
}

fn solve_tight(s: &mut Scene) {
    let set = NewtonSettings {
        tolerance: 1e-11,
        ..Default::default()
    };
    let (rep, res) = s.solve(&set, &mut no_progress);
    res.unwrap_or_else(|e| panic!("{}: {e}", s.design.name));
    assert!(rep.stable);
}

/// S against central differences of equilibria re-solved (warm) at p ± h e_j, p ± 2h e_j, for a
/// sample of columns including positions and both widths. Tolerance 1e-5 relative (the
/// issue's). A second-order difference at h = 1e-3 mm was 3.8e-5 off on the (strongly
/// nonlinear) elastica, scaling as h², while at 1e-4 mm solver noise (residual 1e-11) reached
/// 3e-5; the fourth-order stencil at h = 1e-3 mm avoids both. Width columns are the most
/// sensitive (|S| up to 3e3) and a warm re-solve to residual 1e-11 (the round-off floor is
/// ≈ 2e-12) reproduces positions only to ≈ 2e-8 mm on the soft square frame, so widths use
/// h = 1e-2 mm (errors measured: 4e-9 … 1.5e-6, against 1.3e-5 at h = 1e-4). Rod-only scenes
/// whose gauge fixes a twist (a straight rod's spin, e.g. the elastica) are left out: twist is
/// measured against time-parallel reference frames, whose holonomy makes re-solves
/// path-dependent by O(h²) in that rigid rotation (measured: 1.3e-7 mm after a ±1e-3 loop).
#[test]
fn sensitivity_matches_resolved_equilibria() {
    for (name, columns) in [
        ("square-frame", vec![0usize, 3, 6, 9, 13]),
        ("disk-cross", vec![0, 5, 12, 21, 30, 41]),
    ] {
        let d = common::load(name);
        let mut base = Scene::new(&d).unwrap();
        solve_tight(&mut base);
        let x0 = base.positions.clone();
        let s = base.sensitivity().unwrap();
        let nv = x0.len();
        let sm = s.positions_column_major(nv);
        let p0 = d.parameters();
        let nq = d.control_points.len();
        // One scene walks through all the edits: the gauge rule is path-independent and each
        // warm solve lands on the (locally unique) equilibrium of its parameters.
        let mut sc = Scene::new(&d).unwrap();
        solve_tight(&mut sc);
        assert_eq!(sc.positions, x0);
        for &j in &columns {
            let j = j.min(p0.len() - 1);
            let h = if j < 2 * nq { 1e-3 } else { 1e-2 };
            let mut xs = Vec::new();
            for m in [2.0, 1.0, -1.0, -2.0] {
                let mut pp = p0.clone();
                pp[j] += m * h;
                assert!(sc.set_design(&d.with_parameters(&pp).unwrap()).unwrap());
                solve_tight(&mut sc);
                xs.push(sc.positions.clone());
            }
            // Fourth-order central difference (−f₂ + 8f₁ − 8f₋₁ + f₋₂)/12h.
            let fd: Vec<f64> = (0..nv)
                .flat_map(|v| (0..3).map(move |k| (v, k)))
                .map(|(v, k)| {
                    (-xs[0][v][k] + 8.0 * xs[1][v][k] - 8.0 * xs[2][v][k] + xs[3][v][k])
                        / (12.0 * h)
                })
                .collect();
            let an = &sm[j * 3 * nv..(j + 1) * 3 * nv];
            let diff: Vec<f64> = an.iter().zip(&fd).map(|(a, b)| a - b).collect();
            let rel = norm(&diff) / norm(&fd).max(1e-12);
            eprintln!(
                "{name}: S column {j}: |S| {:.3e}, relative error {rel:.2e}",
                norm(an)
            );
            assert!(rel <= 1e-5, "{name}: column {j}: relative error {rel:.3e}");
        }
    }
}
