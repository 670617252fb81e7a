//! Newton's method for static equilibrium (docs/DESIGN.md §5): sparse Hessian with a fixed pattern,
//! faer Cholesky (symbolic once, numeric per iteration into reused buffers), Armijo
//! backtracking on the energy E_k (rod frames transported from the base), adaptive diagonal
//! regularization when the Hessian is indefinite, and a negative-curvature escape from
//! stationary saddles (the flat layout is one) with the branch chosen by `initial`.
//!
//! Converged = dimensionless residual ≤ tolerance AND the gauge-fixed Hessian factors
//! without regularization (stable). Anything else is reported as what it is.

use super::cholesky::{fill_reducing_order, SparseCholesky};
use super::sparse::{expand_node_pattern, node_pattern, Assembler};
use crate::error::{Error, ErrorKind, Result};
use crate::model::system::{Model, State};
use faer::Par;
use std::time::Instant;

/// How to leave a saddle: the sign rule of docs/DESIGN.md §3 `initial`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Branch {
    Up,
    Down,
}

/// Relative Ritz residual ‖Op y − θy‖_D ≤ tol·θ at which the escape direction's Lanczos
/// process stops (`Solver::negative_curvature`). 1e-2 took the catenoid 63 iterations, 1e-3
/// 40; Table 1 cold solves changed by −11 … +22 % in iterations either way (chaotically).
const ESCAPE_RITZ_TOLERANCE: f64 = 1e-3;

