//! The benchmark report (issue 4, docs/DESIGN.md §9): `cargo bench --bench report` writes
//! bench/REPORT.md and SVG plots. `KPS_BENCH_QUICK=1` runs a reduced set (for checking the
//! program itself); `KPS_BENCH_ONLY=drags` (or `compensation`) re-runs only that section and
//! splices it into the existing report. Timings are wall-clock on this machine, single-threaded numerics
//! (faer Par::Seq).

mod accuracy;
#[path = "../../tests/hard_cases/cases.rs"]
mod cases;
mod designs;
mod drags;
mod plot;
mod states;

use accuracy::Solution;
use kps::solve::newton::{no_progress, NewtonSettings, SolveReport};
use kps::{Design, Scene};
use serde_json::Value;
use std::fmt::Write as _;
use std::time::Instant;

fn sh(cmd: &str) -> String {
    std::process::Command::new("sh")
        .args(["-c", cmd])
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default()
}

fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines().find(|l| l.starts_with("VmHWM")).and_then(|l| {
                l.split_whitespace()
                    .nth(1)
                    .and_then(|v| v.parse::<f64>().ok())
            })
        })
        .unwrap_or(0.0)
        / 1024.0
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn solve(s: &mut Scene, max_it: u32) -> SolveReport {
    let set = NewtonSettings {
        max_iterations: max_it,
        ..Default::default()
    };
    s.solve(&set, &mut no_progress).0
}

/// Median times (s) of Hessian assembly, numeric factorization and a 1-RHS solve at the
/// scene's state. The factorization is of H + shift·diag (positive definite even at a saddle;
/// the supernodal LLT's cost does not depend on the values).
fn kernels(s: &mut Scene) -> (f64, f64, f64) {
    s.ensure_solver_default().unwrap();
    let nd = s.model.n_dofs();
    let (mut g, mut gabs) = (vec![0.0; nd], vec![0.0; nd]);
    let solver = s.solver.as_mut().unwrap();
    let mut ta = Vec::new();
    for _ in 0..5 {
        let t = Instant::now();
        s.model
            .assemble(&s.state, &mut g, &mut gabs, Some(&mut solver.asm));
        ta.push(t.elapsed().as_secs_f64());
    }
    let n = solver.asm.n;
    let mean = (0..n)
        .map(|i| solver.asm.mat.val()[solver.asm.diag[i]].abs())
        .sum::<f64>()
        / n as f64;
    for i in 0..n {
        let k = solver.asm.diag[i];
        solver.asm.mat.val_mut()[k] += mean;
    }
    let mut tf = Vec::new();
    for _ in 0..5 {
        let t = Instant::now();
        assert!(solver.refactor(), "shifted Hessian must factor");
        tf.push(t.elapsed().as_secs_f64());
    }
    let mut ts = Vec::new();
    let mut b = faer::Mat::<f64>::zeros(n, 1);
    for _ in 0..5 {
        b.col_mut(0).iter_mut().for_each(|x| *x = 1.0);
        let t = Instant::now();
        solver.solve_free(b.as_mut()).unwrap();
        ts.push(t.elapsed().as_secs_f64());
    }
    (median(ta), median(tf), median(ts))
}

fn solution(s: &Scene) -> Solution {
    Solution {
        layout: s.layout.clone(),
        positions: s.positions.clone(),
        triangles: s.triangles().to_vec(),
    }
}

fn with_resolution(v: &Value, rod: f64, mem: f64) -> Design {
    let mut w = v.clone();
    w["resolution"] = serde_json::json!({"rod_edge": rod, "membrane_edge": mem});
    designs::parse(&w)
}

