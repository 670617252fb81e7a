//! Inverse drags as users make them (soft region lifted by a fraction of the diameter, with
//! and without "keep the rest"), recovery of a perturbed design's equilibrium, target timing
//! for a 50-vertex selection, and stretch compensation predicted vs re-solved. Every distance
//! is measured here from the reported positions after the result.

use kps::inverse::edit::{fraction_closed, Edit};
use kps::inverse::result::{optimize, ResultSettings};
use kps::inverse::stretch::{compensate, CompensationSettings};
use kps::solve::newton::{no_progress, NewtonSettings};
use kps::{Design, Scene};
use std::fmt::Write;
use std::time::Instant;

/// SQP iterations per result in this section (the library default is 30): bounds the
/// section's run time at Table 1 sizes; a run that stops there says NOT_CONVERGED.
const MAX_SQP: u32 = 10;
/// Weight of "keep the rest" in the rest-kept variant (as in examples_c/inverse_edit.c).
const REST_WEIGHT: f64 = 0.04;

fn load(path: &str) -> Design {
    kps::design::from_json(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn status(r: &kps::Result<()>) -> String {
    match r {
        Ok(()) => "OK".into(),
        Err(e) => format!("{:?}", e.kind),
    }
}

/// ‖W(x̃ − x)‖ over the goal.
fn goal_distance(x: &[f64], verts: &[u32], goal: &[f64], w: &[f64]) -> f64 {
    let mut e = 0.0;
    for (i, &v) in verts.iter().enumerate() {
        for c in 0..3 {
            e += (w[i] * (goal[3 * i + c] - x[3 * v as usize + c])).powi(2);
        }
    }
    e.sqrt()
}

fn aligned_rms(x: &[f64], t: &[f64]) -> f64 {
    let a = kps::align::aligned(x, t);
    let s: f64 = a.iter().zip(t).map(|(u, v)| (u - v) * (u - v)).sum();
    (s / (t.len() / 3) as f64).sqrt()
}

/// Soft region of radius `r` around the layout point of vertex `c` (weights 1 − d/r), lifted
/// by `dz` in the reported frame.
fn soft_lift(s: &Scene, c: usize, r: f64, dz: f64) -> (Vec<u32>, Vec<f64>, Vec<f64>) {
    let x0 = s.reported_positions();
    let (mut verts, mut goal, mut w) = (Vec::new(), Vec::new(), Vec::new());
    for (v, p) in x0.iter().enumerate() {
        let d = (s.layout[v][0] - s.layout[c][0]).hypot(s.layout[v][1] - s.layout[c][1]);
        if d < r {
            verts.push(v as u32);
            w.push(1.0 - d / r);
            goal.extend([p[0], p[1], p[2] + dz]);
        }
    }
    (verts, goal, w)
}

pub struct Case<'a> {
    pub name: &'a str,
    pub design: Design,
}

pub fn cases(quick: bool) -> Vec<Case<'static>> {
    let mut cases: Vec<Case> = Vec::new();
    let bundled = [
        "square-frame",
        "disk-cross",
        "disk-spokes",
        "square-frame-fig2",
        "square-with-hole",
        "square-ghost-split",
        "two-disks",
        "catenoid",
    ];
    for (k, n) in bundled.into_iter().enumerate() {
        if quick && k > 1 {
            break;
        }
        cases.push(Case {
            name: n,
            design: load(&format!("designs/{n}.json")),
        });
    }
    if !quick {
        for n in ["car", "mask", "flower", "butterfly"] {
            cases.push(Case {
                name: n,
                design: load(&format!("bench/designs/{n}.json")),
            });
        }
    }
    cases
}

