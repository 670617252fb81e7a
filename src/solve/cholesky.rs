//! Sparse Cholesky wrapper over faer: symbolic analysis (AMD ordering) once per sparsity
//! pattern, numeric factorization into a reused value buffer and scratch, `Par::Seq` by
//! default (on 2 cores rayon was ~2× slower for numeric LLT, crate notes).

use crate::error::{Error, Result};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::{LltParams, LltRegularization};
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
}

impl SparseCholesky {
    /// Symbolic analysis of the pattern (lower triangle stored, `Side::Lower`).
    pub fn analyze(pattern: SymbolicSparseColMatRef<'_, usize>, par: Par) -> Result<Self> {
        let symbolic = factorize_symbolic_cholesky(
            pattern,
            Side::Lower,
            SymmetricOrdering::Amd,
            Default::default(),
        )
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
        })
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