fn load_value(name: &str) -> Value {
    let text = std::fs::read_to_string(format!("designs/{name}.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

fn ms(x: f64) -> String {
    format!("{:.1}", 1e3 * x)
}

/// The pinned-pinned elastica as one rod and as two rods meeting in a rigid junction at
/// midspan: time and midspan-deflection error against the closed form, per `rod_edge`. Returns
/// the two plot series.
fn elastica_ladder(md: &mut String, quick: bool) -> Vec<plot::Series> {
    let levels: &[f64] = if quick {
        &[2.0, 1.0]
    } else {
        &[4.0, 2.0, 1.0, 0.5, 0.25]
    };
    let _ = writeln!(
        md,
        "### elastica: one rod and through a junction
"
    );
    let _ = writeln!(md, "The pinned-pinned elastica of tests/junction_accuracy.rs (L = 100 mm, 0.3 × 1.5 mm PLA, chord 70 mm), once as one rod and once as two rods meeting in a rigid junction at midspan (same vertices). Error = midspan distance from the pin axis against the closed form δ = L k/K(k) = {:.6} mm, relative (not a surface error: there is no fabric). The one-rod error is second order down to a floor of ≈ 1e-5 set by the rod's axial strain (the closed form is inextensible); the junction must follow it.\n", designs::ELASTICA_DELTA);
    let _ = writeln!(md, "| rod_edge | vertices | one rod: iterations | solve ms | δ error | junction: iterations | solve ms | δ error |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|");
    let mut series = [Vec::new(), Vec::new()];
    for &h in levels {
        let mut cells = Vec::new();
        let mut vertices = 0;
        for (k, cut) in [false, true].into_iter().enumerate() {
            let mut s = Scene::new(&designs::parse(&designs::elastica(cut, h))).unwrap();
            let rep = solve(&mut s, 2000);
            let p = s.positions[s.control_point_vertex(1).unwrap()];
            let err = p[1].hypot(p[2]) / designs::ELASTICA_DELTA - 1.0;
            vertices = s.layout.len();
            cells.push(format!(
                "{} | {} | {:+.2e}{}",
                rep.iterations,
                ms(rep.seconds),
                err,
                if rep.stable { "" } else { " (not stable)" }
            ));
            series[k].push((rep.seconds, err.abs()));
        }
        let _ = writeln!(md, "| {h} | {vertices} | {} | {} |", cells[0], cells[1]);
    }
    let _ = writeln!(md);
    let [one, cut] = series;
    vec![
        plot::Series {
            label: "elastica δ, one rod".into(),
            points: one,
        },
        plot::Series {
            label: "elastica δ, junction".into(),
            points: cut,
        },
    ]
}

// ------------------------------------------------------------------------------------------

struct Table1Row {
    name: String,
    q: usize,
    rod_nodes: usize,
    vertices: usize,
    dofs: usize,
    build: f64,
    /// Cold solve with the default settings (coarse start from 2000 vertices).
    cold: SolveReport,
    /// Cold solve without the coarse start (every iteration on this mesh).
    direct: SolveReport,
    /// Its numeric factorizations (and how many were not positive definite).
    direct_factors: kps::linalg::cholesky::FactorCounts,
    kern: (f64, f64, f64),
    warm_fo: Warm,
    warm_s: Warm,
    s_t: kps::sensitivity::SensitivityTimings,
    modes_t: f64,
    inv: Option<InverseRow>,
    paper: &'static designs::PaperRow,
}

struct InverseRow {
    edit_new: f64,
    target: kps::inverse::edit::TargetResult,
    result: kps::inverse::result::ResultReport,
    status: String,
}

/// A 2 mm lift of the layout region around control point 0 (soft weights, 30% of the
/// diameter), every other vertex kept with weight 0.2; target, then the result (≤ 10 SQP
/// iterations).
fn inverse_row(s: &mut Scene) -> Option<InverseRow> {
    let t = Instant::now();
    let mut e = kps::inverse::edit::Edit::new(s).ok()?;
    let edit_new = t.elapsed().as_secs_f64();
    let nv = s.layout.len();
    let c = s.control_point_vertex(0)?;
    let r = 0.3 * s.diameter();
    let mut goal = Vec::with_capacity(3 * nv);
    let mut w = Vec::with_capacity(nv);
    // Goals are in the frame of the reported positions (the output frame).
    let x0 = s.reported_positions();
    for (v, &p) in x0.iter().enumerate() {
        let (dx, dy) = (
            s.layout[v][0] - s.layout[c][0],
            s.layout[v][1] - s.layout[c][1],
        );
        let d = dx.hypot(dy);
        if d < r {
            goal.extend([p[0], p[1], p[2] + 2.0]);
            w.push((1.0 - d / r).max(0.2));
        } else {
            goal.extend(p);
            w.push(0.2);
        }
    }
    let vs: Vec<u32> = (0..nv as u32).collect();
    e.set_goal(&vs, &goal, &w).ok()?;
    let target = e.target(s).ok()?;
    let set = kps::inverse::result::ResultSettings {
        max_iterations: 10,
        ..Default::default()
    };
    let (result, res) =
        kps::inverse::result::optimize(&e, s, &target.x_star, &set, &mut |_, _| false);
    Some(InverseRow {
        edit_new,
        target,
        status: match res {
            Ok(()) => "converged".into(),
            Err(e) => format!("{:?}", e.kind),
        },
        result,
    })
}

impl Table1Row {
    /// Mean positive definite factorization of the direct solve (s): the denominator of the
    /// per-iteration ratio, measured over the same period as the iterations.
    fn solve_factor(&self) -> f64 {
        self.direct_factors.mean_ok_seconds()
    }
}

/// A warm re-solve after an edit: (iterations, seconds incl. `set_design`, stable), the
/// `set_design` part, the solve's numeric factorizations and its per-iterate times.
struct Warm {
    iterations: u32,
    seconds: f64,
    stable: bool,
    set_design: f64,
    factorizations: u64,
    iterate_seconds: Vec<f64>,
    /// Residual of each iterate, the first at the warm start (after the predictor).
    residuals: Vec<f64>,
    /// Smallest Hessian eigenvalue estimate at the result.
    min_eigenvalue: f64,
}

fn warm_edit(s: &mut Scene, d: &Design, p: &[f64]) -> Warm {
    let t = Instant::now();
    s.set_design(&d.with_parameters(p).unwrap()).unwrap();
    let set_design = t.elapsed().as_secs_f64();
    let calls = |s: &Scene| s.solver.as_ref().map_or(0, |x| x.factor_counts().calls);
    let before = calls(s);
    let r = solve(s, 500);
    Warm {
        iterations: r.iterations,
        seconds: t.elapsed().as_secs_f64(),
        stable: r.stable,
        set_design,
        factorizations: calls(s) - before,
        iterate_seconds: r.history.iter().map(|h| h.seconds).collect(),
        residuals: r.history.iter().map(|h| h.residual).collect(),
        min_eigenvalue: r.min_eigenvalue,
    }
}

/// Mean time of a direct solve's iterations that stepped from a positive definite Hessian
/// and of those that regularized (count, mean s), and its last iterate's (the convergence
/// check: assembly, factorization, stability estimate).
fn iteration_split(r: &SolveReport) -> ((usize, f64), (usize, f64), f64) {
    let n = r.history.len().saturating_sub(1);
    let steps = &r.history[..n];
    let mean = |pd: bool| {
        let t: Vec<f64> = steps
            .iter()
            .filter(|h| (h.regularization == 0.0) == pd)
            .map(|h| h.seconds)
            .collect();
        (t.len(), t.iter().sum::<f64>() / t.len().max(1) as f64)
    };
    (
        mean(true),
        mean(false),
        r.history.last().map_or(0.0, |h| h.seconds),
    )
}

fn table1(md: &mut String, quick: bool) -> Vec<Table1Row> {
    let mut rows = Vec::new();
    for (k, paper) in designs::TABLE1.iter().enumerate() {
        if quick && k > 0 {
            break;
        }
        eprintln!("table 1: {}", paper.name);
        let v = designs::tuned(paper, [5, 4, 6, 2][k]);
        std::fs::write(
            format!("bench/designs/{}.json", paper.name),
            serde_json::to_string_pretty(&v).unwrap(),
        )
        .unwrap();
        let d = designs::parse(&v);
        let (direct, direct_factors) = {
            let mut s = Scene::new(&d).unwrap();
            let set = NewtonSettings {
                max_iterations: 1000,
                coarse_start_vertices: 0,
                ..Default::default()
            };
            let rep = s.solve(&set, &mut no_progress).0;
            let counts = s
                .solver
                .as_ref()
                .map(|x| x.factor_counts())
                .unwrap_or_default();
            (rep, counts)
        };
        let t = Instant::now();
        let mut s = Scene::new(&d).unwrap();
        let build = t.elapsed().as_secs_f64();
        let cold = solve(&mut s, 1000);
        let info = s.info();
        let kern = kernels(&mut s);
        // Restore the converged factorization state (kernels shifted the Hessian in place).
        let _ = solve(&mut s, 10);
        let p0 = d.parameters();
        let mut p1 = p0.clone();
        p1[0] += 1.0;
        // No S is cached yet: this warm start is the first-order step.
        let warm_fo = warm_edit(&mut s, &d, &p1);
        let _ = warm_edit(&mut s, &d, &p0);
        let s_t = s.sensitivity().map(|x| x.timings).unwrap_or_default();
        let t = Instant::now();
        let _ = s.modes(8);
        let modes_t = t.elapsed().as_secs_f64();
        let warm_s = warm_edit(&mut s, &d, &p1);
        let inv = inverse_row(&mut s);
        rows.push(Table1Row {
            name: paper.name.to_string(),
            q: d.control_points.len(),
            rod_nodes: info.rod_vertices,
            vertices: info.vertices,
            dofs: info.dofs,
            build,
            cold,
            direct,
            direct_factors,
            kern,
            warm_fo,
            warm_s,
            s_t,
            modes_t,
            inv,
            paper,
        });
    }
    let _ = writeln!(md, "## Table 1 sizes\n");
    let _ = writeln!(md, "Procedural designs (bench/designs/*.json): a wavy outer loop, an inner loop and radial spokes (every spoke end a T junction), Q control points as in the paper; `rod_edge` and `membrane_edge` tuned by bisection to the paper's rod-node and membrane-node counts (the paper's membrane nodes read as fabric vertices not on rods, so the target is rod + membrane nodes in total: with all vertices counted, a conforming 25° mesh of these networks needs ≥ 3× the rod nodes). Cold = from the flat layout with the default settings (a scene of ≥ 2000 vertices first solves the design at twice the edge lengths, recursively, and starts from that shape; iterations include the coarse levels'); direct = from the flat layout without that coarse start (the per-iteration time and its ratio to one factorization use this solve, whose iterations are all on the row's mesh; its factorizations per iteration count the failed unregularized attempts and the regularization retries of indefinite iterations); warm = control point 0 moved by 1 mm (set_design + solve), with the default warm start without S (one solve with the previous equilibrium's factorization on the central difference of the edited and the mirrored design's gradients, ≈ x + SΔp to second order) and with x + SΔp (S cached). Kernels at the equilibrium: Hessian assembly, one numeric factorization, one 1-RHS solve (medians of 5). The per-iteration ratios divide by the mean wall time of the direct solve's own positive definite factorizations, timed over the same period as its iterations (the shared machine's speed drifts within a run, so a kernel timed at another moment can differ by tens of percent).\n");
    let _ = writeln!(md, "| design | Q | rod nodes (paper) | vertices (paper rod + membr.) | DOFs | build ms | cold: it / ms / stable | direct cold: it / ms / stable | direct: factorizations per it (not PD) | ms per it | assembly ms | factor ms | factor ms in the direct solve (mean PD) | solve ms | it ÷ factor in the solve | warm first-order step: it / ms | warm x+SΔp: it / ms | paper statics ms | cold ÷ paper | warm ÷ paper |");
    let _ = writeln!(
        md,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for r in &rows {
        let per_it = r.direct.seconds / r.direct.iterations.max(1) as f64;
        let best_warm = r.warm_s.seconds.min(r.warm_fo.seconds);
        let _ = writeln!(
            md,
            "| {} | {} | {} ({}) | {} ({}) | {} | {} | {} / {} / {} | {} / {} / {} | {:.2} ({}) | {} | {} | {} | {} | {} | {:.2} | {} / {} | {} / {} | {} | {:.2} | {:.3} |",
            r.name, r.q, r.rod_nodes, r.paper.rod_nodes, r.vertices, r.paper.rod_nodes + r.paper.membrane_nodes, r.dofs,
            ms(r.build), r.cold.iterations, ms(r.cold.seconds), r.cold.stable,
            r.direct.iterations, ms(r.direct.seconds), r.direct.stable,
            r.direct_factors.calls as f64 / r.direct.iterations.max(1) as f64, r.direct_factors.failed, ms(per_it),
            ms(r.kern.0), ms(r.kern.1), ms(r.solve_factor()), ms(r.kern.2), per_it / r.solve_factor(),
            r.warm_fo.iterations, ms(r.warm_fo.seconds), r.warm_s.iterations, ms(r.warm_s.seconds), r.paper.statics_ms,
            1e3 * r.cold.seconds / r.paper.statics_ms, 1e3 * best_warm / r.paper.statics_ms
        );
    }
    let _ = writeln!(md, "\nWhere the time goes. Direct solve: mean time of the iterations that stepped from a positive definite Hessian (one assembly, one factorization, one solve, the line search) and of those that regularized (the failed unregularized attempt unless certified indefinite, the regularization tries, Lanczos solves of escapes), each ÷ one factorization; the last iterate's convergence check. Warm first-order step: `set_design` (remap, predictor: two gradients and one solve with the previous factorization) and each iterate's time.\n");
    let _ = writeln!(md, "| design | PD iterations: n / mean ms / ÷ factor | indefinite: n / mean ms / ÷ factor | final check ms | warm: set_design ms | warm: factorizations / stable | warm: ms per iterate |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|");
    for r in &rows {
        let ((npd, tpd), (nin, tin), last) = iteration_split(&r.direct);
        let per: Vec<String> = r.warm_fo.iterate_seconds.iter().map(|&t| ms(t)).collect();
        let _ = writeln!(
            md,
            "| {} | {} / {} / {:.2} | {} / {} / {:.2} | {} | {} | {} / {} | {} |",
            r.name,
            npd,
            ms(tpd),
            tpd / r.solve_factor(),
            nin,
            ms(tin),
            tin / r.solve_factor(),
            ms(last),
            ms(r.warm_fo.set_design),
            r.warm_fo.factorizations,
            r.warm_fo.stable,
            per.join(", ")
        );
    }
    let _ = writeln!(md, "\n### Sensitivity and modes at Table 1 sizes\n");
    let _ = writeln!(md, "S = dx/dp with 4Q columns: rest Jacobian (harmonic multi-RHS, once per topology), ∂g/∂p assembly, factorization (≈ 0 when S follows a converged solve, whose factorization is reused, as here), the multi-RHS solve; modes = projection + SVD of S P for k = 8 (S cached). Goals: S + modes ≤ 1 s at Car size; ≤ 1.5× the multi-RHS solve alone.\n");
    let _ = writeln!(md, "| design | columns | rest Jacobian ms | ∂g/∂p ms | factor ms | multi-RHS solve ms | S total ms | modes ms | (S + modes) ÷ solve |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
    for r in &rows {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {:.2} |",
            r.name,
            4 * r.q,
            ms(r.s_t.rest_jacobian),
            ms(r.s_t.assembly),
            ms(r.s_t.factorization),
            ms(r.s_t.solve),
            ms(r.s_t.total),
            ms(r.modes_t),
            (r.s_t.total + r.modes_t) / r.s_t.solve.max(1e-12)
        );
    }
    let _ = writeln!(md, "\n### Inverse design at Table 1 sizes\n");
    let _ = writeln!(md, "Edit: lift the layout region around control point 0 (radius 30% of the diameter, soft weights) by 2 mm, every other vertex kept with weight 0.2. Goal in the frame of the reported positions. Edit snapshot (S cached from the row above), first-order target (eq. 7, within its trust region) and its force evaluation, then the result optimization (eq. 8, default objective: the goal itself, weighted) capped at 10 SQP iterations (default 8 trial solves per iteration, each capped at 100 Newton iterations) to bound the benchmark's time. Paper: target 5–146 ms, result 3.3–8.1 s; goals: target ≤ 10 ms at 88 control points, result ≤ 1 s.\n");
    let _ = writeln!(md, "| design | Q | edit snapshot ms | target ms | force eval ms | goal distance mm: start → target (predicted; step fraction) | force residual | result: it / solves / s | goal distance after result mm (closed) | objective start → end | outcome | paper target ms | paper result s |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in &rows {
        if let Some(i) = &r.inv {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} | {:.3} → {:.3} ({:.2}) | {:.2e} | {} / {} / {:.2} | {:.3} ({:.0} %) | {:.3e} → {:.3e} | {} | {} | {} |",
                r.name, r.q, ms(i.edit_new), ms(i.target.seconds), ms(i.target.force_seconds),
                i.target.initial_error, i.target.predicted_error, i.target.step_fraction,
                i.target.force_residual, i.result.iterations, i.result.solves, i.result.seconds,
                i.result.goal_distance_after,
                100.0 * kps::inverse::edit::fraction_closed(i.result.goal_distance_before, i.result.goal_distance_after),
                i.result.initial_objective, i.result.objective, i.status, r.paper.target_ms, r.paper.result_s
            );
        } else {
            let _ = writeln!(
                md,
                "| {} | {} | (edit failed) | | | | | | | | | | |",
                r.name, r.q
            );
        }
    }
    rows
}

// ------------------------------------------------------------------------------------------

struct AccRow {
    rod: f64,
    mem: f64,
    vertices: usize,
    build: f64,
    rep: SolveReport,
    err: (f64, f64),
}

fn accuracy(md: &mut String, quick: bool) -> Vec<(String, Vec<AccRow>)> {
    // (name, design, rod_edge and membrane_edge at factor 1, extra coarsest level): the
    // square frame (120 mm) also runs at 32/64 mm, 4 rod edges per side, to show where
    // the 1 % error goal is reached; the disks' rods would be too coarse to mesh there.
    let cases: Vec<(&str, Value, f64, f64, bool)> = vec![
        ("square-frame", load_value("square-frame"), 2.0, 4.0, true),
        ("disk-cross", load_value("disk-cross"), 2.0, 4.0, false),
        ("disk-ring", designs::disk_ring(), 2.0, 4.0, false),
    ];
    let mut all = Vec::new();
    for (name, v, r0, m0, coarsest) in cases.iter().take(if quick { 1 } else { 3 }) {
        eprintln!("accuracy: {name}");
        let levels: Vec<f64> = if quick {
            vec![4.0, 2.0, 1.0]
        } else if *coarsest {
            vec![16.0, 8.0, 4.0, 2.0, 1.0, 0.5, 0.25]
        } else {
            vec![8.0, 4.0, 2.0, 1.0, 0.5, 0.25]
        };
        let mut sols = Vec::new();
        let mut rows = Vec::new();
        for &f in &levels {
            let (rod, mem) = (r0 * f, m0 * f);
            let d = with_resolution(v, rod, mem);
            let t = Instant::now();
            let mut s = Scene::new(&d).unwrap();
            let build = t.elapsed().as_secs_f64();
            let rep = solve(&mut s, 2000);
            eprintln!(
                "  {rod}/{mem}: {} vertices, {} it, {:.2} s, stable {}",
                s.layout.len(),
                rep.iterations,
                rep.seconds,
                rep.stable
            );
            rows.push(AccRow {
                rod,
                mem,
                vertices: s.layout.len(),
                build,
                rep,
                err: (0.0, 0.0),
            });
            sols.push((solution(&s), s.diameter()));
        }
        let reference = sols.last().unwrap();
        for (k, row) in rows.iter_mut().enumerate() {
            row.err = accuracy::shape_error(&sols[k].0, &reference.0, reference.1);
        }
        all.push((name.to_string(), rows));
    }
    let _ = writeln!(md, "## Speed against error\n");
    let _ = writeln!(md, "Each design solved cold (from the flat layout) at successively halved `rod_edge` and `membrane_edge`; the finest is the reference. Error = distance between the deformed surfaces sampled at the reference's layout vertices (barycentric in the coarse layout mesh), after the best rigid alignment (each resolution's 3-2-1 gauge differs), relative to the design diameter. Time = Newton time (mesh build listed separately; levels of ≥ 2000 vertices use the default coarse start, their iterations include the coarse levels'). Convergence of the reference: the error ratio between successive levels (≈ 4 for second order) and the error of the second-finest level bound the reference's own error.\n");
    for (name, rows) in &all {
        let _ = writeln!(md, "### {name}\n");
        let _ = writeln!(md, "| rod_edge | membrane_edge | vertices | build ms | iterations | solve ms | stable | RMS error | max error | RMS ratio to next |");
        let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|");
        for (k, r) in rows.iter().enumerate() {
            let ratio = if k + 2 < rows.len() && rows[k + 1].err.0 > 0.0 {
                format!("{:.2}", r.err.0 / rows[k + 1].err.0)
            } else {
                "—".into()
            };
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} | {} | {} | {:.2e} | {:.2e} | {} |",
                r.rod,
                r.mem,
                r.vertices,
                ms(r.build),
                r.rep.iterations,
                ms(r.rep.seconds),
                r.rep.stable,
                r.err.0,
                r.err.1,
                ratio
            );
        }
        let _ = writeln!(md);
    }
    let elastica = elastica_ladder(md, quick);
    let series: Vec<plot::Series> = all
        .iter()
        .map(|(n, rows)| plot::Series {
            label: n.clone(),
            points: rows
                .iter()
                .filter(|r| r.err.0 > 0.0)
                .map(|r| (r.rep.seconds, r.err.0))
                .collect(),
        })
        .chain(elastica)
        .collect();
    plot::loglog(
        std::path::Path::new("bench/speed_vs_error.svg"),
        "Cold solve time against RMS shape error",
        "solve time (s)",
        "relative error (RMS / diameter; elastica: midspan δ)",
        &series,
    );
    let _ = writeln!(md, "![speed against error](speed_vs_error.svg)\n");
    all
}

