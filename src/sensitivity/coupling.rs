//! The Hessian coupling of free DOFs to prescribed DOFs that move with the parameters
//! (anchored vertices follow their layout targets, gauge vertices follow the push-forward of
//! their rest change): out += K[:, c] · S[c, :], visiting only the elements that touch a moving
//! prescribed DOF.

use crate::model::system::{Model, State};
use crate::model::terms::{Term, Visitor};
use faer::Mat;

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
    struct Coupling<'a> {
        st: &'a State,
        moving: &'a [bool],
        s: &'a Mat<f64>,
        rows: &'a [Option<usize>],
        out: &'a mut Mat<f64>,
    }
    impl Visitor for Coupling<'_> {
        fn visit<const N: usize, T: Term<N>>(&mut self, t: &T) {
            for i in 0..t.len() {
                let dofs = t.dofs(i);
                if dofs.iter().any(|&d| self.moving[d]) {
                    let h = t.hessian(i, self.st);
                    apply(
                        self.out,
                        self.rows,
                        &dofs,
                        h.as_slice(),
                        self.moving,
                        self.s,
                    );
                }
            }
        }
    }
    model.visit_terms(&mut Coupling {
        st,
        moving,
        s,
        rows,
        out,
    });
}
