//! Stretch increase with width compensation (paper §5.1): the derivatives and the bounded
//! fit; the compensation itself is `crate::inverse::stretch::first_order`.
//!
//! Raising the pre-stretch s tightens sagging fabric but also pulls the rods harder and
//! changes the shape. To first order the deployed positions move by
//! Δx ≈ x_s Δs + S_w Δw, with x_s = dz/ds = −K⁻¹ ∂g/∂s and S_w the width columns of the
//! sensitivity S. The compensation picks the width change that keeps the shape change
//! smallest in the least-squares sense, measured after removing rigid motions
//! (P = I − TTᵀ, T the six rigid modes of the current positions):
//!   min ‖P (x_s Δs + S_w D y)‖² + μ ‖y‖²,  Δw = D y,  w + Δw within `width_bounds`,
//! D = diag(w) (relative width changes), μ = 1e-6 · max diag(DᵀS_wᵀPS_wD) (a tiny Tikhonov term
//! for directions the shape does not see). Bounds are handled by an active set: widths that
//! would leave the bounds are fixed there and the rest re-solved, until none does.
//!
//! ∂g/∂s is exact: the fabric rest is x̄/s, so ∂g/∂s = −(1/s) Σ_v ∂g/∂r̄_v · r̄_v with the
//! elements' rest derivatives (`mixed::force_stretch_derivative`); a unit test checks it
//! against central differences of the assembled gradient.

use super::Sensitivity;
use crate::design::{Design, FabricMaterial};
use crate::error::{Error, Result};
use crate::model::system::{Model, State};
use crate::solve::newton::Solver;
use faer::Mat;
use nalgebra::{DMatrix, DVector};

/// The pre-stretch of an StVK fabric, or an error naming why the design has none.
pub(crate) fn stvk_stretch(d: &Design) -> Result<f64> {
    match &d.membrane {
        Some(m) if matches!(m.material, FabricMaterial::Stvk { .. }) => Ok(m.stretch),
        Some(_) => Err(Error::invalid_argument(
            "stretch: a `tension` film has no pre-stretch",
        )),
        None => Err(Error::invalid_argument(
            "stretch: the design has no membrane (a rod-only scene)",
        )),
    }
}

/// x_s = dz/ds at a converged, stable equilibrium (`state` of `model`, with `solver`'s
/// factorization reused or refreshed there), over all DOFs (fixed DOFs 0: the layout, hence
/// the supports and the gauge, does not depend on s). `Scene::stretch_derivative` checks the
/// equilibrium.
pub fn stretch_derivative(
    model: &Model,
    state: &State,
    design: &Design,
    layout: &[[f64; 2]],
    solver: &mut Solver,
) -> Result<Vec<f64>> {
    stvk_stretch(design)?;
    let nd = model.n_dofs();
    let g_s = super::mixed::force_stretch_derivative(model, state, design, layout);
    if !solver.ensure_factored_at(model, state) {
        return Err(Error::numerical(
            "the equilibrium's Hessian is not positive definite: dz/ds is undefined",
        ));
    }
    let nf = solver.free_dofs.len();
    let mut b = Mat::<f64>::from_fn(nf, 1, |i, _| -g_s[solver.free_dofs[i]]);
    solver.solve_free(b.as_mut())?;
    let mut xs = vec![0.0; nd];
    for (i, &d) in solver.free_dofs.iter().enumerate() {
        xs[d] = b[(i, 0)];
    }
    if xs.iter().any(|v| !v.is_finite()) {
        return Err(Error::numerical("non-finite stretch derivative"));
    }
    Ok(xs)
}

/// Remove the rigid-motion part: v − T (Tᵀ v).
pub(crate) fn project(t: &Mat<f64>, v: &mut [f64]) {
    for m in 0..t.ncols() {
        let c = t.col(m);
        let dot: f64 = (0..v.len()).map(|i| c[i] * v[i]).sum();
        for (i, x) in v.iter_mut().enumerate() {
            *x -= dot * c[i];
        }
    }
}

pub(crate) fn rms_per_vertex(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / (v.len() / 3).max(1) as f64).sqrt()
}

/// A = P S_w D over the 3V position rows, one column per width parameter (w_n then w_b): the
/// shape effect of a relative width change, rigid motion (the modes `t`) removed.
pub(crate) fn width_columns(
    sens: &Sensitivity,
    p: &[f64],
    nq: usize,
    nv: usize,
    t: &Mat<f64>,
) -> Vec<Vec<f64>> {
    (0..2 * nq)
        .map(|j| {
            let w = p[2 * nq + j];
            let mut c: Vec<f64> = (0..3 * nv).map(|i| sens.dz[(i, 2 * nq + j)] * w).collect();
            project(t, &mut c);
            c
        })
        .collect()
}

