//! Sensitivity of the equilibrium to the design parameters (paper eqs. 2–6, §5.2; docs/DESIGN.md §6):
//! S = dz/dp = −K⁻¹ (∂g/∂p + ∂g/∂x̄ ∂x̄/∂p), all 4Q columns solved with one factorization of the
//! gauge-fixed Hessian at the equilibrium.
//!
//! Gauge (what S means for the prescribed DOFs): every fixed x or y coordinate — anchors
//! (target = layout + offset) and the 3-2-1 gauge coordinates alike — follows the layout,
//! ∂x_v/∂q = ∂x̄_v/∂q; fixed z coordinates and twist gauge DOFs stay put. A cold solve from the
//! flat layout satisfies exactly this rule at every p, and `Scene::set_design` applies it to
//! warm starts, so S is the derivative of what an edit followed by a solve produces, whichever
//! path it takes. Free DOFs: K_ff S_f = −(∂g_f/∂p + K_fc S_c).

pub mod coupling;
pub mod mixed;
pub mod modes;
pub mod rest_force;
pub mod rest_map;
pub mod stretch;

use crate::design::Design;
use crate::error::{Error, Result};
use crate::model::system::{Model, State};
use crate::solve::newton::Solver;
use faer::Mat;
use rest_force::RestForcePattern;
use rest_map::RestJacobian;
use std::time::Instant;

/// Where the time of one sensitivity computation went (seconds).
#[derive(Clone, Copy, Debug, Default)]
pub struct SensitivityTimings {
    /// Rest Jacobian ∂x̄/∂q (harmonic multi-RHS solve; cached per topology, 0 when reused).
    pub rest_jacobian: f64,
    /// ∂g/∂p assembly (element mixed derivatives) plus the prescribed-DOF coupling.
    pub assembly: f64,
    /// Hessian assembly and numeric factorization at the equilibrium.
    pub factorization: f64,
    /// The multi-right-hand-side solve (4Q columns).
    pub solve: f64,
    pub total: f64,
}

/// S = dz/dp at the scene's current equilibrium.
pub struct Sensitivity {
    /// n_dofs × 4Q (positions, then twists, then junction rotation vectors).
    pub dz: Mat<f64>,
    pub timings: SensitivityTimings,
    /// The right-hand-side block of the solve (kept for reuse, n_free × 4Q).
    rhs: Mat<f64>,
}

/// A zeroed r × c matrix, reusing `spare` when it has that shape (its pages are resident).
fn zeroed(spare: Option<Mat<f64>>, r: usize, c: usize) -> Mat<f64> {
    match spare {
        Some(mut m) if m.nrows() == r && m.ncols() == c => {
            m.fill(0.0);
            m
        }
        _ => Mat::zeros(r, c),
    }
}

impl Sensitivity {
    /// The storage, for reuse by the next computation.
    pub fn into_buffers(self) -> (Mat<f64>, Mat<f64>) {
        (self.dz, self.rhs)
    }

    /// Positions block (3V × 4Q) copied out column-major.
    pub fn positions_column_major(&self, n_vertices: usize) -> Vec<f64> {
        let mut out = vec![0.0; 3 * n_vertices * self.dz.ncols()];
        self.write_positions_column_major(n_vertices, &mut out);
        out
    }

    /// The positions block into `out` (length 3V·4Q), column-major.
    pub fn write_positions_column_major(&self, n_vertices: usize, out: &mut [f64]) {
        let r = 3 * n_vertices;
        for (j, chunk) in out.chunks_exact_mut(r).enumerate() {
            chunk.copy_from_slice(
                &self
                    .dz
                    .col(j)
                    .try_as_col_major()
                    .expect("contiguous")
                    .as_slice()[..r],
            );
        }
    }
}