/// Newton settings with documented defaults.
#[derive(Clone, Debug)]
pub struct NewtonSettings {
    /// Dimensionless residual target ‖g‖ / ‖Σ_e |g_e|‖ over free DOFs. Default 1e-9.
    pub tolerance: f64,
    /// Iteration limit (each iteration = one assembly + factorization). Default 500.
    pub max_iterations: u32,
    /// Armijo sufficient-decrease constant. Default 1e-4.
    pub armijo: f64,
    /// Largest rod tangent rotation per step (DER sheet §1.6). Default π/4.
    pub max_tangent_rotation: f64,
    /// Largest raw reference-twist increment per step. Default π/2.
    pub max_twist_increment: f64,
    /// Residual below which an indefinite Hessian also computes the negative-curvature escape
    /// direction (the point may be a saddle, not just far from equilibrium). Default ∞: every
    /// indefinite iteration computes it (3–14 solves of the Lanczos process at Car size; the
    /// measurement that follows was with the former inverse iteration's 16–33). Measured
    /// with 1e-4: Car's first 40 iterations drop from 238 to 158 ms each, but
    /// the catenoid and the elastica then stall (their continuation needs escapes at larger
    /// residuals), so the cheaper gate is not the default. `Scene::solve` lowers it to 1e-4
    /// for a solve that does not start from the flat layout (a warm start, a coarse seed).
    pub escape_residual: f64,
    /// Escape step: largest vertex displacement of the first trial, as a fraction of the
    /// design diameter. Default 0.05.
    pub escape_fraction: f64,
    /// Largest number of Lanczos steps (one solve each) for the negative-curvature
    /// direction. Default 20: where the most negative curvature stands out against the
    /// regularization shift, escapes take 2–18 steps (catenoid, elastica, Table 1); the
    /// longer runs (28–60 steps with a cap of 60) are at nearly singular Hessians just off
    /// a minimum, where the curvature is tiny against the shift — Car's warm re-solve after a
    /// 1 mm edit spent 51 steps (≈ 0.4 s) there on a direction the Newton step beat. With
    /// 20: that re-solve 559 instead of 952 ms; catenoid, elastica and mask unchanged; the
    /// Fig. 2 frame 364 instead of 359 iterations, in less time.
    pub escape_lanczos_steps: usize,
    /// The Lanczos step cap instead of `escape_lanczos_steps` where the residual is above
    /// `FAR_ESCAPE_RESIDUAL` (far from any stationary point, where the escape direction only
    /// competes with the regularized Newton step and rarely wins: Car's direct cold solve took
    /// it once in 27 indefinite iterations, whose Lanczos runs mostly hit the cap of 20 and
    /// were a fifth of the solve's time). Default 8, measured: Car direct 114 iterations in
    /// 16.5–18.0 s → 125 in 14.0–16.4 s (a neighbouring minimum, 154.235 vs 154.293 N·mm),
    /// per iteration 145–158 → 112–131 ms; the default (coarse-start) solves of the 13 bundled
    /// and Table 1 designs 1697 → 1663 iterations in all, 28.4 → 28.3 s.
    pub far_escape_steps: usize,
    /// A solve from the flat layout of a scene with at least this many vertices, no anchors
    /// and an iteration budget of at least 100 starts from the solution at twice the edge
    /// lengths (recursively; `Scene::solve`, 0 = never). The call's budget is shared: the
    /// coarse levels may use all of it, this level gets what they leave. Iterations,
    /// history, budget and progress numbers include the coarse levels. Default 2000: with
    /// watchdog steps and frame-keeping seeds, flower (3 300 vertices) 10–11 s direct → 3.8 s,
    /// mask 5.7 → 3.7 s, butterfly 7.8 → 4.9 s, each to the direct solve's minimum (Car is
    /// unchanged: its levels already recursed from 4000). Below ≈ 2000 vertices the coarse
    /// meshes of the bundled designs (all below it, but the catenoid, which is anchored)
    /// sometimes land on another branch or stall (two-disks at 1000, before the watchdog).
    pub coarse_start_vertices: usize,
    /// Regularization level (μ of H + μD, D = |diag H|) from which an indefinite iteration
    /// also tries the projected Newton step (element Hessians projected onto the PSD cone,
    /// `super::psd`); the lower energy of the two line searches wins. Why: a μ that large
    /// adds to every rod vertex μ times its stretch stiffness and freezes the soft bending
    /// modes, so the regularized step crawls (the Fig. 2 square frame with thin rods went 500
    /// iterations at μ ≈ 0.03–0.1 without converging; with the projected candidate it
    /// converges in 362; the elastica takes 71 iterations instead of 357). Below it the
    /// projected candidate is not computed (an extra assembly with element eigen-
    /// decompositions and a factorization). Not used for soap films (`tension` fabric), whose
    /// area energy is indefinite by nature: the catenoid stalled with it. `Scene::solve` uses
    /// it only in cold solves (`Scene::from_flat`): the lower-energy candidate can leave the
    /// basin a warm start was put in (an SQP trial solve of tests/inverse.rs then found another
    /// branch). Default 1e-2: with 1e-3 Car's coarse levels (μ = 1e-3 early on) took 389
    /// iterations instead of 274; at 1e-2 no Table 1 solve changes. ∞ = never.
    pub projected_step_mu: f64,
    /// Watchdog (non-monotone) steps: where the Armijo line search of a positive definite
    /// iteration would shorten the Newton step, the full step is taken anyway and the next
    /// iterate's full Newton step must end with sufficient decrease relative to the point
    /// before (E ≤ E_w + armijo·gᵀp there); if it does not, or the next Hessian is
    /// indefinite, the solve returns to that point and takes the shortened step after all
    /// (the second iterate is discarded: one iteration spent). Why: near-inextensible rods
    /// make the energy a curved valley — the post-buckling path contracts in-plane ∝ a² —
    /// so a straight step of Δa leaves it at a stretch cost ∝ EA·Δa⁴ and the monotone line
    /// search caps Δa ≲ (g/EA)^{1/3}; the next Newton step restores the rod lengths, so a pair
    /// of full steps gets far along the valley (the Maratos effect of SQP, and its classical
    /// watchdog remedy, Chamberlain et al. 1982). Measured, cold solves: square frame 51 / 1791
    /// vertices 202 → 110 / 202 → 108 iterations, Fig. 2 frame 359 → 209, two-disks
    /// 307 → 124, disk-cross 61 → 49, disk-spokes 683 → 37, Car (coarse start) 327 → 176, each
    /// to the same energy (Car: a neighbouring minimum, 153.2300 vs 153.2284 N·mm); catenoid
    /// and elastica unchanged. Tried and not kept: also after regularized (indefinite)
    /// iterations (catenoid 40 → 56, Fig. 2 222); a line search at the second iterate (sq. frame
    /// 123, two-disks 167); waiting 3 iterations after a failed watchdog (131, 249). A solve
    /// that stops (limit, cancel) right after a watchdog step keeps that iterate, whose energy
    /// may exceed the one before; resuming continues the watchdog. Default true.
    pub watchdog: bool,
    /// The watchdog takes the full step only while its energy rise stays below this multiple
    /// of the predicted decrease: E(x + p) − E(x) ≤ `watchdog_max_rise` · |gᵀp| (a quadratic
    /// model predicts −½|gᵀp|). A larger rise means the model is wrong far out along p (a
    /// nearly singular Hessian's soft mode), and such steps were discarded at the next
    /// iterate, one iteration spent for the shortened step taken then anyway. Measured, 9
    /// bundled designs and the 4 Table 1 rows (default and direct solves): every step the
    /// bound refused would have been discarded (iterates and energies bit-identical), 33 of
    /// 2 414 iterations saved (two-disks 124 → 117, flower 307 → 295, butterfly direct 243 →
    /// 238, disk-spokes 37 → 34). Under another vertex numbering (a trial, 769 watchdog
    /// steps) the largest rise among the 571 that stood was 2.1e4·|gᵀp|, and all 56 above
    /// 3e4 failed. Default 3e4 (∞ = no bound).
    pub watchdog_max_rise: f64,
    /// Skip factorizations that are certain to fail: when the last negative-curvature
    /// direction v found (by an escape's Lanczos run) still has vᵀHv < 0 at the new iterate,
    /// neither H nor H + μD for μ ≤ −vᵀHv / vᵀDv can be positive definite, so those attempts
    /// are not made. The iterates are the same either way (only failures are skipped).
    /// Measured, cold solves:
    /// failed factorizations elastica 115 → 18, catenoid 52 → 48, Fig. 2 frame 184 → 169,
    /// Car direct 45 → 40 (the previous direction usually turns positive after the step).
    /// Default true.
    pub skip_certified_failures: bool,
    /// faer parallelism. Default `Par::Seq` (~2× faster than rayon on 2 cores).
    pub par: Par,
}

/// vᵀHv < −this · vᵀDv certifies H + μD indefinite for μ ≤ −vᵀHv / vᵀDv (the quadratic
/// form's round-off is ≈ 1e-14 of vᵀ|H|v; the regularizations that occur are 1e-8–1e-5).
const INDEFINITE_CERTIFICATE: f64 = 1e-9;

/// Shift (relative to |diag H|) of the round-off certificate: at a residual below tolerance
/// where H does not factor but H + 1e-12·D does, every eigenvalue of H v = λ D v is above
/// −1e-12, which is within the Cholesky factorization's own backward error (≈ γ_k ≈ k·ε per
/// entry with k ≈ 10²–10³ nonzeros in a column of L, summed over a row: 1e-13–1e-11), so the
/// failure says nothing about stability. Found on disk-spokes: at residual 1.4e-10 H failed,
/// H + 1e-12·D factored, the lowest curvature Lanczos found was +4e-9.
const ROUNDOFF_SHIFT: f64 = 1e-12;

/// The energy's resolution relative to its size: changes below 1e-13·|E| are round-off of
/// the sum over elements.
const ENERGY_RESOLUTION: f64 = 1e-13;