pub fn drags(md: &mut String, quick: bool) {
    let cases = cases(quick);
    let fracs: &[f64] = if quick { &[0.05] } else { &[0.02, 0.05, 0.10] };
    let _ = writeln!(md, "\n## Inverse drags\n");
    let _ = writeln!(md, "Every design solved cold, then edited as a user drags: the layout region within 15 % of the diameter of control point 0 (weights 1 − d/r) lifted by 2, 5 and 10 % of the diameter in the frame of `kps_scene_positions`, with nothing else selected (rest 0) and with the rest kept (`rest_weight` {REST_WEIGHT}). Goal distance ‖W(x̃ − x)‖ (mm): before, predicted by the first-order target (`kps_edit_target`, trust-region limited) and after the result (`kps_edit_result`, at most {MAX_SQP} SQP iterations here, the library default is 30), measured from the reported positions after the result; closed = 1 − after/before. Each run starts from the same equilibrium.\n");
    let _ = writeln!(md, "| design | V | drag | rest | before | target | after | closed | SQP it | solves | result s | status |\n|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut recovery = String::new();
    let mut timing = String::new();
    let mut worst_closer = f64::INFINITY;
    for case in &cases {
        eprintln!("drags: {}", case.name);
        let mut s = Scene::new(&case.design).unwrap();
        let (sr, res) = s.solve(&NewtonSettings::default(), &mut no_progress);
        if res.is_err() || !sr.stable {
            let _ = writeln!(
                md,
                "| {} | {} | — | — | cold solve {} | | | | | | | |",
                case.name,
                s.layout.len(),
                status(&res)
            );
            continue;
        }
        let d0 = s.design.clone();
        let st0 = s.state.clone();
        let diameter = s.diameter();
        let nv = s.layout.len();
        let Some(c) = s.control_point_vertex(0) else {
            continue;
        };
        for &frac in fracs {
            for rest in [0.0, REST_WEIGHT] {
                s.restore(&d0, st0.clone(), true).unwrap();
                let (verts, goal, w) = soft_lift(&s, c, 0.15 * diameter, frac * diameter);
                let x0 = s.reported_positions_flat();
                let before = goal_distance(&x0, &verts, &goal, &w);
                let mut e = Edit::new(&mut s).unwrap();
                e.set_goal(&verts, &goal, &w).unwrap();
                let t = match e.target(&mut s) {
                    Ok(t) => t,
                    Err(err) => {
                        let _ = writeln!(md, "| {} | {nv} | {:.0} % | {rest} | {before:.3} | target {:?} | | | | | | |", case.name, 100.0 * frac, err.kind);
                        continue;
                    }
                };
                let set = ResultSettings {
                    max_iterations: MAX_SQP,
                    rest_weight: rest,
                    ..Default::default()
                };
                let (rep, res) = optimize(&e, &mut s, &t.x_star, &set, &mut |_, _| false);
                let after = goal_distance(&s.reported_positions_flat(), &verts, &goal, &w);
                worst_closer = worst_closer.min(fraction_closed(before, after));
                let _ = writeln!(
                    md,
                    "| {} | {nv} | {:.0} % | {rest} | {before:.3} | {:.3} | {after:.3} | {:.0} % | {} | {} | {:.2} | {} |",
                    case.name,
                    100.0 * frac,
                    t.predicted_error,
                    100.0 * fraction_closed(before, after),
                    rep.iterations,
                    rep.solves,
                    rep.seconds,
                    status(&res)
                );
            }
        }
        // Recovery: the equilibrium of a perturbed design (control point 1 moved by 1.5 % of
        // the diameter, two widths +20 % and +25 %, same mesh) as a goal on every vertex.
        s.restore(&d0, st0.clone(), true).unwrap();
        let nq = d0.control_points.len();
        let mut p = d0.parameters();
        p[2] += 0.015 * diameter;
        p[2 * nq] *= 1.2;
        p[3 * nq + 1] *= 1.25;
        let dp = d0.with_parameters(&p).unwrap();
        let goal_x = {
            let mut t = Scene::new(&d0).unwrap();
            t.restore(&d0, st0.clone(), true).unwrap();
            let warm = t.set_design(&dp).unwrap();
            let (sr, res) = t.solve(&NewtonSettings::default(), &mut no_progress);
            (warm && res.is_ok() && sr.stable).then(|| t.reported_positions_flat())
        };
        if let Some(goal) = goal_x {
            let x0 = s.reported_positions_flat();
            let e0 = aligned_rms(&x0, &goal);
            let mut e = Edit::new(&mut s).unwrap();
            let verts: Vec<u32> = (0..nv as u32).collect();
            let w = vec![1.0; nv];
            e.set_goal(&verts, &goal, &w).unwrap();
            if let Ok(t) = e.target(&mut s) {
                let set = ResultSettings {
                    max_iterations: MAX_SQP,
                    ..Default::default()
                };
                let (rep, res) = optimize(&e, &mut s, &t.x_star, &set, &mut |_, _| false);
                let e1 = aligned_rms(&s.reported_positions_flat(), &goal);
                let _ = writeln!(
                    recovery,
                    "| {} | {nv} | {e0:.3} | {:.3} | {e1:.2e} | {:.1e} | {} | {} | {:.2} | {} |",
                    case.name,
                    aligned_rms(&t.x_star, &goal),
                    e1 / e0,
                    rep.iterations,
                    rep.solves,
                    rep.seconds,
                    status(&res)
                );
            }
        } else {
            let _ = writeln!(
                recovery,
                "| {} | {nv} | perturbed design did not re-solve warm | | | | | | | |",
                case.name
            );
        }
        // Target timing: the 50 vertices nearest control point 0, lifted 1 mm; the first
        // target of a selection (factorizes its Gram matrix) and a moved goal (cached).
        s.restore(&d0, st0.clone(), true).unwrap();
        {
            let x0 = s.reported_positions_flat();
            let mut order: Vec<usize> = (0..nv).collect();
            let dist =
                |v: usize| (s.layout[v][0] - s.layout[c][0]).hypot(s.layout[v][1] - s.layout[c][1]);
            order.sort_by(|a, b| dist(*a).total_cmp(&dist(*b)));
            let verts: Vec<u32> = order.iter().take(50).map(|&v| v as u32).collect();
            let w = vec![1.0; verts.len()];
            let goal_at = |dz: f64| -> Vec<f64> {
                verts
                    .iter()
                    .flat_map(|&v| {
                        let v = v as usize;
                        [x0[3 * v], x0[3 * v + 1], x0[3 * v + 2] + dz]
                    })
                    .collect()
            };
            let t = Instant::now();
            let mut e = Edit::new(&mut s).unwrap();
            let t_new = t.elapsed().as_secs_f64();
            e.set_goal(&verts, &goal_at(1.0), &w).unwrap();
            let t = Instant::now();
            let first = e.target(&mut s).map(|r| (r.seconds, r.force_seconds));
            let t_first = t.elapsed().as_secs_f64();
            let mut moved = Vec::new();
            for k in 0..5 {
                e.set_goal(&verts, &goal_at(1.0 + 0.1 * k as f64), &w)
                    .unwrap();
                let t = Instant::now();
                if e.target(&mut s).is_ok() {
                    moved.push(t.elapsed().as_secs_f64());
                }
            }
            moved.sort_by(f64::total_cmp);
            let _ = writeln!(
                timing,
                "| {} | {nv} | {:.0} | {:.1} | {} | {} |",
                case.name,
                1e3 * t_new,
                1e3 * t_first,
                first.map_or("—".into(), |(a, b)| format!(
                    "{:.1} + {:.1}",
                    1e3 * a,
                    1e3 * b
                )),
                moved
                    .get(moved.len() / 2)
                    .map_or("—".into(), |m| format!("{:.1}", 1e3 * m))
            );
        }
    }
    let _ = writeln!(
        md,
        "\nEvery drag ends at most as far from its goal as it started (least closed: {:.0} %).\n",
        100.0 * worst_closer.max(-1.0)
    );
    let _ = writeln!(md, "### Recovery of a perturbed design\n\nControl point 1 moved by 1.5 % of the diameter and two widths changed by +20 % and +25 % (same mesh); its re-solved equilibrium (reported positions) is the goal on every vertex, weight 1, from the original design. Shape error = RMS per vertex after rigid alignment (mm): before, of the first-order target x*, after the result (≤ {MAX_SQP} SQP iterations); relative = after / before.\n");
    let _ = writeln!(md, "| design | V | before | target | after | relative | SQP it | solves | s | status |\n|---|---|---|---|---|---|---|---|---|---|");
    md.push_str(&recovery);
    let _ = writeln!(md, "\n### Target timing\n\nThe 50 vertices nearest control point 0 lifted by 1 mm: `kps_edit_new` (snapshot and S), the first target of the selection (target + force check, ms) and the median of five targets after moving the goal (the selection's factorization cached). Paper, Car: 140 ms.\n");
    let _ = writeln!(md, "| design | V | edit new ms | first target ms | of which target + force | moved goal ms |\n|---|---|---|---|---|---|");
    md.push_str(&timing);
}

/// Stretch compensation on the same designs: s → s + 0.1, first-order predicted and re-solved
/// changes (`kps_scene_compensate_stretch`).
pub fn compensation(md: &mut String, quick: bool) {
    let mut comp = String::new();
    for case in &cases(quick) {
        eprintln!("compensation: {}", case.name);
        let mut s = Scene::new(&case.design).unwrap();
        let (sr, res) = s.solve(&NewtonSettings::default(), &mut no_progress);
        if res.is_err() || !sr.stable {
            continue;
        }
        let d0 = s.design.clone();
        let nv = s.layout.len();
        if let Some(m) = d0.membrane.as_ref() {
            let s1 = m.stretch + 0.1;
            let (rep, design, res) = compensate(&mut s, s1, &CompensationSettings::default());
            if design.is_some() {
                let _ = writeln!(
                    comp,
                    "| {} | {nv} | {:.2} → {:.2} | {:.3} | {:.3} | {:.3} | {:.3} | {:.2} | {} | {} | {} | {} | {:.2} | {} |",
                    case.name,
                    m.stretch,
                    s1,
                    rep.predicted_uncompensated,
                    rep.predicted_compensated,
                    rep.resolved_uncompensated,
                    rep.resolved_compensated,
                    rep.max_relative_width_change,
                    rep.clamped,
                    rep.iterations,
                    rep.left_branch
                        .map_or("—".into(), |[a, b]| format!("{a:.4}–{b:.4}")),
                    rep.solves,
                    rep.seconds,
                    status(&res)
                );
            } else {
                let _ = writeln!(
                    comp,
                    "| {} | {nv} | {:.2} → {s1:.2} | {} | | | | | | | | | | |",
                    case.name,
                    m.stretch,
                    status(&res)
                );
            }
        }
    }
    let _ = writeln!(md, "\n## Stretch compensation\n\n`kps_scene_compensate_stretch` to s + 0.1: RMS shape change per vertex after rigid alignment (mm) of the stretch alone and compensated, first-order predicted and re-solved. Candidates: the first-order widths, a continuation in the stretch (steps ≤ 0.02, first-order widths at each step's equilibrium), then Gauss-Newton on the re-solved change from the best, and last, where the continuation left the start's branch (a step's solve moved some vertex more than twice its warm start's move plus 0.5 % of the diameter), its last design on the branch at the target stretch; the returned design is the best re-solved one, so never worse than the stretch alone. Steps = accepted candidates and Gauss-Newton steps. Left branch = the last stretch on the branch and the stretch of the step that left it: a fold of the compensated designs (holding the shape while the stretch rises drove the smallest Hessian eigenvalue to 7e-10 on Car by s = 1.3325 and to 2e-9 on flower by 1.310, measured in steps of 0.001–0.0025 with tools/probes comp_probe), or drift along a nearly neutral mode (disk-spokes; two-disks, also nearly neutral, did not leave).\n");
    let _ = writeln!(md, "| design | V | s | predicted alone | predicted comp. | re-solved alone | re-solved comp. | max Δw/w | clamped | steps | left branch | solves | s | status |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    md.push_str(&comp);
}
