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

use crate::error::{Error, ErrorKind, Result};
use crate::scene::Scene;
use faer::Mat;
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

/// Compute S at the scene's current state, which must be a converged, stable equilibrium.
pub fn compute(scene: &mut Scene) -> Result<Sensitivity> {
    if !scene.at_equilibrium {
        return Err(Error::new(
            ErrorKind::NotConverged,
            "sensitivity needs a converged, stable equilibrium: solve the scene first",
        ));
    }
    let t0 = Instant::now();
    let mut tm = SensitivityTimings::default();
    scene.ensure_rest_jacobian()?;
    tm.rest_jacobian = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let nq = scene.design.control_points.len();
    let np = 4 * nq;
    let (wn, wb) = scene.rod_vertex_widths();
    scene.ensure_solver_default()?;
    let spare = scene.take_sensitivity_buffers();
    let mut pattern = scene.rest_force_pattern.take();
    let rj = scene.rest_jacobian().expect("rest Jacobian was just built");
    let model = &scene.model;
    let solver = scene.solver.as_ref().expect("solver was just built");
    let nd = model.n_dofs();
    let nf = solver.free_dofs.len();
    // Prescribed rows of S: anchored and gauge position DOFs follow the in-plane layout.
    let (spare_s, spare_b) = match spare {
        Some((a, b)) => (Some(a), Some(b)),
        None => (None, None),
    };
    let mut s = zeroed(spare_s, nd, np);
    let mut moving = vec![false; nd];
    for &d in &scene.fixed {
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
        &scene.state,
        &scene.design,
        &scene.layout,
        &wn,
        &wb,
        rj,
        &mut pattern,
        &solver.free,
        b.as_mut(),
    );
    coupling::add_prescribed_coupling(model, &scene.state, &moving, &s, &solver.free, &mut b);
    scene.rest_force_pattern = pattern;
    tm.assembly = t1.elapsed().as_secs_f64();

    let t2 = Instant::now();
    let solver = scene.solver.as_mut().expect("solver was just built");
    if !solver.ensure_factored_at(&scene.model, &scene.state) {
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
    tm.total = t0.elapsed().as_secs_f64();
    if s.col_iter().any(|c| c.iter().any(|v| !v.is_finite())) {
        return Err(Error::numerical("non-finite sensitivity"));
    }
    Ok(Sensitivity {
        dz: s,
        timings: tm,
        rhs: b,
    })
}
