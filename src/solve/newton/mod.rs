//! Newton's method for static equilibrium (docs/DESIGN.md §5): sparse Hessian with a fixed
//! pattern, faer Cholesky (symbolic once, numeric per iteration into reused buffers), Armijo
//! backtracking on the energy E_k (`line_search`), adaptive diagonal regularization when the
//! Hessian is indefinite (`regularize`), a negative-curvature escape from stationary saddles
//! (the flat layout is one) with the branch chosen by `initial` (`escape`), the projected
//! Newton step for strongly regularized iterations (`projected`) and non-monotone watchdog
//! steps (`watchdog`).
//!
//! Converged = dimensionless residual ≤ tolerance AND the gauge-fixed Hessian factors
//! without regularization (stable). Anything else is reported as what it is (`termination`).

mod eigen;
mod escape;
mod line_search;
mod projected;
mod regularize;
mod report;
mod settings;
mod termination;
mod watchdog;

pub(crate) use escape::FAR_ESCAPE_RESIDUAL;
pub use report::{Branch, IterationRecord, SolveReport, StepKind};
pub use settings::NewtonSettings;

use crate::error::Result;
use crate::linalg::cholesky::{fill_reducing_order, SparseCholesky};
use crate::linalg::sparse::{expand_node_pattern, node_pattern, Assembler};
use crate::model::system::{Model, State};
use faer::Par;
use line_search::{Decrease, Found, Origin};
use std::time::Instant;
use termination::Termination;
use watchdog::Watch;

pub struct Solver {
    /// Free index of each DOF (None: fixed). Free indices follow the fill-reducing order.
    pub free: Vec<Option<usize>>,
    /// DOF of each free index.
    pub free_dofs: Vec<usize>,
    /// Rank of each free index's DOF among the free DOFs in DOF order (numbering-independent
    /// start vectors of the eigensolvers).
    natural: Vec<usize>,
    pub asm: Assembler,
    chol: SparseCholesky,
    g: Vec<f64>,
    gabs: Vec<f64>,
    /// Design diameter (mm), for the escape step size.
    pub diameter: f64,
    /// Current regularization level (adapted across iterations; carried to the next call
    /// only when it resumes, see `resume_z`).
    mu: f64,
    /// Last negative-curvature direction (warm start of the next escape's Lanczos process).
    last_dir: Vec<f64>,
    /// Krylov basis storage of that Lanczos process (kept: no allocation per iteration).
    lanczos_basis: Vec<Vec<f64>>,
    /// Last smallest-eigenvalue vector at a converged state (warm start of the estimate).
    last_min_vec: Vec<f64>,
    /// The unshifted diagonal during `factorize_shifted` (kept: no allocation per attempt).
    diag_scratch: Vec<f64>,
    /// The DOFs at which `chol` holds the unregularized, positive definite Hessian (a
    /// converged solve's final state, or `factor_at`; for a state positive definite to
    /// round-off, H + ROUNDOFF_SHIFT·D); None once it holds anything else.
    factored_z: Option<Vec<f64>>,
    /// The point a watchdog step left, while the step is on trial (kept for a call that
    /// resumes, `resume_z`, which starts at the watchdog iterate).
    watch: Option<Watch>,
    /// The state the last call ended at without converging, on the model it was solved on.
    /// A call that starts there resumes it: μ, the last negative-curvature direction and a
    /// watchdog step on trial carry over, so that n single steps equal one n-iteration
    /// solve. Any other call (another start, an edited model, after a converged solve)
    /// starts afresh, so that a solve depends only on its model, start and settings, not on
    /// what earlier calls left behind (inverse design's trial solves on one scene gave
    /// different results than from a fresh scene).
    resume_z: Option<Vec<f64>>,
}

/// A progress callback that never cancels.
pub fn no_progress(_: u32, _: f64, _: f64) -> bool {
    false
}

