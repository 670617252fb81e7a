//! Newton settings and their documented defaults. The measurements behind each default are in
//! bench/TUNING.md (also the last section of bench/REPORT.md).

use crate::error::{Error, ErrorKind, Result};
use faer::Par;

/// Newton settings with documented defaults (`NewtonSettings::default()`).
#[derive(Clone, Debug)]
pub struct NewtonSettings {
    /// Dimensionless residual target ‖g‖ / ‖Σ_e |g_e|‖ over the free DOFs. Default 1e-9.
    pub tolerance: f64,
    /// Iteration limit (an iteration = one assembly + factorization). Default 500.
    pub max_iterations: u32,
    /// Armijo sufficient-decrease constant. Default 1e-4.
    pub armijo: f64,
    /// Largest rod tangent rotation per step (rad). Default π/4.
    pub max_tangent_rotation: f64,
    /// Largest raw reference-twist increment per step (rad). Default π/2.
    pub max_twist_increment: f64,
    /// Residual at or below which an indefinite iteration also looks for a negative-curvature
    /// escape. Default ∞ (every indefinite iteration); `Scene::solve` lowers it to 1e-4 for
    /// deformed starts.
    pub escape_residual: f64,
    /// Escape step: largest vertex displacement of its first trial, as a fraction of the
    /// design diameter. Default 0.05.
    pub escape_fraction: f64,
    /// Most Lanczos steps (one solve each) for an escape direction. Default 20.
    pub escape_lanczos_steps: usize,
    /// The Lanczos step cap where the residual is above `FAR_ESCAPE_RESIDUAL` (far from any
    /// stationary point). Default 8.
    pub far_escape_steps: usize,
    /// Cold solves of scenes with at least this many vertices, no anchors and a budget of at
    /// least 100 iterations start from the solution at twice the edge lengths (recursively,
    /// sharing the budget; 0 = never). Default 2000.
    pub coarse_start_vertices: usize,
    /// Regularization μ from which an indefinite iteration also tries the projected Newton
    /// step (element Hessians projected onto the PSD cone; the lower energy wins; not for
    /// soap films; cold solves only). Default 1e-2; ∞ = never.
    pub projected_step_mu: f64,
    /// Watchdog (non-monotone) steps: a shortened positive definite Newton step is replaced by
    /// the full step, which stands if the next iterate's full step reaches sufficient decrease
    /// relative to the point before (`watchdog.rs`). Default true.
    pub watchdog: bool,
    /// The watchdog takes the full step only while E(x + p) − E(x) ≤ this · |gᵀp|. Default
    /// 3e4 (∞ = no bound).
    pub watchdog_max_rise: f64,
    /// Skip factorizations certified to fail by the last negative-curvature direction (the
    /// iterates are the same either way). Default true.
    pub skip_certified_failures: bool,
    /// A solve stops (not converged) once an iterate has moved some vertex farther than this
    /// from where the call started (mm): a warm solve that far from its prediction is heading
    /// for another equilibrium. Default ∞ (no limit); inverse design's trial solves set it.
    pub max_move: f64,
    /// A looser residual tolerance for a solve whose `tolerance` is out of reach: the first
    /// stable iterate (positive definite, to round-off at least) with a residual at or below
    /// it is kept, and when `tolerance` is not met within `FALLBACK_PATIENCE` more iterations
    /// (or the solve stops otherwise) the solve returns there, converged at this tolerance
    /// and saying so. Why: along a nearly neutral mode (the orientation of a buckled, nearly
    /// axisymmetric part) the gradient's round-off drives Newton to creep: two-disks after a
    /// 1.5 % edit reaches 9.7e-11 in 21 iterations, then creeps 380 more at tolerance 1e-11.
    /// Default 0 (off); inverse design's trial solves use 1e-9, the default `tolerance`.
    pub fallback_tolerance: f64,
    /// faer parallelism. Default `Par::Seq` (≈ 2× faster than rayon on 2 cores).
    pub par: Par,
}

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
            max_move: f64::INFINITY,
            fallback_tolerance: 0.0,
            par: Par::Seq,
        }
    }
}

impl NewtonSettings {
    /// Check every setting; the error names the field and the reason (`prefix` is how the
    /// caller spells the struct, e.g. "options").
    pub fn validate(&self, prefix: &str) -> Result<()> {
        let bad = |field: &str, why: &str, got: String| {
            Err(Error::new(
                ErrorKind::InvalidArgument,
                format!("{prefix}.{field}: {why}, got {got}"),
            ))
        };
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !positive(self.tolerance) {
            return bad(
                "tolerance",
                "must be a positive finite number",
                self.tolerance.to_string(),
            );
        }
        if !(self.fallback_tolerance.is_finite() && self.fallback_tolerance >= 0.0) {
            return bad(
                "fallback_tolerance",
                "must be a finite number ≥ 0 (0 = off)",
                self.fallback_tolerance.to_string(),
            );
        }
        if self.max_iterations == 0 {
            return bad("max_iterations", "must be at least 1", "0".into());
        }
        if !(positive(self.armijo) && self.armijo < 0.5) {
            return bad("armijo", "must be in (0, 0.5)", self.armijo.to_string());
        }
        for (field, v) in [
            ("max_tangent_rotation", self.max_tangent_rotation),
            ("max_twist_increment", self.max_twist_increment),
            ("escape_fraction", self.escape_fraction),
        ] {
            if !positive(v) {
                return bad(field, "must be a positive finite number", v.to_string());
            }
        }
        for (field, v) in [
            ("escape_residual", self.escape_residual),
            ("projected_step_mu", self.projected_step_mu),
            ("watchdog_max_rise", self.watchdog_max_rise),
            ("max_move", self.max_move),
        ] {
            if v.is_nan() || v <= 0.0 {
                return bad(field, "must be positive (∞ allowed)", v.to_string());
            }
        }
        for (field, v) in [
            ("escape_lanczos_steps", self.escape_lanczos_steps),
            ("far_escape_steps", self.far_escape_steps),
        ] {
            if v == 0 {
                return bad(field, "must be at least 1", "0".into());
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_bad_fields_are_named() {
        assert!(NewtonSettings::default().validate("s").is_ok());
        let e = NewtonSettings {
            tolerance: f64::NAN,
            ..Default::default()
        }
        .validate("options")
        .unwrap_err();
        assert!(e.message.starts_with("options.tolerance:"), "{}", e.message);
        let e = NewtonSettings {
            escape_lanczos_steps: 0,
            ..Default::default()
        }
        .validate("s")
        .unwrap_err();
        assert!(
            e.message.starts_with("s.escape_lanczos_steps:"),
            "{}",
            e.message
        );
        let e = NewtonSettings {
            armijo: 0.7,
            ..Default::default()
        }
        .validate("s")
        .unwrap_err();
        assert!(e.message.contains("armijo"), "{}", e.message);
        let e = NewtonSettings {
            fallback_tolerance: -1.0,
            ..Default::default()
        }
        .validate("s")
        .unwrap_err();
        assert!(
            e.message.starts_with("s.fallback_tolerance:"),
            "{}",
            e.message
        );
    }
}
