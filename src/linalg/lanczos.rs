//! Largest eigenpair of an operator that is self-adjoint in a diagonal inner product
//! ⟨a, b⟩_D = Σ aᵢ dᵢ bᵢ, by the Lanczos process with full reorthogonalization.
//!
//! Used for the shift-and-invert operator (H + μD)⁻¹D of the Newton solver's saddle escape:
//! its largest eigenvalue θ = 1/(λ_min + μ) belongs to the most negative curvature of
//! H v = λ D v. Power iteration converges like (θ₂/θ₁)ᵏ, slowly when negative eigenvalues
//! cluster; Lanczos extracts the Ritz pair from the whole Krylov space (one operator
//! application per step, like a power sweep) and converges much faster there.

use nalgebra::{DMatrix, SymmetricEigen};

/// Outcome of `largest`.
#[derive(Clone, Debug)]
pub struct Ritz {
    /// Ritz vector, unit D-norm.
    pub vector: Vec<f64>,
    /// Ritz value (estimate of the largest eigenvalue).
    pub theta: f64,
    /// Operator applications used.
    pub steps: usize,
    /// Residual norm ‖Op y − θ y‖_D of the Ritz pair (|β_m s_m|).
    pub residual: f64,
}

fn dot(a: &[f64], b: &[f64], d: &[f64]) -> f64 {
    a.iter().zip(b).zip(d).map(|((x, y), w)| x * w * y).sum()
}

/// Largest eigenpair of `apply` (out = Op v, self-adjoint in ⟨·,·⟩_D, `d` > 0) from `start`:
/// stops when the Ritz residual is ≤ `tol`·|θ| (after at least 2 steps), at `max_steps`, or
/// when the Krylov space is invariant. `basis` is reused storage.
pub fn largest(
    apply: &mut dyn FnMut(&[f64], &mut [f64]),
    d: &[f64],
    start: &[f64],
    max_steps: usize,
    tol: f64,
    basis: &mut Vec<Vec<f64>>,
) -> Ritz {
    let n = start.len();
    let max_steps = max_steps.max(1);
    while basis.len() < max_steps + 1 {
        basis.push(vec![0.0; n]);
    }
    let n0 = dot(start, start, d).sqrt();
    for (q, s) in basis[0].iter_mut().zip(start) {
        *q = s / n0;
    }
    let (mut alpha, mut beta): (Vec<f64>, Vec<f64>) = (Vec::new(), Vec::new());
    let mut w = vec![0.0; n];
    let mut best = (f64::NAN, Vec::new(), f64::INFINITY);
    let mut steps = 0;
    for j in 0..max_steps {
        apply(&basis[j], &mut w);
        steps += 1;
        let a = dot(&w, &basis[j], d);
        alpha.push(a);
        // Full reorthogonalization, twice (classical Gram–Schmidt is not enough alone).
        for _ in 0..2 {
            for q in &basis[..=j] {
                let c = dot(&w, q, d);
                for (x, y) in w.iter_mut().zip(q) {
                    *x -= c * y;
                }
            }
        }
        let b = dot(&w, &w, d).sqrt();
        // Ritz pair of the tridiagonal T_{j+1}.
        let m = j + 1;
        let t = DMatrix::from_fn(m, m, |r, c| {
            if r == c {
                alpha[r]
            } else if r + 1 == c {
                beta[r]
            } else if c + 1 == r {
                beta[c]
            } else {
                0.0
            }
        });
        let eig = SymmetricEigen::new(t);
        let k = (0..m)
            .max_by(|&x, &y| eig.eigenvalues[x].total_cmp(&eig.eigenvalues[y]))
            .unwrap_or(0);
        let theta = eig.eigenvalues[k];
        let s: Vec<f64> = (0..m).map(|r| eig.eigenvectors[(r, k)]).collect();
        let residual = (b * s[m - 1]).abs();
        best = (theta, s, residual);
        let invariant = !(b > 1e-14 * theta.abs().max(1e-300)) || !b.is_finite();
        if (m >= 2 && residual <= tol * theta.abs()) || invariant || m == max_steps {
            break;
        }
        beta.push(b);
        for (q, x) in basis[j + 1].iter_mut().zip(&w) {
            *q = x / b;
        }
    }
    let (theta, s, residual) = best;
    let mut y = vec![0.0; n];
    for (c, q) in s.iter().zip(basis.iter()) {
        for (a, b) in y.iter_mut().zip(q) {
            *a += c * b;
        }
    }
    let ny = dot(&y, &y, d).sqrt();
    y.iter_mut().for_each(|a| *a /= ny);
    Ritz {
        vector: y,
        theta,
        steps,
        residual,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Op = D⁻¹ A with A symmetric (self-adjoint in ⟨·,·⟩_D): a 1-D Laplacian-like A with a
    /// clustered top of the spectrum, compared with a dense generalized eigensolve.
    #[test]
    fn matches_the_dense_generalized_eigenpair() {
        let n = 60;
        let d: Vec<f64> = (0..n)
            .map(|i| 1.0 + 0.5 * ((i as f64) * 0.37).sin())
            .collect();
        let a = DMatrix::from_fn(n, n, |r, c| {
            if r == c {
                2.0 + 0.01 * r as f64
            } else if r.abs_diff(c) == 1 {
                -1.0
            } else {
                0.0
            }
        });
        // Reference: eigenpairs of D^{-1/2} A D^{-1/2}.
        let s = DMatrix::from_fn(n, n, |r, c| a[(r, c)] / (d[r] * d[c]).sqrt());
        let eig = SymmetricEigen::new(s);
        let k = (0..n)
            .max_by(|&x, &y| eig.eigenvalues[x].total_cmp(&eig.eigenvalues[y]))
            .unwrap();
        let theta_ref = eig.eigenvalues[k];
        let y_ref: Vec<f64> = (0..n)
            .map(|r| eig.eigenvectors[(r, k)] / d[r].sqrt())
            .collect();
        let mut apply = |v: &[f64], out: &mut [f64]| {
            for r in 0..n {
                out[r] = (0..n).map(|c| a[(r, c)] * v[c]).sum::<f64>() / d[r];
            }
        };
        let start: Vec<f64> = (0..n)
            .map(|i| 1.0 + 0.25 * (i as f64 * 0.75).sin())
            .collect();
        let mut basis = Vec::new();
        let r = largest(&mut apply, &d, &start, n, 1e-10, &mut basis);
        assert!(
            (r.theta - theta_ref).abs() <= 1e-10 * theta_ref,
            "{} vs {theta_ref}",
            r.theta
        );
        // Same direction to the accuracy the residual bound allows (gap ≥ 1e-3 here).
        let c = dot(&r.vector, &y_ref, &d) / dot(&y_ref, &y_ref, &d).sqrt();
        assert!(1.0 - c.abs() <= 1e-8, "cos {c}");
        assert!(r.steps < n);
    }
}
