//! Why a solve stopped, its message, and the status it maps to.

use super::regularize::ROUNDOFF_SHIFT;
use super::{NewtonSettings, Solver};
use crate::error::{Error, ErrorKind, Result};
use crate::model::system::{Model, State};

/// How a solve ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Termination {
    /// Residual ≤ tolerance, H factored.
    Converged {
        residual: f64,
    },
    /// Residual ≤ tolerance, H did not factor but H + ROUNDOFF_SHIFT·D did (positive definite
    /// to round-off).
    ConvergedToRoundoff {
        residual: f64,
    },
    /// |g| at the gradient's round-off floor, H factored (`Solver::roundoff_floor`).
    ConvergedAtFloor {
        residual: f64,
        gradient: f64,
        floor: f64,
    },
    /// `tolerance` out of reach: returned to the first stable iterate with residual ≤
    /// `fallback_tolerance` (`NewtonSettings::fallback_tolerance`).
    ConvergedLoosely {
        residual: f64,
        /// Iterations spent after it, and why they ended.
        further: u32,
        why: &'static str,
    },
    IterationLimit {
        residual: f64,
        positive_definite: bool,
    },
    LineSearchFailed {
        residual: f64,
    },
    NonFinite,
    /// An iterate moved a vertex farther than `NewtonSettings::max_move` from the start.
    LeftNeighbourhood {
        moved: f64,
    },
    NotRegularizable,
    RegularizedFactorizationFailed,
    Cancelled,
}

impl Termination {
    /// Converged (and stable).
    pub(super) fn converged(&self) -> bool {
        matches!(
            self,
            Termination::Converged { .. }
                | Termination::ConvergedToRoundoff { .. }
                | Termination::ConvergedAtFloor { .. }
                | Termination::ConvergedLoosely { .. }
        )
    }

    /// The report's message.
    pub(super) fn message(&self, set: &NewtonSettings) -> String {
        let tol = set.tolerance;
        match *self {
            Termination::Converged { residual: res } => format!(
                "converged: residual {res:.3e} ≤ {tol:.1e}, Hessian positive definite (stable)"
            ),
            Termination::ConvergedToRoundoff { residual: res } => format!(
                "converged: residual {res:.3e} ≤ {tol:.1e}, Hessian positive definite to \
                 round-off (stable): H did not factor, H + {ROUNDOFF_SHIFT:.0e}·|diag H| \
                 did (every eigenvalue above −{ROUNDOFF_SHIFT:.0e} relative to |diag H|, \
                 the factorization's round-off level)"
            ),
            Termination::ConvergedAtFloor {
                residual: res,
                gradient,
                floor,
            } => format!(
                "converged at round-off: |g| = {gradient:.3e} ≤ ε·|diag H|·max|x| = {floor:.3e} \
                 (the gradient cannot be resolved further; residual {res:.3e}), \
                 Hessian positive definite (stable)"
            ),
            Termination::ConvergedLoosely {
                residual: res,
                further,
                why,
            } => format!(
                "converged at the fallback tolerance: residual {res:.3e} ≤ {:.1e}, Hessian \
                 positive definite (to round-off at least; stable); the tolerance {tol:.1e} was \
                 out of reach ({further} further iterations did not meet it: {why}), so the \
                 solve returned to that iterate",
                set.fallback_tolerance
            ),
            Termination::IterationLimit {
                residual: res,
                positive_definite,
            } => format!(
                "iteration limit {} reached: residual {res:.3e} (tolerance {tol:.1e}), Hessian {}",
                set.max_iterations,
                if positive_definite {
                    "positive definite"
                } else {
                    "indefinite"
                }
            ),
            Termination::LineSearchFailed { residual: res } => {
                format!("line search failed at residual {res:.3e}: no step decreases the energy")
            }
            Termination::NonFinite => "non-finite energy or gradient at the current iterate".into(),
            Termination::LeftNeighbourhood { moved } => format!(
                "left the start's neighbourhood: a vertex moved {moved:.3e} mm from where the \
                 solve started, more than max_move = {:.3e} mm (the iterates are heading for \
                 another equilibrium)",
                set.max_move
            ),
            Termination::NotRegularizable => {
                "the Hessian could not be regularized to positive definite".into()
            }
            Termination::RegularizedFactorizationFailed => {
                "regularized factorization failed".into()
            }
            Termination::Cancelled => "cancelled by the progress callback".into(),
        }
    }

