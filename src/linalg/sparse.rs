//! Sparse symmetric assembly with a pattern built once per topology: every element's local
//! Hessian entries get precomputed positions in the CSC value array (lower triangle, free
//! DOFs only), so an assembly is a zero fill plus scatter-adds — no allocation, no search.

use faer::sparse::{SparseColMat, SymbolicSparseColMat};

/// Lower-triangular CSC matrix over the free DOFs with per-element scatter maps.
pub struct Assembler {
    pub n: usize,
    pub mat: SparseColMat<usize, f64>,
    /// Position of each diagonal entry in the value array.
    pub diag: Vec<usize>,
    /// Scatter lists, all elements in one array: element e's entries are
    /// `entries[start[e]..start[e + 1]]`, each (value position, local index lb·k + la) in
    /// the order la-major, lb-minor — fixed DOFs and the strict upper triangle's duplicates
    /// are left out, so `add` runs branch-free over contiguous memory.
    entries: Vec<(u32, u32)>,
    start: Vec<usize>,
    /// The second half's buffers of the two-part fabric assembly (kept so that an assembly
    /// allocates nothing after the first).
    part: PartBuffers,
    /// Scatter the PSD projection of each element Hessian instead of the Hessian itself
    /// (`super::psd`; the Newton solver's projected step). Off by default.
    pub project_psd: bool,
    psd_buf: Vec<f64>,
    /// Buffered rod-stencil results of the two-thread assembly (`Model::assemble`), kept
    /// so that an assembly allocates nothing after the first.
    pub stencil_scratch: Vec<f64>,
}

impl Assembler {
    /// `free[g]` maps a global DOF to its free index (None = fixed); `elements[e]` lists the
    /// global DOFs of element e in local order.
    pub fn new(free: &[Option<usize>], n_free: usize, elements: &[Vec<usize>]) -> Assembler {
        let mut entries: Vec<(usize, usize)> = (0..n_free).map(|i| (i, i)).collect(); // (col, row)
        for dofs in elements {
            for &a in dofs {
                for &b in dofs {
                    if let (Some(i), Some(j)) = (free[a], free[b]) {
                        if i >= j {
                            entries.push((j, i));
                        }
                    }
                }
            }
        }
        let (colptr, rowidx) = csc_from_pairs(n_free, entries);
        let find = |c: usize, r: usize| -> usize {
            let s = &rowidx[colptr[c]..colptr[c + 1]];
            colptr[c] + s.binary_search(&r).expect("pattern entry")
        };
        assert!(
            rowidx.len() < u32::MAX as usize,
            "Hessian pattern with {} entries exceeds the scatter index range",
            rowidx.len()
        );
        let mut entries = Vec::new();
        let mut start = Vec::with_capacity(elements.len() + 1);
        start.push(0);
        for dofs in elements {
            let k = dofs.len();
            for (la, &a) in dofs.iter().enumerate() {
                for (lb, &b) in dofs.iter().enumerate() {
                    if let (Some(i), Some(j)) = (free[a], free[b]) {
                        // Entry (i, j) with i ≥ j lives in column j; the mirrored local pair
                        // maps to the same slot, so only one of them is kept.
                        if i > j || (i == j && la <= lb) {
                            entries.push((find(j, i) as u32, (lb * k + la) as u32));
                        }
                    }
                }
            }
            start.push(entries.len());
        }
        let diag = (0..n_free).map(|i| find(i, i)).collect();
        let nnz = rowidx.len();
        // SAFETY: colptr is non-decreasing, ends at nnz, and row indices are sorted and unique
        // within each column and < n_free.
        let sym =
            unsafe { SymbolicSparseColMat::new_unchecked(n_free, n_free, colptr, None, rowidx) };
        let mat = SparseColMat::new(sym, vec![0.0; nnz]);
        Assembler {
            n: n_free,
            mat,
            diag,
            entries,
            start,
            part: PartBuffers::default(),
            project_psd: false,
            psd_buf: Vec::new(),
            stencil_scratch: Vec::new(),
        }
    }

    pub fn zero(&mut self) {
        self.mat.val_mut().iter_mut().for_each(|v| *v = 0.0);
    }

