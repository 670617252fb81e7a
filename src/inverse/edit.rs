//! Edit sessions and the interactive first-order target (paper §5.3, eq. 7; docs/DESIGN.md §7).
//!
//! An edit snapshots the equilibrium (x₀, p₀, S) of its scene. Widths are mapped to unbounded
//! parameters p = l + (u − l)(1 + sin p̂)/2 (positions: p̂ = p), so Ŝ = S ∂p/∂p̂. Eq. 7,
//! min ½‖W(Δx̃ − Ŝ P̂ Δp̂)‖² + ½‖Ĵ Δp̂‖², decouples: the Ĵ term vanishes exactly on null(Ĵ) =
//! range(P̂) and forces the row-space part of Δp̂ to zero, so the minimizer is Δp̂ ∈ range(P̂)
//! minimizing the weighted distance. That least-squares problem is rank-deficient (few goal
//! vertices, many parameters), so the minimum-norm solution in the scaled coordinates y
//! (Δp̂ = D y, D the column scaling of docs/DESIGN.md §6) is taken: a truncated pseudo-inverse through
//! the eigendecomposition of the Gram matrix AᵀA (A = W Ŝ_goal D P̃), eigenvalues below 1e-12 of
//! the largest dropped (singular values below 1e-6 of the largest; the Gram route's absolute
//! error ≈ eps·λ_max is far below that cut), and damped by `TARGET_DAMPING` (Tikhonov). The eigendecomposition depends only on the goal's
//! vertices and weights and is cached, so moving the goal positions costs two small products.
//!
//! Frame: the snapshot x₀ and S are those of the reported positions (the output frame,
//! `model::output_frame`: without anchors each part is placed where its rod network best
//! overlays its flat layout; with anchors the world), so goals, x* and the user's view share one
//! frame, whichever vertices the solver's gauge pins. The frame's own rule fixes the rigid
//! motion of x*: a dragged region lifts relative to the rest (whose rod centroid and best-fit
//! rotation stay put), instead of the whole shape translating after it. The result
//! optimization measures the goal in the same frame (src/inverse/result.rs). With anchors the
//! frame is physical.

use crate::design::Design;
use crate::error::{Error, Result};
use crate::model::output_frame::FrameJacobian;
use crate::scene::Scene;
use crate::sensitivity::modes::{column_scaling, projector, rigid_q_rows, row_space_basis};
use faer::{Mat, Side};
use std::time::Instant;

/// Tikhonov damping of the target's least squares relative to the largest Gram eigenvalue:
/// directions whose shape effect is below ~1e-3 of the strongest are suppressed. Without it a
/// 10 mm drag of a disk-cross rim region asked for control-point moves of hundreds of mm (a
/// design beyond the mesh size limit) to gain a fraction of a millimetre of fit.
pub const TARGET_DAMPING: f64 = 1e-6;

/// Trust region of the first-order target: the largest control-point move, as a fraction of
/// the design diameter (0.1). Beyond it the linearization of a buckled network is rarely
/// valid (measured: a 6 mm lift on a 100 mm star asked for 17.6 mm moves and +210 % widths,
/// and the re-solved shape ended farther from the goal than the start).
pub const TARGET_TRUST_FRACTION: f64 = 0.1;

/// Trust region of the target's widths: the largest change, as a fraction of each width (0.5).
pub const TARGET_TRUST_WIDTH: f64 = 0.5;

/// The target step was shortened to the trust region (`TargetResult::limits`).
pub const LIMIT_TRUST_REGION: u32 = 1;
/// The target step was shortened until the design validates and keeps the mesh (rods would
/// cross, a triangle would invert or degenerate).
pub const LIMIT_INVALID_DESIGN: u32 = 2;

/// The bound mapping of the width parameters.
#[derive(Clone, Debug)]
pub struct ParamMap {
    pub n_positions: usize,
    pub lo: f64,
    pub hi: f64,
}