impl Solver {
    pub fn new(model: &Model, fixed: &[usize], diameter: f64, par: Par) -> Result<Solver> {
        let nd = model.n_dofs();
        let mut free = vec![None; nd];
        let mut is_fixed = vec![false; nd];
        for &f in fixed {
            is_fixed[f] = true;
        }
        // Number the free DOFs in the fill-reducing (AMD) order, so that the assembled Hessian
        // is already in the order the factorization wants: no permuted copy of it per
        // factorization. The DOF pattern for the ordering comes from the node graph
        // (vertices, twists, junctions), which is cheaper to collect than every element's DOF
        // pairs. `natural` keeps each free DOF's rank in DOF order.
        let elements = model.element_dofs();
        let (n_nodes, node) = model.dof_nodes();
        let mut natural_dofs = Vec::with_capacity(nd);
        for d in 0..nd {
            if !is_fixed[d] {
                free[d] = Some(natural_dofs.len());
                natural_dofs.push(d);
            }
        }
        let nf = natural_dofs.len();
        let nodes = node_pattern(n_nodes, &node, &elements);
        let order =
            fill_reducing_order(expand_node_pattern(nodes.as_ref(), &node, &free, nf).as_ref())?;
        let free_dofs: Vec<usize> = order.iter().map(|&k| natural_dofs[k]).collect();
        let natural = order;
        for (i, &d) in free_dofs.iter().enumerate() {
            free[d] = Some(i);
        }
        let asm = Assembler::new(&free, free_dofs.len(), &elements);
        let chol = SparseCholesky::analyze_ordered(asm.mat.symbolic(), par)?;
        Ok(Solver {
            free,
            natural,
            free_dofs,
            asm,
            chol,
            g: vec![0.0; nd],
            gabs: vec![0.0; nd],
            diameter,
            mu: 0.0,
            last_dir: Vec::new(),
            lanczos_basis: Vec::new(),
            last_min_vec: Vec::new(),
            diag_scratch: Vec::new(),
            factored_z: None,
            watch: None,
            resume_z: None,
        })
    }

    /// Numeric factorizations so far (and how many were not positive definite).
    pub fn factor_counts(&self) -> crate::linalg::cholesky::FactorCounts {
        self.chol.counts
    }

    /// Stored values of the Cholesky factor (its fill, for reports).
    pub fn factor_len(&self) -> usize {
        self.chol.factor_len()
    }

    /// Assemble the Hessian at `st` and factorize it without regularization; true when it is
    /// positive definite, or positive definite to round-off as a converged solve certifies it
    /// (then `solve_free` solves with it, or with H + ROUNDOFF_SHIFT·D).
    pub fn factor_at(&mut self, model: &Model, st: &State) -> bool {
        model.assemble(st, &mut self.g, &mut self.gabs, Some(&mut self.asm));
        let (pd, _) = self.factorize_to_roundoff(&mut None);
        self.factored_z = pd.then(|| st.z.clone());
        pd
    }

    /// Whether the factorization at hand is the positive definite Hessian at exactly `z`.
    pub fn factored_at(&self, z: &[f64]) -> bool {
        self.factored_z.as_deref() == Some(z)
    }

    /// `factor_at` unless the factorization at hand already is the one at `st` (a converged
    /// solve leaves it): S, dz/ds and the stretch compensation right after a solve need no
    /// second factorization (≈ 50–80 ms at Car size).
    pub fn ensure_factored_at(&mut self, model: &Model, st: &State) -> bool {
        self.factored_at(&st.z) || self.factor_at(model, st)
    }

    /// The model changed (an edit): the factorization at hand belongs to the old one.
    pub fn forget_factored_state(&mut self) {
        self.factored_z = None;
        self.resume_z = None;
    }

    /// The first-order warm start after an edit: z − H₀⁻¹ g over the free DOFs, H₀ the
    /// factorization at hand (the previous equilibrium's, see `factored_at`) and g the
    /// gradient of `model` (the edited design) at `st` — or, given the mirrored design's
    /// (parameters 2p₀ − p) model and state, the central difference ½(g₊ − g₋). Starting at
    /// the previous equilibrium z₀, g₊ = ∂g/∂p Δp + O(Δp²) and ½(g₊ − g₋) = ∂g/∂p Δp + O(Δp³),
    /// so the step is z₀ + S Δp to first order (one-sided) or to second order (central), for
    /// one or two gradients and one solve instead of S. The one-sided step's second-order
    /// error was 50× that of z₀ + S Δp on disk-cross. None without a factorization.
    pub fn first_order_step(
        &mut self,
        model: &Model,
        st: &State,
        minus: Option<(&Model, &State)>,
    ) -> Option<Vec<f64>> {
        if !self.chol.is_factored() {
            return None;
        }
        model.assemble(st, &mut self.g, &mut self.gabs, None);
        if let Some((m, s)) = minus {
            let mut gm = vec![0.0; self.g.len()];
            m.assemble(s, &mut gm, &mut self.gabs, None);
            for (a, b) in self.g.iter_mut().zip(&gm) {
                *a = 0.5 * (*a - b);
            }
        }
        let mut step = vec![0.0; self.free_dofs.len()];
        self.newton_direction(&mut step);
        let mut z = st.z.clone();
        for (i, &d) in self.free_dofs.iter().enumerate() {
            z[d] += step[i];
        }
        z.iter().all(|v| v.is_finite()).then_some(z)
    }