/// Residual above which the escape direction's Lanczos run is capped at
/// `NewtonSettings::far_escape_steps` (the residual below which deformed starts look for
/// escapes at all, `Scene::solve`).
pub(crate) const FAR_ESCAPE_RESIDUAL: f64 = 1e-4;

impl Default for NewtonSettings {
    fn default() -> Self {
        NewtonSettings {
            tolerance: 1e-9,
            max_iterations: 500,
            armijo: 1e-4,
            max_tangent_rotation: std::f64::consts::FRAC_PI_4,
            max_twist_increment: std::f64::consts::FRAC_PI_2,
            escape_residual: f64::INFINITY,
            escape_fraction: 0.05,
            escape_lanczos_steps: 20,
            far_escape_steps: 8,
            coarse_start_vertices: 2000,
            projected_step_mu: 1e-2,
            watchdog: true,
            watchdog_max_rise: 3e4,
            skip_certified_failures: true,
            par: Par::Seq,
        }
    }
}

/// One Newton iterate: its residual and energy, and the step taken from it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IterationRecord {
    pub residual: f64,
    pub energy: f64,
    /// Accepted step length (0 for the final iterate).
    pub alpha: f64,
    /// Diagonal regularization μ used (0 when the Hessian was positive definite).
    pub regularization: f64,
    /// The step was the negative-curvature (saddle escape) step.
    pub escape: bool,
    /// The step was the projected Newton step (`NewtonSettings::projected_step_mu`).
    pub projected: bool,
    /// The step was a watchdog step: the full Newton step without sufficient decrease
    /// (`NewtonSettings::watchdog`; the next iterate decides whether it stands).
    pub relaxed: bool,
    /// The watchdog failed at this iterate: it was discarded, and the step (length `alpha`)
    /// went from the iterate before it along that iterate's Newton direction.
    pub restored: bool,
    /// Wall time spent at this iterate (s): its assembly, factorizations, step and line
    /// search; for the last iterate, the convergence check (and the stability estimate).
    pub seconds: f64,
}

/// What a solve did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SolveReport {
    pub iterations: u32,
    pub residual: f64,
    pub energy: f64,
    /// Smallest eigenvalue estimate of the gauge-fixed Hessian (DOF units; its sign agrees
    /// with the Cholesky inertia test that decides `stable`).
    pub min_eigenvalue: f64,
    pub seconds: f64,
    /// Residual ≤ tolerance and the Hessian factored without regularization.
    pub stable: bool,
    /// Saddle escapes taken.
    pub escapes: u32,
    /// Stopped because the iteration budget was used up (not for any other failure).
    pub iteration_limit: bool,
    /// One record per iterate visited (the last one is the final state).
    pub history: Vec<IterationRecord>,
    /// Leading `history` records that belong to a coarse start's levels (other meshes: the
    /// energy is not comparable across that boundary). 0 without a coarse start.
    pub coarse_records: usize,
    /// Why it stopped, in words.
    pub message: String,
}

/// Per-topology solver data: free-DOF map, assembly pattern, symbolic factorization, buffers.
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
    /// Current regularization level (adapted across iterations and calls).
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
    /// The point a watchdog step left, while the step is on trial (kept across calls, so
    /// that n single steps equal one n-iteration solve).
    watch: Option<Watch>,
}

/// A watchdog step on trial (`NewtonSettings::watchdog`).
struct Watch {
    /// The point the step left, its energy and gᵀp of its Newton direction p.
    point: State,
    energy: f64,
    slope: f64,
    /// Where the monotone line search from `point` ended (the fallback) and its step length.
    fallback: Vec<f64>,
    fallback_alpha: f64,
    /// The watchdog iterate (a call resumed elsewhere drops the watch).
    relaxed_z: Vec<f64>,
}

/// Progress callback: (iteration, residual, energy) → true to cancel.
pub type Progress<'a> = &'a mut dyn FnMut(u32, f64, f64) -> bool;