// ------------------------------------------------------------------------------------------

struct ScaleRow {
    vertices: usize,
    dofs: usize,
    build: f64,
    kern: (f64, f64, f64),
    first10: f64,
    full: Option<SolveReport>,
    peak_mb: f64,
}

fn scaling(md: &mut String, quick: bool) -> Vec<ScaleRow> {
    let v = load_value("square-frame");
    let fs: Vec<f64> = if quick {
        vec![1.4, 1.0]
    } else {
        vec![1.4, 1.0, 0.7, 0.5, 0.35, 0.25, 0.18, 0.125]
    };
    let mut rows = Vec::new();
    for f in fs {
        let d = with_resolution(&v, 2.0 * f, 4.0 * f);
        let t = Instant::now();
        let mut s = Scene::new(&d).unwrap();
        let build = t.elapsed().as_secs_f64();
        let n = s.layout.len();
        eprintln!("scaling: {n} vertices");
        let kern = kernels(&mut s);
        let mut s = Scene::new(&d).unwrap();
        let r10 = solve(&mut s, 10);
        let first10 = r10.seconds / r10.iterations.max(1) as f64;
        let full = if n <= 30_000 {
            let mut s = Scene::new(&d).unwrap();
            Some(solve(&mut s, 2000))
        } else {
            None
        };
        rows.push(ScaleRow {
            vertices: n,
            dofs: s.model.n_dofs(),
            build,
            kern,
            first10,
            full,
            peak_mb: peak_rss_mb(),
        });
    }
    let _ = writeln!(md, "## Scaling\n");
    let _ = writeln!(md, "Square frame, `rod_edge`/`membrane_edge` = 2/4 mm scaled by a common factor. Kernels at the flat layout (assembly; numeric factorization of the shifted Hessian; 1-RHS solve); mean time per iteration of the first 10 Newton iterations (they include regularization retries at the saddle); full cold solves up to 30k vertices (default settings: from 2000 vertices with the coarse start). Peak RSS is the process high-water mark after each size (sizes ascending).\n");
    let _ = writeln!(md, "| vertices | DOFs | build ms | assembly ms | factor ms | solve ms | ms per iteration (first 10) | full solve: it / s / stable | ms per iteration (full) | peak RSS MB |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|");
    for r in &rows {
        let (full, per) = match &r.full {
            Some(f) => (
                format!("{} / {:.2} / {}", f.iterations, f.seconds, f.stable),
                ms(f.seconds / f.iterations.max(1) as f64),
            ),
            None => ("—".into(), "—".into()),
        };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.0} |",
            r.vertices,
            r.dofs,
            ms(r.build),
            ms(r.kern.0),
            ms(r.kern.1),
            ms(r.kern.2),
            ms(r.first10),
            full,
            per,
            r.peak_mb
        );
    }
    let pts = |f: &dyn Fn(&ScaleRow) -> f64| {
        rows.iter()
            .map(|r| (r.vertices as f64, f(r)))
            .collect::<Vec<_>>()
    };
    let it_pts = pts(&|r| r.first10);
    let fac_pts = pts(&|r| r.kern.1);
    let asm_pts = pts(&|r| r.kern.0);
    let solve_pts: Vec<(f64, f64)> = rows
        .iter()
        .filter_map(|r| r.full.as_ref().map(|f| (r.vertices as f64, f.seconds)))
        .collect();
    let _ = writeln!(
        md,
        "\nFitted exponents (time ∝ vertices^k): per iteration k = {:.2}, factorization k = {:.2}, assembly k = {:.2}{}.\n",
        plot::fitted_exponent(&it_pts),
        plot::fitted_exponent(&fac_pts),
        plot::fitted_exponent(&asm_pts),
        if solve_pts.len() >= 2 { format!(", full solve k = {:.2}", plot::fitted_exponent(&solve_pts)) } else { String::new() }
    );
    plot::loglog(
        std::path::Path::new("bench/scaling.svg"),
        "Scaling with mesh size (square frame)",
        "vertices",
        "seconds",
        &[
            plot::Series {
                label: "per iteration".into(),
                points: it_pts,
            },
            plot::Series {
                label: "factorization".into(),
                points: fac_pts,
            },
            plot::Series {
                label: "assembly".into(),
                points: asm_pts,
            },
            plot::Series {
                label: "full solve".into(),
                points: solve_pts,
            },
        ],
    );
    let _ = writeln!(md, "![scaling](scaling.svg)\n");
    rows
}

