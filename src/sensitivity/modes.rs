//! Design-space modes (paper eqs. 5–6, §5.2; docs/DESIGN.md §6): the dominant right singular
//! vectors of S P, with P the projection onto parameter changes that keep the design's
//! constraint vertices in place and contain no in-plane rigid motion of the control points.
//!
//! Column scaling: position and width parameters have different units and S has very
//! different column norms for them, so the columns are scaled by D (each group to average
//! norm 1) and everything below works in scaled coordinates p̃ (Δp = D Δp̃).
//!
//! Projection: J̃ = J D with J = [S_c; R] (S_c: S rows of the constraint vertices, R: the three
//! in-plane rigid motions of q). Rows are normalized and an orthonormal basis B of the row
//! space is taken from the thin SVD of J̃ᵀ, dropping singular values ≤ 1e-10 of the largest, so a
//! redundant constraint set just has a lower rank; P̃ = I − B Bᵀ (never (JJᵀ)⁻¹).
//!
//! SVD of A = S̃ P̃ (3V × 4Q): by the Gram route A ᵀA (one GEMM plus a small symmetric
//! eigenproblem, ~10× cheaper than a thin SVD at these sizes) when every requested singular
//! value is ≥ `GRAM_MIN_RATIO` of the largest: the Gram eigenvalues carry an absolute error of
//! ≈ eps·σ₁², i.e. a relative error of eps (σ₁/σ_k)² ≤ 2.2e-8 in σ_k² there. Otherwise the
//! thin SVD of A is used (crate notes: the Gram route loses every σ below √eps σ₁).

use crate::error::{Error, Result};
use faer::{Mat, Side};

/// Smallest σ_k/σ₁ for which the Gram route is trusted (see the module doc).
pub const GRAM_MIN_RATIO: f64 = 1e-4;

/// Which factorization produced the modes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Route {
    Gram,
    Svd,
}

pub struct Modes {
    /// σ_i, nonincreasing.
    pub singular_values: Vec<f64>,
    /// Shape change ΔX_i = S P Δp̃_i per vertex (3V), i.e. σ_i u_i.
    pub shapes: Vec<Vec<f64>>,
    /// Parameter direction Δp_i = D ṽ_i in parameter units (4Q).
    pub parameters: Vec<Vec<f64>>,
    /// Rank of the constraint-and-rigid-motion set J (rows removed by P).
    pub constraint_rank: usize,
    pub route: Route,
    pub seconds: f64,
}

/// Inputs: `s` the positions block of S (3V × 4Q), `q` the control points, `constraint_vertices`
/// the vertices whose equilibrium positions must stay, `k` the number of modes wanted.
/// Column scaling D (docs/DESIGN.md §6): position and width columns of `s` scaled so that each
/// group has average column norm 1 (a group of zero columns keeps scale 1).
pub fn column_scaling(s: faer::MatRef<'_, f64>, nq: usize) -> Vec<f64> {
    let np = s.ncols();
    let col_norm = |j: usize| s.col(j).norm_l2();
    let mean = |r: std::ops::Range<usize>| {
        let n = r.len().max(1) as f64;
        r.map(col_norm).sum::<f64>() / n
    };
    let (a_pos, a_w) = (mean(0..2 * nq), mean(2 * nq..np));
    let dpos = if a_pos > 0.0 { 1.0 / a_pos } else { 1.0 };
    let dw = if a_w > 0.0 { 1.0 / a_w } else { 1.0 };
    (0..np)
        .map(|j| if j < 2 * nq { dpos } else { dw })
        .collect()
}

/// Orthonormal basis (np × rank) of the row space of J C, where Δp = C y: J stacks the S rows
/// of the constraint vertices (3 each) and the three in-plane rigid motions R of the control
/// points `q`; `c` is the column scaling. Rows are normalized and the rank is taken from the
/// thin SVD of (J C)ᵀ at 1e-10 of the largest singular value, so a redundant constraint set
/// just has a lower rank (never (JJᵀ)⁻¹).
pub fn constraint_basis(
    s: faer::MatRef<'_, f64>,
    c: &[f64],
    q: &[[f64; 2]],
    constraint_vertices: &[usize],
) -> Result<Mat<f64>> {
    let np = s.ncols();
    let mut rows: Vec<Vec<f64>> = Vec::new();
    for &v in constraint_vertices {
        for kk in 0..3 {
            rows.push((0..np).map(|j| s[(3 * v + kk, j)] * c[j]).collect());
        }
    }
    rows.extend(rigid_q_rows(q, c));
    row_space_basis(rows, np)
}

/// The three in-plane rigid motions of the control points `q` as rows over the parameters
/// (translation x, translation y, rotation about the centroid), in the coordinates Δp = C y.
pub fn rigid_q_rows(q: &[[f64; 2]], c: &[f64]) -> Vec<Vec<f64>> {
    let np = c.len();
    let nq = q.len();
    let (cx, cy) = (
        q.iter().map(|p| p[0]).sum::<f64>() / nq as f64,
        q.iter().map(|p| p[1]).sum::<f64>() / nq as f64,
    );
    (0..3)
        .map(|r| {
            let mut row = vec![0.0; np];
            for (i, p) in q.iter().enumerate() {
                let (dx, dy) = match r {
                    0 => (1.0, 0.0),
                    1 => (0.0, 1.0),
                    _ => (-(p[1] - cy), p[0] - cx),
                };
                row[2 * i] = dx * c[2 * i];
                row[2 * i + 1] = dy * c[2 * i + 1];
            }
            row
        })
        .collect()
}

