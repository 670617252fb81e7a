//! Developer probe: one inverse case on one design, with the result optimization's progress
//! and report. Default: the drag benchmark's recovery case (control point 1 moved by 1.5 % of
//! the diameter, two widths scaled; `KPS_DX`, `KPS_W0`, `KPS_W1` change them; `KPS_COLD`
//! solves the perturbed design cold, `KPS_ONLY_SOLVE` stops after that solve and
//! `KPS_DESCENT` checks its final Newton direction against the energy). `KPS_TABLE1`: the
//! Table 1 inverse edit. `KPS_DRAG=fraction,rest`: a drag of the benchmark. `KPS_COMP=s`:
//! stretch compensation to stretch s.
use kps::inverse::edit::Edit;
use kps::inverse::result::{optimize, ResultSettings};
use kps::scene::Scene;
use kps::solve::newton::{no_progress, NewtonSettings};

/// Edit session on `s` with this goal, first-order target, then the result optimization
/// (10 SQP iterations, `rest` weight; `KPS_NOWD`: trial solves without the watchdog,
/// `KPS_TRIAL_TOL`: their tolerance), with
/// its progress and report printed.
fn edit_and_result(s: &mut Scene, verts: &[u32], goal: &[f64], w: &[f64], rest: f64) {
    let mut e = Edit::new(s).unwrap();
    e.set_goal(verts, goal, w).unwrap();
    let tg = e.target(s).unwrap();
    let mut rs = ResultSettings {
        max_iterations: 10,
        rest_weight: rest,
        ..Default::default()
    };
    if std::env::var("KPS_NOWD").is_ok() {
        rs.newton.watchdog = false;
    }
    if let Some(t) = std::env::var("KPS_TRIAL_TOL")
        .ok()
        .and_then(|v| v.parse().ok())
    {
        rs.newton.tolerance = t;
    }
    let t0 = std::time::Instant::now();
    let (rep, res) = optimize(&e, s, &tg.x_star, &rs, &mut |it, f| {
        println!(
            "  sqp it {it} F {f:.6e} t {:.2}",
            t0.elapsed().as_secs_f64()
        );
        false
    });
    println!(
        "seconds: solves {:.2}, S {:.2}, Gauss-Newton {:.2}, QP {:.2}",
        rep.seconds_solves, rep.seconds_sensitivity, rep.seconds_gauss_newton, rep.seconds_qp
    );
    println!(
        "trial Newton iterations (* accepted): {}",
        rep.trial_iterations
            .iter()
            .map(|(n, a)| format!("{n}{}", if *a { "*" } else { "" }))
            .collect::<Vec<_>>()
            .join(" ")
    );
    println!(
        "result: {} it, {} solves, {:.2} s, ok {}, {:.4} → {:.4}: {}",
        rep.iterations,
        rep.solves,
        rep.seconds,
        res.is_ok(),
        rep.goal_distance_before,
        rep.goal_distance_after,
        rep.message
    );
}