impl ParamMap {
    /// p̂ for p (widths: asin of the normalized position inside [l, u]).
    pub fn to_hat(&self, p: &[f64]) -> Vec<f64> {
        p.iter()
            .enumerate()
            .map(|(j, &x)| {
                if j < self.n_positions {
                    x
                } else {
                    (2.0 * (x - self.lo) / (self.hi - self.lo) - 1.0)
                        .clamp(-1.0, 1.0)
                        .asin()
                }
            })
            .collect()
    }
    /// p for p̂.
    pub fn from_hat(&self, ph: &[f64]) -> Vec<f64> {
        ph.iter()
            .enumerate()
            .map(|(j, &x)| {
                if j < self.n_positions {
                    x
                } else {
                    // Clamped: sin can round a hair past ±1's image.
                    (self.lo + (self.hi - self.lo) * (1.0 + x.sin()) * 0.5).clamp(self.lo, self.hi)
                }
            })
            .collect()
    }
    /// ∂p/∂p̂ at p̂.
    pub fn jacobian(&self, ph: &[f64]) -> Vec<f64> {
        ph.iter()
            .enumerate()
            .map(|(j, &x)| {
                if j < self.n_positions {
                    1.0
                } else {
                    0.5 * (self.hi - self.lo) * x.cos()
                }
            })
            .collect()
    }
}

/// A goal: selected vertices, their target positions and soft-selection weights.
#[derive(Clone, Debug, Default)]
pub struct Goal {
    pub vertices: Vec<usize>,
    pub targets: Vec<[f64; 3]>,
    pub weights: Vec<f64>,
}

/// Cached per goal selection: eigendecomposition of AᵀA.
struct GoalFactor {
    vertices: Vec<usize>,
    weights: Vec<f64>,
    /// Eigenvectors (np × r) and eigenvalues kept by the truncation (undamped).
    v: Mat<f64>,
    lambda: Vec<f64>,
    /// The Tikhonov damping `TARGET_DAMPING`·λ_max.
    damping: f64,
}

/// What `target` computed.
#[derive(Clone, Debug, Default)]
pub struct TargetResult {
    /// First-order feasible shape x* = x₀ + Ŝ' P̂ Δp̂* (3 per vertex; see the module doc).
    pub x_star: Vec<f64>,
    /// Parameters p₀ + Δp (through the bound mapping, so widths stay within bounds).
    pub parameters: Vec<f64>,
    /// ‖W(Δx̃ − (x* − x₀))‖ over the goal vertices (mm).
    pub predicted_error: f64,
    /// ‖f‖ over the free DOFs at (p₀ + Δp, x*) (N): the linearization-validity indicator.
    pub force_norm: f64,
    /// The same as the solver's dimensionless residual ‖f‖/‖Σ|f_e|‖ (comparable to its
    /// tolerance; ≈ 1e-9 at an equilibrium).
    pub force_residual: f64,
    /// Time of the target optimization (without the force evaluation), s.
    pub seconds: f64,
    /// Time of the force evaluation, s.
    pub force_seconds: f64,
    /// ‖W Δx̃‖: the goal's distance from the snapshot (mm).
    pub initial_error: f64,
    /// Fraction of the goal distance the target closes: 1 − predicted_error/initial_error.
    pub goal_fraction: f64,
    /// Size of the step taken relative to the unlimited first-order step (scaled parameter
    /// norm; 1 unless `limits` ≠ 0).
    pub step_fraction: f64,
    /// Why the step was shortened: `LIMIT_TRUST_REGION` | `LIMIT_INVALID_DESIGN` (0: it was not).
    pub limits: u32,
}

pub struct Edit {
    pub design0: Design,
    pub p0: Vec<f64>,
    pub x0: Vec<f64>,
    pub z0: Vec<f64>,
    /// S snapshot (n_dofs × 4Q).
    dz: Mat<f64>,
    pub map: ParamMap,
    ph0: Vec<f64>,
    /// Δp_linear = c ∘ y: c = ∂p/∂p̂ ∘ D.
    c: Vec<f64>,
    /// D (scaling of the p̂ columns), Δp̂ = D y.
    d: Vec<f64>,
    /// Projection onto the free parameter directions (np × np).
    p_tilde: Mat<f64>,
    /// The output-frame derivative: S_out = d(reported positions)/dp from `dz`.
    frame: FrameJacobian,
    pub goal: Goal,
    factor: Option<GoalFactor>,
    pub n_vertices: usize,
}

