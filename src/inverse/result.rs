//! Result optimization (paper §5.3, eq. 8; docs/DESIGN.md §7): SQP on
//! F(p) = ½ Σ_v (1 − b)|X_v − x*_v|² + ½ Σ_goal b w_i² |X_i − x̃_i|² + ½ ρ Σ_rest |X_v − x₀_v|²
//!      + ½ k Σ_c |X_c − x₀_c|²,
//! X(p) the reported positions of the equilibrium (the output frame, `model::output_frame`, in
//! which the goal x̃ and the snapshot x₀ were given), subject to the width bounds: b =
//! `goal_blend` blends the paper's eq. 8 (b = 0: towards the first-order target x* everywhere)
//! with the user's goal itself (b = 1, the default: the weighted goal at goal vertices, which
//! does not inherit the linearization's error); ρ = `rest_weight` keeps the other vertices
//! where they are; c are the design's constraint vertices. S_out = dX/dp is the Jacobian.
//!
//! Each iteration: the Gauss-Newton Hessian Σ ω_v S_vᵀS_v (exact first-order part) plus a
//! structured secant (Dennis-Gay-Welsch, Nocedal & Wright §10.3) correction A for the
//! second-order part, dropped when H would not be positive definite; Levenberg-Marquardt
//! damping λ·diag(H_GN) adapted between iterations; the bound- and trust-constrained QP solved by
//! clarabel; every trial step is an equilibrium solve (warm, first-order predictor) and is
//! accepted only if it decreases F (Armijo) and does not end farther from the goal than the
//! start, else λ grows ×10 and the QP is re-solved (up to `max_trials`); a step whose design
//! is invalid or whose layout needs a remesh costs no solve and halves the trust box below
//! it (up to `MAX_REFUSED_SHAPES` per iteration; an accepted step doubles it back, up to its
//! full size); a trial solve that does not converge, strays from its warm start towards
//! another equilibrium (`trial_max_move`) or is rejected halves the box below its step too. A
//! restored best iterate keeps its S (`Scene::restore`), so every trial starts from
//! z + S Δp. The objective never increases and the goal distance never exceeds its initial
//! value.
//!
//! Stop rules: (1) converged — the bound-projected gradient fell below `tolerance` times its
//! initial value, or F ≤ 1e-20·(1 + F₀), or an accepted iteration lowered F by less than
//! `objective_tolerance` of itself, or the goal is within `goal_tolerance` of the diameter
//! (RMS) while the objective stalls; (2) no trial of the line search decreases F — converged
//! if the projected gradient is within 1e-6 of its initial value (a stationary point, which a
//! goal beyond reach also gives: the report's goal distance says how close it got), else not
//! converged; (3) the iteration limit (not converged); (4) cancel by the progress callback;
//! (5) a stop of (1) or (2) short of the goal while steps of the last `REFUSAL_WINDOW`
//! iterations were refused because the mesh or the design could not follow them is not
//! converged (`LIMIT_MESH`, `LIMIT_INVALID_DESIGN`: the optimum of the problem lies beyond what
//! this mesh can represent); (6) steps refused within the last `REFUSAL_WINDOW` iterations
//! while the objective fell by less than `STALL_FRACTION` over them (not converged, same
//! limits). In every case the scene ends at the best accepted iterate (the start if none was), and the
//! report gives the goal distance before and after.

use super::edit::Edit;
use super::tally::{trial_max_move, Tally, MOVE_FLOOR};
use crate::error::{Error, ErrorKind, Result};
use crate::scene::Scene;
use crate::solve::newton::NewtonSettings;
use clarabel::algebra::*;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT::NonnegativeConeT,
};
use faer::{Mat, Side};
use std::time::Instant;