/// What S needs of a converged, stable equilibrium: the design and its layout, the model at
/// the state, the prescribed DOFs, the rest Jacobian ∂x̄/∂q and the rod-vertex widths, and
/// the solver whose factorization is reused (or refreshed) at the state. The scene builds it
/// (`Scene::sensitivity`).
pub struct Equilibrium<'a> {
    pub design: &'a Design,
    pub layout: &'a [[f64; 2]],
    pub model: &'a Model,
    pub state: &'a State,
    /// Prescribed DOFs (supports and gauge).
    pub fixed: &'a [usize],
    pub rest_jacobian: &'a RestJacobian,
    /// Rod-vertex widths (normal, binormal).
    pub widths: (&'a [f64], &'a [f64]),
    pub solver: &'a mut Solver,
}

/// Storage one computation leaves for the next: the ∂g/∂p sparsity pattern and the dense
/// blocks of a dropped S (first-touching them costs ~40 ms each at Car size).
#[derive(Default)]
pub struct Buffers {
    pub pattern: Option<RestForcePattern>,
    pub spare: Option<(Mat<f64>, Mat<f64>)>,
}

/// Compute S at `eq`, which must be a converged, stable equilibrium. `rest_jacobian_seconds`
/// is reported as the timings' rest-Jacobian part (the caller builds it).
pub fn compute(
    eq: Equilibrium,
    buffers: &mut Buffers,
    rest_jacobian_seconds: f64,
) -> Result<Sensitivity> {
    let t1 = Instant::now();
    let mut tm = SensitivityTimings {
        rest_jacobian: rest_jacobian_seconds,
        ..Default::default()
    };
    let nq = eq.design.control_points.len();
    let np = 4 * nq;
    let (wn, wb) = eq.widths;
    let spare = buffers.spare.take();
    let mut pattern = buffers.pattern.take();
    let rj = eq.rest_jacobian;
    let model = eq.model;
    let solver = eq.solver;
    let nd = model.n_dofs();
    let nf = solver.free_dofs.len();
    // Prescribed rows of S: anchored and gauge position DOFs follow the in-plane layout.
    let (spare_s, spare_b) = match spare {
        Some((a, b)) => (Some(a), Some(b)),
        None => (None, None),
    };
    let mut s = zeroed(spare_s, nd, np);
    let mut moving = vec![false; nd];
    for &d in eq.fixed {
        let (v, k) = (d / 3, d % 3);
        if d >= 3 * model.n_vertices || k == 2 {
            continue; // z of supports and gauge, and twist gauge DOFs, stay put
        }
        rj.for_each_weight(v, |i, w| s[(d, mixed::col_q(i, k))] = w);
        moving[d] = true;
    }
    // Right-hand side over the free DOFs: B = ∂g_f/∂p + K_fc S_c (negated before the solve).
    let mut b = zeroed(spare_b, nf, np);
    mixed::add_force_parameter_derivative(
        model,
        eq.state,
        eq.design,
        eq.layout,
        wn,
        wb,
        rj,
        &mut pattern,
        &solver.free,
        b.as_mut(),
    );
    coupling::add_prescribed_coupling(model, eq.state, &moving, &s, &solver.free, &mut b);
    buffers.pattern = pattern;
    tm.assembly = t1.elapsed().as_secs_f64();

    let t2 = Instant::now();
    if !solver.ensure_factored_at(model, eq.state) {
        return Err(Error::numerical(
            "the equilibrium's Hessian is not positive definite: S is undefined at an unstable state",
        ));
    }
    tm.factorization = t2.elapsed().as_secs_f64();
    let t3 = Instant::now();
    b.col_iter_mut()
        .for_each(|c| c.iter_mut().for_each(|x| *x = -*x));
    solver.solve_free(b.as_mut())?;
    for j in 0..np {
        let (src, mut dst) = (b.col(j), s.col_mut(j));
        for (i, &d) in solver.free_dofs.iter().enumerate() {
            dst[d] = src[i];
        }
    }
    tm.solve = t3.elapsed().as_secs_f64();
    tm.total = rest_jacobian_seconds + t1.elapsed().as_secs_f64();
    if s.col_iter().any(|c| c.iter().any(|v| !v.is_finite())) {
        return Err(Error::numerical("non-finite sensitivity"));
    }
    Ok(Sensitivity {
        dz: s,
        timings: tm,
        rhs: b,
    })
}