impl Edit {
    /// Snapshot the scene (which must be at a converged, stable equilibrium).
    pub fn new(scene: &mut Scene) -> Result<Edit> {
        let nv = scene.layout.len();
        let design0 = scene.design.clone();
        let nq = design0.control_points.len();
        let dz = scene.sensitivity()?.dz.clone();
        let frame = scene.frame_jacobian()?.clone();
        let p0 = design0.parameters();
        let [lo, hi] = design0.width_bounds;
        let map = ParamMap {
            n_positions: 2 * nq,
            lo,
            hi,
        };
        let ph0 = map.to_hat(&p0);
        let jac = map.jacobian(&ph0);
        let s_hat = Mat::<f64>::from_fn(3 * nv, 4 * nq, |i, j| {
            frame.entry(i, j, |r| dz[(r, j)]) * jac[j]
        });
        let d = column_scaling(s_hat.as_ref(), nq);
        let c: Vec<f64> = jac.iter().zip(&d).map(|(a, b)| a * b).collect();
        let mut cv: Vec<usize> = design0
            .constraints
            .iter()
            .flat_map(|sel| {
                crate::model::gauge::select(&design0, &scene.sampling, &scene.layout, sel)
            })
            .collect();
        cv.sort_unstable();
        cv.dedup();
        let x0: Vec<f64> = scene.reported_positions_flat();
        let mut edit = Edit {
            p0,
            x0,
            z0: scene.state.z.clone(),
            dz,
            map,
            ph0,
            c,
            d,
            p_tilde: Mat::zeros(0, 0),
            frame,
            goal: Goal::default(),
            factor: None,
            n_vertices: nv,
            design0,
        };
        // Constraint rows (S' rows of the constraint vertices) and the rigid motions of q.
        let np = 4 * nq;
        let mut rows: Vec<Vec<f64>> = Vec::new();
        for &v in &cv {
            for k in 0..3 {
                rows.push(
                    (0..np)
                        .map(|j| edit.s_prime(3 * v + k, j) * edit.c[j])
                        .collect(),
                );
            }
        }
        rows.extend(rigid_q_rows(&edit.design0.control_points, &edit.c));
        let basis = row_space_basis(rows, np)?;
        edit.p_tilde = projector(&basis);
        Ok(edit)
    }

    /// Entry (row, j) of S_out, the derivative of the reported positions.
    fn s_prime(&self, row: usize, j: usize) -> f64 {
        self.frame.entry(row, j, |r| self.dz[(r, j)])
    }

