//! Projection of a symmetric element Hessian onto the positive semidefinite cone:
//! `P = V max(Λ, 0) Vᵀ` for `H = V Λ Vᵀ` — the nearest PSD matrix in the Frobenius norm
//! (Higham 1988). Summed over elements it gives a PSD global Hessian whose soft modes keep
//! their own curvature, which is what the Newton solver needs where a diagonal shift would
//! have to be so large that it freezes them (`NewtonSettings::projected_step_mu`).

use nalgebra::{DMatrix, SMatrix};

/// Write the PSD projection of the k×k column-major matrix `h` (symmetrized first) into
/// `out[..k*k]`. Fixed-size eigensolvers for the element sizes of the model (6, 9, 10, 11,
/// 12), a dynamic one otherwise.
pub fn project_psd(k: usize, h: &[f64], out: &mut [f64]) {
    match k {
        6 => fixed6(h, out),
        9 => fixed9(h, out),
        10 => fixed10(h, out),
        11 => fixed11(h, out),
        12 => fixed12(h, out),
        _ => {
            let m = DMatrix::from_column_slice(k, k, &h[..k * k]);
            let m = (&m + m.transpose()) * 0.5;
            let eig = m.symmetric_eigen();
            let lam = eig.eigenvalues.map(|l| l.max(0.0));
            let p = &eig.eigenvectors * DMatrix::from_diagonal(&lam) * eig.eigenvectors.transpose();
            out[..k * k].copy_from_slice(p.as_slice());
        }
    }
}

/// Fixed-size projection (nalgebra's eigensolver needs concrete dimensions, hence a macro).
macro_rules! fixed_projection {
    ($name:ident, $n:literal) => {
        fn $name(h: &[f64], out: &mut [f64]) {
            let m = SMatrix::<f64, $n, $n>::from_column_slice(&h[..$n * $n]);
            let m = (m + m.transpose()) * 0.5;
            let eig = m.symmetric_eigen();
            let mut p = SMatrix::<f64, $n, $n>::zeros();
            for (i, &l) in eig.eigenvalues.iter().enumerate() {
                if l > 0.0 {
                    let v = eig.eigenvectors.column(i);
                    p += v * v.transpose() * l;
                }
            }
            out[..$n * $n].copy_from_slice(p.as_slice());
        }
    };
}
fixed_projection!(fixed6, 6);
fixed_projection!(fixed9, 9);
fixed_projection!(fixed10, 10);
fixed_projection!(fixed11, 11);
fixed_projection!(fixed12, 12);

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic symmetric test matrix with eigenvalues of both signs.
    fn sym(k: usize, seed: f64) -> Vec<f64> {
        let mut a = vec![0.0; k * k];
        for c in 0..k {
            for r in 0..=c {
                let v = ((r * 31 + c * 17) as f64 * 0.618 + seed).sin();
                a[c * k + r] = v;
                a[r * k + c] = v;
            }
        }
        a
    }

    fn eigen_min(k: usize, a: &[f64]) -> f64 {
        DMatrix::from_column_slice(k, k, a)
            .symmetric_eigen()
            .eigenvalues
            .min()
    }

    #[test]
    fn projection_is_the_nearest_psd_matrix() {
        // Characterization of the Frobenius-nearest PSD matrix P of A: P ⪰ 0, P − A ⪰ 0 and
        // P(P − A) = 0 (complementarity), checked independently of the eigen path used.
        for k in [3, 6, 9, 10, 11, 12] {
            let a = sym(k, 0.3 * k as f64);
            assert!(eigen_min(k, &a) < -0.1, "test matrix must be indefinite");
            let mut p = vec![0.0; k * k];
            project_psd(k, &a, &mut p);
            let scale = a.iter().map(|v| v.abs()).fold(0.0, f64::max);
            let d: Vec<f64> = p.iter().zip(&a).map(|(x, y)| x - y).collect();
            assert!(eigen_min(k, &p) >= -1e-12 * scale, "k={k}: P not PSD");
            assert!(eigen_min(k, &d) >= -1e-12 * scale, "k={k}: P − A not PSD");
            let pm = DMatrix::from_column_slice(k, k, &p);
            let dm = DMatrix::from_column_slice(k, k, &d);
            let c = (&pm * &dm).abs().max();
            assert!(
                c <= 1e-12 * scale * scale * k as f64,
                "k={k}: P(P − A) = {c:e}"
            );
        }
    }

    #[test]
    fn a_psd_matrix_is_left_unchanged() {
        for k in [6, 9, 12] {
            let b = DMatrix::from_column_slice(k, k, &sym(k, 1.0));
            let a = &b * b.transpose(); // PSD
            let mut p = vec![0.0; k * k];
            project_psd(k, a.as_slice(), &mut p);
            let scale = a.abs().max();
            for (x, y) in p.iter().zip(a.as_slice()) {
                assert!((x - y).abs() <= 1e-12 * scale, "k={k}: {x} vs {y}");
            }
        }
    }
}
