//! Sparse Cholesky wrapper over faer: symbolic analysis (AMD ordering) once per sparsity
//! pattern, numeric factorization into a reused value buffer and scratch, `Par::Seq` by
//! default (on 2 cores rayon was ~2× slower for numeric LLT, crate notes).

use crate::error::{Error, Result};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::{LltParams, LltRegularization};
use faer::sparse::linalg::amd;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, LltRef, SymbolicCholesky, SymmetricOrdering,
};
use faer::sparse::{SparseColMat, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side, Spec};

/// A symmetric positive-definite factorization with a fixed pattern (lower triangle used).
pub struct SparseCholesky {
    symbolic: SymbolicCholesky<usize>,
    values: Vec<f64>,
    factor_mem: MemBuffer,
    solve_mem: MemBuffer,
    solve_cols: usize,
    par: Par,
    factored: bool,
    /// Numeric factorizations so far, of which not positive definite (diagnostics: how many
    /// factorizations a Newton iteration costs).
    pub counts: FactorCounts,
}

/// Numeric factorization counts of a `SparseCholesky`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FactorCounts {
    pub calls: u64,
    pub failed: u64,
    /// Wall time of the positive definite ones (s): a solve's own factorization cost, for
    /// ratios measured over the same period as the solve (the machine's speed drifts).
    pub ok_seconds: f64,
}

impl FactorCounts {
    /// Mean wall time of a positive definite factorization (s); NaN before the first.
    pub fn mean_ok_seconds(&self) -> f64 {
        let ok = self.calls - self.failed;
        if ok == 0 {
            f64::NAN
        } else {
            self.ok_seconds / ok as f64
        }
    }
}

impl SparseCholesky {
    /// Symbolic analysis of the pattern (lower triangle stored, `Side::Lower`) with an AMD
    /// fill-reducing ordering.
    pub fn analyze(pattern: SymbolicSparseColMatRef<'_, usize>, par: Par) -> Result<Self> {
        Self::analyze_with(pattern, par, SymmetricOrdering::Amd)
    }

    /// Symbolic analysis of a pattern that is already in a fill-reducing order (numbered by
    /// `fill_reducing_order`): no ordering, so a numeric factorization reads the matrix as
    /// it is instead of first copying it into the permuted order (faer's
    /// `permute_self_adjoint_to_unsorted`, ≈ 6 % of a cold solve in perf).
    pub fn analyze_ordered(pattern: SymbolicSparseColMatRef<'_, usize>, par: Par) -> Result<Self> {
        // Without an ordering faer's symbolic analysis reads the pattern as the upper
        // triangle whatever `side` says (the ordered path converts to upper while permuting),
        // so it gets the transpose of our lower triangle. The numeric factorization takes the
        // lower triangle directly.
        let upper = pattern
            .transpose()
            .to_col_major()
            .map_err(|e| Error::numerical(format!("pattern transpose failed: {e:?}")))?;
        Self::analyze_with(upper.as_ref(), par, SymmetricOrdering::Identity)
    }

    fn analyze_with(
        pattern: SymbolicSparseColMatRef<'_, usize>,
        par: Par,
        ordering: SymmetricOrdering<'_, usize>,
    ) -> Result<Self> {
        let symbolic =
            factorize_symbolic_cholesky(pattern, Side::Lower, ordering, Default::default())
                .map_err(|e| Error::numerical(format!("symbolic Cholesky failed: {e:?}")))?;
        let factor_mem = MemBuffer::new(
            symbolic.factorize_numeric_llt_scratch::<f64>(par, Spec::<LltParams, f64>::default()),
        );
        let solve_mem = MemBuffer::new(symbolic.solve_in_place_scratch::<f64>(1, par));
        Ok(SparseCholesky {
            values: vec![0.0; symbolic.len_val()],
            symbolic,
            factor_mem,
            solve_mem,
            solve_cols: 1,
            par,
            factored: false,
            counts: FactorCounts::default(),
        })
    }

    /// Number of stored values of the factor L (its fill).
    pub fn factor_len(&self) -> usize {
        self.symbolic.len_val()
    }

    /// Whether the last numeric factorization succeeded (solves are possible).
    pub fn is_factored(&self) -> bool {
        self.factored
    }

    pub fn dim(&self) -> usize {
        self.symbolic.nrows()
    }

    /// Numeric factorization. Returns false (not an error) when the matrix is not positive
    /// definite: that is the caller's regularization / stability signal.
    pub fn factorize(&mut self, a: &SparseColMat<usize, f64>) -> bool {
        let t = std::time::Instant::now();
        let stack = MemStack::new(&mut self.factor_mem);
        let ok = self
            .symbolic
            .factorize_numeric_llt(
                &mut self.values,
                a.as_ref(),
                Side::Lower,
                LltRegularization::default(),
                self.par,
                stack,
                Spec::default(),
            )
            .is_ok();
        self.factored = ok;
        self.counts.calls += 1;
        self.counts.failed += u64::from(!ok);
        if ok {
            self.counts.ok_seconds += t.elapsed().as_secs_f64();
        }
        ok
    }

    /// Solve A X = B in place for the columns of `b` (after a successful `factorize`).
    pub fn solve_in_place(&mut self, b: MatMut<'_, f64>) -> Result<()> {
        let par = self.par;
        self.solve_in_place_par(b, par)
    }