    /// The solve's result, carrying `message`.
    pub(super) fn result(&self, message: &str) -> Result<()> {
        let kind = match self {
            _ if self.converged() => return Ok(()),
            Termination::IterationLimit { .. }
            | Termination::LineSearchFailed { .. }
            | Termination::LeftNeighbourhood { .. } => ErrorKind::NotConverged,
            Termination::Cancelled => ErrorKind::Cancelled,
            _ => ErrorKind::Numerical,
        };
        Err(Error::new(kind, message))
    }
}

/// The factorization at an iterate and what it says about convergence.
pub(super) struct Inertia {
    /// H factored (or H + ROUNDOFF_SHIFT·D below tolerance).
    pub positive_definite: bool,
    /// The certified lower bound of any μ that makes H + μD positive definite (0 without one).
    pub bound: f64,
    /// D, when it was formed.
    pub dscale: Option<Vec<f64>>,
    /// Converged (and how), or None.
    pub converged: Option<Termination>,
    /// Not converged, but stable with residual ≤ `fallback_tolerance`.
    pub loosely: bool,
}

impl Solver {
    /// Dimensionless residual ‖g‖ / ‖Σ_e |g_e|‖ over the free DOFs, and ‖g‖.
    pub(super) fn residual(&self) -> (f64, f64) {
        let (mut a, mut b) = (0.0, 0.0);
        for &d in &self.free_dofs {
            a += self.g[d] * self.g[d];
            b += self.gabs[d] * self.gabs[d];
        }
        let (a, b) = (a.sqrt(), b.sqrt());
        (if a == 0.0 { 0.0 } else { a / b.max(1e-300) }, a)
    }

    /// Round-off level of the gradient: ε · |diag H_ff| · max|x|. Forces k·(xᵢ − xⱼ) computed
    /// from coordinates of size |x| carry errors ≈ ε·k·|x|, so no iterate resolves |g| below
    /// this. The dimensionless residual cannot see it in an unstressed state (a rod-only
    /// network carried back to its rest shape: energy 1e-26, every element force and hence
    /// the residual's denominator round-off, residual ≈ 0.8 forever); there |g| ≤ floor counts
    /// as converged. At the default tolerance it sits below the tolerance's threshold at
    /// stressed states (Car: floor 4.6e-8 N vs |g| 1.1e-7 N at residual 2e-10); the SQP trial
    /// solves (tolerance 1e-11) end there. Uses the matrix assembled last (this iterate's).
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

    /// Factorize the Hessian assembled at `st` (skipping a factorization certified to fail by
    /// the last negative-curvature direction, `skip_certified_failures`) and test convergence:
    /// positive definite and residual ≤ tolerance (below it H + ROUNDOFF_SHIFT·D factoring
    /// certifies H positive definite to round-off) or |g| at the round-off floor.
    pub(super) fn examine(
        &mut self,
        model: &Model,
        st: &State,
        set: &NewtonSettings,
        residual: f64,
        gradient: f64,
    ) -> Inertia {
        let res = residual;
        // D is formed only when a direction exists or the Hessian turns out indefinite.
        let mut dscale = None;
        let lb = if set.skip_certified_failures && self.last_dir.len() == self.free_dofs.len() {
            let d = dscale.insert(self.regularization_scale());
            self.indefinite_bound(d)
        } else {
            None
        };
        let loose = res <= set.fallback_tolerance;
        let (pd, roundoff) = match lb {
            Some(_) => (false, false),
            None if res <= set.tolerance || loose => self.factorize_to_roundoff(&mut dscale),
            None => (self.chol.factorize(&self.asm.mat), false),
        };
        // (the floor test is for H itself: a shifted factorization occurs above tolerance
        // only with a fallback tolerance)
        let floor = if pd && !roundoff && res > set.tolerance {
            self.roundoff_floor(model, st)
        } else {
            0.0
        };
        let at_floor = floor > 0.0 && gradient <= floor;
        let converged = (pd && (res <= set.tolerance || at_floor)).then_some(if roundoff {
            Termination::ConvergedToRoundoff { residual: res }
        } else if at_floor {
            Termination::ConvergedAtFloor {
                residual: res,
                gradient,
                floor,
            }
        } else {
            Termination::Converged { residual: res }
        });
        Inertia {
            positive_definite: pd,
            bound: lb.unwrap_or(0.0),
            dscale,
            loosely: converged.is_none() && pd && loose,
            converged,
        }
    }
}
