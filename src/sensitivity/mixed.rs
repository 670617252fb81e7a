//! The exact parameter derivative of the internal forces, ∂g/∂p = ∂g/∂w + ∂g/∂x̄ · ∂x̄/∂p
//! (paper eq. 4, docs/DESIGN.md §6), assembled from the elements' analytic mixed derivatives.
//!
//! p = (q₁x, q₁y, …, q_Qx, q_Qy, w_n₁ … w_nQ, w_b₁ … w_bQ). The rest state depends on q through
//! the constant rest Jacobian `RestJacobian` (rod vertices H q, interior vertices harmonic);
//! the fabric rest is layout / s (a factor 1/s), the tension film's regularization rest is the
//! layout itself. Widths enter the rod stiffnesses of each edge through the mean of its two
//! vertex widths, which use the same Catmull-Rom basis as the positions.

use super::rest_force::{RestForce, RestForcePattern};
use super::rest_map::RestJacobian;
use crate::design::Design;
use crate::model::materials::Section;
use crate::model::system::{Fabric, Model, State};
use crate::model::terms::{RestSink, StiffnessSink, Term, Visitor};
use faer::{Mat, MatMut};
use nalgebra::Vector2;

/// Parameter column of control point i's coordinate c (0 = x, 1 = y).
pub fn col_q(i: usize, c: usize) -> usize {
    2 * i + c
}

/// Scatter a gradient column `ge` (∂g/∂(edge width)) into the width columns of `out` through
/// the edge's two vertex rows (edge width = mean of its vertex widths); rows by `rows`.
fn scatter_width(
    out: &mut MatMut<'_, f64>,
    rows: &[Option<usize>],
    rj: &RestJacobian,
    dofs: &[usize],
    edge: [usize; 2],
    ge: &[f64],
    first_col: usize,
) {
    for &v in &edge {
        rj.for_each_weight(v, |i, w| {
            let col = first_col + i;
            for (a, &d) in dofs.iter().enumerate() {
                if let Some(r) = rows[d] {
                    out[(r, col)] += 0.5 * w * ge[a];
                }
            }
        });
    }
}

/// ∂g/∂p (n_dofs × 4Q, dense) at the base point `st` of `model` built from design `d` with
/// rest layout `layout` and rod-vertex widths `wn`, `wb`, added into `out`: DOF d goes to row
/// `rows[d]` (None: skipped, e.g. a fixed DOF). `pattern` caches the block pattern of ∂g/∂x̄
/// for the topology (built when None).
#[allow(clippy::too_many_arguments)]
pub fn add_force_parameter_derivative(
    model: &Model,
    st: &State,
    d: &Design,
    layout: &[[f64; 2]],
    wn: &[f64],
    wb: &[f64],
    rj: &RestJacobian,
    pattern: &mut Option<RestForcePattern>,
    rows: &[Option<usize>],
    mut out: MatMut<'_, f64>,
) {
    let nq = d.control_points.len();
    assert_eq!(out.ncols(), 4 * nq);
    let mut sink = RestForce::new(pattern.as_ref());
    let (ey, nu) = (d.rod_material.young, d.rod_material.poisson);
    let (col_wn, col_wb) = (2 * nq, 3 * nq);
    // Per rod edge: its section derivatives (∂/∂wn, ∂/∂wb).
    let dsec: Vec<(Section, Section)> = model
        .edge_v
        .iter()
        .map(|&[a, b]| {
            Section::width_derivatives(ey, nu, 0.5 * (wn[a] + wn[b]), 0.5 * (wb[a] + wb[b]))
        })
        .collect();

    // The rest blocks of every term (`Term::rest_block`), in element order.
    let stretch_s = d.membrane.as_ref().map(|m| m.stretch).unwrap_or(1.0);
    model.visit_terms(&mut RestBlocks {
        st,
        layout,
        s: stretch_s,
        sink: &mut |dofs: &[usize], v: &[usize], m: &[f64], f: f64| sink.add(dofs, v, m, f),
        only_stretch_scaled: false,
    });
    // The width (stiffness) derivatives of every term (`Term::stiffness_block`).
    model.visit_terms(&mut StiffnessBlocks {
        st,
        dsec: &dsec,
        sink: &mut |dofs: &[usize], edge: [usize; 2], ge: &[f64], axis: usize| {
            let first_col = [col_wn, col_wb][axis];
            scatter_width(&mut out, rows, rj, dofs, edge, ge, first_col);
        },
    });

    let sizes = (model.n_vertices, model.n_edges, model.n_junctions);
    let mut store = None;
    sink.finish(
        sizes,
        &mut store,
        rj.dense_row_major(),
        nq,
        rows,
        out.as_mut(),
    );
    if store.is_some() {
        *pattern = store;
    }
}