/// Settings of the result optimization (defaults in `Default`).
#[derive(Clone, Debug)]
pub struct ResultSettings {
    /// Relative reduction of the bound-projected gradient that counts as converged (1e-9).
    pub tolerance: f64,
    /// An accepted iteration that lowers the objective by less than this fraction of itself
    /// counts as converged (1e-6): the optimizer is at a stationary point to that tolerance
    /// (a goal that cannot be reached exactly leaves a nonzero objective, where the gradient
    /// test alone would run to the iteration limit: measured, a 6 mm lift on a star network
    /// gained 1e-5 of its objective per iteration for the last ten of 30).
    pub objective_tolerance: f64,
    /// A goal whose weighted RMS distance ‖W(x̃ − X)‖/‖w‖ is below this fraction of the design
    /// diameter counts as reached once the objective stalls (less than halved over three
    /// accepted iterations) (1e-6: 0.1 µm on a 100 mm design, far below any print accuracy).
    /// Why: near the equilibria's own resolution the objective only creeps (measured,
    /// recovering a perturbed disk-cross reached 5e-6 mm RMS after 10 iterations, then gained
    /// 5 % per iteration from solve noise until the iteration limit), while a converging
    /// Gauss-Newton run falls by orders of magnitude per iteration and is not stopped early.
    pub goal_tolerance: f64,
    /// SQP iteration limit (30).
    pub max_iterations: u32,
    /// Weight k of the constraint penalty relative to the target term (100; the paper: "larger
    /// than for the target positions").
    pub constraint_weight: f64,
    /// Largest control-point move per iteration, as a fraction of the design diameter (0.05):
    /// keeps each equilibrium solve warm and the mesh's harmonic rest update valid. The box
    /// shrinks below steps the design or the mesh refuses (module doc).
    pub trust_fraction: f64,
    /// Largest width change per iteration, as a fraction of the width bound range (0.25).
    pub trust_width_fraction: f64,
    /// Trial steps (equilibrium solves) per iteration before giving up (8); each rejected
    /// trial multiplies the damping by 10.
    pub max_trials: u32,
    /// b of the objective (module doc): 1 (default) = the user's goal, weighted, at goal
    /// vertices (a feasible goal is recovered exactly); 0 = the paper's eq. 8, the first-order
    /// target x* at every vertex (which carries the linearization's error and, for a large
    /// edit, can lead away from the goal); values in between blend the two.
    pub goal_blend: f64,
    /// ρ of the objective: weight of "keep the other vertices where they are" (every vertex
    /// not in the goal pulled towards its snapshot position), relative to a goal vertex of
    /// weight 1 (default 0: the rest is free).
    pub rest_weight: f64,
    /// Newton settings of the equilibrium solves (tolerance 1e-11: the objective compares
    /// equilibria to ~1e-6 of an edit; where a nearly neutral mode puts that out of reach, the
    /// library's default 1e-9 (`NewtonSettings::fallback_tolerance`: two-disks' trials crept
    /// to the iteration cap without it, and its drags closed 0 %); at most 100 iterations: a trial that needs more is a step
    /// too far and is rejected like one that does not decrease F). Why not fewer: a lower cap
    /// refuses trials the soft designs need. Measured over the drag benchmark (72 drags, 10 SQP
    /// iterations), a cap of 50 cut the total time 1391 → 970 s but ended 12 drags farther
    /// from their goals (disk-spokes 2 %: 0.25 → 3.1 mm; Car 5 %: 66 → 164 mm; Car 10 % with
    /// the rest kept: 161 → 449 mm), 3 closer; a cap of 30 was worse (square-ghost-split 5 %:
    /// 1.2 → 32.7 mm). Each trial also stops once it strays from its warm start
    /// (`trial_max_move`; `max_move` here is overridden per trial).
    pub newton: NewtonSettings,
}

impl Default for ResultSettings {
    fn default() -> Self {
        ResultSettings {
            tolerance: 1e-9,
            objective_tolerance: 1e-6,
            goal_tolerance: 1e-6,
            max_iterations: 30,
            constraint_weight: 100.0,
            trust_fraction: 0.05,
            trust_width_fraction: 0.25,
            goal_blend: 1.0,
            rest_weight: 0.0,
            max_trials: 8,
            newton: NewtonSettings {
                tolerance: 1e-11,
                fallback_tolerance: 1e-9,
                max_iterations: 100,
                ..Default::default()
            },
        }
    }
}

/// What the result optimization did.
#[derive(Clone, Debug, Default)]
pub struct ResultReport {
    /// Accepted SQP iterations.
    pub iterations: u32,
    pub initial_objective: f64,
    pub objective: f64,
    pub seconds: f64,
    /// The final state is a stable equilibrium.
    pub stable: bool,
    /// Objective after each accepted iteration (nonincreasing), starting with F₀.
    pub objectives: Vec<f64>,
    /// Parameters of each accepted iterate (starting with p₀).
    pub parameters: Vec<Vec<f64>>,
    /// Equilibrium solves (line-search trials).
    pub solves: u32,
    /// Newton iterations of each trial solve, in order, and whether the trial was accepted
    /// (diagnostics: what the trials cost).
    pub trial_iterations: Vec<(u32, bool)>,
    /// Where the time went (s): the trial solves, S and ∇F at accepted iterates, the
    /// Gauss-Newton matrix and the QPs.
    pub seconds_solves: f64,
    pub seconds_sensitivity: f64,
    pub seconds_gauss_newton: f64,
    pub seconds_qp: f64,
    /// ‖W(x̃ − X)‖ over the goal vertices at the start and at the end (mm, output frame).
    pub goal_distance_before: f64,
    pub goal_distance_after: f64,
    /// What kept the result from the goal where it did not reach it: `LIMIT_*` bits.
    pub limits: u32,
    pub message: String,
}