    /// Numeric factorization of the Hessian assembled last (no assembly; benchmarks time the two
    /// separately). True when positive definite.
    pub fn refactor(&mut self) -> bool {
        self.factored_z = None;
        self.chol.factorize(&self.asm.mat)
    }

    /// Solve K_ff X = B in place (columns of `b`, free-DOF order) with the last factorization.
    pub fn solve_free(&mut self, b: faer::MatMut<'_, f64>) -> Result<()> {
        self.chol.solve_in_place(b)
    }

    /// step = −H⁻¹ g over free DOFs with the current factorization.
    fn newton_direction(&mut self, step: &mut [f64]) {
        for (i, &d) in self.free_dofs.iter().enumerate() {
            step[i] = -self.g[d];
        }
        // Factorization succeeded just before; a failure here is impossible.
        let _ = self.chol.solve_vec(step);
    }

    /// gᵀ step over the free DOFs.
    fn slope(&self, step: &[f64]) -> f64 {
        (0..step.len())
            .map(|i| self.g[self.free_dofs[i]] * step[i])
            .sum()
    }

    /// Run Newton from `st` (the last accepted iterate). On every exit `st` is the last
    /// accepted iterate; errors carry the report's message. Per iteration: assemble, factorize
    /// and test convergence (`examine`); judge a watchdog step on trial; else the Newton step
    /// (regularized if H is indefinite, with the escape and projected candidates), the line
    /// searches, the lowest energy of them, and possibly a watchdog step.
    pub fn solve(
        &mut self,
        model: &Model,
        st: &mut State,
        set: &NewtonSettings,
        branch: Branch,
        progress: &mut dyn FnMut(u32, f64, f64) -> bool,
    ) -> (SolveReport, Result<()>) {
        let t0 = Instant::now();
        let mut rep = SolveReport {
            min_eigenvalue: f64::NAN,
            ..Default::default()
        };
        let nf = self.free_dofs.len();
        let mut step = vec![0.0; nf];
        let mut curv = vec![0.0; nf];
        let mut pstep = vec![0.0; nf];
        let mut trial = st.z.clone();
        let mut trial_p = st.z.clone();
        let projection_suits = model.suits_psd_projection();
        if self.resume_z.take().is_none_or(|z| z != st.z) {
            self.mu = 0.0;
            self.last_dir.clear();
            self.watch = None;
        }
        let mut mu = self.mu;
        if !set.watchdog {
            self.watch = None;
        }
        let start_z = set.max_move.is_finite().then(|| st.z.clone());
        // The first iterate that met `fallback_tolerance` (stable), and when.
        let mut fallback: Option<(State, u32)> = None;
        let mut t_iterate = Instant::now();
        let stop = loop {
            if let Some(h) = rep.history.last_mut() {
                h.seconds = t_iterate.elapsed().as_secs_f64();
            }
            t_iterate = Instant::now();
            let energy = model.assemble(st, &mut self.g, &mut self.gabs, Some(&mut self.asm));
            let (res, gnorm) = self.residual();
            rep.record(res, energy);
            if !energy.is_finite() || !res.is_finite() {
                break Termination::NonFinite;
            }
            if progress(rep.iterations, res, energy) {
                break Termination::Cancelled;
            }
            // (a watchdog step on trial may stray; the next iterate judges it)
            if let (Some(z0), None) = (&start_z, &self.watch) {
                let moved = largest_move(&st.z[..3 * model.n_vertices], z0);
                if moved > set.max_move {
                    break Termination::LeftNeighbourhood { moved };
                }
            }
            self.factored_z = None;
            let inertia = self.examine(model, st, set, res, gnorm);
            let pd = inertia.positive_definite;
            if let Some(done) = inertia.converged {
                rep.stable = true;
                self.watch = None;
                rep.min_eigenvalue = self.min_eigenvalue_pd(30);
                self.factored_z = Some(st.z.clone());
                break done;
            }
            if inertia.loosely && fallback.is_none() {
                fallback = Some((st.clone(), rep.iterations));
            }
            if fallback
                .as_ref()
                .is_some_and(|(_, at)| rep.iterations >= at + FALLBACK_PATIENCE)
            {
                let why = "patience exhausted";
                if let Some(t) = self.return_to_fallback(model, st, &mut rep, &mut fallback, why) {
                    break t;
                }
            }
            if rep.iterations >= set.max_iterations {
                rep.iteration_limit = true;
                if pd {
                    // (the message says whether a nearly neutral mode is why it creeps)
                    rep.min_eigenvalue = self.min_eigenvalue_pd(30);
                }
                break Termination::IterationLimit {
                    residual: res,
                    positive_definite: pd,
                };
            }
            rep.iterations += 1;
            let at = Origin {
                model,
                st,
                energy,
                set,
            };
            if let Some(w) = self.watch.take() {
                let stands = self.watchdog_stands(&at, &w, pd, &mut step, &mut trial);
                if let Some(h) = rep.history.last_mut() {
                    h.alpha = if stands { 1.0 } else { w.fallback_alpha };
                    h.kind = if stands {
                        StepKind::Newton
                    } else {
                        StepKind::Restored
                    };
                }
                *st = if stands {
                    model.accept(st, &trial)
                } else {
                    model.accept(&w.point, &w.fallback)
                };
                continue;
            }
            // The escape candidate's curvature term dᵀHd, when there is one (in `curv`).
            let mut escape_hd = None;
            if pd {
                mu = (mu * 0.1).max(0.0);
                if mu < 1e-10 {
                    mu = 0.0;
                }
                self.newton_direction(&mut step);
            } else {
                // Each attempt shifts and restores only the diagonal: the matrix stays H.
                let dscale = inertia
                    .dscale
                    .unwrap_or_else(|| self.regularization_scale());
                mu = match self.regularize(mu, inertia.bound, &dscale) {
                    Ok(m) => m,
                    Err(t) => break t,
                };
                // Regularized Newton direction, and the most negative curvature direction as
                // a competing step (at a symmetric saddle such as the flat layout, where
                // g_z = 0 exactly, only the latter can leave; its sign comes from `initial`).
                self.newton_direction(&mut step);
                if res <= set.escape_residual {
                    let (lambda, hd) = self.escape_candidate(&at, &dscale, res, branch, &mut curv);
                    rep.min_eigenvalue = lambda;
                    escape_hd = hd;
                }
            }
            let projected = !pd
                && mu >= set.projected_step_mu
                && projection_suits
                && self.projected_direction(model, st, &mut pstep);
            // Line searches on E_k: x + α p (Armijo), and, when negative curvature was found,
            // x + α d (sufficient decrease on the curvature term ½α²dᵀHd). The lower energy
            // wins: near a saddle the regularized step only creeps along g·d, while the
            // curvature step leaves it; far from one the Newton step usually wins.
            let slope = self.slope(&step);
            let mut full_energy = None;
            let newton = Decrease::Armijo {
                slope,
                positive_definite: pd,
            };
            let mut chosen = self
                .line_search(&at, &step, newton, &mut trial, &mut full_energy)
                .map(|f| (f, StepKind::Newton));
            let better = |c: &Option<(Found, StepKind)>, e: f64| c.is_none_or(|c| e < c.0.energy);
            if projected {
                let decrease = Decrease::Armijo {
                    slope: self.slope(&pstep),
                    positive_definite: false,
                };
                if let Some(f) = self.line_search(&at, &pstep, decrease, &mut trial_p, &mut None) {
                    if better(&chosen, f.energy) {
                        trial.copy_from_slice(&trial_p);
                        chosen = Some((f, StepKind::Projected));
                    }
                }
            }
            if let Some(hd) = escape_hd {
                let mut trial2 = st.z.clone();
                let decrease = Decrease::Curvature { hd };
                if let Some(f) = self.line_search(&at, &curv, decrease, &mut trial2, &mut None) {
                    if better(&chosen, f.energy) {
                        trial.copy_from_slice(&trial2);
                        chosen = Some((f, StepKind::Escape));
                    }
                }
            }
            // Watchdog: a shortened positive definite Newton step is replaced by the full step
            // (within the step limits), on trial until the next iterate.
            if let Some((f, StepKind::Newton)) = chosen {
                if set.watchdog && pd && f.alpha < 1.0 {
                    if let Some(e) = self.offer_watchdog(
                        &at,
                        &step,
                        f.alpha,
                        full_energy,
                        &mut trial,
                        &mut trial_p,
                    ) {
                        let full = Found {
                            alpha: 1.0,
                            energy: e,
                        };
                        chosen = Some((full, StepKind::Watchdog));
                    }
                }
            }
            let Some((found, kind)) = chosen else {
                break Termination::LineSearchFailed { residual: res };
            };
            if kind == StepKind::Escape {
                rep.escapes += 1;
            }
            if let Some(h) = rep.history.last_mut() {
                h.alpha = found.alpha;
                h.regularization = if pd { 0.0 } else { mu };
                h.kind = kind;
            }
            *st = model.accept(st, &trial);
        };
        let why = match stop {
            Termination::IterationLimit { .. } => Some("iteration limit"),
            Termination::LineSearchFailed { .. } => Some("line search failed"),
            Termination::LeftNeighbourhood { .. } => Some("left max_move"),
            _ => None,
        };
        let stop = why
            .and_then(|why| self.return_to_fallback(model, st, &mut rep, &mut fallback, why))
            .unwrap_or(stop);
        self.mu = mu;
        let resumable = !stop.converged() && st.z.iter().all(|v| v.is_finite());
        self.resume_z = resumable.then(|| st.z.clone());
        if let Some(h) = rep.history.last_mut() {
            h.seconds = t_iterate.elapsed().as_secs_f64();
        }
        rep.seconds = t0.elapsed().as_secs_f64();
        rep.message = stop.message(set);
        if stop.converged() {
            rep.message.push_str(&neutral_mode_note(
                rep.min_eigenvalue,
                rep.energy,
                self.diameter,
            ));
        }
        if matches!(stop, Termination::IterationLimit { .. }) {
            rep.message.push_str(&limit_trend(&rep.history));
            if let Termination::IterationLimit {
                positive_definite: true,
                ..
            } = stop
            {
                let note = neutral_mode_note(rep.min_eigenvalue, rep.energy, self.diameter);
                rep.message.push_str(&if note.is_empty() {
                    format!("; smallest Hessian eigenvalue {:.2e}", rep.min_eigenvalue)
                } else {
                    note
                });
            }
        }
        rep.strayed = matches!(stop, Termination::LeftNeighbourhood { .. });
        let result = stop.result(&rep.message);
        (rep, result)
    }
}