fn main() {
    let path = std::env::args().nth(1).unwrap();
    let d0 = kps::design::from_json(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let mut s = Scene::new(&d0).unwrap();
    let (r, _) = s.solve(&NewtonSettings::default(), &mut no_progress);
    println!(
        "cold: {} it, stable {}, E {:.8}",
        r.iterations, r.stable, r.energy
    );
    if let Ok(spec) = std::env::var("KPS_DRAG") {
        // The drag benchmark's soft lift: "fraction,rest_weight".
        let v: Vec<f64> = spec.split(',').map(|x| x.parse().unwrap()).collect();
        let c = s.control_point_vertex(0).unwrap();
        let (r, dz) = (0.15 * s.diameter(), v[0] * s.diameter());
        let x0 = s.reported_positions();
        let (mut verts, mut goal, mut w) = (Vec::new(), Vec::new(), Vec::new());
        for (k, p) in x0.iter().enumerate() {
            let d = (s.layout[k][0] - s.layout[c][0]).hypot(s.layout[k][1] - s.layout[c][1]);
            if d < r {
                verts.push(k as u32);
                w.push(1.0 - d / r);
                goal.extend([p[0], p[1], p[2] + dz]);
            }
        }
        edit_and_result(&mut s, &verts, &goal, &w, v[1]);
        return;
    }
    if let Ok(to) = std::env::var("KPS_COMP") {
        // Stretch compensation to this stretch, with its report.
        let to: f64 = to.parse().unwrap();
        let mut set = kps::inverse::stretch::CompensationSettings::default();
        if let Some(c) = std::env::var("KPS_CSTEP").ok().and_then(|v| v.parse().ok()) {
            set.continuation_step = c;
        }
        let (rep, d, res) = kps::inverse::stretch::compensate(&mut s, to, &set);
        println!(
            "compensation to {to}: ok {} design {}: predicted {:.4} / {:.4}, re-solved {:.4} / {:.4} mm, {} steps, {} solves, {:.2} s: {}",
            res.is_ok(),
            d.is_some(),
            rep.predicted_uncompensated,
            rep.predicted_compensated,
            rep.resolved_uncompensated,
            rep.resolved_compensated,
            rep.iterations,
            rep.solves,
            rep.seconds,
            rep.message
        );
        return;
    }
    if std::env::var("KPS_TABLE1").is_ok() {
        let (vs, goal, w) = kps_probes::table1_goal(&s);
        edit_and_result(&mut s, &vs, &goal, &w, 0.0);
        return;
    }
    let st0 = s.state.clone();
    let diameter = s.diameter();
    let nq = d0.control_points.len();
    let mut p = d0.parameters();
    let f = |k: &str, d: f64| {
        std::env::var(k)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(d)
    };
    p[2] += f("KPS_DX", 0.015) * diameter;
    p[2 * nq] *= f("KPS_W0", 1.2);
    p[3 * nq + 1] *= f("KPS_W1", 1.25);
    let dp = d0.with_parameters(&p).unwrap();
    let mut t = Scene::new(&d0).unwrap();
    t.restore(&d0, st0.clone(), true).unwrap();
    let warm = t.set_design(&dp).unwrap();
    println!("set_design warm path: {warm}");
    if std::env::var("KPS_COLD").is_ok() {
        t = Scene::new(&dp).unwrap();
    }
    if std::env::var("KPS_CHUNKS").is_ok() {
        let set = NewtonSettings {
            tolerance: 1e-11,
            max_iterations: 40,
            ..Default::default()
        };
        let comp = t.model.component.clone();
        let mut prev = t.reported_positions_flat();
        for k in 0..10 {
            let (sr, _) = t.solve(&set, &mut no_progress);
            let x = t.reported_positions_flat();
            let mut mx = [0.0f64; 2];
            for v in 0..x.len() / 3 {
                let d = ((x[3 * v] - prev[3 * v]).powi(2)
                    + (x[3 * v + 1] - prev[3 * v + 1]).powi(2)
                    + (x[3 * v + 2] - prev[3 * v + 2]).powi(2))
                .sqrt();
                mx[comp[v].min(1)] = mx[comp[v].min(1)].max(d);
            }
            println!(
                "chunk {k}: E {:.12} r {:.2e} max move comp0 {:.4} comp1 {:.4} mm",
                sr.energy, sr.residual, mx[0], mx[1]
            );
            prev = x;
        }
        return;
    }
    let set = NewtonSettings {
        tolerance: f("KPS_TOL", 1e-11),
        max_iterations: 400,
        ..Default::default()
    };
    let (sr, res) = t.solve(&set, &mut no_progress);
    if std::env::var("KPS_DESCENT").is_ok() {
        let m = &t.model;
        let st = t.state.clone();
        let nd = m.n_dofs();
        let (mut g, mut ga) = (vec![0.0; nd], vec![0.0; nd]);
        let e0 = m.assemble(&st, &mut g, &mut ga, None);
        if let kps::model::system::Fabric::Tension { films, .. } = &m.fabric {
            let mut q: Vec<(f64, usize)> = films
                .iter()
                .enumerate()
                .map(|(k, el)| {
                    let x = |i: usize| {
                        nalgebra::Vector3::new(
                            st.z[3 * el.v[i]],
                            st.z[3 * el.v[i] + 1],
                            st.z[3 * el.v[i] + 2],
                        )
                    };
                    let (a, b, c) = (x(0), x(1), x(2));
                    let n = (b - a).cross(&(c - a)).norm();
                    let s2 =
                        (b - a).norm_squared() + (c - b).norm_squared() + (a - c).norm_squared();
                    (n / s2, k)
                })
                .collect();
            q.sort_by(|a, b| a.0.total_cmp(&b.0));
            println!("smallest |n|/Σe²: {:?}", &q[..6]);
            let nrod = t.rod_vertex_count();
            for &(_, k) in &q[..2] {
                for &v in &films[k].v {
                    let anch = t.anchors.iter().any(|a| a.0 == v);
                    println!(
                        "  tri {k} v {v}: rod {} anchored {anch} layout {:?} x {:?}",
                        v < nrod,
                        t.layout[v],
                        &st.z[3 * v..3 * v + 3]
                    );
                }
            }
        }
        let solver = t.solver.as_mut().unwrap();
        let pd = solver.factor_at(m, &st);
        let nf = solver.free_dofs.len();
        let mut b = faer::Mat::<f64>::from_fn(nf, 1, |i, _| -g[solver.free_dofs[i]]);
        solver.solve_free(b.as_mut()).unwrap();
        let slope: f64 = (0..nf).map(|i| g[solver.free_dofs[i]] * b[(i, 0)]).sum();
        let pmax = (0..nf).map(|i| b[(i, 0)].abs()).fold(0.0, f64::max);
        println!("pd {pd}, E {e0:.12}, slope {slope:.3e}, |p|max {pmax:.3e}");
        for k in 0..50 {
            let a = 0.5f64.powi(k);
            let mut z = st.z.clone();
            for i in 0..nf {
                z[solver.free_dofs[i]] += a * b[(i, 0)];
            }
            let e = m.energy_trial(&st, &z);
            let (rot, inc) = m.step_limits(&st, &z);
            if k % 3 == 0 || k > 40 {
                println!("  α 2^-{k}: ΔE {:.3e}, α·slope {:.3e}, ratio {:.3}, rot {rot:.2e} inc {inc:.2e}", e - e0, a * slope, (e - e0) / (a * slope));
            }
        }
        return;
    }
    if std::env::var("KPS_ONLY_SOLVE").is_ok() {
        println!(
            "perturbed: {} it, stable {}, E {:.9}, {}",
            sr.iterations, sr.stable, sr.energy, sr.message
        );
        return;
    }
    println!(
        "warm perturbed: {} it, stable {}, ok {}, λmin {:.3e}",
        sr.iterations,
        sr.stable,
        res.is_ok(),
        sr.min_eigenvalue
    );
    for (i, h) in sr.history.iter().enumerate() {
        if i < 10 || i % 10 == 0 || i + 3 > sr.history.len() || std::env::var("KPS_ALL").is_ok() {
            println!(
                "  {i:3} r {:.3e} E {:.12} α {:.3} μ {:.1e} {:?}",
                h.residual, h.energy, h.alpha, h.regularization, h.kind
            );
        }
    }
    let goal = t.reported_positions_flat();
    let nv = s.layout.len();
    let verts: Vec<u32> = (0..nv as u32).collect();
    edit_and_result(&mut s, &verts, &goal, &vec![1.0; nv], 0.0);
}
