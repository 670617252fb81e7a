//! Result optimization (paper §5.3, eq. 8; DESIGN.md §7): SQP on
//! F(p) = ½‖x(p) − x*‖² + ½k‖c(x(p))‖², x(p) the equilibrium, c the design constraints
//! (constraint vertices stay at their snapshot positions), subject to the width bounds.
//! Without anchors the equilibrium is defined up to a rigid motion (the 3-2-1 gauge fixes one),
//! and the target term is measured after the best rigid alignment of x(p) onto x* (Kabsch;
//! by the envelope theorem its gradient is Sᵀ Rᵀ ρ, ρ the aligned residual).
//!
//! Each iteration: the Gauss-Newton Hessian SᵀS + k S_cᵀS_c (exact first-order part) plus a
//! structured secant (Dennis-Gay-Welsch, Nocedal & Wright §10.3) correction A for the
//! second-order part, dropped when H would not be positive definite; Levenberg-Marquardt
//! damping λ·diag(H_GN) adapted between iterations; the bound- and trust-constrained QP solved by
//! clarabel; every trial step is an equilibrium solve (warm, first-order predictor) and is
//! accepted only if it decreases F (Armijo), else λ grows ×10 and the QP is re-solved (up to
//! `max_trials`); the objective never increases.
//!
//! Stop rules: (1) converged — the bound-projected gradient fell below `tolerance` times its
//! initial value, or F ≤ 1e-20·(1 + F₀); (2) no trial of the line search decreases F — converged
//! if the projected gradient is within 1e-6 of its initial value (round-off), else not
//! converged; (3) the iteration limit (not converged); (4) cancel by the progress callback.
//! In every case the scene ends at the best accepted iterate (the start if none was).

use super::edit::Edit;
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
    /// SQP iteration limit (30).
    pub max_iterations: u32,
    /// Weight k of the constraint penalty relative to the target term (100; the paper: "larger
    /// than for the target positions").
    pub constraint_weight: f64,
    /// Largest control-point move per iteration, as a fraction of the design diameter (0.05):
    /// keeps each equilibrium solve warm and the mesh's harmonic rest update valid.
    pub trust_fraction: f64,
    /// Largest width change per iteration, as a fraction of the width bound range (0.25).
    pub trust_width_fraction: f64,
    /// Trial steps (equilibrium solves) per iteration before giving up (8); each rejected
    /// trial multiplies the damping by 10.
    pub max_trials: u32,
    /// Target of the objective: 0 (default) = the first-order target x* (eq. 8); 1 = each goal
    /// vertex's own goal position, blended by its weight (t = x* + b·w·(x̃ − x*)): a feasible
    /// goal is then recovered exactly, where x* alone carries the linearization's O(Δp²) error.
    pub goal_blend: f64,
    /// Newton settings of the equilibrium solves (tolerance 1e-11: the objective compares
    /// equilibria to ~1e-6 of an edit; at most 100 iterations: a trial that needs more is a step
    /// too far and is rejected like one that does not decrease F).
    pub newton: NewtonSettings,
}