/// Iterations a solve goes on towards `tolerance` after meeting `fallback_tolerance`: Newton
/// converges quadratically there (one or two iterations from 1e-9 to 1e-11 on the bundled
/// designs), so five without it mean the tolerance is out of reach.
const FALLBACK_PATIENCE: u32 = 5;

impl Solver {
    /// Return to the iterate kept by `NewtonSettings::fallback_tolerance` (if any) and certify
    /// it again (the factorization and the stability estimate at the final state); None
    /// without one (or if it no longer factors, which a deterministic re-assembly rules out).
    fn return_to_fallback(
        &mut self,
        model: &Model,
        st: &mut State,
        rep: &mut SolveReport,
        fallback: &mut Option<(State, u32)>,
        why: &'static str,
    ) -> Option<Termination> {
        let (kept, at) = fallback.take()?;
        let energy = model.assemble(&kept, &mut self.g, &mut self.gabs, Some(&mut self.asm));
        let (res, _) = self.residual();
        let (pd, _) = self.factorize_to_roundoff(&mut None);
        if !pd {
            return None;
        }
        *st = kept;
        self.watch = None;
        rep.record(res, energy);
        rep.stable = true;
        rep.iteration_limit = false;
        rep.min_eigenvalue = self.min_eigenvalue_pd(30);
        self.factored_z = Some(st.z.clone());
        Some(Termination::ConvergedLoosely {
            residual: res,
            further: rep.iterations - at,
            why,
        })
    }
}