/// ∂g/∂p for every DOF as a new n_dofs × 4Q matrix (tests and tools).
#[allow(clippy::too_many_arguments)]
pub fn force_parameter_derivative(
    model: &Model,
    st: &State,
    d: &Design,
    layout: &[[f64; 2]],
    wn: &[f64],
    wb: &[f64],
    rj: &RestJacobian,
    pattern: &mut Option<RestForcePattern>,
) -> Mat<f64> {
    let nd = model.n_dofs();
    let rows: Vec<Option<usize>> = (0..nd).map(Some).collect();
    let mut out = Mat::<f64>::zeros(nd, 4 * d.control_points.len());
    add_force_parameter_derivative(
        model,
        st,
        d,
        layout,
        wn,
        wb,
        rj,
        pattern,
        &rows,
        out.as_mut(),
    );
    out
}

/// ∂g/∂s, the force derivative with respect to the StVK pre-stretch s (n_dofs; zero for rods,
/// `tension` films and rod-only scenes). The fabric's rest is r̄ = x̄/s, so with the elements'
/// rest derivatives ∂g/∂r̄ (the same as in `add_force_parameter_derivative`):
/// ∂g/∂s = Σ_v ∂g/∂r̄_v · ∂r̄_v/∂s = −(1/s) Σ_v ∂g/∂r̄_v · r̄_v (CSTs and hinges).
pub fn force_stretch_derivative(
    model: &Model,
    st: &State,
    d: &Design,
    layout: &[[f64; 2]],
) -> Vec<f64> {
    let mut out = vec![0.0; model.n_dofs()];
    let Some(s) = d.membrane.as_ref().map(|m| m.stretch) else {
        return out;
    };
    let r = |v: usize| Vector2::new(layout[v][0], layout[v][1]) / s;
    // out[dofs] += −(1/s) M · (r̄ of the element's vertices, stacked (x, y) per vertex).
    let mut add = |dofs: &[usize], verts: &[usize], m: &[f64]| {
        let nr = dofs.len();
        for (k, &v) in verts.iter().enumerate() {
            let rv = r(v);
            for (c, rc) in [rv.x, rv.y].into_iter().enumerate() {
                let col = &m[(2 * k + c) * nr..(2 * k + c + 1) * nr];
                for (i, &dof) in dofs.iter().enumerate() {
                    out[dof] -= col[i] * rc / s;
                }
            }
        }
    };
    if matches!(model.fabric, Fabric::Stvk { .. }) {
        model.visit_fabric_terms(&mut RestBlocks {
            st,
            layout,
            s,
            sink: &mut |dofs: &[usize], v: &[usize], m: &[f64], _: f64| add(dofs, v, m),
            only_stretch_scaled: true,
        });
    }
    out
}

/// Every visited term's `Term::stiffness_block` into `sink`.
struct StiffnessBlocks<'a, 'b> {
    st: &'a State,
    dsec: &'a [(Section, Section)],
    sink: &'a mut StiffnessSink<'b>,
}

impl Visitor for StiffnessBlocks<'_, '_> {
    fn visit<const N: usize, T: Term<N>>(&mut self, t: &T) {
        for i in 0..t.len() {
            t.stiffness_block(i, self.st, self.dsec, self.sink);
        }
    }
}

/// Every visited term's `Term::rest_block` into `sink` (with `only_stretch_scaled`, only the
/// terms whose rest is the layout / s).
struct RestBlocks<'a, 'b> {
    st: &'a State,
    layout: &'a [[f64; 2]],
    s: f64,
    sink: &'a mut RestSink<'b>,
    only_stretch_scaled: bool,
}

impl Visitor for RestBlocks<'_, '_> {
    fn visit<const N: usize, T: Term<N>>(&mut self, t: &T) {
        if self.only_stretch_scaled && !T::REST_SCALES_WITH_STRETCH {
            return;
        }
        for i in 0..t.len() {
            t.rest_block(i, self.st, self.layout, self.s, self.sink);
        }
    }
}
