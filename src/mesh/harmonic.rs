//! Harmonic rest interpolation (docs/DESIGN.md §4): interior fabric vertices follow the rod
//! vertices through m̄ = −L_m⁻¹ L_r r̄, with L the cotangent Laplacian of the initial mesh
//! (constant until remeshing). L is the P1 finite-element stiffness matrix, so L_m is SPD
//! whenever every interior component touches a rod vertex (always: the fabric is bounded by rods).
//! For a planar mesh the cotangent Laplacian annihilates the coordinate functions, so at the
//! initial parameters this reproduces the mesh exactly.

use super::FabricMesh;
use crate::error::{Error, Result};
use crate::linalg::cholesky::SparseCholesky;
use faer::sparse::{SparseColMat, Triplet};
use faer::Par;

/// The constant linear map from rod-vertex layout positions to interior-vertex positions.
pub struct Harmonic {
    n_rod: usize,
    n_int: usize,
    /// L_r as (interior row, rod column, weight) entries.
    coupling: Vec<(usize, usize, f64)>,
    chol: Option<SparseCholesky>,
}

/// ½ cot of the angle at corner a of triangle (a, b, c).
fn half_cot(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    let u = [b[0] - a[0], b[1] - a[1]];
    let v = [c[0] - a[0], c[1] - a[1]];
    0.5 * (u[0] * v[0] + u[1] * v[1]) / (u[0] * v[1] - u[1] * v[0]).abs()
}

impl Harmonic {
    pub fn new(mesh: &FabricMesh) -> Result<Self> {
        let n_rod = mesh.n_rod;
        let n = mesh.vertex_count();
        let n_int = n - n_rod;
        let mut lm = Vec::new();
        let mut coupling = Vec::new();
        let p = &mesh.layout;
        for t in &mesh.triangles {
            for k in 0..3 {
                let (a, i, j) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
                let w = half_cot(p[a], p[i], p[j]);
                // Edge (i, j): L_ij −= w, L_ii += w, L_jj += w.
                for (r, c) in [(i, j), (j, i)] {
                    if r >= n_rod {
                        lm.push(Triplet::new(r - n_rod, r - n_rod, w));
                        if c >= n_rod {
                            if r > c {
                                lm.push(Triplet::new(r - n_rod, c - n_rod, -w));
                            }
                        } else {
                            coupling.push((r - n_rod, c, -w));
                        }
                    }
                }
            }
        }
        let chol = if n_int > 0 {
            let a = SparseColMat::<usize, f64>::try_new_from_triplets(n_int, n_int, &lm)
                .map_err(|e| Error::numerical(format!("harmonic Laplacian assembly: {e:?}")))?;
            let mut c = SparseCholesky::analyze(a.symbolic(), Par::Seq)?;
            if !c.factorize(&a) {
                return Err(Error::numerical(
                    "harmonic Laplacian is not positive definite (a fabric region touches no rod)",
                ));
            }
            Some(c)
        } else {
            None
        };
        Ok(Harmonic {
            n_rod,
            n_int,
            coupling,
            chol,
        })
    }

    /// Interior positions from rod-vertex positions (2D), m̄ = −L_m⁻¹ L_r r̄.
    pub fn interpolate(&mut self, rod: &[[f64; 2]]) -> Result<Vec<[f64; 2]>> {
        assert_eq!(rod.len(), self.n_rod);
        let Some(chol) = self.chol.as_mut() else {
            return Ok(Vec::new());
        };
        let n = self.n_int;
        let mut b = vec![0.0; 2 * n];
        for &(r, c, w) in &self.coupling {
            b[r] -= w * rod[c][0];
            b[n + r] -= w * rod[c][1];
        }
        chol.solve_in_place(faer::MatMut::from_column_major_slice_mut(&mut b, n, 2))?;
        Ok((0..n).map(|i| [b[i], b[n + i]]).collect())
    }

    /// The same map applied to `m` scalar fields given at the rod vertices (columns of `rod`,
    /// n_rod × m): interior values −L_m⁻¹ L_r rod (n_int × m), one multi-right-hand-side solve.
    /// Used for the constant rest Jacobian ∂m̄/∂q = −L_m⁻¹ L_r H (docs/DESIGN.md §6).
    pub fn interpolate_columns(&mut self, rod: faer::MatRef<'_, f64>) -> Result<faer::Mat<f64>> {
        assert_eq!(rod.nrows(), self.n_rod);
        let m = rod.ncols();
        let mut b = faer::Mat::<f64>::zeros(self.n_int, m);
        let Some(chol) = self.chol.as_mut() else {
            return Ok(b);
        };
        for &(r, c, w) in &self.coupling {
            for j in 0..m {
                b[(r, j)] -= w * rod[(c, j)];
            }
        }
        chol.solve_in_place(b.as_mut())?;
        Ok(b)
    }
}