    /// As `solve_in_place` with an explicit parallelism (many right-hand sides profit from
    /// threads even where the factorization does not).
    pub fn solve_in_place_par(&mut self, mut b: MatMut<'_, f64>, par: Par) -> Result<()> {
        if !self.factored {
            return Err(Error::numerical("solve without a successful factorization"));
        }
        if b.ncols() > self.solve_cols || par != self.par {
            self.solve_mem =
                MemBuffer::new(self.symbolic.solve_in_place_scratch::<f64>(b.ncols(), par));
            self.solve_cols = if par == self.par { b.ncols() } else { 0 };
        }
        let llt = LltRef::<'_, usize, f64>::new(&self.symbolic, &self.values);
        llt.solve_in_place_with_conj(
            Conj::No,
            b.as_mut(),
            par,
            MemStack::new(&mut self.solve_mem),
        );
        Ok(())
    }

    /// Solve for one right-hand side stored in a slice.
    pub fn solve_vec(&mut self, b: &mut [f64]) -> Result<()> {
        let n = b.len();
        let m = faer::MatMut::from_column_major_slice_mut(b, n, 1);
        self.solve_in_place(m)
    }
}

/// The AMD fill-reducing order of a symmetric pattern (lower triangle stored): `order[k]` is
/// the index that goes to position k. Numbering the unknowns this way and analyzing with
/// `SparseCholesky::analyze_ordered` gives the factor of `analyze` without a permutation.
pub fn fill_reducing_order(pattern: SymbolicSparseColMatRef<'_, usize>) -> Result<Vec<usize>> {
    let n = pattern.ncols();
    let nnz = pattern.row_idx().len();
    let (mut fwd, mut inv) = (vec![0usize; n], vec![0usize; n]);
    let mut mem = MemBuffer::new(amd::order_maybe_unsorted_scratch::<usize>(n, nnz));
    amd::order_maybe_unsorted(
        &mut fwd,
        &mut inv,
        pattern,
        amd::Control::default(),
        MemStack::new(&mut mem),
    )
    .map_err(|e| Error::numerical(format!("AMD ordering failed: {e:?}")))?;
    Ok(fwd)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::sparse::Assembler;

    /// 5-point Laplacian + identity on an n × n grid, one 2-DOF "element" per grid edge, in
    /// the natural (row-by-row) numbering `number[v]`.
    fn grid(n: usize, number: &[usize]) -> Assembler {
        let mut els = Vec::new();
        for r in 0..n {
            for c in 0..n {
                if c + 1 < n {
                    els.push(vec![r * n + c, r * n + c + 1]);
                }
                if r + 1 < n {
                    els.push(vec![r * n + c, (r + 1) * n + c]);
                }
            }
        }
        let free: Vec<Option<usize>> = number.iter().map(|&k| Some(k)).collect();
        let mut a = Assembler::new(&free, n * n, &els);
        a.zero();
        // Edge element [[1.25, -1], [-1, 1.25]] (the 0.25 makes it positive definite).
        let h = [1.25, -1.0, -1.0, 1.25];
        for e in 0..els.len() {
            a.add(e, 2, &h);
        }
        a
    }

    #[test]
    fn renumbering_in_the_fill_reducing_order_gives_the_amd_factor() {
        let n = 24;
        let natural: Vec<usize> = (0..n * n).collect();
        let a0 = grid(n, &natural);
        let amd = SparseCholesky::analyze(a0.mat.symbolic(), Par::Seq).unwrap();
        let order = fill_reducing_order(a0.mat.symbolic()).unwrap();
        // Vertex order[k] gets number k.
        let mut number = vec![0; n * n];
        for (k, &v) in order.iter().enumerate() {
            number[v] = k;
        }
        let a1 = grid(n, &number);
        let ordered = SparseCholesky::analyze_ordered(a1.mat.symbolic(), Par::Seq).unwrap();
        let identity = SparseCholesky::analyze_ordered(a0.mat.symbolic(), Par::Seq).unwrap();
        // Same fill as AMD's own permuted factorization, and far below the natural order's
        // banded fill (which would show a wrong direction of the permutation).
        assert_eq!(ordered.factor_len(), amd.factor_len());
        assert!(2 * amd.factor_len() < identity.factor_len());
        // Both factorizations solve the same system: x = A⁻¹ b with b(v) = 1 + v mod 5.
        let (mut c0, mut c1) = (amd, ordered);
        assert!(c0.factorize(&a0.mat) && c1.factorize(&a1.mat));
        let b = |v: usize| 1.0 + (v % 5) as f64;
        let mut x0: Vec<f64> = (0..n * n).map(b).collect();
        let mut x1 = vec![0.0; n * n];
        for v in 0..n * n {
            x1[number[v]] = b(v);
        }
        c0.solve_vec(&mut x0).unwrap();
        c1.solve_vec(&mut x1).unwrap();
        for v in 0..n * n {
            assert!((x0[v] - x1[number[v]]).abs() <= 1e-12 * x0[v].abs().max(1.0));
        }
    }

    #[test]
    fn counts_time_only_the_positive_definite_factorizations() {
        let n = 12;
        let natural: Vec<usize> = (0..n * n).collect();
        let mut a = grid(n, &natural);
        let mut c = SparseCholesky::analyze(a.mat.symbolic(), Par::Seq).unwrap();
        assert!(c.factorize(&a.mat) && c.factorize(&a.mat));
        let after_ok = c.counts;
        // A negative diagonal entry: not positive definite, counted but not timed.
        let p = a.diag[0];
        a.mat.val_mut()[p] = -1.0;
        assert!(!c.factorize(&a.mat));
        assert_eq!((c.counts.calls, c.counts.failed), (3, 1));
        assert!(after_ok.ok_seconds > 0.0 && c.counts.ok_seconds == after_ok.ok_seconds);
        assert_eq!(c.counts.mean_ok_seconds(), 0.5 * after_ok.ok_seconds);
        assert!(FactorCounts::default().mean_ok_seconds().is_nan());
    }
}