/// Steps were refused because the moved layout would need a remesh (a fabric triangle would
/// invert or fall below the warm path's minimum angle), in the last iterations.
pub const LIMIT_MESH: u32 = 1;
/// Steps were refused because the design would be invalid (rods would cross).
pub const LIMIT_INVALID_DESIGN: u32 = 2;
/// Widths ended at their bounds.
pub const LIMIT_WIDTH_BOUNDS: u32 = 4;
/// The iteration limit was reached.
pub const LIMIT_ITERATIONS: u32 = 8;
/// Constraint vertices were held.
pub const LIMIT_CONSTRAINTS: u32 = 16;

/// Iterations looked back on for `LIMIT_MESH` / `LIMIT_INVALID_DESIGN`: refusals there mean
/// the steps the optimizer wanted were cut short by them.
const REFUSAL_WINDOW: usize = 3;

/// Refused steps (invalid design, remesh needed) per iteration before giving up: each halves
/// the trust box, so 12 leave 2.4e-4 of the step first refused.
const MAX_REFUSED_SHAPES: u32 = 12;

/// Relative objective decrease over `REFUSAL_WINDOW` iterations with refused steps, below
/// which the run stops (not converged): the limit, not the optimizer, sets the pace.
const STALL_FRACTION: f64 = 0.01;

struct Iterate {
    p: Vec<f64>,
    design: crate::design::Design,
    state: crate::model::system::State,
    f: f64,
    /// Gradient of F, S_out (3V × np) and the weighted residual q (3V) at this iterate.
    grad: Vec<f64>,
    s: Mat<f64>,
    q: Vec<f64>,
    /// Goal distance ‖W(x̃ − X)‖ (mm).
    goal_d: f64,
}

/// The objective of one run (module doc), per vertex: the terms' weights and targets.
struct Objective {
    /// 1 − b, on every vertex towards x*.
    star_w: f64,
    x_star: Vec<f64>,
    /// Per vertex: b w_i² and the goal (goal vertices), or ρ towards x₀ (the rest).
    own_w: Vec<f64>,
    own_t: Vec<f64>,
    /// Per vertex: k on constraint vertices, towards x₀.
    c_w: Vec<f64>,
    x0: Vec<f64>,
}

impl Objective {
    fn new(edit: &Edit, x_star: &[f64], cvert: &[usize], set: &ResultSettings) -> Self {
        let nv = x_star.len() / 3;
        let b = set.goal_blend.clamp(0.0, 1.0);
        let mut own_w = vec![set.rest_weight.max(0.0); nv];
        let mut own_t = edit.x0.clone();
        for (i, &v) in edit.goal.vertices.iter().enumerate() {
            own_w[v] = b * edit.goal.weights[i].powi(2);
            own_t[3 * v..3 * v + 3].copy_from_slice(&edit.goal.targets[i]);
        }
        let mut c_w = vec![0.0; nv];
        for &v in cvert {
            c_w[v] = set.constraint_weight;
        }
        Objective {
            star_w: 1.0 - b,
            x_star: x_star.to_vec(),
            own_w,
            own_t,
            c_w,
            x0: edit.x0.clone(),
        }
    }

    /// Gauss-Newton weight of vertex v.
    fn omega(&self, v: usize) -> f64 {
        self.star_w + self.own_w[v] + self.c_w[v]
    }
}

/// F, the weighted residual q (per vertex Σ weight·(X − target)) and the goal distance at the
/// scene's equilibrium: what a trial needs to be judged, without S.
fn objective(scene: &Scene, obj: &Objective, edit: &Edit) -> (f64, Vec<f64>, f64) {
    let nv = scene.layout.len();
    let x: Vec<f64> = scene.reported_positions_flat();
    let mut f = 0.0;
    let mut q = vec![0.0; 3 * nv];
    for v in 0..nv {
        for c in 0..3 {
            let i = 3 * v + c;
            let (a, b, d) = (x[i] - obj.x_star[i], x[i] - obj.own_t[i], x[i] - obj.x0[i]);
            f += 0.5 * (obj.star_w * a * a + obj.own_w[v] * b * b + obj.c_w[v] * d * d);
            q[i] = obj.star_w * a + obj.own_w[v] * b + obj.c_w[v] * d;
        }
    }
    (f, q, edit.goal_distance(&x))
}