/// A callback that never cancels.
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
        })
    }

    /// Numeric factorizations so far (and how many were not positive definite).
    pub fn factor_counts(&self) -> super::cholesky::FactorCounts {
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

    /// Factorize H + m·D (D = `dscale` on the diagonal) and leave H in the assembled matrix
    /// (the factorization holds the shifted one; the diagonal is restored bit for bit, so
    /// no copy of the whole matrix is needed). True when positive definite.
    fn factorize_shifted(&mut self, m: f64, dscale: &[f64]) -> bool {
        let vals = self.asm.mat.val_mut();
        self.diag_scratch.clear();
        self.diag_scratch
            .extend(self.asm.diag.iter().map(|&p| vals[p]));
        for (i, &d) in dscale.iter().enumerate() {
            vals[self.asm.diag[i]] += m * d;
        }
        let ok = self.chol.factorize(&self.asm.mat);
        let vals = self.asm.mat.val_mut();
        for (i, &v) in self.diag_scratch.iter().enumerate() {
            vals[self.asm.diag[i]] = v;
        }
        ok
    }

    /// Factorize the assembled H; if it does not factor, whether H + ROUNDOFF_SHIFT·D does
    /// (positive definite to round-off: every eigenvalue of H v = λ D v above −1e-12, within
    /// the factorization's backward error). Returns (positive definite, to round-off only).
    /// D is formed into `dscale` unless already there (the caller's regularization reuses it).
    fn factorize_to_roundoff(&mut self, dscale: &mut Option<Vec<f64>>) -> (bool, bool) {
        if self.chol.factorize(&self.asm.mat) {
            return (true, false);
        }
        let d = dscale.get_or_insert_with(|| self.regularization_scale());
        let ok = self.factorize_shifted(ROUNDOFF_SHIFT, d);
        (ok, ok)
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

    /// Round-off level of the gradient: ε · |diag H_ff| · max|x|. Forces k·(xᵢ − xⱼ) computed
    /// from coordinates of size |x| carry errors ≈ ε·k·|x|, so no iterate resolves |g| below
    /// this. The dimensionless residual cannot see it in an unstressed state (a rod-only
    /// network carried back to its rest shape: energy 1e-26, every element force and hence
    /// the residual's denominator round-off, residual ≈ 0.8 forever); there |g| ≤ floor counts
    /// as converged. At the default tolerance it sits below the tolerance's threshold at
    /// stressed states (Car: floor 4.6e-8 N vs |g| 1.1e-7 N at residual 2e-10), so it does not
    /// end those solves earlier; a tighter tolerance can ask for less than round-off allows,
    /// and then the floor ends the solve: the SQP trial solves (tolerance 1e-11) end there
    /// (butterfly: |g| ≈ 6e-9 N ≤ floor 3.6e-8 N after 2–11 iterations; Car's used to run into
    /// their 100-iteration cap). Uses the matrix assembled last (this iterate's).
    fn roundoff_floor(&self, model: &Model, st: &State) -> f64 {
        let vals = self.asm.mat.val();
        let dn = self
            .asm
            .diag
            .iter()
            .map(|&p| vals[p] * vals[p])
            .sum::<f64>()
            .sqrt();
        let xmax = st.z[..3 * model.n_vertices]
            .iter()
            .fold(0.0, |m: f64, v| m.max(v.abs()));
        f64::EPSILON * dn * xmax
    }

    fn residual(&self) -> (f64, f64) {
        let (mut a, mut b) = (0.0, 0.0);
        for &d in &self.free_dofs {
            a += self.g[d] * self.g[d];
            b += self.gabs[d] * self.gabs[d];
        }
        let (a, b) = (a.sqrt(), b.sqrt());
        (if a == 0.0 { 0.0 } else { a / b.max(1e-300) }, a)
    }

    /// Run Newton from `st` (the last accepted iterate). On every exit `st` is the last
    /// accepted iterate; errors carry the report's message.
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
        // μ persists across calls so that n single steps equal one n-iteration solve.
        let mut mu = self.mu;
        if self.watch.as_ref().is_some_and(|w| w.relaxed_z != st.z) || !set.watchdog {
            self.watch = None;
        }
        let mut t_iterate = Instant::now();
        let result = loop {
            if let Some(h) = rep.history.last_mut() {
                h.seconds = t_iterate.elapsed().as_secs_f64();
            }
            t_iterate = Instant::now();
            let energy = model.assemble(st, &mut self.g, &mut self.gabs, Some(&mut self.asm));
            let (res, gnorm) = self.residual();
            rep.residual = res;
            rep.energy = energy;
            rep.history.push(IterationRecord {
                residual: res,
                energy,
                ..Default::default()
            });
            if !energy.is_finite() || !res.is_finite() {
                break Err(Error::numerical(
                    "non-finite energy or gradient at the current iterate",
                ));
            }
            if progress(rep.iterations, res, energy) {
                break Err(Error::new(
                    ErrorKind::Cancelled,
                    "cancelled by the progress callback",
                ));
            }
            self.factored_z = None;
            // H + μD is indefinite for every μ ≤ lb when the last negative-curvature direction
            // still has negative curvature (lb = −vᵀHv / vᵀDv): factorizations that would fail
            // are skipped, the unregularized one first (`skip_certified_failures`). D is
            // formed only when a direction exists or the Hessian turns out indefinite.
            let mut dscale = None;
            let lb = if set.skip_certified_failures && self.last_dir.len() == nf {
                let d = dscale.insert(self.regularization_scale());
                self.indefinite_bound(d)
            } else {
                None
            };
            // Below tolerance, H + ROUNDOFF_SHIFT·D factoring certifies H positive definite to
            // round-off (a certified-indefinite H, lb > INDEFINITE_CERTIFICATE, is not tried).
            let (pd, roundoff) = match lb {
                Some(_) => (false, false),
                None if res <= set.tolerance => self.factorize_to_roundoff(&mut dscale),
                None => (self.chol.factorize(&self.asm.mat), false),
            };
            let lb = lb.unwrap_or(0.0);
            let floor = if pd && res > set.tolerance {
                self.roundoff_floor(model, st)
            } else {
                0.0
            };
            let at_roundoff = floor > 0.0 && gnorm <= floor;
            if pd && (res <= set.tolerance || at_roundoff) {
                rep.stable = true;
                self.watch = None;
                rep.min_eigenvalue = self.min_eigenvalue_pd(30);
                self.factored_z = Some(st.z.clone());
                rep.message = if roundoff {
                    format!(
                        "converged: residual {res:.3e} ≤ {:.1e}, Hessian positive definite to \
                         round-off (stable): H did not factor, H + {ROUNDOFF_SHIFT:.0e}·|diag H| \
                         did (every eigenvalue above −{ROUNDOFF_SHIFT:.0e} relative to |diag H|, \
                         the factorization's round-off level)",
                        set.tolerance
                    )
                } else if at_roundoff {
                    format!(
                        "converged at round-off: |g| = {gnorm:.3e} ≤ ε·|diag H|·max|x| = {:.3e} \
                         (the gradient cannot be resolved further; residual {res:.3e}), \
                         Hessian positive definite (stable)",
                        floor
                    )
                } else {
                    format!(
                        "converged: residual {res:.3e} ≤ {:.1e}, Hessian positive definite (stable)",
                        set.tolerance
                    )
                };
                break Ok(());
            }
            if rep.iterations >= set.max_iterations {
                rep.iteration_limit = true;
                rep.message =
                    format!(
                    "iteration limit {} reached: residual {res:.3e} (tolerance {:.1e}), Hessian {}",
                    set.max_iterations,
                    set.tolerance,
                    if pd { "positive definite" } else { "indefinite" }
                );
                break Err(Error::new(ErrorKind::NotConverged, rep.message.clone()));
            }
            rep.iterations += 1;
            if let Some(w) = self.watch.take() {
                // The watchdog's verdict: this iterate's full Newton step must reach
                // sufficient decrease relative to the watchdog point.
                let mut stands = false;
                if pd {
                    self.newton_direction(&mut step);
                    if let Some(e) = self.full_step(model, st, &step, set, &mut trial) {
                        stands = e <= w.energy + set.armijo * w.slope;
                    }
                }
                if let Some(h) = rep.history.last_mut() {
                    h.alpha = if stands { 1.0 } else { w.fallback_alpha };
                    h.restored = !stands;
                }
                *st = if stands {
                    model.accept(st, &trial)
                } else {
                    model.accept(&w.point, &w.fallback)
                };
                continue;
            }
            let mut escape = false;
            let mut curv_hd = 0.0;
            if pd {
                mu = (mu * 0.1).max(0.0);
                if mu < 1e-10 {
                    mu = 0.0;
                }
                self.newton_direction(&mut step);
            } else {
                // Regularize: H + μ D, D = |diag| (floored). Each attempt shifts and restores
                // only the diagonal, so the assembled matrix stays H.
                let dscale = dscale.unwrap_or_else(|| self.regularization_scale());
                // μ near the smallest that makes H + μD positive definite (found as below): a
                // μ near the threshold keeps the regularized step undamped and the escape's
                // Lanczos run short.
                let try_mu = |this: &mut Self, m: f64| -> bool {
                    // Certain failure (with a margin for the factorization's round-off).
                    if m < lb - INDEFINITE_CERTIFICATE {
                        return false;
                    }
                    this.factorize_shifted(m, &dscale)
                };
                // Warm: from the last μ try μ/4, then μ, then grow ×4 (1–2 factorizations in the
                // common case). Cold: grow ×10 from 1e-6, then bisect (log scale) 3 times.
                let mut hi;
                if mu > 0.0 {
                    let mut ok = try_mu(self, 0.25 * mu);
                    hi = 0.25 * mu;
                    if !ok {
                        hi = mu;
                        for _ in 0..40 {
                            if try_mu(self, hi) {
                                ok = true;
                                break;
                            }
                            hi *= 4.0;
                        }
                    }
                    if !ok {
                        break Err(Error::numerical(
                            "the Hessian could not be regularized to positive definite",
                        ));
                    }
                } else {
                    hi = 1e-6;
                    let mut lo = 0.0;
                    let mut ok = false;
                    for _ in 0..40 {
                        if try_mu(self, hi) {
                            ok = true;
                            break;
                        }
                        lo = hi;
                        hi *= 10.0;
                    }
                    if !ok {
                        break Err(Error::numerical(
                            "the Hessian could not be regularized to positive definite",
                        ));
                    }
                    if lo > 0.0 {
                        let mut last_ok = true;
                        for _ in 0..3 {
                            let mid = (lo * hi).sqrt();
                            last_ok = try_mu(self, mid);
                            if last_ok {
                                hi = mid;
                            } else {
                                lo = mid;
                            }
                        }
                        // Leave the factorization of H + hi·D in place.
                        if !last_ok && !try_mu(self, hi) {
                            break Err(Error::numerical("regularized factorization failed"));
                        }
                    }
                }
                mu = hi;
                // Regularized Newton direction, and the most negative curvature direction as a
                // competing step (at a symmetric saddle such as the flat layout, where g_z = 0
                // exactly, only the latter can leave; its sign comes from `initial`).
                self.newton_direction(&mut step);
                if res <= set.escape_residual {
                    let steps = if res > FAR_ESCAPE_RESIDUAL {
                        set.far_escape_steps
                    } else {
                        set.escape_lanczos_steps
                    };
                    let (d, lambda) = self.negative_curvature(&dscale, steps);
                    rep.min_eigenvalue = lambda;
                    if lambda < 0.0 {
                        let s = self.escape_sign(model, st, &d, branch);
                        let maxd = (0..model.n_vertices)
                            .map(|v| {
                                (0..3)
                                    .filter_map(|k| self.free[3 * v + k])
                                    .map(|i| d[i] * d[i])
                                    .sum::<f64>()
                                    .sqrt()
                            })
                            .fold(0.0, f64::max);
                        let scale = s * set.escape_fraction * self.diameter / maxd.max(1e-300);
                        for i in 0..nf {
                            curv[i] = scale * d[i];
                        }
                        curv_hd = lambda * scale * scale;
                        escape = true;
                    }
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
            let slope: f64 = (0..nf).map(|i| self.g[self.free_dofs[i]] * step[i]).sum();
            let mut full_energy = None;
            let newton = self.line_search(
                model,
                st,
                energy,
                &step,
                slope,
                false,
                0.0,
                pd,
                set,
                &mut trial,
                &mut full_energy,
            );
            let mut chosen = newton.map(|(a, e)| (a, e, false));
            let mut took_projected = false;
            if projected {
                let pslope: f64 = (0..nf).map(|i| self.g[self.free_dofs[i]] * pstep[i]).sum();
                if let Some((a, e)) = self.line_search(
                    model,
                    st,
                    energy,
                    &pstep,
                    pslope,
                    false,
                    0.0,
                    false,
                    set,
                    &mut trial_p,
                    &mut None,
                ) {
                    if chosen.map(|c| e < c.1).unwrap_or(true) {
                        trial.copy_from_slice(&trial_p);
                        chosen = Some((a, e, false));
                        took_projected = true;
                    }
                }
            }
            if escape {
                let mut trial2 = st.z.clone();
                if let Some((a2, e2)) = self.line_search(
                    model,
                    st,
                    energy,
                    &curv,
                    0.0,
                    true,
                    curv_hd,
                    false,
                    set,
                    &mut trial2,
                    &mut None,
                ) {
                    if chosen.map(|c| e2 < c.1).unwrap_or(true) {
                        trial.copy_from_slice(&trial2);
                        chosen = Some((a2, e2, true));
                        took_projected = false;
                    }
                }
            }
            // Watchdog: a shortened positive definite Newton step is replaced by the full step
            // (within the step limits), on trial until the next iterate.
            let mut relaxed = false;
            if let Some((a, _, false)) = chosen {
                if set.watchdog && pd && a < 1.0 {
                    // The line search tried the full step first: its energy, and the point
                    // formed as `trial_energy` forms it (no second evaluation).
                    let bound = energy + set.watchdog_max_rise * slope.abs();
                    if let Some(e) = full_energy.filter(|&e| e.is_finite() && e <= bound) {
                        self.step_point(st, &step, 1.0, &mut trial_p);
                        self.watch = Some(Watch {
                            point: st.clone(),
                            energy,
                            slope,
                            fallback: trial.clone(),
                            fallback_alpha: a,
                            relaxed_z: Vec::new(),
                        });
                        std::mem::swap(&mut trial, &mut trial_p);
                        chosen = Some((1.0, e, false));
                        relaxed = true;
                    }
                }
            }
            let Some((alpha, _, took_escape)) = chosen else {
                rep.message = format!(
                    "line search failed at residual {res:.3e}: no step decreases the energy"
                );
                break Err(Error::new(ErrorKind::NotConverged, rep.message.clone()));
            };
            let escape = took_escape;
            if escape {
                rep.escapes += 1;
            }
            if let Some(h) = rep.history.last_mut() {
                h.alpha = alpha;
                h.regularization = if pd { 0.0 } else { mu };
                h.escape = escape;
                h.projected = took_projected;
                h.relaxed = relaxed;
            }
            *st = model.accept(st, &trial);
            if let Some(w) = self.watch.as_mut() {
                w.relaxed_z.clone_from(&st.z);
            }
        };
        self.mu = mu;
        if let Some(h) = rep.history.last_mut() {
            h.seconds = t_iterate.elapsed().as_secs_f64();
        }
        rep.seconds = t0.elapsed().as_secs_f64();
        if let Err(e) = &result {
            if rep.message.is_empty() {
                rep.message = e.message.clone();
            }
        }
        (rep, result)
    }

    /// The full step x + dir into `trial` and its energy, if within the step limits and finite.
    fn full_step(
        &self,
        model: &Model,
        st: &State,
        dir: &[f64],
        set: &NewtonSettings,
        trial: &mut [f64],
    ) -> Option<f64> {
        self.trial_energy(model, st, dir, 1.0, set, trial)
            .filter(|e| e.is_finite())
    }

    /// The point x + α dir (over the free DOFs) into `trial`.
    fn step_point(&self, st: &State, dir: &[f64], alpha: f64, trial: &mut [f64]) {
        trial.copy_from_slice(&st.z);
        for (i, &d) in self.free_dofs.iter().enumerate() {
            trial[d] += alpha * dir[i];
        }
    }

    /// The trial point x + α dir into `trial` and its energy E_k (possibly not finite), or
    /// None when the step exceeds the step limits.
    fn trial_energy(
        &self,
        model: &Model,
        st: &State,
        dir: &[f64],
        alpha: f64,
        set: &NewtonSettings,
        trial: &mut [f64],
    ) -> Option<f64> {
        self.step_point(st, dir, alpha, trial);
        let (rot, inc) = model.step_limits(st, trial);
        (rot.is_finite()
            && inc.is_finite()
            && rot <= set.max_tangent_rotation
            && inc <= set.max_twist_increment)
            .then(|| model.energy_trial(st, trial))
    }

    /// Backtracking along `dir` (x + α dir) on E_k with the step limits; Armijo on `slope`, or
    /// for a curvature direction sufficient decrease on ½α²·`hd`. On success `trial` holds the
    /// accepted point and (α, energy) is returned. `full_energy` receives the energy of the
    /// full step α = 1 when it was within the step limits (the watchdog reuses it).
    #[allow(clippy::too_many_arguments)]
    fn line_search(
        &self,
        model: &Model,
        st: &State,
        energy: f64,
        dir: &[f64],
        slope: f64,
        curvature: bool,
        hd: f64,
        pd: bool,
        set: &NewtonSettings,
        trial: &mut [f64],
        full_energy: &mut Option<f64>,
    ) -> Option<(f64, f64)> {
        let mut alpha = 1.0;
        for _ in 0..60 {
            if let Some(e) = self.trial_energy(model, st, dir, alpha, set, trial) {
                if alpha == 1.0 {
                    *full_energy = Some(e);
                }
                let sufficient = if curvature {
                    e <= energy + set.armijo * alpha * alpha * 0.5 * hd
                } else {
                    e <= energy + set.armijo * alpha * slope
                };
                // At round-off level the energy cannot decide: accept a full PD Newton step, or
                // a full regularized one whose predicted decrease is below the resolution too
                // (disk-spokes stopped at residual 3.6e-9 with "no step decreases the energy").
                let resolution = ENERGY_RESOLUTION * energy.abs().max(1e-300);
                let roundoff = (pd || 0.5 * slope.abs() <= resolution)
                    && !curvature
                    && alpha == 1.0
                    && e.is_finite()
                    && (e - energy).abs() <= resolution;
                if e.is_finite() && (sufficient || roundoff) {
                    return Some((alpha, e));
                }
            }
            alpha *= 0.5;
        }
        None
    }

    /// The projected Newton step −P⁻¹g at `st` into `step`, P the sum of the element
    /// Hessians projected onto the PSD cone (`NewtonSettings::projected_step_mu`). P is only
    /// semidefinite (zero curvature where every element is flat along a direction), so a
    /// vanishing diagonal shift is grown from 1e-10·|diag P| until it factors. Overwrites the
    /// assembled matrix and the factorization; false if no shift up to |diag P| factors.
    fn projected_direction(&mut self, model: &Model, st: &State, step: &mut [f64]) -> bool {
        let nf = self.free_dofs.len();
        self.asm.project_psd = true;
        model.assemble(st, &mut self.g, &mut self.gabs, Some(&mut self.asm));
        self.asm.project_psd = false;
        let diag: Vec<f64> = (0..nf)
            .map(|i| self.asm.mat.val()[self.asm.diag[i]].abs())
            .collect();
        let mut shift = 0.0;
        while !self.chol.factorize(&self.asm.mat) {
            let next = if shift == 0.0 { 1e-10 } else { 10.0 * shift };
            if next > 1.0 {
                return false;
            }
            let vals = self.asm.mat.val_mut();
            for (i, d) in diag.iter().enumerate() {
                vals[self.asm.diag[i]] += (next - shift) * d.max(1e-300);
            }
            shift = next;
        }
        self.newton_direction(step);
        step.iter().all(|v| v.is_finite())
    }

    /// Deterministic all-non-zero start vector of the eigensolvers, a function of each free
    /// DOF's rank in DOF order (so independent of the free-index numbering).
    fn start_vector(&self) -> Vec<f64> {
        self.natural
            .iter()
            .map(|&k| 1.0 + 0.25 * ((k as f64) * 0.7548776662).sin())
            .collect()
    }

    /// The regularization scaling D = |diag H| (floored at 1e-8 of its mean) of the
    /// assembled Hessian, over free DOFs.
    fn regularization_scale(&self) -> Vec<f64> {
        let nf = self.free_dofs.len();
        let vals = self.asm.mat.val();
        let mean = (0..nf).map(|i| vals[self.asm.diag[i]].abs()).sum::<f64>() / nf.max(1) as f64;
        (0..nf)
            .map(|i| vals[self.asm.diag[i]].abs().max(1e-8 * mean).max(1e-300))
            .collect()
    }

    /// −vᵀHv / vᵀDv for the last negative-curvature direction v when it is still negative
    /// curvature of the assembled Hessian, beyond `INDEFINITE_CERTIFICATE` (far above the
    /// quadratic form's round-off): then H + μD is indefinite for every μ up to that value.
    /// None when there is no direction yet or it no longer certifies anything. Tried at
    /// every iterate (one quadratic form, ≈ 1 % of an iteration at Car size).
    fn indefinite_bound(&self, dscale: &[f64]) -> Option<f64> {
        if self.last_dir.len() != dscale.len() {
            return None;
        }
        let v = &self.last_dir;
        let vdv: f64 = v.iter().zip(dscale).map(|(a, d)| a * a * d).sum();
        let q = self.asm.quadratic_form(v);
        (vdv > 0.0 && q < -INDEFINITE_CERTIFICATE * vdv).then(|| -q / vdv)
    }

    /// step = −H⁻¹ g over free DOFs with the current factorization.
    fn newton_direction(&mut self, step: &mut [f64]) {
        for (i, &d) in self.free_dofs.iter().enumerate() {
            step[i] = -self.g[d];
        }
        // Factorization succeeded just before; a failure here is impossible.
        let _ = self.chol.solve_vec(step);
    }

    /// Most negative eigenpair of the generalized problem H v = λ D v (D = the regularization
    /// scaling, which makes positions, twists and rotations commensurable) as the largest
    /// eigenpair of (H + μD)⁻¹ D (Lanczos, `super::lanczos`) with the regularized
    /// factorization; μ sits just above −λ_min, so that eigenvalue is well separated. At most
    /// `sweeps` steps. Returns the direction (unit D-norm) and its Rayleigh quotient
    /// vᵀHv / vᵀDv with the unregularized values.
    fn negative_curvature(&mut self, dscale: &[f64], sweeps: usize) -> (Vec<f64>, f64) {
        let nf = self.free_dofs.len();
        // Start from the previous direction (the mode changes little between iterations) plus
        // a deterministic all-non-zero vector so that no component is missing.
        let mut v = self.start_vector();
        if self.last_dir.len() == nf {
            let scale = 1e3 / (nf as f64).sqrt();
            for (a, d) in v.iter_mut().zip(&self.last_dir) {
                *a = 1e-3 * *a + scale * d;
            }
        }
        let dnorm = |v: &[f64]| {
            v.iter()
                .zip(dscale)
                .map(|(a, d)| a * a * d)
                .sum::<f64>()
                .sqrt()
        };
        // Lanczos on the shift-and-invert operator (H + μD)⁻¹D (self-adjoint in the D inner
        // product), to a Ritz residual of 1e-3 of its value. Why not power iteration (as
        // before): with clustered negative eigenvalues it needed up to its cap of 60
        // solves for a direction Lanczos finds in ≈ 3–14 (Car's first 40 iterations: 336
        // sweeps vs 128 steps), and it stopped at directions up to 4 % off where it had not
        // converged; the catenoid then took 327 iterations instead of 40.
        let chol = &mut self.chol;
        let mut apply = |x: &[f64], out: &mut [f64]| {
            for ((o, a), d) in out.iter_mut().zip(x).zip(dscale) {
                *o = a * d;
            }
            let _ = chol.solve_vec(out);
        };
        let ritz = super::lanczos::largest(
            &mut apply,
            dscale,
            &v,
            sweeps,
            ESCAPE_RITZ_TOLERANCE,
            &mut self.lanczos_basis,
        );
        let v = if ritz.vector.iter().all(|a| a.is_finite()) {
            ritz.vector
        } else {
            let n0 = dnorm(&v);
            v.iter().map(|a| a / n0).collect()
        };
        self.last_dir.clone_from(&v);
        // The assembled matrix is H (`factorize_shifted` restores it).
        let mut hv = vec![0.0; nf];
        self.asm.mul(&v, &mut hv);
        let lambda: f64 = v.iter().zip(&hv).map(|(a, b)| a * b).sum();
        (v, lambda)
    }

    /// Sign of the escape direction: against the gradient when it has a component along d;
    /// off the flat state, along the current shape; else docs/DESIGN.md §3's rule (weighted mean z positive for `up`; on a symmetric saddle the
    /// largest |z| entry, lowest vertex on ties).
    fn escape_sign(&self, model: &Model, st: &State, d: &[f64], branch: Branch) -> f64 {
        let gd: f64 = (0..d.len()).map(|i| self.g[self.free_dofs[i]] * d[i]).sum();
        let gn = self
            .free_dofs
            .iter()
            .map(|&k| self.g[k] * self.g[k])
            .sum::<f64>()
            .sqrt();
        let dn = d.iter().map(|a| a * a).sum::<f64>().sqrt();
        // Beyond round-off the gradient decides (descent); at a symmetric saddle g·d vanishes
        // to round-off and the design's rule picks the branch.
        if gd.abs() > 1e-9 * gn * dn {
            return -gd.signum();
        }
        // Off the flat state, keep going the way the shape already went (no branch flips):
        // the sign that correlates the step's z with the current z (length/area-weighted).
        let (mut corr, mut zz, mut dd) = (0.0, 0.0, 0.0);
        for v in 0..model.n_vertices {
            if let Some(i) = self.free[3 * v + 2] {
                let w = model.vertex_weight[v];
                corr += w * st.z[3 * v + 2] * d[i];
                zz += w * st.z[3 * v + 2] * st.z[3 * v + 2];
                dd += w * d[i] * d[i];
            }
        }
        if corr.abs() > 1e-6 * (zz * dd).sqrt() && zz > 0.0 {
            return corr.signum();
        }
        let want = if branch == Branch::Up { 1.0 } else { -1.0 };
        let (mut mean, mut wsum, mut big, mut big_v) = (0.0, 0.0, 0.0f64, 0.0);
        for v in 0..model.n_vertices {
            if let Some(i) = self.free[3 * v + 2] {
                mean += model.vertex_weight[v] * d[i];
                wsum += model.vertex_weight[v];
                if d[i].abs() > big.abs() * (1.0 + 1e-9) {
                    big = d[i];
                    big_v = d[i];
                }
            }
        }
        let maxz = big.abs();
        if wsum > 0.0 && (mean / wsum).abs() > 1e-6 * maxz {
            want * (mean / wsum).signum()
        } else if big_v != 0.0 {
            want * big_v.signum()
        } else {
            want
        }
    }

    /// Smallest eigenpair (free-DOF vector) of the last factored matrix, by inverse iteration.
    pub fn min_eigenpair(&mut self, sweeps: usize) -> (f64, Vec<f64>) {
        let mut v = self.start_vector();
        let mut lambda = f64::NAN;
        for _ in 0..sweeps {
            let n = v.iter().map(|a| a * a).sum::<f64>().sqrt();
            v.iter_mut().for_each(|a| *a /= n);
            let mut w = v.clone();
            let _ = self.chol.solve_vec(&mut w);
            let vw: f64 = v.iter().zip(&w).map(|(a, b)| a * b).sum();
            lambda = 1.0 / vw;
            v = w;
        }
        let n = v.iter().map(|a| a * a).sum::<f64>().sqrt();
        v.iter_mut().for_each(|a| *a /= n);
        (lambda, v)
    }

    /// Smallest eigenvalue of the (positive definite, factored) Hessian by inverse power
    /// iteration, started from the previous call's vector (the soft mode changes little
    /// between the converged states of an edit session) and stopped when the estimate moves
    /// by less than 1e-4 of itself (at most `sweeps`). Why: 30 fixed sweeps (≈ 7 ms each at
    /// Car size) were a third of a warm 3-iteration re-solve.
    fn min_eigenvalue_pd(&mut self, sweeps: usize) -> f64 {
        let nf = self.free_dofs.len();
        if nf == 0 {
            return f64::NAN;
        }
        let mut v = self.start_vector();
        if self.last_min_vec.len() == nf {
            // Mostly the previous mode, plus a little of every component.
            for (a, p) in v.iter_mut().zip(&self.last_min_vec) {
                *a = 1e-3 * *a / (nf as f64).sqrt() + p;
            }
        }
        let mut lambda = f64::NAN;
        let mut w = vec![0.0; nf];
        for k in 0..sweeps {
            let n = v.iter().map(|a| a * a).sum::<f64>().sqrt();
            v.iter_mut().for_each(|a| *a /= n);
            w.copy_from_slice(&v);
            if self.chol.solve_vec(&mut w).is_err() {
                break;
            }
            let vw: f64 = v.iter().zip(&w).map(|(a, b)| a * b).sum();
            let next = 1.0 / vw;
            std::mem::swap(&mut v, &mut w);
            let settled = k >= 2 && (next - lambda).abs() <= 1e-4 * next.abs();
            lambda = next;
            if settled {
                break;
            }
        }
        let n = v.iter().map(|a| a * a).sum::<f64>().sqrt();
        self.last_min_vec = v.iter().map(|a| a / n).collect();
        lambda
    }
}
