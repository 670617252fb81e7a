//! The constant rest Jacobian ∂x̄/∂q (paper eq. 4, docs/DESIGN.md §4/§6): rod vertices r̄ = H q
//! (sparse Catmull-Rom rows), interior fabric vertices m̄ = −L_m⁻¹ L_r H q (dense, one
//! multi-right-hand-side harmonic solve). x and y decouple: ∂x̄_v/∂q_i = w_vi · I₂, so one scalar
//! weight per (vertex, control point) describes it. Constant while the topology is fixed.

use crate::design::spline::Row;
use crate::design::topology::Sampling;
use crate::error::Result;
use crate::mesh::harmonic::Harmonic;
use faer::Mat;

pub struct RestJacobian {
    pub n_controls: usize,
    rows: Vec<Row>,
    /// n_int × Q weights of the interior vertices.
    interior: Mat<f64>,
    /// All weights, V × Q row-major (for dense products).
    dense: Vec<f64>,
}

impl RestJacobian {
    pub fn new(
        sampling: &Sampling,
        harmonic: Option<&mut Harmonic>,
        n_controls: usize,
    ) -> Result<Self> {
        let rows = sampling.rows.clone();
        let interior = match harmonic {
            Some(h) => {
                let mut hq = Mat::<f64>::zeros(rows.len(), n_controls);
                for (v, r) in rows.iter().enumerate() {
                    for &(i, w) in &r.0 {
                        hq[(v, i)] += w;
                    }
                }
                h.interpolate_columns(hq.as_ref())?
            }
            None => Mat::zeros(0, n_controls),
        };
        let nv = rows.len() + interior.nrows();
        let mut dense = vec![0.0; nv * n_controls];
        for (v, r) in rows.iter().enumerate() {
            for &(i, w) in &r.0 {
                dense[v * n_controls + i] += w;
            }
        }
        for k in 0..interior.nrows() {
            for i in 0..n_controls {
                dense[(rows.len() + k) * n_controls + i] = interior[(k, i)];
            }
        }
        Ok(RestJacobian {
            n_controls,
            rows,
            interior,
            dense,
        })
    }

    /// ∂x̄_v/∂q_i at `[v·Q + i]`.
    pub fn dense_row_major(&self) -> &[f64] {
        &self.dense
    }

    pub fn n_vertices(&self) -> usize {
        self.rows.len() + self.interior.nrows()
    }

    /// Calls f(i, w) for every control point i with a nonzero weight w = ∂x̄_v/∂q_i.
    pub fn for_each_weight(&self, v: usize, mut f: impl FnMut(usize, f64)) {
        if let Some(r) = self.rows.get(v) {
            for &(i, w) in &r.0 {
                if w != 0.0 {
                    f(i, w);
                }
            }
        } else {
            let k = v - self.rows.len();
            for i in 0..self.n_controls {
                let w = self.interior[(k, i)];
                if w != 0.0 {
                    f(i, w);
                }
            }
        }
    }
}
