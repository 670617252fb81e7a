//! Assembly of the rest-state force derivative A = ∂g/∂x̄ (n_dofs × 2V) in vertex blocks and its
//! product with the dense rest Jacobian W = ∂x̄/∂q (V × Q): G_q = A (W ⊗ I₂).
//!
//! Every DOF has an owner node (a vertex for positions, a rod edge for its twist, a junction for
//! its rotation vector); A's nonzeros are blocks (owner, rest vertex) of size dofs(owner) × 2.
//! The block pattern and each element's block positions are computed once per topology (like
//! the Hessian's scatter maps), so an assembly is a zero fill plus scatter-adds, and the product
//! touches each block once per control point (elements sharing a vertex pair are summed first).

use crate::model::system::dof_owner_nodes;
use faer::MatMut;

/// Per topology: block pattern and per-element block positions.
pub struct RestForcePattern {
    /// Owner of each DOF and its rank within the owner.
    dof_owner: Vec<(usize, usize)>,
    /// Blocks of owner o: `blockptr[o]..blockptr[o + 1]` into `block_vertex` / `block_offset`.
    blockptr: Vec<usize>,
    block_vertex: Vec<usize>,
    /// Offset of each block's values (dofs(owner) × 2, row-major: rank r, coordinate c).
    block_offset: Vec<usize>,
    n_values: usize,
    /// Per element (in assembly order), per (owner slot, rest vertex) pair: block offset.
    maps: Vec<usize>,
}

/// The distinct owners of an element's DOF list, in order of first appearance.
fn element_owners(dof_owner: &[(usize, usize)], dofs: &[usize], out: &mut Vec<usize>) {
    out.clear();
    for &d in dofs {
        let o = dof_owner[d].0;
        if !out.contains(&o) {
            out.push(o);
        }
    }
}

/// Element blocks as recorded on the first (pattern-building) pass.
pub struct Recorded {
    dofs: Vec<usize>,
    verts: Vec<usize>,
    m: Vec<f64>,
}

/// The assembler: records elements on the first pass, scatters into block values afterwards.
pub enum RestForce<'a> {
    Record(Vec<Recorded>),
    Fill {
        pattern: &'a RestForcePattern,
        values: Vec<f64>,
        cursor: usize,
        slots: Vec<usize>,
    },
}

impl RestForcePattern {
    fn build(
        n_vertices: usize,
        n_edges: usize,
        n_junctions: usize,
        elements: &[Recorded],
    ) -> RestForcePattern {
        let owner_dofs = dof_owner_nodes(n_vertices, n_edges, n_junctions);
        let nd = owner_dofs.last().map(|o| o.0 + o.1).unwrap_or(0);
        let mut dof_owner = vec![(0, 0); nd];
        for (o, &(first, n)) in owner_dofs.iter().enumerate() {
            for r in 0..n {
                dof_owner[first + r] = (o, r);
            }
        }
        let mut lists: Vec<Vec<usize>> = vec![Vec::new(); owner_dofs.len()];
        let mut slots = Vec::new();
        for e in elements {
            element_owners(&dof_owner, &e.dofs, &mut slots);
            for &o in &slots {
                lists[o].extend_from_slice(&e.verts);
            }
        }
        let mut blockptr = Vec::with_capacity(lists.len() + 1);
        let mut block_vertex = Vec::new();
        let mut block_offset = Vec::new();
        let mut n_values = 0;
        blockptr.push(0);
        for (o, l) in lists.iter_mut().enumerate() {
            l.sort_unstable();
            l.dedup();
            for &u in l.iter() {
                block_vertex.push(u);
                block_offset.push(n_values);
                n_values += 2 * owner_dofs[o].1;
            }
            blockptr.push(block_vertex.len());
        }
        let mut maps = Vec::new();
        for e in elements {
            element_owners(&dof_owner, &e.dofs, &mut slots);
            for &o in &slots {
                let bv = &block_vertex[blockptr[o]..blockptr[o + 1]];
                for u in &e.verts {
                    let b = blockptr[o] + bv.binary_search(u).expect("pattern block");
                    maps.push(block_offset[b]);
                }
            }
        }
        RestForcePattern {
            dof_owner,
            blockptr,
            block_vertex,
            block_offset,
            n_values,
            maps,
        }
    }