impl Default for ResultSettings {
    fn default() -> Self {
        ResultSettings {
            tolerance: 1e-9,
            max_iterations: 30,
            constraint_weight: 100.0,
            trust_fraction: 0.05,
            trust_width_fraction: 0.25,
            goal_blend: 0.0,
            max_trials: 8,
            newton: NewtonSettings {
                tolerance: 1e-11,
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
    pub message: String,
}

struct Iterate {
    p: Vec<f64>,
    design: crate::design::Design,
    state: crate::model::system::State,
    f: f64,
    /// Gradient of F and the positions block of S at this iterate.
    grad: Vec<f64>,
    s: Mat<f64>,
    residual: Vec<f64>,
    /// Alignment rotation (identity with anchors).
    rot: nalgebra::Matrix3<f64>,
}

/// F, ∇F, the positions block of S, the residual vector (aligned x − t, then √k (x_c − x0_c))
/// and the alignment rotation at the scene's equilibrium.
fn evaluate(
    scene: &mut Scene,
    target: &[f64],
    x0: &[f64],
    cvert: &[usize],
    k: f64,
    align: bool,
) -> Result<Eval> {
    let nv = scene.layout.len();
    let mut s = scene
        .sensitivity()?
        .dz
        .as_ref()
        .subrows(0, 3 * nv)
        .to_owned();
    let x: Vec<f64> = scene.positions.iter().flatten().copied().collect();
    if align {
        // The alignment absorbs rigid motions: the residual's Jacobian is S' = (I − T Tᵀ) S
        // (T the rigid modes of x), which Gauss-Newton must use (SᵀS would credit parameter
        // directions that only move the shape rigidly).
        let t = super::edit::rigid_modes(&x);
        let ts = t.transpose() * &s;
        s -= &t * &ts;
    }
    let (rot, ca, cb) = if align {
        crate::align::kabsch(&x, target)
    } else {
        (nalgebra::Matrix3::identity(), [0.0; 3], [0.0; 3])
    };
    let mut r = vec![0.0; 3 * nv];
    let mut back = vec![0.0; 3 * nv]; // Rᵀ ρ
    for v in 0..nv {
        let a =
            nalgebra::Vector3::new(x[3 * v] - ca[0], x[3 * v + 1] - ca[1], x[3 * v + 2] - ca[2]);
        let ra = rot * a;
        let rho = nalgebra::Vector3::new(
            ra.x + cb[0] - target[3 * v],
            ra.y + cb[1] - target[3 * v + 1],
            ra.z + cb[2] - target[3 * v + 2],
        );
        let b = rot.transpose() * rho;
        for c in 0..3 {
            r[3 * v + c] = rho[c];
            back[3 * v + c] = b[c];
        }
    }
    let sk = k.sqrt();
    for &v in cvert {
        for c in 0..3 {
            r.push(sk * (x[3 * v + c] - x0[3 * v + c]));
        }
    }
    let f = 0.5 * r.iter().map(|v| v * v).sum::<f64>();
    let np = s.ncols();
    let bm = Mat::<f64>::from_fn(3 * nv, 1, |i, _| back[i]);
    let g0 = s.transpose() * &bm;
    let mut grad: Vec<f64> = (0..np).map(|j| g0[(j, 0)]).collect();
    for (ci, &v) in cvert.iter().enumerate() {
        for c in 0..3 {
            let rc = r[3 * nv + 3 * ci + c];
            for (j, gj) in grad.iter_mut().enumerate() {
                *gj += sk * s[(3 * v + c, j)] * rc;
            }
        }
    }
    Ok(Eval {
        f,
        grad,
        s,
        residual: r,
        rot,
    })
}

/// One evaluation of the objective (see `evaluate`).
struct Eval {
    f: f64,
    grad: Vec<f64>,
    s: Mat<f64>,
    residual: Vec<f64>,
    rot: nalgebra::Matrix3<f64>,
}

/// The Gauss-Newton matrix SᵀS + k S_cᵀS_c.
fn gauss_newton(s: &Mat<f64>, cvert: &[usize], k: f64) -> Mat<f64> {
    let mut h = s.transpose() * s;
    let np = s.ncols();
    for &v in cvert {
        for c in 0..3 {
            for i in 0..np {
                let a = k * s[(3 * v + c, i)];
                for j in 0..np {
                    h[(i, j)] += a * s[(3 * v + c, j)];
                }
            }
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
    let k = set.constraint_weight;
    let x0 = &edit.x0;
    let align = edit.rigid_free;
    // The objective's target: x*, or blended towards the goal positions (see `goal_blend`).
    let mut target = x_star.to_vec();
    if set.goal_blend != 0.0 {
        for (i, &v) in edit.goal.vertices.iter().enumerate() {
            let w = set.goal_blend * edit.goal.weights[i];
            for c in 0..3 {
                target[3 * v + c] += w * (edit.goal.targets[i][c] - x_star[3 * v + c]);
            }
        }
    }
    let x_star = &target[..];
    let tr_pos = set.trust_fraction * scene.diameter();
    let tr_w = set.trust_width_fraction * (wu - wl);

    let e = evaluate(scene, x_star, x0, &cvert, k, align)?;
    let f = e.f;
    let mut best = Iterate {
        p: design0.parameters(),
        design: design0.clone(),
        state: scene.state.clone(),
        f: e.f,
        grad: e.grad,
        s: e.s,
        residual: e.residual,
        rot: e.rot,
    };
    rep.initial_objective = f;
    rep.objective = f;
    rep.objectives.push(f);
    rep.parameters.push(best.p.clone());
    let g0 = projected_norm(&best.grad, &best.p, &lo, &hi).max(1e-300);
    let mut a_corr = Mat::<f64>::zeros(np, np);
    let mut lambda = 1e-4;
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
        let hgn = gauss_newton(&best.s, &cvert, k);
        let tr = (0..np).map(|i| hgn[(i, i)]).sum::<f64>() / np as f64;
        let mut h0 = &hgn + &a_corr;
        if !is_pd(&h0) {
            a_corr = Mat::zeros(np, np);
            h0 = hgn.clone();
        }
        // Box: bounds, and a trust region (control points: a fraction of the diameter; widths:
        // a fraction of the bound range and of the current width, whichever is smaller).
        let dlo: Vec<f64> = (0..np)
            .map(|j| {
                if j < 2 * nq {
                    -tr_pos
                } else {
                    (lo[j] - best.p[j]).max(-tr_w.min(0.5 * best.p[j]))
                }
            })
            .collect();
        let dhi: Vec<f64> = (0..np)
            .map(|j| {
                if j < 2 * nq {
                    tr_pos
                } else {
                    (hi[j] - best.p[j]).min(tr_w.min(0.5 * best.p[j]))
                }
            })
            .collect();
        let mut accepted = None;
        for _ in 0..set.max_trials {
            let h = Mat::<f64>::from_fn(np, np, |i, j| {
                h0[(i, j)]
                    + if i == j {
                        lambda * hgn[(i, i)] + 1e-10 * tr.max(1e-300)
                    } else {
                        0.0
                    }
            });
            let delta = match solve_qp(&h, &best.grad, &dlo, &dhi) {
                Ok(d) => d,
                Err(_) => {
                    // An ill-conditioned QP: more damping makes it better conditioned.
                    lambda *= 10.0;
                    continue;
                }
            };
            let slope: f64 = delta.iter().zip(&best.grad).map(|(a, b)| a * b).sum();
            let p: Vec<f64> = (0..np)
                .map(|j| (best.p[j] + delta[j]).clamp(lo[j], hi[j]))
                .collect();
            let Ok(d) = design0.with_parameters(&p) else {
                lambda *= 10.0; // e.g. rods would cross: a shorter step
                continue;
            };
            // A step that would need a remesh is rejected before touching the scene (a remeshed
            // scene could not return to the best iterate's state).
            if scene.warm_layout(&d)?.is_none() {
                lambda *= 10.0;
                continue;
            }
            if !scene.set_design(&d)? {
                return Err(Error::numerical("inverse: unexpected remesh"));
            }
            rep.solves += 1;
            let (sr, res) = scene.solve(&set.newton, &mut crate::solve::newton::no_progress);
            if res.is_err() || !sr.stable {
                scene.restore(&best.design, best.state.clone(), true)?;
                lambda *= 10.0;
                continue;
            }
            let e = evaluate(scene, x_star, x0, &cvert, k, align)?;
            if e.f < best.f && e.f <= best.f + 1e-4 * slope.min(0.0) {
                accepted = Some(Iterate {
                    p,
                    design: d,
                    state: scene.state.clone(),
                    f: e.f,
                    grad: e.grad,
                    s: e.s,
                    residual: e.residual,
                    rot: e.rot,
                });
                lambda = (lambda / 3.0).max(1e-9);
                break;
            }
            scene.restore(&best.design, best.state.clone(), true)?;
            lambda *= 10.0;
        }
        let Some(next) = accepted else {
            let gp = projected_norm(&best.grad, &best.p, &lo, &hi);
            if gp <= 1e-6 * g0.max(gp) && gp <= 1e-6 * g0 {
                rep.message =
                    "converged: no step decreases the objective further (round-off)".into();
                result = Ok(());
            } else {
                rep.message = format!(
                    "stopped: no step decreases the objective (projected gradient {:.2e} of its initial value)",
                    gp / g0
                );
                result = Err(Error::new(ErrorKind::NotConverged, rep.message.clone()));
            }
            break;
        };
        // Structured secant update of the second-order part (Dennis-Gay-Welsch).
        let sv: Vec<f64> = (0..np).map(|j| next.p[j] - best.p[j]).collect();
        let y: Vec<f64> = (0..np).map(|j| next.grad[j] - best.grad[j]).collect();
        // y# = (J₊ − J)ᵀ r₊ with J the residual Jacobian (S rows, √k S_c rows).
        let rn = &next.residual;
        let (mut bn, mut bo) = (vec![0.0; 3 * nv], vec![0.0; 3 * nv]);
        for v in 0..nv {
            let rho = nalgebra::Vector3::new(rn[3 * v], rn[3 * v + 1], rn[3 * v + 2]);
            let (a, b) = (next.rot.transpose() * rho, best.rot.transpose() * rho);
            for c in 0..3 {
                bn[3 * v + c] = a[c];
                bo[3 * v + c] = b[c];
            }
        }
        let mut ysharp = vec![0.0; np];
        for j in 0..np {
            let mut acc = 0.0;
            for i in 0..3 * nv {
                acc += next.s[(i, j)] * bn[i] - best.s[(i, j)] * bo[i];
            }
            for (ci, &v) in cvert.iter().enumerate() {
                for c in 0..3 {
                    let row = 3 * v + c;
                    acc +=
                        k.sqrt() * (next.s[(row, j)] - best.s[(row, j)]) * rn[3 * nv + 3 * ci + c];
                }
            }
            ysharp[j] = acc;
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
        best = next;
        rep.iterations += 1;
        rep.objective = best.f;
        rep.objectives.push(best.f);
        rep.parameters.push(best.p.clone());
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
    result
}
