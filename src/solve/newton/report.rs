//! What a solve reports: one record per iterate and the summary.

/// How to leave a saddle: the sign rule of docs/DESIGN.md §3 `initial`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Branch {
    Up,
    Down,
}

/// The step taken from an iterate.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum StepKind {
    /// No step: the final iterate (or a stop before the step).
    #[default]
    Final,
    /// The (possibly regularized, see `IterationRecord::regularization`) Newton step,
    /// line-searched.
    Newton,
    /// The projected Newton step (`NewtonSettings::projected_step_mu`).
    Projected,
    /// The negative-curvature (saddle escape) step.
    Escape,
    /// A watchdog step: the full Newton step without sufficient decrease
    /// (`NewtonSettings::watchdog`; the next iterate decides whether it stands).
    Watchdog,
    /// The watchdog failed at this iterate: it was discarded, and the step (length `alpha`)
    /// went from the iterate before it along that iterate's Newton direction.
    Restored,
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
    /// The step taken.
    pub kind: StepKind,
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
    /// Stopped because an iterate left `NewtonSettings::max_move` of the start.
    pub strayed: bool,
    /// One record per iterate visited (the last one is the final state).
    pub history: Vec<IterationRecord>,
    /// Leading `history` records that belong to a coarse start's levels (other meshes: the
    /// energy is not comparable across that boundary). 0 without a coarse start.
    pub coarse_records: usize,
    /// Why it stopped, in words.
    pub message: String,
}

impl SolveReport {
    /// Record an iterate: its residual and energy become the report's, and a history record.
    pub(super) fn record(&mut self, residual: f64, energy: f64) {
        self.residual = residual;
        self.energy = energy;
        self.history.push(IterationRecord {
            residual,
            energy,
            ..Default::default()
        });
    }
}