    /// out[rows[d], 2i + c] += Σ_u A[d, 2u + c] w[u·Q + i], in tiles of `TILE` consecutive
    /// output rows: a row-major tile accumulates each row's blocks against contiguous rows of
    /// w, then goes into the column-major `out` column by column (contiguous runs). Why: a
    /// pass per output column (2Q passes over the blocks, scattered writes) was ≈ 90 ms at
    /// Car size.
    fn multiply(
        &self,
        values: &[f64],
        w: &[f64],
        nq: usize,
        rows: &[Option<usize>],
        mut out: MatMut<'_, f64>,
    ) {
        const TILE: usize = 32;
        let nr = out.nrows();
        let mut row_dof = vec![usize::MAX; nr];
        for (d, r) in rows.iter().enumerate() {
            if let Some(r) = *r {
                row_dof[r] = d;
            }
        }
        // Tile layout: [row t][coordinate c][control point i].
        let width = 2 * nq;
        let mut tile = vec![0.0; TILE * width];
        for r0 in (0..nr).step_by(TILE) {
            let nt = TILE.min(nr - r0);
            tile[..nt * width].iter_mut().for_each(|x| *x = 0.0);
            for t in 0..nt {
                let d = row_dof[r0 + t];
                if d == usize::MAX {
                    continue;
                }
                let (o, rank) = self.dof_owner[d];
                let acc = &mut tile[t * width..(t + 1) * width];
                let (ax, ay) = acc.split_at_mut(nq);
                for b in self.blockptr[o]..self.blockptr[o + 1] {
                    let off = self.block_offset[b] + 2 * rank;
                    let (vx, vy) = (values[off], values[off + 1]);
                    let wu = &w[self.block_vertex[b] * nq..(self.block_vertex[b] + 1) * nq];
                    for ((x, y), &wi) in ax.iter_mut().zip(ay.iter_mut()).zip(wu) {
                        *x += vx * wi;
                        *y += vy * wi;
                    }
                }
            }
            for i in 0..nq {
                for c in 0..2 {
                    let col = out.as_mut().col_mut(2 * i + c).subrows_mut(r0, nt);
                    for (t, o) in col.iter_mut().enumerate() {
                        *o += tile[t * width + c * nq + i];
                    }
                }
            }
        }
    }
}

impl<'a> RestForce<'a> {
    pub fn new(pattern: Option<&'a RestForcePattern>) -> RestForce<'a> {
        match pattern {
            Some(p) => RestForce::Fill {
                pattern: p,
                values: vec![0.0; p.n_values],
                cursor: 0,
                slots: Vec::new(),
            },
            None => RestForce::Record(Vec::new()),
        }
    }

    /// Add a local mixed block `m` (k × 2·|verts|, column-major; columns (x, y) per rest vertex)
    /// times `scale`, for an element with global DOFs `dofs` and rest vertices `verts`.
    pub fn add(&mut self, dofs: &[usize], verts: &[usize], m: &[f64], scale: f64) {
        match self {
            RestForce::Record(list) => list.push(Recorded {
                dofs: dofs.to_vec(),
                verts: verts.to_vec(),
                m: m.iter().map(|x| x * scale).collect(),
            }),
            RestForce::Fill {
                pattern,
                values,
                cursor,
                slots,
            } => {
                let k = dofs.len();
                element_owners(&pattern.dof_owner, dofs, slots);
                let nv = verts.len();
                let base = *cursor;
                for (a, &d) in dofs.iter().enumerate() {
                    let (o, r) = pattern.dof_owner[d];
                    let slot = slots.iter().position(|&x| x == o).expect("owner slot");
                    for u in 0..nv {
                        let off = pattern.maps[base + slot * nv + u] + 2 * r;
                        values[off] += scale * m[a + k * (2 * u)];
                        values[off + 1] += scale * m[a + k * (2 * u + 1)];
                    }
                }
                *cursor += slots.len() * nv;
            }
        }
    }

    /// Finish: build the pattern if this was the recording pass (stored into `store`), and add
    /// A (W ⊗ I₂) into the position columns of `out` (row of DOF d: `rows[d]`).
    pub fn finish(
        self,
        model_sizes: (usize, usize, usize),
        store: &mut Option<RestForcePattern>,
        w: &[f64],
        nq: usize,
        rows: &[Option<usize>],
        out: MatMut<'_, f64>,
    ) {
        match self {
            RestForce::Record(list) => {
                let p = RestForcePattern::build(model_sizes.0, model_sizes.1, model_sizes.2, &list);
                let mut fill = RestForce::new(Some(&p));
                for e in &list {
                    fill.add(&e.dofs, &e.verts, &e.m, 1.0);
                }
                if let RestForce::Fill { values, .. } = fill {
                    p.multiply(&values, w, nq, rows, out);
                }
                *store = Some(p);
            }
            RestForce::Fill {
                pattern, values, ..
            } => pattern.multiply(&values, w, nq, rows, out),
        }
    }
}