/// Softness ½·λ_min·D²/E below which a converged state's softest mode is reported as nearly
/// neutral: the energy of moving along it by one design diameter D (in the DOF norm its
/// eigenvector is normalized in) relative to the stored energy E. Measured on the bundled
/// designs: two-disks 2e-8 and disk-spokes 1e-7 (the saddle orientation of a nearly
/// axisymmetric disk, a symmetry of the continuum that only the mesh breaks: cold deploys of
/// two-disks with a control point moved by 1e-6 mm land up to 3.3 mm apart along it); the
/// other seven 4e-5–1e-2; the Table 1 designs stay above the threshold too.
const NEUTRAL_SOFTNESS: f64 = 1e-6;

/// The solve report's note on a nearly neutral softest mode (`NEUTRAL_SOFTNESS`), or "".
fn neutral_mode_note(min_eigenvalue: f64, energy: f64, diameter: f64) -> String {
    let softness = 0.5 * min_eigenvalue * diameter * diameter / energy.abs();
    if !(0.0..NEUTRAL_SOFTNESS).contains(&softness) {
        return String::new();
    }
    format!(
        "; nearly neutral mode: moving along the softest mode (eigenvalue {min_eigenvalue:.2e}) by \
         the design's diameter changes the energy by {softness:.1e} of itself, so the shape \
         along it is set by the mesh and round-off rather than by the design (e.g. the \
         orientation of a buckled, nearly axisymmetric part)"
    )
}