/// F, ∇F = S_outᵀ q, S_out and q at the scene's equilibrium, with the goal distance: an
/// accepted iterate (S costs a multi-RHS solve, ≈ 1 s at Car size; rejected trials skip it).
fn evaluate(scene: &mut Scene, obj: &Objective, edit: &Edit) -> Result<Eval> {
    let (f, q, goal_d) = objective(scene, obj, edit);
    let s = scene.reported_sensitivity()?;
    let qm = Mat::<f64>::from_fn(q.len(), 1, |i, _| q[i]);
    let g = s.transpose() * &qm;
    let grad = (0..s.ncols()).map(|j| g[(j, 0)]).collect();
    Ok(Eval {
        f,
        grad,
        s,
        q,
        goal_d,
    })
}

/// One evaluation of the objective (see `evaluate`).
struct Eval {
    f: f64,
    grad: Vec<f64>,
    s: Mat<f64>,
    q: Vec<f64>,
    goal_d: f64,
}

/// The Gauss-Newton matrix Σ_v ω_v S_vᵀ S_v over the vertices of nonzero weight (with the
/// rest free only the goal's: a drag's goal region is a few percent of the mesh), the lower
/// triangle by one product and mirrored (half the flops of the full product: 0.44 s per
/// iteration at Car size with every vertex weighted).
fn gauss_newton(s: &Mat<f64>, obj: &Objective) -> Mat<f64> {
    use faer::linalg::matmul::triangular::{matmul, BlockStructure};
    let rows: Vec<usize> = (0..s.nrows()).filter(|&i| obj.omega(i / 3) > 0.0).collect();
    let np = s.ncols();
    let ws = Mat::<f64>::from_fn(rows.len(), np, |r, j| {
        obj.omega(rows[r] / 3).sqrt() * s[(rows[r], j)]
    });
    let mut h = Mat::<f64>::zeros(np, np);
    matmul(
        h.as_mut(),
        BlockStructure::TriangularLower,
        faer::Accum::Replace,
        ws.transpose(),
        BlockStructure::Rectangular,
        ws.as_ref(),
        BlockStructure::Rectangular,
        1.0,
        faer::Par::Seq,
    );
    for j in 0..np {
        for i in 0..j {
            h[(i, j)] = h[(j, i)];
        }
    }
    h
}

/// Bound-projected gradient norm: components at an active bound that push outward are zero.
fn projected_norm(g: &[f64], p: &[f64], lo: &[f64], hi: &[f64]) -> f64 {
    g.iter()
        .enumerate()
        .map(|(j, &gj)| {
            let at_lo = p[j] <= lo[j] + 1e-12 * (1.0 + lo[j].abs()) && gj > 0.0;
            let at_hi = p[j] >= hi[j] - 1e-12 * (1.0 + hi[j].abs()) && gj < 0.0;
            if at_lo || at_hi {
                0.0
            } else {
                gj * gj
            }
        })
        .sum::<f64>()
        .sqrt()
}

/// min ½ δᵀHδ + gᵀδ subject to lo ≤ δ ≤ hi, by clarabel (P: upper triangle).
fn solve_qp(h: &Mat<f64>, g: &[f64], lo: &[f64], hi: &[f64]) -> Result<Vec<f64>> {
    let n = g.len();
    let (mut colptr, mut rowval, mut nzval) = (vec![0usize], Vec::new(), Vec::new());
    for j in 0..n {
        for i in 0..=j {
            let v = 0.5 * (h[(i, j)] + h[(j, i)]);
            if v != 0.0 {
                rowval.push(i);
                nzval.push(v);
            }
        }
        colptr.push(rowval.len());
    }
    let p = CscMatrix::new(n, n, colptr, rowval, nzval);
    let mut neg = CscMatrix::<f64>::identity(n);
    neg.negate();
    let a = CscMatrix::vcat(&CscMatrix::identity(n), &neg)
        .map_err(|e| Error::numerical(format!("QP assembly: {e:?}")))?;
    let b: Vec<f64> = hi.iter().copied().chain(lo.iter().map(|l| -l)).collect();
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .build()
        .map_err(|e| Error::numerical(format!("QP settings: {e:?}")))?;
    let mut solver = DefaultSolver::new(&p, g, &a, &b, &[NonnegativeConeT(2 * n)], settings)
        .map_err(|e| Error::numerical(format!("QP setup: {e:?}")))?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {
            // Clip interior-point round-off onto the box.
            Ok(solver
                .solution
                .x
                .iter()
                .enumerate()
                .map(|(j, &x)| x.clamp(lo[j], hi[j]))
                .collect())
        }
        s => Err(Error::numerical(format!("QP not solved: {s:?}"))),
    }
}