/// Orthonormal basis (n × rank) of the span of `rows` (each of length n): rows normalized, rank
/// from the thin SVD at 1e-10 of the largest singular value (redundant rows just lower it).
pub fn row_space_basis(rows: Vec<Vec<f64>>, n: usize) -> Result<Mat<f64>> {
    let rows: Vec<Vec<f64>> = rows
        .into_iter()
        .filter_map(|r| {
            let nr = r.iter().map(|x| x * x).sum::<f64>().sqrt();
            (nr > 0.0).then(|| r.iter().map(|x| x / nr).collect())
        })
        .collect();
    if rows.is_empty() {
        return Ok(Mat::<f64>::zeros(n, 0));
    }
    let jt = Mat::<f64>::from_fn(n, rows.len(), |i, j| rows[j][i]);
    let svd = jt
        .thin_svd()
        .map_err(|e| Error::numerical(format!("constraint SVD failed: {e:?}")))?;
    let sv = svd.S().column_vector();
    let smax = if sv.nrows() > 0 { sv[0] } else { 0.0 };
    let rank = (0..sv.nrows()).filter(|&i| sv[i] > 1e-10 * smax).count();
    Ok(svd.U().subcols(0, rank).to_owned())
}

/// P̃ = I − B Bᵀ for an orthonormal basis B.
pub fn projector(basis: &Mat<f64>) -> Mat<f64> {
    let np = basis.nrows();
    Mat::<f64>::from_fn(np, np, |i, j| if i == j { 1.0 } else { 0.0 }) - basis * basis.transpose()
}

pub fn compute(
    s: faer::MatRef<'_, f64>,
    q: &[[f64; 2]],
    constraint_vertices: &[usize],
    k: usize,
) -> Result<Modes> {
    let t0 = std::time::Instant::now();
    let np = s.ncols();
    let nq = q.len();
    if np != 4 * nq {
        return Err(Error::invalid_argument(
            "modes: S has the wrong number of columns",
        ));
    }
    if k == 0 {
        return Err(Error::invalid_argument("k: must be at least 1"));
    }
    let dscale = column_scaling(s, nq);
    let basis = constraint_basis(s, &dscale, q, constraint_vertices)?;
    let rank = basis.ncols();
    let free_dim = np - rank;
    if free_dim == 0 {
        return Err(Error::invalid_argument(
            "modes: the constraints and rigid motions leave no free parameter direction",
        ));
    }
    let k = k.min(free_dim);
    // P̃ = I − B Bᵀ (np × np, small) and the Gram matrix (S̃ P̃)ᵀ(S̃ P̃) = P̃ D SᵀS D P̃: one GEMM
    // over the tall S, the rest on np × np matrices.
    let p_tilde = projector(&basis);
    let sts = s.transpose() * s;
    let g0 = Mat::<f64>::from_fn(np, np, |i, j| dscale[i] * sts[(i, j)] * dscale[j]);
    let gram = &p_tilde * &g0 * &p_tilde;
    let evd = gram
        .self_adjoint_eigen(Side::Lower)
        .map_err(|e| Error::numerical(format!("Gram eigendecomposition failed: {e:?}")))?;
    let lam = evd.S().column_vector();
    let sig = |i: usize| lam[np - 1 - i].max(0.0).sqrt();
    let (route, sigma, v): (Route, Vec<f64>, Mat<f64>) =
        if sig(0) > 0.0 && sig(k - 1) >= GRAM_MIN_RATIO * sig(0) {
            let v = Mat::from_fn(np, k, |i, j| evd.U()[(i, np - 1 - j)]);
            (Route::Gram, (0..k).map(sig).collect(), v)
        } else {
            // A = S D P̃ explicitly, then its thin SVD (accurate for small σ).
            let dp = Mat::<f64>::from_fn(np, np, |i, j| dscale[i] * p_tilde[(i, j)]);
            let a = s * &dp;
            let svd = a
                .thin_svd()
                .map_err(|e| Error::numerical(format!("SVD of S P failed: {e:?}")))?;
            let sv = svd.S().column_vector();
            let v = svd.V().subcols(0, k).to_owned();
            (Route::Svd, (0..k).map(|i| sv[i]).collect(), v)
        };
    // Remove round-off components along the constraint row space (exact J̃ṽ = 0), map to
    // parameter units Δp = D ṽ, and the shapes ΔX = S Δp in one GEMM.
    let vp = &p_tilde * &v;
    let dpm = Mat::<f64>::from_fn(np, k, |i, j| dscale[i] * vp[(i, j)]);
    let x = s * &dpm;
    let mut shapes = Vec::with_capacity(k);
    let mut parameters = Vec::with_capacity(k);
    for i in 0..k {
        let mut xi: Vec<f64> = x.col(i).iter().copied().collect();
        let mut pi: Vec<f64> = dpm.col(i).iter().copied().collect();
        // Deterministic sign: the largest |ΔX| entry (lowest index on ties) is positive.
        let big = xi.iter().fold(0.0f64, |b, &xv| {
            if xv.abs() > b.abs() * (1.0 + 1e-12) {
                xv
            } else {
                b
            }
        });
        if big < 0.0 {
            xi.iter_mut().for_each(|t| *t = -*t);
            pi.iter_mut().for_each(|t| *t = -*t);
        }
        shapes.push(xi);
        parameters.push(pi);
    }
    Ok(Modes {
        singular_values: sigma,
        shapes,
        parameters,
        constraint_rank: rank,
        route,
        seconds: t0.elapsed().as_secs_f64(),
    })
}