fn hard_cases(md: &mut String, quick: bool) {
    let _ = writeln!(md, "## Hard cases\n");
    let _ = writeln!(md, "The suite of tests/hard_cases.rs (its tests assert these outcomes: stable, or KPS_ERROR_NOT_CONVERGED with the last accepted iterate and a message; never NaN). Residual = dimensionless ‖g‖/‖Σ|g_e|‖; the plot shows every case's residual history.\n");
    let _ = writeln!(
        md,
        "| case | what | vertices | iterations | final residual | stable | seconds | outcome |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|");
    let mut series = Vec::new();
    for c in cases::cases() {
        if quick && c.name != "t-and-x-junctions" {
            continue;
        }
        eprintln!("hard case: {}", c.name);
        let mut s = Scene::new(&c.design).unwrap();
        let rep = solve(&mut s, c.max_iterations);
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {:.2e} | {} | {:.2} | {} |",
            c.name,
            c.why,
            s.layout.len(),
            rep.iterations,
            rep.residual,
            rep.stable,
            rep.seconds,
            rep.message.replace('|', "/")
        );
        series.push(plot::Series {
            label: c.name.to_string(),
            points: rep
                .history
                .iter()
                .enumerate()
                .map(|(i, h)| (i as f64, h.residual))
                .collect(),
        });
    }
    // Two plots of at most 6 series each (the palette has 6 colours).
    for (k, chunk) in series.chunks(7).enumerate() {
        let name = format!("hard_cases_{}.svg", k + 1);
        plot::semilogy(
            &std::path::Path::new("bench").join(&name),
            "Newton residual histories",
            "iteration",
            "residual",
            chunk,
        );
        let _ = writeln!(md, "\n![hard cases {}]({name})", k + 1);
    }
    let _ = writeln!(md);
}