/// A step's extent in units of the full trust box: the largest control-point move ÷ `tr_pos`
/// or width change ÷ `tr_w`, whichever is larger.
fn step_radius(delta: &[f64], nq: usize, tr_pos: f64, tr_w: f64) -> f64 {
    delta.iter().enumerate().fold(0.0, |m: f64, (j, d)| {
        m.max(d.abs() / if j < 2 * nq { tr_pos } else { tr_w })
    })
}

fn is_pd(h: &Mat<f64>) -> bool {
    h.llt(Side::Lower).is_ok()
}

/// Run eq. 8 from the edit's snapshot towards `x_star` (3 per vertex). `progress(iteration,
/// objective)` returning true cancels. The scene ends at the best accepted iterate.
pub fn optimize(
    edit: &Edit,
    scene: &mut Scene,
    x_star: &[f64],
    set: &ResultSettings,
    progress: &mut dyn FnMut(u32, f64) -> bool,
) -> (ResultReport, Result<()>) {
    let t0 = Instant::now();
    let mut rep = ResultReport::default();
    let res = run(edit, scene, x_star, set, progress, &mut rep);
    rep.seconds = t0.elapsed().as_secs_f64();
    rep.stable = scene.at_equilibrium;
    if let Err(e) = &res {
        if rep.message.is_empty() {
            rep.message = e.message.clone();
        }
    }
    (rep, res)
}