/// The largest vertex displacement (mm) between two position blocks (3 per vertex).
pub(crate) fn largest_move(a: &[f64], b: &[f64]) -> f64 {
    a.chunks_exact(3)
        .zip(b.chunks_exact(3))
        .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]).hypot(p[2] - q[2]))
        .fold(0.0, f64::max)
}

/// Iterations over which an iteration-limit report measures the trend.
const TREND_WINDOW: usize = 20;

/// What the last `TREND_WINDOW` iterations of a solve stopped by its iteration limit did, so
/// that NOT_CONVERGED says whether more iterations could help: the energy's relative fall
/// (the lowest energy of the window against its first, watchdog rises included) and the
/// residual's range. "Still descending" above 1e-9 relative (the energies of a converging
/// tail change by far less), else stalled. Empty for shorter solves (single steps).
fn limit_trend(history: &[IterationRecord]) -> String {
    let n = history.len();
    if n <= TREND_WINDOW {
        return String::new();
    }
    let w = &history[n - 1 - TREND_WINDOW..];
    let e0 = w[0].energy;
    let lowest = w.iter().map(|h| h.energy).fold(f64::INFINITY, f64::min);
    let fall = (e0 - lowest) / e0.abs().max(1e-300);
    let (rmin, rmax) = w.iter().fold((f64::INFINITY, 0.0f64), |(a, b), h| {
        (a.min(h.residual), b.max(h.residual))
    });
    // Indefinite at every iterate of the window: a descent from saddle to saddle (measured,
    // tests/hard_cases.rs's thin rods at s = 2: residuals fall to ~2e-6 at one indefinite
    // iterate after another, and 3000 iterations end at residual 0.25, still descending).
    let iterates = &w[..w.len() - 1];
    let indefinite = iterates.iter().all(|h| h.regularization > 0.0);
    let verdict = if fall > 1e-9 && indefinite {
        "still descending, but the Hessian was indefinite at every one of them: the iterates \
         pass from saddle to saddle, so more iterations may not reach a stable state"
    } else if fall > 1e-9 {
        "still descending: more iterations may converge"
    } else {
        "stalled: more iterations are unlikely to help"
    };
    format!(
        "; over the last {TREND_WINDOW} iterations the energy fell by {:.2e} relative and the \
         residual stayed within {rmin:.1e}…{rmax:.1e} ({verdict})",
        fall.max(0.0)
    )
}