fn main() {
    let quick = std::env::var("KPS_BENCH_QUICK")
        .map(|v| v != "0")
        .unwrap_or(false);
    std::fs::create_dir_all("bench/designs").unwrap();
    let mut md = String::new();
    let cpu = sh("grep -m1 'model name' /proc/cpuinfo | cut -d: -f2");
    let _ = writeln!(md, "# kps benchmark report\n");
    let _ = writeln!(
        md,
        "Generated by `cargo bench --bench report` on {} (commit {}). Machine: {}, {} cores, {} GiB RAM; the paper used a 3.1 GHz i7-3770S. Release build, numerics single-threaded (faer `Par::Seq`), default Newton settings (tolerance 1e-9).{}\n",
        sh("date -u +%Y-%m-%dT%H:%MZ"),
        sh("git rev-parse --short HEAD"),
        cpu.trim(),
        sh("nproc"),
        sh("awk '/MemTotal/ {printf \"%.0f\", $2/1048576}' /proc/meminfo"),
        if quick { " **Quick run (KPS_BENCH_QUICK): reduced set.**" } else { "" }
    );
    if let Ok(only) = std::env::var("KPS_BENCH_ONLY") {
        // Re-run one section and splice it into the existing report.
        let mut sec = String::new();
        let title = match only.as_str() {
            "drags" => {
                drags::drags(&mut sec, quick);
                "\n## Inverse drags"
            }
            "compensation" => {
                drags::compensation(&mut sec, quick);
                "\n## Stretch compensation"
            }
            "states" => {
                states::states(&mut sec, quick);
                "\n## Other stable states and continuity"
            }
            other => {
                panic!("KPS_BENCH_ONLY={other}: known sections are drags, compensation, states")
            }
        };
        let old = std::fs::read_to_string("bench/REPORT.md").unwrap_or_default();
        let start = old.find(title);
        let end = start.and_then(|a| old[a + 2..].find("\n## ").map(|b| a + 2 + b));
        let md = match (start, end) {
            (Some(a), Some(b)) => format!("{}{}{}", &old[..a], sec, &old[b..]),
            (Some(a), None) => format!("{}{}", &old[..a], sec),
            _ => format!("{old}{sec}"),
        };
        std::fs::write("bench/REPORT.md", md).unwrap();
        eprintln!("updated the {only} section of bench/REPORT.md");
        return;
    }
    let t1 = table1(&mut md, quick);
    let acc = accuracy(&mut md, quick);
    let sc = scaling(&mut md, quick);
    hard_cases(&mut md, quick);
    drags::drags(&mut md, quick);
    drags::compensation(&mut md, quick);
    states::states(&mut md, quick);
    // The measurements behind the solver's defaults (hand-written, kept with the report).
    md.push('\n');
    md.push_str(include_str!("../../bench/TUNING.md"));
    let summary = goals(&t1, &acc, &sc);
    let md = md.replacen(
        "\n## Table 1 sizes",
        &format!("\n{summary}\n## Table 1 sizes"),
        1,
    );
    std::fs::write("bench/REPORT.md", md).unwrap();
    eprintln!("wrote bench/REPORT.md");
}