    /// Set the goal (validated; on error the previous goal stays).
    pub fn set_goal(&mut self, vertices: &[u32], xyz: &[f64], weights: &[f64]) -> Result<()> {
        let n = vertices.len();
        if xyz.len() != 3 * n || weights.len() != n {
            return Err(Error::invalid_argument(format!(
                "goal: {n} vertices need {} coordinates and {n} weights",
                3 * n
            )));
        }
        let mut seen = vec![false; self.n_vertices];
        for (i, &v) in vertices.iter().enumerate() {
            let v = v as usize;
            if v >= self.n_vertices {
                return Err(Error::invalid_argument(format!(
                    "vertices[{i}]: vertex {v} does not exist ({} vertices)",
                    self.n_vertices
                )));
            }
            if seen[v] {
                return Err(Error::invalid_argument(format!(
                    "vertices[{i}]: vertex {v} appears twice"
                )));
            }
            seen[v] = true;
            if !(weights[i] >= 0.0 && weights[i] <= 1.0) {
                return Err(Error::invalid_argument(format!(
                    "weights[{i}]: {} is not in [0, 1]",
                    weights[i]
                )));
            }
            if let Some(k) = (0..3).find(|&k| !xyz[3 * i + k].is_finite()) {
                return Err(Error::invalid_argument(format!(
                    "xyz[{}]: not a finite number",
                    3 * i + k
                )));
            }
        }
        self.goal = Goal {
            vertices: vertices.iter().map(|&v| v as usize).collect(),
            targets: (0..n)
                .map(|i| [xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]])
                .collect(),
            weights: weights.to_vec(),
        };
        Ok(())
    }

    fn ensure_factor(&mut self) -> Result<()> {
        if let Some(f) = &self.factor {
            if f.vertices == self.goal.vertices && f.weights == self.goal.weights {
                return Ok(());
            }
        }
        let np = self.c.len();
        let n = np;
        let g = &self.goal;
        // A = W S'_goal C P̃ (C = diag(c)).
        let rows = 3 * g.vertices.len();
        let sg = Mat::<f64>::from_fn(rows, n, |r, j| {
            let row = 3 * g.vertices[r / 3] + r % 3;
            g.weights[r / 3] * self.s_prime(row, j) * self.c[j]
        });
        let a = &sg * &self.p_tilde;
        let gram = a.transpose() * &a;
        let evd = gram
            .self_adjoint_eigen(Side::Lower)
            .map_err(|e| Error::numerical(format!("target eigendecomposition failed: {e:?}")))?;
        let lam = evd.S().column_vector();
        let lmax = (0..n).map(|i| lam[i]).fold(0.0, f64::max);
        let keep: Vec<usize> = (0..n).filter(|&i| lam[i] > 1e-12 * lmax).collect();
        let damping = TARGET_DAMPING * lmax;
        let v = Mat::<f64>::from_fn(n, keep.len(), |i, k| evd.U()[(i, keep[k])]);
        self.factor = Some(GoalFactor {
            vertices: g.vertices.clone(),
            weights: g.weights.clone(),
            v,
            lambda: keep.iter().map(|&i| lam[i]).collect(),
            damping,
        });
        Ok(())
    }

    /// Eq. 7 for the current goal; `scene` (the edit's scene, same topology) evaluates the
    /// nonlinear force at the result.
    pub fn target(&mut self, scene: &mut Scene) -> Result<TargetResult> {
        if self.goal.vertices.is_empty() {
            return Err(Error::invalid_argument(
                "edit: no goal set (kps_edit_set_goal first)",
            ));
        }
        let t0 = Instant::now();
        self.ensure_factor()?;
        let f = self.factor.as_ref().expect("factor was just built");
        let np = self.c.len();
        let n = np;
        let g = &self.goal;
        // Aᵀ b = P̃ C S'_goalᵀ W² Δx̃.
        let mut atb = vec![0.0; n];
        for (k, &v) in g.vertices.iter().enumerate() {
            let w2 = g.weights[k] * g.weights[k];
            for c in 0..3 {
                let dx = w2 * (g.targets[k][c] - self.x0[3 * v + c]);
                if dx != 0.0 {
                    for j in 0..np {
                        atb[j] += self.s_prime(3 * v + c, j) * self.c[j] * dx;
                    }
                }
            }
        }
        let atb = Mat::<f64>::from_fn(n, 1, |i, _| atb[i]);
        let atb = &self.p_tilde * &atb;
        let vt_atb = f.v.transpose() * &atb;
        // The damped least-squares step in scaled coordinates for damping μ:
        // y(μ) = P̃ V diag(1/(λ + μ)) Vᵀ Aᵀb (cheap: the eigendecomposition is cached).
        let step = |mu: f64| -> Vec<f64> {
            let coef = Mat::<f64>::from_fn(vt_atb.nrows(), 1, |i, _| {
                vt_atb[(i, 0)] / (f.lambda[i] + mu)
            });
            let y = &self.p_tilde * (&f.v * &coef);
            (0..np).map(|j| y[(j, 0)]).collect()
        };
        // The step stays where the linearization can hold. Trust region (Levenberg-Marquardt):
        // the damping grows until no control point moves more than TARGET_TRUST_FRACTION of
        // the diameter and no width changes by more than TARGET_TRUST_WIDTH of itself — the
        // best step of that size, not a shortened copy of the undamped one (whose direction,
        // dominated by weakly determined parameters, is poor when it is large). Then the step
        // is halved until the design it implies validates and keeps the mesh, so a
        // well-formed goal never yields an invalid design (at worst the step is zero).
        let nq2 = self.map.n_positions;
        let trust_q = TARGET_TRUST_FRACTION * scene.diameter();
        let excess = |y: &[f64]| -> f64 {
            let mut e: f64 = 0.0;
            for i in 0..nq2 / 2 {
                let m = (self.c[2 * i] * y[2 * i]).hypot(self.c[2 * i + 1] * y[2 * i + 1]);
                e = e.max(m / trust_q);
            }
            for j in nq2..np {
                e = e.max((self.c[j] * y[j]).abs() / (TARGET_TRUST_WIDTH * self.p0[j]));
            }
            e
        };
        let y_free = step(f.damping);
        let mut y = y_free.clone();
        let mut limits = 0;
        if excess(&y) > 1.0 {
            limits |= LIMIT_TRUST_REGION;
            let lmax = f.lambda.iter().copied().fold(0.0, f64::max).max(1e-300);
            let (mut lo, mut hi) = (f.damping.max(1e-300).ln(), (lmax * 1e12).ln());
            // The step's size falls monotonically with μ: bisect ln μ for the trust boundary.
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if excess(&step(mid.exp())) > 1.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            y = step(hi.exp());
        }
        let norm = |v: &[f64]| v.iter().map(|a| a * a).sum::<f64>().sqrt();
        let mut alpha: f64 = 1.0;
        let y = Mat::<f64>::from_fn(np, 1, |j, _| y[j]);
        let full: Vec<f64> = (0..np).map(|j| self.c[j] * y[(j, 0)]).collect();
        let params_at = |a: f64| {
            let ph: Vec<f64> = (0..np)
                .map(|j| self.ph0[j] + a * self.d[j] * y[(j, 0)])
                .collect();
            self.map.from_hat(&ph)
        };
        let mut halvings = 0;
        let (parameters, design) = loop {
            let p = params_at(alpha);
            let ok = match self.design0.with_parameters(&p) {
                Ok(d) => scene.warm_layout(&d)?.is_some().then_some(d),
                Err(_) => None,
            };
            if let Some(d) = ok {
                break (p, d);
            }
            limits |= LIMIT_INVALID_DESIGN;
            halvings += 1;
            alpha = if halvings >= 30 { 0.0 } else { 0.5 * alpha };
        };
        let dp_lin: Vec<f64> = full.iter().map(|v| alpha * v).collect();
        let step_fraction = if norm(&y_free) > 0.0 {
            alpha * norm(y.col(0).try_as_col_major().expect("column").as_slice()) / norm(&y_free)
        } else {
            1.0
        };
        let dpm = Mat::<f64>::from_fn(np, 1, |j, _| dp_lin[j]);
        let dzv = &self.dz * &dpm;
        let nv3 = 3 * self.n_vertices;
        // x* = x₀ + S_out Δp (the output-frame change of the solver's S Δp).
        let dzv_pos: Vec<f64> = (0..nv3).map(|i| dzv[(i, 0)]).collect();
        let mut x_star = vec![0.0; nv3];
        self.frame.combine(&dp_lin, &dzv_pos, &mut x_star);
        for (x, x0) in x_star.iter_mut().zip(&self.x0) {
            *x += x0;
        }
        let err2 = self.goal_distance(&x_star).powi(2);
        let initial_error = self.goal_distance(&self.x0);
        let seconds = t0.elapsed().as_secs_f64();
        let t1 = Instant::now();
        let z_star: Vec<f64> = self
            .z0
            .iter()
            .enumerate()
            .map(|(i, z)| z + dzv[(i, 0)])
            .collect();
        let (force_norm, force_residual) = scene.force_at(&design, &z_star)?;
        Ok(TargetResult {
            x_star,
            parameters,
            predicted_error: err2.sqrt(),
            force_norm,
            force_residual,
            seconds,
            force_seconds: t1.elapsed().as_secs_f64(),
            initial_error,
            goal_fraction: fraction_closed(initial_error, err2.sqrt()),
            step_fraction,
            limits,
        })
    }

    /// ‖W(x̃ − x)‖ over the goal vertices (mm): the weighted distance of positions `x` (3 per
    /// vertex, output frame) from the goal.
    pub fn goal_distance(&self, x: &[f64]) -> f64 {
        let g = &self.goal;
        let mut e2 = 0.0;
        for (k, &v) in g.vertices.iter().enumerate() {
            for c in 0..3 {
                let e = g.weights[k] * (g.targets[k][c] - x[3 * v + c]);
                e2 += e * e;
            }
        }
        e2.sqrt()
    }
}

/// 1 − after/before: the fraction of a distance closed (1 when there was nothing to close).
pub fn fraction_closed(before: f64, after: f64) -> f64 {
    if before > 0.0 {
        1.0 - after / before
    } else {
        1.0
    }
}