fn run(
    edit: &Edit,
    scene: &mut Scene,
    x_star: &[f64],
    set: &ResultSettings,
    progress: &mut dyn FnMut(u32, f64) -> bool,
    rep: &mut ResultReport,
) -> Result<()> {
    let nv = scene.layout.len();
    if x_star.len() != 3 * nv || x_star.iter().any(|v| !v.is_finite()) {
        return Err(Error::invalid_argument(format!(
            "target: expected {} finite coordinates (3 per vertex)",
            3 * nv
        )));
    }
    if !scene.at_equilibrium {
        return Err(Error::new(
            ErrorKind::NotConverged,
            "result optimization needs the scene at a converged, stable equilibrium",
        ));
    }
    let design0 = scene.design.clone();
    let np = design0.parameter_count();
    let nq = design0.control_points.len();
    let [wl, wu] = design0.width_bounds;
    let lo: Vec<f64> = (0..np)
        .map(|j| if j < 2 * nq { f64::NEG_INFINITY } else { wl })
        .collect();
    let hi: Vec<f64> = (0..np)
        .map(|j| if j < 2 * nq { f64::INFINITY } else { wu })
        .collect();
    let mut cvert: Vec<usize> = design0
        .constraints
        .iter()
        .flat_map(|sel| crate::model::gauge::select(&design0, &scene.sampling, &scene.layout, sel))
        .collect();
    cvert.sort_unstable();
    cvert.dedup();
    let obj = Objective::new(edit, x_star, &cvert, set);
    let diameter = scene.diameter();
    let goal_norm_w = edit
        .goal
        .weights
        .iter()
        .map(|w| w * w)
        .sum::<f64>()
        .sqrt()
        .max(1e-300);
    let tr_pos = set.trust_fraction * diameter;
    let tr_w = set.trust_width_fraction * (wu - wl);

    let t = Instant::now();
    let e = evaluate(scene, &obj, edit)?;
    rep.seconds_sensitivity += t.elapsed().as_secs_f64();
    let f = e.f;
    let mut best = Iterate {
        p: design0.parameters(),
        design: design0.clone(),
        state: scene.state.clone(),
        f: e.f,
        grad: e.grad,
        s: e.s,
        q: e.q,
        goal_d: e.goal_d,
    };
    let goal_d0 = best.goal_d;
    rep.goal_distance_before = goal_d0;
    rep.goal_distance_after = goal_d0;
    rep.initial_objective = f;
    rep.objective = f;
    rep.objectives.push(f);
    rep.parameters.push(best.p.clone());
    let g0 = projected_norm(&best.grad, &best.p, &lo, &hi).max(1e-300);
    let mut a_corr = Mat::<f64>::zeros(np, np);
    let mut lambda = 1e-4;
    // The trust box's scale (1: `trust_fraction`, `trust_width_fraction`): halved below a step
    // the design or the mesh refused, doubled (up to 1) after an accepted step.
    let mut radius = 1.0f64;
    let mut trial_design = None;
    // Per iteration: trials refused for the mesh and for an invalid design.
    let mut refusals: Vec<(u32, u32)> = Vec::new();
    let mut result = Err(Error::new(
        ErrorKind::NotConverged,
        format!("iteration limit {} reached", set.max_iterations),
    ));
    for it in 0..set.max_iterations {
        if progress(it, best.f) {
            result = Err(Error::new(
                ErrorKind::Cancelled,
                "cancelled by the progress callback",
            ));
            break;
        }
        let gp = projected_norm(&best.grad, &best.p, &lo, &hi);
        let goal_rms = best.goal_d / goal_norm_w;
        let n_obj = rep.objectives.len();
        let stalled = n_obj >= 4 && rep.objectives[n_obj - 1] >= 0.5 * rep.objectives[n_obj - 4];
        if stalled && goal_rms <= set.goal_tolerance * diameter {
            rep.message = format!(
                "converged: the goal is reached to {goal_rms:.2e} mm RMS ({:.1e} of the diameter) and the objective stalls at the equilibria's resolution",
                goal_rms / diameter
            );
            result = Ok(());
            break;
        }
        if gp <= set.tolerance * g0 || best.f <= 1e-20 * (1.0 + rep.initial_objective) {
            rep.message = format!(
                "converged: projected gradient {:.2e} of its initial value, objective {:.3e}",
                gp / g0,
                best.f
            );
            result = Ok(());
            break;
        }
        // H = Gauss-Newton + secant correction (dropped if not PD) + Levenberg-Marquardt damping
        // λ·diag(H_GN) (adapted: ÷3 after a full success, ×10 after a rejected trial) + a tiny
        // ridge for strict convexity in parameter directions with no effect.
        let t = Instant::now();
        let hgn = gauss_newton(&best.s, &obj);
        rep.seconds_gauss_newton += t.elapsed().as_secs_f64();
        let tr = (0..np).map(|i| hgn[(i, i)]).sum::<f64>() / np as f64;
        let mut h0 = &hgn + &a_corr;
        if !is_pd(&h0) {
            a_corr = Mat::zeros(np, np);
            h0 = hgn.clone();
        }
        let mut accepted = None;
        refusals.push((0, 0));
        let mut tally = Tally::default();
        let (mut trials, mut shapes_refused) = (0, 0);
        while trials < set.max_trials && shapes_refused < MAX_REFUSED_SHAPES {
            // Box: bounds, and the trust region (control points: `radius` times a fraction of
            // the diameter; widths: of the bound range and of the current width, whichever is
            // smaller).
            let (rq, rw) = (radius * tr_pos, radius * tr_w);
            let dlo: Vec<f64> = (0..np)
                .map(|j| {
                    if j < 2 * nq {
                        -rq
                    } else {
                        (lo[j] - best.p[j]).max(-rw.min(0.5 * best.p[j]))
                    }
                })
                .collect();
            let dhi: Vec<f64> = (0..np)
                .map(|j| {
                    if j < 2 * nq {
                        rq
                    } else {
                        (hi[j] - best.p[j]).min(rw.min(0.5 * best.p[j]))
                    }
                })
                .collect();
            let h = Mat::<f64>::from_fn(np, np, |i, j| {
                h0[(i, j)]
                    + if i == j {
                        lambda * hgn[(i, i)] + 1e-10 * tr.max(1e-300)
                    } else {
                        0.0
                    }
            });
            let t = Instant::now();
            let qp = solve_qp(&h, &best.grad, &dlo, &dhi);
            rep.seconds_qp += t.elapsed().as_secs_f64();
            let delta = match qp {
                Ok(d) => d,
                Err(_) => {
                    // An ill-conditioned QP: more damping makes it better conditioned.
                    trials += 1;
                    lambda *= 10.0;
                    continue;
                }
            };
            let slope: f64 = delta.iter().zip(&best.grad).map(|(a, b)| a * b).sum();
            let p: Vec<f64> = (0..np)
                .map(|j| (best.p[j] + delta[j]).clamp(lo[j], hi[j]))
                .collect();
            // A step whose design is invalid (e.g. rods would cross) or whose layout would
            // need a remesh is refused before touching the scene (a remeshed scene could not
            // return to the best iterate's state): the box shrinks to half of that step, so
            // the next one is shorter whatever the damping does, and no solve is spent.
            let refused = match design0.with_parameters(&p) {
                Err(_) => Some((0, 1)),
                Ok(d) => match scene.warm_layout(&d)? {
                    None => Some((1, 0)),
                    Some(_) => {
                        if !scene.set_design(&d)? {
                            return Err(Error::numerical("inverse: unexpected remesh"));
                        }
                        trial_design = Some(d);
                        None
                    }
                },
            };
            if let Some((m, i)) = refused {
                let r = refusals.last_mut().expect("pushed above");
                (r.0, r.1) = (r.0 + m, r.1 + i);
                shapes_refused += 1;
                radius = 0.5 * step_radius(&delta, nq, tr_pos, tr_w).min(radius);
                continue;
            }
            let d = trial_design.take().expect("set above");
            trials += 1;
            rep.solves += 1;
            let newton = NewtonSettings {
                max_move: trial_max_move(scene, &best.state, MOVE_FLOOR),
                ..set.newton.clone()
            };
            let t = Instant::now();
            let (sr, res) = scene.solve(&newton, &mut crate::solve::newton::no_progress);
            rep.seconds_solves += t.elapsed().as_secs_f64();
            rep.trial_iterations.push((sr.iterations, false));
            if res.is_err() || !sr.stable {
                tally.failed(&sr, &res);
                // A step the equilibrium cannot follow warm is too long: shorten it in every
                // direction (the damping alone shortens mostly the soft ones).
                scene.restore(&best.design, best.state.clone(), true)?;
                lambda *= 10.0;
                radius = 0.5 * step_radius(&delta, nq, tr_pos, tr_w).min(radius);
                continue;
            }
            let (f, _, goal_d) = objective(scene, &obj, edit);
            // (the goal distance may trade against other terms, never beyond its start)
            let closer = goal_d <= goal_d0 * (1.0 + 1e-12);
            let decreases = f < best.f && f <= best.f + 1e-4 * slope.min(0.0);
            if !decreases {
                tally.no_better(None);
            } else if !closer {
                tally.farther += 1;
            }
            if decreases && closer {
                if let Some(t) = rep.trial_iterations.last_mut() {
                    t.1 = true;
                }
                let t = Instant::now();
                let e = evaluate(scene, &obj, edit)?;
                rep.seconds_sensitivity += t.elapsed().as_secs_f64();
                accepted = Some(Iterate {
                    p,
                    design: d,
                    state: scene.state.clone(),
                    f: e.f,
                    grad: e.grad,
                    s: e.s,
                    q: e.q,
                    goal_d: e.goal_d,
                });
                lambda = (lambda / 3.0).max(1e-9);
                radius = (2.0 * radius).min(1.0);
                break;
            }
            scene.restore(&best.design, best.state.clone(), true)?;
            lambda *= 10.0;
            radius = 0.5 * step_radius(&delta, nq, tr_pos, tr_w).min(radius);
        }
        let Some(next) = accepted else {
            let gp = projected_norm(&best.grad, &best.p, &lo, &hi);
            if gp <= 1e-6 * g0.max(gp) && gp <= 1e-6 * g0 {
                // (a stationary point of the objective: not necessarily the goal, whose
                // distance the message's tail gives)
                rep.message = format!(
                    "converged: no step decreases the objective further, projected gradient \
                     {:.1e} of its initial value (a stationary point)",
                    gp / g0
                );
                result = Ok(());
            } else {
                rep.message = format!(
                    "stopped: no step decreases the objective (projected gradient {:.2e} of its initial value){}",
                    gp / g0,
                    tally
                        .describe("did not decrease the objective")
                        .map(|d| format!(
                            "; of the last iteration's {} trial equilibrium solves, {d}",
                            tally.solves()
                        ))
                        .unwrap_or_default()
                );
                result = Err(Error::new(ErrorKind::NotConverged, rep.message.clone()));
            }
            break;
        };
        // Structured secant update of the second-order part (Dennis-Gay-Welsch).
        let sv: Vec<f64> = (0..np).map(|j| next.p[j] - best.p[j]).collect();
        let y: Vec<f64> = (0..np).map(|j| next.grad[j] - best.grad[j]).collect();
        // y# = (J₊ − J)ᵀ r₊ with J the residual Jacobian: Σ_v (S₊ − S)_vᵀ q₊_v.
        let mut ysharp = vec![0.0; np];
        for (j, yj) in ysharp.iter_mut().enumerate() {
            *yj = (0..3 * nv)
                .map(|i| (next.s[(i, j)] - best.s[(i, j)]) * next.q[i])
                .sum();
        }
        let ys: f64 = y.iter().zip(&sv).map(|(a, b)| a * b).sum();
        if ys
            > 1e-12
                * y.iter().map(|v| v * v).sum::<f64>().sqrt()
                * sv.iter().map(|v| v * v).sum::<f64>().sqrt()
        {
            let as_: Vec<f64> = (0..np)
                .map(|i| (0..np).map(|j| a_corr[(i, j)] * sv[j]).sum())
                .collect();
            let w: Vec<f64> = (0..np).map(|i| ysharp[i] - as_[i]).collect();
            let ws: f64 = w.iter().zip(&sv).map(|(a, b)| a * b).sum();
            for i in 0..np {
                for j in 0..np {
                    a_corr[(i, j)] +=
                        (w[i] * y[j] + y[i] * w[j]) / ys - ws * y[i] * y[j] / (ys * ys);
                }
            }
        }
        let gain = best.f - next.f;
        best = next;
        rep.iterations += 1;
        rep.objective = best.f;
        rep.goal_distance_after = best.goal_d;
        rep.objectives.push(best.f);
        rep.parameters.push(best.p.clone());
        // Cut short by the mesh or the design validity in the last iterations while the
        // objective hardly moves: more iterations only creep along the limit (measured,
        // a 2 % drag on Car: 5e-5 of the objective per iteration after the refusals began,
        // 1.1 s each).
        let n_obj = rep.objectives.len();
        let window = &refusals[refusals.len().saturating_sub(REFUSAL_WINDOW)..];
        if window.len() == REFUSAL_WINDOW
            && window.iter().any(|(m, i)| m + i > 0)
            && n_obj > REFUSAL_WINDOW
            && rep.objectives[n_obj - 1 - REFUSAL_WINDOW] - best.f
                < STALL_FRACTION * rep.objectives[n_obj - 1 - REFUSAL_WINDOW]
        {
            rep.message = format!(
                "stopped: steps were refused in the last {REFUSAL_WINDOW} iterations and the objective fell by less than {:.0} % over them",
                100.0 * STALL_FRACTION
            );
            result = Err(Error::new(ErrorKind::NotConverged, rep.message.clone()));
            break;
        }
        if gain <= set.objective_tolerance * (best.f + gain) {
            rep.message = format!(
                "converged: the objective fell by {:.1e} of itself in the last iteration (≤ {:.0e}), objective {:.3e}",
                gain / (best.f + gain),
                set.objective_tolerance,
                best.f
            );
            result = Ok(());
            break;
        }
    }
    // The scene holds the best accepted iterate (every rejected trial was restored).
    if scene.design != best.design {
        scene.restore(&best.design, best.state.clone(), true)?;
    }
    if rep.message.is_empty() {
        if let Err(e) = &result {
            rep.message = e.message.clone();
        }
    }
    // Say what limits the edit where it did not reach the goal.
    if best.goal_d > 1e-6 * goal_d0.max(1e-300) {
        let at_bound = (2 * nq..np)
            .filter(|&j| best.p[j] <= lo[j] * (1.0 + 1e-9) || best.p[j] >= hi[j] * (1.0 - 1e-9))
            .count();
        let recent = &refusals[refusals.len().saturating_sub(REFUSAL_WINDOW)..];
        let (mesh, invalid) = recent.iter().fold((0, 0), |(a, b), (m, i)| (a + m, b + i));
        rep.message.push_str(&format!(
            "; goal distance {:.4} → {:.4} mm ({:.1} % closed)",
            goal_d0,
            best.goal_d,
            100.0 * super::edit::fraction_closed(goal_d0, best.goal_d)
        ));
        if mesh > 0 {
            rep.limits |= LIMIT_MESH;
            rep.message.push_str(&format!(
                "; limited by the fabric mesh: {mesh} steps of the last {} iterations were refused because the moved layout would need a remesh (to continue: kps_scene_remesh, solve, and a new edit)",
                recent.len()
            ));
        }
        if invalid > 0 {
            rep.limits |= LIMIT_INVALID_DESIGN;
            rep.message.push_str(&format!(
                "; {invalid} steps of the last {} iterations were refused because rods would cross",
                recent.len()
            ));
        }
        if at_bound > 0 {
            rep.limits |= LIMIT_WIDTH_BOUNDS;
            rep.message
                .push_str(&format!("; {at_bound} widths at their bounds [{wl}, {wu}]"));
        }
        if !cvert.is_empty() {
            rep.limits |= LIMIT_CONSTRAINTS;
            rep.message.push_str(&format!(
                "; {} constraint vertices held (weight {})",
                cvert.len(),
                set.constraint_weight
            ));
        }
        if rep.iterations >= set.max_iterations {
            rep.limits |= LIMIT_ITERATIONS;
        }
        // A stationary point reached only because the mesh or the design validity cut the
        // steps short is not a converged optimization.
        if result.is_ok() && (mesh > 0 || invalid > 0) {
            rep.message = rep.message.replacen(
                "converged: ",
                "not converged, the steps were cut short: ",
                1,
            );
            result = Err(Error::new(ErrorKind::NotConverged, rep.message.clone()));
        }
    }
    result
}