fn goals(t1: &[Table1Row], acc: &[(String, Vec<AccRow>)], _sc: &[ScaleRow]) -> String {
    let mut s = String::from("## Goals\n\n| goal | measured | met |\n|---|---|---|\n");
    if let Some(car) = t1.iter().find(|r| r.name == "car") {
        let warm = car.warm_s.seconds.min(car.warm_fo.seconds);
        let _ = writeln!(s, "| warm statics at Car size ≤ 75 ms | {} ms (first-order step {} ms / {} it, x+SΔp {} ms / {} it) | {} |", ms(warm), ms(car.warm_fo.seconds), car.warm_fo.iterations, ms(car.warm_s.seconds), car.warm_s.iterations, if warm <= 0.075 { "yes" } else { "no" });
        let _ = writeln!(
            s,
            "| cold statics at Car size ≤ 746 ms | {} ms ({} iterations incl. coarse levels; direct {} ms / {} it) | {} |",
            ms(car.cold.seconds),
            car.cold.iterations,
            ms(car.direct.seconds),
            car.direct.iterations,
            if car.cold.seconds <= 0.746 {
                "yes"
            } else {
                "no"
            }
        );
        // Every Table 1 row, not Car's alone: the ratio scatters by ±0.5 between runs.
        let ratio =
            |r: &Table1Row| r.direct.seconds / r.direct.iterations.max(1) as f64 / r.solve_factor();
        let others: Vec<String> = t1
            .iter()
            .filter(|r| r.name != "car")
            .map(|r| format!("{} {:.2}×", r.name, ratio(r)))
            .collect();
        let worst = t1.iter().map(ratio).fold(0.0, f64::max);
        let per_it = car.direct.seconds / car.direct.iterations.max(1) as f64;
        let _ = writeln!(s, "| time per Newton iteration ≤ 2× one numeric factorization (every Table 1 row, direct solves) | Car {:.2}× ({} ms vs {} ms; {:.2} factorizations per iteration), {} | {} |", per_it / car.solve_factor(), ms(per_it), ms(car.solve_factor()), car.direct_factors.calls as f64 / car.direct.iterations.max(1) as f64, others.join(", "), if worst <= 2.0 { "yes" } else { "no" });
        let st = car.s_t.total + car.modes_t;
        let _ = writeln!(
            s,
            "| S and modes ≤ 1 s at Car size | {} ms | {} |",
            ms(st),
            if st <= 1.0 { "yes" } else { "no" }
        );
        let _ = writeln!(
            s,
            "| S and modes ≤ 1.5× the multi-RHS solve | {:.2}× | {} |",
            st / car.s_t.solve.max(1e-12),
            if st <= 1.5 * car.s_t.solve {
                "yes"
            } else {
                "no"
            }
        );
    }
    if let Some((_, rows)) = acc.iter().find(|(n, _)| n == "square-frame") {
        let best = rows
            .iter()
            .filter(|r| r.err.0 > 0.0 && r.err.0 <= 0.01)
            .min_by(|a, b| a.rep.seconds.total_cmp(&b.rep.seconds));
        let _ = writeln!(
            s,
            "| 1% relative shape error in ≤ 50 ms on the square frame | {} | {} |",
            match best {
                Some(r) => format!(
                    "{} ms ({} vertices, {} iterations; RMS {:.2e}, max {:.2e})",
                    ms(r.rep.seconds),
                    r.vertices,
                    r.rep.iterations,
                    r.err.0,
                    r.err.1
                ),
                None => "no level below 1%".into(),
            },
            if best.is_some_and(|r| r.rep.seconds <= 0.05) {
                "yes"
            } else {
                "no"
            }
        );
    }
    let one_percent = acc
        .iter()
        .find(|(n, _)| n == "square-frame")
        .and_then(|(_, rows)| {
            rows.iter()
                .filter(|r| r.err.0 > 0.0 && r.err.0 <= 0.01)
                .map(|r| r.rep.seconds)
                .min_by(f64::total_cmp)
        });
    why(&mut s, t1, one_percent);
    let speed: Vec<String> = t1
        .iter()
        .filter_map(|r| {
            let (_, t) = REFERENCE_FACTOR_MS.iter().find(|(n, _)| *n == r.name)?;
            Some(format!(
                "{} {} ms against {t} ms ({:.2}×)",
                r.name,
                ms(r.kern.1),
                1e3 * r.kern.1 / t
            ))
        })
        .collect();
    if !speed.is_empty() {
        let _ = writeln!(
            s,
            "\nMachine speed: one numeric factorization of each Table 1 Hessian took, in this run against {REFERENCE_RUN} (same factorization code, same machine type): {}. The shared machine's speed varies between days, and not by one factor for every size, so absolute times do not carry over between reports; it drifts within a run too, so the ratios divide times taken over the same period (an iteration by its own solve's factorizations).",
            speed.join("; ")
        );
    }
    s
}