/// A solution of [`bounded_least_squares`].
pub struct BoundedFit {
    pub y: Vec<f64>,
    /// Variables held at a bound.
    pub at_bound: Vec<bool>,
    /// b + Σ_j y_j c_j.
    pub residual: Vec<f64>,
}

/// min ‖b + Σ_j y_j c_j‖² + μ‖y‖² subject to ylo ≤ y ≤ yhi, μ = `mu_rel` · max diag(CᵀC) (a
/// Tikhonov term for directions b does not see). Active set: variables that leave their
/// interval are fixed at the bound and the rest re-solved, until none leaves (at most one
/// pass per variable).
pub fn bounded_least_squares(
    cols: &[Vec<f64>],
    b: &[f64],
    mu_rel: f64,
    ylo: &[f64],
    yhi: &[f64],
) -> Result<BoundedFit> {
    let nw = cols.len();
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let n = DMatrix::<f64>::from_fn(nw, nw, |i, j| dot(&cols[i], &cols[j]));
    let r = DVector::<f64>::from_fn(nw, |i, _| dot(&cols[i], b));
    let mu = mu_rel * (0..nw).map(|i| n[(i, i)]).fold(0.0, f64::max).max(1e-300);
    let mut y = vec![0.0; nw];
    let mut fixed = vec![false; nw];
    for _ in 0..=nw {
        let free: Vec<usize> = (0..nw).filter(|&j| !fixed[j]).collect();
        let mut a = DMatrix::<f64>::zeros(free.len(), free.len());
        let mut rhs = DVector::<f64>::zeros(free.len());
        for (k, &i) in free.iter().enumerate() {
            rhs[k] = -r[i]
                - (0..nw)
                    .filter(|&j| fixed[j])
                    .map(|j| n[(i, j)] * y[j])
                    .sum::<f64>();
            for (l, &j) in free.iter().enumerate() {
                a[(k, l)] = n[(i, j)] + if k == l { mu } else { 0.0 };
            }
        }
        let sol = a
            .cholesky()
            .ok_or_else(|| Error::numerical("width compensation: singular normal equations"))?
            .solve(&rhs);
        let mut newly = false;
        for (k, &j) in free.iter().enumerate() {
            y[j] = sol[k];
            if y[j] < ylo[j] || y[j] > yhi[j] {
                y[j] = y[j].clamp(ylo[j], yhi[j]);
                fixed[j] = true;
                newly = true;
            }
        }
        if !newly {
            break;
        }
    }
    let mut residual = b.to_vec();
    for (j, c) in cols.iter().enumerate() {
        for (e, v) in residual.iter_mut().zip(c) {
            *e += v * y[j];
        }
    }
    Ok(BoundedFit {
        y,
        at_bound: fixed,
        residual,
    })
}

#[cfg(test)]
mod tests {
    use crate::design::{edit, from_json};
    use crate::model::system::Model;
    use crate::scene::{rod_widths, Scene};

    #[test]
    fn stretch_force_derivative_matches_central_differences() {
        // At a non-equilibrium, non-planar state (the flat layout lifted by a bump) so that
        // membrane and hinge terms all contribute; h = 1e-5 s: truncation ~1e-10 relative.
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/designs/disk-cross.json"
        ))
        .unwrap();
        let d = from_json(&text).unwrap();
        let mut sc = Scene::new(&d).unwrap();
        let mut z = sc.state.z.clone();
        for v in 0..sc.positions.len() {
            let p = sc.layout[v];
            z[3 * v + 2] = 10.0 * (-(p[0] * p[0] + p[1] * p[1]) / 1800.0).exp() + 0.01 * p[0];
        }
        sc.state = sc.model.accept(&sc.state, &z);
        let exact = super::super::mixed::force_stretch_derivative(
            &sc.model, &sc.state, &sc.design, &sc.layout,
        );
        let s = d.membrane.as_ref().unwrap().stretch;
        let h = 1e-5 * s;
        let (wn, wb) = rod_widths(&d, &sc.sampling);
        let tris = sc.triangles().to_vec();
        let nd = sc.model.n_dofs();
        let mut fd = vec![0.0; nd];
        for (sign, ss) in [(1.0, s + h), (-1.0, s - h)] {
            let e = edit::set_stretch(&d, ss).unwrap();
            let m = Model::new(&e, &sc.network, &sc.layout, &tris, &wn, &wb).unwrap();
            let (mut g, mut gabs) = (vec![0.0; nd], vec![0.0; nd]);
            m.assemble(&sc.state, &mut g, &mut gabs, None);
            for (a, b) in fd.iter_mut().zip(&g) {
                *a += sign * b / (2.0 * h);
            }
        }
        let scale = exact.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let err = exact
            .iter()
            .zip(&fd)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        println!("∂g/∂s: max {scale:.3e}, error {err:.3e}");
        assert!(scale > 0.0);
        assert!(
            err <= 1e-6 * scale,
            "∂g/∂s error {:.3e} of {scale:.3e}",
            err
        );
    }
}