    /// Scatter-add the local Hessian of element `e` (k×k, column-major slice as nalgebra
    /// stores it; `k` is implied by the element's scatter list and kept for call-site clarity),
    /// or its PSD projection when `project_psd` is set.
    #[inline]
    pub fn add(&mut self, e: usize, k: usize, local: &[f64]) {
        let lists = ScatterLists {
            entries: &self.entries,
            start: &self.start,
            project_psd: self.project_psd,
        };
        lists.add(e, k, local, self.mat.val_mut(), &mut self.psd_buf);
    }

    /// The matrix values and a second, zeroed value array with gradient buffers of
    /// `n_dofs` (the two halves of a two-part assembly), with the scatter lists to add
    /// into either.
    pub fn two_part(&mut self, n_dofs: usize) -> (ScatterLists<'_>, &mut [f64], &mut PartBuffers) {
        let nnz = self.mat.val().len();
        let p = &mut self.part;
        for (buf, n) in [
            (&mut p.vals, nnz),
            (&mut p.g, n_dofs),
            (&mut p.gabs, n_dofs),
        ] {
            buf.clear();
            buf.resize(n, 0.0);
        }
        let lists = ScatterLists {
            entries: &self.entries,
            start: &self.start,
            project_psd: self.project_psd,
        };
        (lists, self.mat.val_mut(), &mut self.part)
    }

    /// y = A x for the symmetric matrix stored as its lower triangle.
    pub fn mul(&self, x: &[f64], y: &mut [f64]) {
        y.iter_mut().for_each(|v| *v = 0.0);
        let colptr = self.mat.symbolic().col_ptr();
        let rowidx = self.mat.symbolic().row_idx();
        let vals = self.mat.val();
        for c in 0..self.n {
            for p in colptr[c]..colptr[c + 1] {
                let r = rowidx[p];
                y[r] += vals[p] * x[c];
                if r != c {
                    y[c] += vals[p] * x[r];
                }
            }
        }
    }

    /// xᵀ A x from the stored lower triangle (no temporary).
    pub fn quadratic_form(&self, x: &[f64]) -> f64 {
        let colptr = self.mat.symbolic().col_ptr();
        let rowidx = self.mat.symbolic().row_idx();
        let vals = self.mat.val();
        let mut q = 0.0;
        for c in 0..self.n {
            let mut col = 0.0;
            for p in colptr[c]..colptr[c + 1] {
                let r = rowidx[p];
                let w = if r == c { 1.0 } else { 2.0 };
                col += w * vals[p] * x[r];
            }
            q += col * x[c];
        }
        q
    }
}

/// Second value array and gradient buffers of a two-part assembly (`Assembler::two_part`).
#[derive(Default)]
pub struct PartBuffers {
    pub vals: Vec<f64>,
    pub g: Vec<f64>,
    pub gabs: Vec<f64>,
}

/// The per-element scatter lists of an `Assembler`, borrowed apart from its values, so that
/// two threads can scatter into two value arrays.
#[derive(Clone, Copy)]
pub struct ScatterLists<'a> {
    entries: &'a [(u32, u32)],
    start: &'a [usize],
    project_psd: bool,
}

impl ScatterLists<'_> {
    /// Scatter-add the local Hessian of element `e` (k×k, column-major) into `vals`, or its
    /// PSD projection (computed in `psd_buf`) when the assembler projects.
    #[inline]
    pub fn add(&self, e: usize, k: usize, local: &[f64], vals: &mut [f64], psd_buf: &mut Vec<f64>) {
        debug_assert!(local.len() >= k * k);
        let local = if self.project_psd {
            psd_buf.resize(k * k, 0.0);
            super::psd::project_psd(k, local, psd_buf);
            &psd_buf[..]
        } else {
            local
        };
        for &(p, l) in &self.entries[self.start[e]..self.start[e + 1]] {
            vals[p as usize] += local[l as usize];
        }
    }
}

/// Column pointers and sorted row indices of an n × n pattern from (column, row) pairs
/// (duplicates allowed).
fn csc_from_pairs(n: usize, mut pairs: Vec<(usize, usize)>) -> (Vec<usize>, Vec<usize>) {
    pairs.sort_unstable();
    pairs.dedup();
    let mut colptr = vec![0usize; n + 1];
    for &(c, _) in &pairs {
        colptr[c + 1] += 1;
    }
    for c in 0..n {
        colptr[c + 1] += colptr[c];
    }
    (colptr, pairs.into_iter().map(|p| p.1).collect())
}

