//! The Hessian coupling of free DOFs to prescribed DOFs that move with the parameters
//! (anchored vertices follow their layout targets, gauge vertices follow the push-forward of
//! their rest change): out += K[:, c] · S[c, :], visiting only the elements that touch a moving
//! prescribed DOF.

use crate::model::system::{Fabric, Model, State};
use crate::model::{fabric_hinge as hinge, fabric_stvk as stvk, fabric_tension as tension};
use crate::model::{junction, rod_bend_twist as bt, rod_stretch as stretch};
use faer::Mat;
use nalgebra::Vector3;

fn v3(z: &[f64], v: usize) -> Vector3<f64> {
    Vector3::new(z[3 * v], z[3 * v + 1], z[3 * v + 2])
}

fn tri_dofs(t: &[usize]) -> Vec<usize> {
    t.iter()
        .flat_map(|&v| [3 * v, 3 * v + 1, 3 * v + 2])
        .collect()
}

/// Add K_e[:, moving] · s[moving, :] of one element (k×k column-major `he`) to `out` (row of
/// DOF d: `rows[d]`).
fn apply(
    out: &mut Mat<f64>,
    rows: &[Option<usize>],
    dofs: &[usize],
    he: &[f64],
    moving: &[bool],
    s: &Mat<f64>,
) {
    let k = dofs.len();
    for (b, &db) in dofs.iter().enumerate() {
        if !moving[db] {
            continue;
        }
        for col in 0..s.ncols() {
            let sv = s[(db, col)];
            if sv == 0.0 {
                continue;
            }
            for (a, &da) in dofs.iter().enumerate() {
                if let Some(r) = rows[da] {
                    out[(r, col)] += he[a + k * b] * sv;
                }
            }
        }
    }
}

/// out += K[:, c] S[c, :] for the DOFs flagged in `moving` (rows of `s` elsewhere ignored);
/// DOF d's row in `out` is `rows[d]` (None: skipped).
pub fn add_prescribed_coupling(
    model: &Model,
    st: &State,
    moving: &[bool],
    s: &Mat<f64>,
    rows: &[Option<usize>],
    out: &mut Mat<f64>,
) {
    let z = &st.z;
    let touches = |dofs: &[usize]| dofs.iter().any(|&d| moving[d]);
    for e in &model.stretch {
        let (a, b) = (3 * e.v[0], 3 * e.v[1]);
        let dofs = [a, a + 1, a + 2, b, b + 1, b + 2];
        if touches(&dofs) {
            let h = stretch::hessian(&e.p, &v3(z, e.v[0]), &v3(z, e.v[1]));
            apply(out, rows, &dofs, h.as_slice(), moving, s);
        }
    }
    for (i, e) in model.stencils.iter().enumerate() {
        let dofs = model.stencil_dofs(e);
        if touches(&dofs) {
            let h = bt::hessian(
                &model.stencil_q(z, e),
                &model.stencil_frames(st, i),
                &e.rest,
            );
            apply(out, rows, &dofs, h.as_slice(), moving, s);
        }
    }
    for (i, a) in model.attachments.iter().enumerate() {
        let dofs = model.attach_dofs(a);
        if touches(&dofs) {
            let h = junction::hessian(&model.attach_y(z, a), &a.att, &st.att[i]);
            apply(out, rows, &dofs, h.as_slice(), moving, s);
        }
    }
    match &model.fabric {
        Fabric::None => {}
        Fabric::Stvk {
            mat,
            thickness,
            csts,
        } => {
            for c in csts {
                let dofs = tri_dofs(&c.v);
                if touches(&dofs) {
                    let (x0, x1, x2) = (v3(z, c.v[0]), v3(z, c.v[1]), v3(z, c.v[2]));
                    let h = stvk::hessian(&x0, &x1, &x2, &c.rest, mat, *thickness);
                    apply(out, rows, &dofs, h.as_slice(), moving, s);
                }
            }
        }
        Fabric::Tension { sigma, films, reg } => {
            for c in films {
                let dofs = tri_dofs(&c.v);
                if touches(&dofs) {
                    let (x0, x1, x2) = (v3(z, c.v[0]), v3(z, c.v[1]), v3(z, c.v[2]));
                    let h = tension::hessian(&x0, &x1, &x2, *sigma)
                        + stvk::hessian(&x0, &x1, &x2, &c.rest, reg, 1.0);
                    apply(out, rows, &dofs, h.as_slice(), moving, s);
                }
            }
        }
    }
    for hg in &model.hinges {
        let dofs = tri_dofs(&hg.v);
        if touches(&dofs) {
            let x: Vec<Vector3<f64>> = hg.v.iter().map(|&v| v3(z, v)).collect();
            let h = hinge::hessian(&x[0], &x[1], &x[2], &x[3], &hg.rest, model.hinge_k);
            apply(out, rows, &dofs, h.as_slice(), moving, s);
        }
    }
}
