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
use crate::model::fabric_hinge as hinge;
use crate::model::fabric_stvk as stvk;
use crate::model::junction;
use crate::model::materials::Section;
use crate::model::rod_bend_twist as bt;
use crate::model::rod_stretch as stretch;
use crate::model::system::{Fabric, Model, State};
use crate::model::terms::vertex_dofs;
use faer::{Mat, MatMut};
use nalgebra::{Vector2, Vector3};

/// Parameter column of control point i's coordinate c (0 = x, 1 = y).
pub fn col_q(i: usize, c: usize) -> usize {
    2 * i + c
}

fn v3(z: &[f64], v: usize) -> Vector3<f64> {
    Vector3::new(z[3 * v], z[3 * v + 1], z[3 * v + 2])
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
    let z = &st.z;
    let l2 = |v: usize| Vector2::new(layout[v][0], layout[v][1]);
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

    for (k, s) in model.stretch.iter().enumerate() {
        let (x0, x1) = (v3(z, s.v[0]), v3(z, s.v[1]));
        let dofs: [usize; 6] = vertex_dofs(&s.v);
        let m = stretch::d_gradient_d_rest(&s.p, &x0, &x1, &l2(s.v[0]), &l2(s.v[1]));
        sink.add(&dofs, &s.v, m.as_slice(), 1.0);
        let gk = stretch::d_gradient_d_ks(&s.p, &x0, &x1);
        let (dn, db) = dsec[k];
        scatter_width(
            &mut out,
            rows,
            rj,
            &dofs,
            s.v,
            (gk * dn.ea).as_slice(),
            col_wn,
        );
        scatter_width(
            &mut out,
            rows,
            rj,
            &dofs,
            s.v,
            (gk * db.ea).as_slice(),
            col_wb,
        );
    }

    for (i, s) in model.stencils.iter().enumerate() {
        let q = model.stencil_q(z, s);
        let f = model.stencil_frames(st, i);
        let dofs = model.stencil_dofs(s);
        let m = bt::d_gradient_d_rest(
            &q,
            &f,
            s.rest.bend,
            s.rest.beta,
            &l2(s.v[0]),
            &l2(s.v[1]),
            &l2(s.v[2]),
        );
        sink.add(&dofs, &s.v, m.as_slice(), 1.0);
        let c = bt::d_gradient_d_stiffness(&q, &f, &s.rest);
        for (j, &e) in s.e.iter().enumerate() {
            let (dn, db) = dsec[e];
            for (ds, col) in [(dn, col_wn), (db, col_wb)] {
                // β = ½ (GJ₀ + GJ₁).
                let ge = c.column(2 * j) * ds.bend[0]
                    + c.column(2 * j + 1) * ds.bend[1]
                    + c.column(4) * (0.5 * ds.gj);
                scatter_width(
                    &mut out,
                    rows,
                    rj,
                    &dofs,
                    model.edge_v[e],
                    ge.as_slice(),
                    col,
                );
            }
        }
    }

    for (i, a) in model.attachments.iter().enumerate() {
        let y = model.attach_y(z, a);
        let dofs = model.attach_dofs(a);
        let e_bar = l2(a.xb) - l2(a.xa);
        let m = junction::d_gradient_d_rest_edge(&y, &a.att, &st.att[i], &e_bar);
        // ē = x̄_b − x̄_a: columns for x̄_a are −M, for x̄_b +M.
        let mut m4 = nalgebra::SMatrix::<f64, 10, 4>::zeros();
        m4.fixed_columns_mut::<2>(0).copy_from(&(-m));
        m4.fixed_columns_mut::<2>(2).copy_from(&m);
        sink.add(&dofs, &[a.xa, a.xb], m4.as_slice(), 1.0);
        let c = junction::d_gradient_d_stiffness(&y, &a.att, &st.att[i]);
        let (dn, db) = dsec[a.edge];
        for (ds, col) in [(dn, col_wn), (db, col_wb)] {
            // The virtual and the real edge both carry the end edge's section.
            let ge = (c.column(0) + c.column(2)) * ds.bend[0]
                + (c.column(1) + c.column(3)) * ds.bend[1]
                + c.column(4) * ds.gj;
            scatter_width(
                &mut out,
                rows,
                rj,
                &dofs,
                model.edge_v[a.edge],
                ge.as_slice(),
                col,
            );
        }
    }

    let stretch_s = d.membrane.as_ref().map(|m| m.stretch).unwrap_or(1.0);
    match &model.fabric {
        Fabric::None => {}
        Fabric::Stvk {
            mat,
            thickness,
            csts,
        } => {
            cst_rest_blocks(
                csts,
                mat,
                *thickness,
                z,
                layout,
                stretch_s,
                &mut |d, v, m| sink.add(d, v, m, 1.0 / stretch_s),
            );
        }
        Fabric::Tension { films, reg, .. } => {
            // σ·area has no rest state; the regularization's rest is the layout.
            for c in films {
                let m = stvk::d_gradient_d_rest(
                    &v3(z, c.v[0]),
                    &v3(z, c.v[1]),
                    &v3(z, c.v[2]),
                    &l2(c.v[0]),
                    &l2(c.v[1]),
                    &l2(c.v[2]),
                    reg,
                    1.0,
                );
                sink.add(&vertex_dofs::<3, 9>(&c.v), &c.v, m.as_slice(), 1.0);
            }
        }
    }
    hinge_rest_blocks(model, z, layout, stretch_s, &mut |d, v, m| {
        sink.add(d, v, m, 1.0 / stretch_s)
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
    let z = &st.z;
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
    if let Fabric::Stvk {
        mat,
        thickness,
        csts,
    } = &model.fabric
    {
        cst_rest_blocks(csts, mat, *thickness, z, layout, s, &mut add);
        hinge_rest_blocks(model, z, layout, s, &mut add);
    }
    out
}

/// Receives one element's rest-derivative block: (DOFs, rest vertices, ∂g/∂r̄ column-major).
type BlockSink<'a> = dyn FnMut(&[usize], &[usize], &[f64]) + 'a;

/// `f(dofs, rest vertices, ∂g/∂r̄)` for every StVK CST, rest r̄ = x̄ / s (paper §4.3).
fn cst_rest_blocks(
    csts: &[crate::model::system::CstEl],
    mat: &stvk::PlaneStress,
    thickness: f64,
    z: &[f64],
    layout: &[[f64; 2]],
    s: f64,
    f: &mut BlockSink<'_>,
) {
    let r = |v: usize| Vector2::new(layout[v][0], layout[v][1]) / s;
    for c in csts {
        let m = stvk::d_gradient_d_rest(
            &v3(z, c.v[0]),
            &v3(z, c.v[1]),
            &v3(z, c.v[2]),
            &r(c.v[0]),
            &r(c.v[1]),
            &r(c.v[2]),
            mat,
            thickness,
        );
        f(&vertex_dofs::<3, 9>(&c.v), &c.v, m.as_slice());
    }
}

/// `f(dofs, rest vertices, ∂g/∂r̄)` for every fabric hinge, rest r̄ = x̄ / s.
fn hinge_rest_blocks(model: &Model, z: &[f64], layout: &[[f64; 2]], s: f64, f: &mut BlockSink<'_>) {
    let r = |v: usize| Vector2::new(layout[v][0], layout[v][1]) / s;
    for h in &model.hinges {
        let x = [v3(z, h.v[0]), v3(z, h.v[1]), v3(z, h.v[2]), v3(z, h.v[3])];
        let m = hinge::d_gradient_d_rest(
            &x[0],
            &x[1],
            &x[2],
            &x[3],
            &r(h.v[0]),
            &r(h.v[1]),
            &r(h.v[2]),
            &r(h.v[3]),
            model.hinge_k,
        );
        f(&vertex_dofs::<4, 12>(&h.v), &h.v, m.as_slice());
    }
}