/// Lower-triangular pattern (diagonal included) of the graph whose nodes are `node[d]` of the
/// DOFs (0..n_nodes), two nodes adjacent when an element's DOF list touches both.
pub fn node_pattern(
    n_nodes: usize,
    node: &[usize],
    elements: &[Vec<usize>],
) -> SymbolicSparseColMat<usize> {
    let mut pairs: Vec<(usize, usize)> = (0..n_nodes).map(|i| (i, i)).collect(); // (col, row)
    let mut local = Vec::new();
    for dofs in elements {
        local.clear();
        local.extend(dofs.iter().map(|&d| node[d]));
        local.sort_unstable();
        local.dedup();
        for (k, &a) in local.iter().enumerate() {
            for &b in &local[k + 1..] {
                pairs.push((a, b));
            }
        }
    }
    let (colptr, rowidx) = csc_from_pairs(n_nodes, pairs);
    SymbolicSparseColMat::new_checked(n_nodes, n_nodes, colptr, None, rowidx)
}

/// The DOF-level lower pattern of a node pattern (`node_pattern`): node pair (a, b) becomes
/// the block of all pairs of their DOFs; `index[d]` numbers DOF d (None: left out, e.g.
/// fixed), n of them. Cheaper than collecting every element's DOF pairs.
pub fn expand_node_pattern(
    nodes: faer::sparse::SymbolicSparseColMatRef<'_, usize>,
    node: &[usize],
    index: &[Option<usize>],
    n: usize,
) -> SymbolicSparseColMat<usize> {
    let n_nodes = nodes.ncols();
    let mut dofs_of: Vec<Vec<usize>> = vec![Vec::new(); n_nodes];
    for (d, &i) in index.iter().enumerate() {
        if let Some(i) = i {
            dofs_of[node[d]].push(i);
        }
    }
    let (cp, ri) = (nodes.col_ptr(), nodes.row_idx());
    let mut pairs: Vec<(usize, usize)> = Vec::new(); // (col, row), row ≥ col
    for a in 0..n_nodes {
        for &b in &ri[cp[a]..cp[a + 1]] {
            for &i in &dofs_of[a] {
                for &j in &dofs_of[b] {
                    pairs.push((i.min(j), i.max(j)));
                }
            }
        }
    }
    let (colptr, rowidx) = csc_from_pairs(n, pairs);
    SymbolicSparseColMat::new_checked(n, n, colptr, None, rowidx)
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn scatter_matches_dense_assembly() {
        // Two overlapping 3-DOF elements over 5 DOFs, DOF 2 fixed.
        let free = [Some(0), Some(1), None, Some(2), Some(3)];
        let els = vec![vec![0, 2, 3], vec![3, 4, 1]];
        let mut a = Assembler::new(&free, 4, &els);
        let h1 = [1.0, 2.0, 3.0, 2.0, 5.0, 6.0, 3.0, 6.0, 9.0];
        let h2 = [4.0, 1.0, 0.5, 1.0, 7.0, 2.0, 0.5, 2.0, 8.0];
        a.zero();
        a.add(0, 3, &h1);
        a.add(1, 3, &h2);
        let mut dense = [[0.0; 4]; 4];
        for (els, h) in [(&els[0], &h1), (&els[1], &h2)] {
            for i in 0..3 {
                for j in 0..3 {
                    if let (Some(fi), Some(fj)) = (free[els[i]], free[els[j]]) {
                        dense[fi][fj] += h[j * 3 + i];
                    }
                }
            }
        }
        for c in 0..4 {
            let mut e = [0.0; 4];
            e[c] = 1.0;
            let mut y = [0.0; 4];
            a.mul(&e, &mut y);
            for r in 0..4 {
                assert_eq!(y[r], dense[r][c], "({r},{c})");
            }
        }
        // xᵀAx from the lower triangle against the dense double sum (entries and x are
        // small integers/halves, so both are exact).
        let x = [1.0, -2.0, 0.5, 3.0];
        let q: f64 = (0..4)
            .map(|r| (0..4).map(|c| x[r] * dense[r][c] * x[c]).sum::<f64>())
            .sum();
        assert_eq!(a.quadratic_form(&x), q);
    }
}