/// Why the unmet Car-size goals are not met, from this run's own measurements.
fn why(s: &mut String, t1: &[Table1Row], one_percent: Option<f64>) {
    let Some(car) = t1.iter().find(|r| r.name == "car") else {
        return;
    };
    let (asm, fac, sol) = car.kern;
    let _ = writeln!(
        s,
        "\nWhy the unmet goals are not met (this run's numbers):\n"
    );
    let w = &car.warm_fo;
    let per: Vec<String> = w.iterate_seconds.iter().map(|&t| ms(t)).collect();
    let res: Vec<String> = w.residuals.iter().map(|r| format!("{r:.1e}")).collect();
    let _ = writeln!(
        s,
        "- **Warm statics.** `set_design` takes {} ms (remap, two gradients, one solve with the previous factorization). The solve then takes {} iterations plus the final check ({} iterates: {} ms; residuals {}; {} numeric factorizations). Every iterate needs an assembly ({} ms) and a factorization ({} ms), the last one as the stability certificate (stable = the final Hessian factors), so even a predictor followed by one Newton step costs `set_design` + 2 × (assembly + factorization) = {} ms, {:.1}× the goal. Near convergence the full Newton steps contract slowly here (a soft mode: smallest Hessian eigenvalue {:.1e} in DOF units). Reusing one factorization for several steps (chord steps, tried on 2026-12-21) saved at most one factorization of a warm solve and lengthened cold solves (two-disks 117 → 204 iterations, mask 194 → 243), so it was not kept.",
        ms(w.set_design),
        w.iterations,
        w.iterate_seconds.len(),
        per.join(", "),
        res.join(" → "),
        w.factorizations,
        ms(asm),
        ms(fac),
        ms(w.set_design + 2.0 * (asm + fac)),
        (w.set_design + 2.0 * (asm + fac)) / 0.075,
        w.min_eigenvalue
    );
    let c = &car.cold;
    let (levels, fine) = c.history.split_at(c.coarse_records.min(c.history.len()));
    let coarse_t: f64 = levels.iter().map(|h| h.seconds).sum();
    let fine_t: f64 = fine.iter().map(|h| h.seconds).sum();
    let _ = writeln!(
        s,
        "- **Cold statics.** {} iterations: {} iterates on the coarse levels ({} ms), {} on the Car mesh ({} ms, the final check included), {} ms for the coarse meshes and seeding. The iteration count comes from the path off the flat layout (a saddle: escapes along negative curvature, then a post-buckling valley the watchdog steps follow), not from the mesh size, which is why the coarse start pays; one Car-mesh iterate costs at least assembly + factorization + solve = {} ms, so 746 ms would allow ≈ {:.0} of them and no coarse levels.",
        c.iterations,
        levels.len(),
        ms(coarse_t),
        fine.len(),
        ms(fine_t),
        ms(c.seconds - coarse_t - fine_t),
        ms(asm + fac + sol),
        0.746 / (asm + fac + sol)
    );
    let rows: Vec<String> = t1
        .iter()
        .map(|r| {
            let ((_, tpd), (nin, tin), _) = iteration_split(&r.direct);
            format!(
                "{} {:.2}× (assembly {:.2}×) positive definite, {:.2}× for the {} regularized",
                r.name,
                tpd / r.solve_factor(),
                r.kern.0 / r.solve_factor(),
                tin / r.solve_factor(),
                nin
            )
        })
        .collect();
    let pd_over: Vec<&str> = t1
        .iter()
        .filter(|r| iteration_split(&r.direct).0 .1 > 2.0 * r.solve_factor())
        .map(|r| r.name.as_str())
        .collect();
    let _ = writeln!(
        s,
        "- **Time per iteration.** An iteration from a positive definite Hessian is one assembly, one factorization, one solve and the line search's energies; a regularized one adds the failed unregularized attempt (skipped when certified indefinite), the regularization tries and an escape's Lanczos solves. Per iteration ÷ one factorization of the same solve: {}. {}",
        rows.join("; "),
        if pd_over.is_empty() {
            "Positive definite iterations stay within 2× on every row; the regularized ones lift the mean.".to_string()
        } else {
            format!("Positive definite iterations alone exceed 2× on {}.", pd_over.join(", "))
        }
    );
    if let Some(one) = one_percent {
        if one > 0.05 {
            let _ = writeln!(
                s,
                "- **1 % error.** The coarsest square-frame level already reaches it; its solve took {} ms here against {REFERENCE_ONE_PERCENT_MS} ms on {REFERENCE_RUN} (met then): this run's machine speed, below.",
                ms(one)
            );
        }
    }
    let st = car.s_t.total + car.modes_t;
    if st > 1.5 * car.s_t.solve {
        let _ = writeln!(
            s,
            "- **S and modes ÷ solve.** Besides the {}-column solve ({} ms), S needs ∂g/∂p assembled ({} ms) and the modes an SVD ({} ms): together {:.2}× the solve.",
            4 * car.q,
            ms(car.s_t.solve),
            ms(car.s_t.assembly),
            ms(car.modes_t),
            st / car.s_t.solve.max(1e-12)
        );
    }
}

/// Each Table 1 row's numeric factorization time (ms) in the reference run: the machine's
/// speed then, for the report's machine-speed line.
const REFERENCE_FACTOR_MS: [(&str, f64); 4] = [
    ("car", 40.2),
    ("mask", 35.8),
    ("flower", 12.4),
    ("butterfly", 26.7),
];
const REFERENCE_RUN: &str = "2026-12-15 (commit e5cdada)";
/// The reference run's time to 1 % error on the square frame (ms).
const REFERENCE_ONE_PERCENT_MS: f64 = 24.2;
