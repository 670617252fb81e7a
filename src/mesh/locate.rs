//! Point location in a planar triangle mesh (a uniform grid of triangle bounding boxes) and
//! nearest-vertex queries: used to carry a deployed shape over to a new mesh after a remesh.

/// Uniform-grid index of a planar triangle mesh.
pub struct Locator<'a> {
    pos: &'a [[f64; 2]],
    tris: &'a [[usize; 3]],
    lo: [f64; 2],
    cell: f64,
    dims: [usize; 2],
    /// CSR buckets: triangles overlapping each cell.
    start: Vec<usize>,
    items: Vec<usize>,
}

impl<'a> Locator<'a> {
    /// Cells about the mean triangle size, so a query tests a handful of triangles.
    pub fn new(pos: &'a [[f64; 2]], tris: &'a [[usize; 3]]) -> Self {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in pos {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        if pos.is_empty() {
            lo = [0.0; 2];
            hi = [1.0; 2];
        }
        let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-9);
        let area = (hi[0] - lo[0]).max(1e-9) * (hi[1] - lo[1]).max(1e-9);
        let cell = (area / tris.len().max(1) as f64).sqrt().max(extent * 1e-4);
        let dims = [
            ((hi[0] - lo[0]) / cell) as usize + 1,
            ((hi[1] - lo[1]) / cell) as usize + 1,
        ];
        let mut l = Locator {
            pos,
            tris,
            lo,
            cell,
            dims,
            start: vec![0; dims[0] * dims[1] + 1],
            items: Vec::new(),
        };
        // Two passes (count, fill) over each triangle's bounding-box cells.
        for pass in 0..2 {
            let mut fill = l.start.clone();
            for (t, tri) in tris.iter().enumerate() {
                let (c0, c1) = l.bbox_cells(tri);
                for cy in c0[1]..=c1[1] {
                    for cx in c0[0]..=c1[0] {
                        let c = cy * dims[0] + cx;
                        if pass == 0 {
                            l.start[c + 1] += 1;
                        } else {
                            l.items[fill[c]] = t;
                            fill[c] += 1;
                        }
                    }
                }
            }
            if pass == 0 {
                for c in 0..dims[0] * dims[1] {
                    l.start[c + 1] += l.start[c];
                }
                l.items = vec![0; l.start[dims[0] * dims[1]]];
            }
        }
        l
    }

    fn cell_of(&self, p: [f64; 2]) -> [usize; 2] {
        let f = |k: usize| {
            (((p[k] - self.lo[k]) / self.cell).floor().max(0.0) as usize).min(self.dims[k] - 1)
        };
        [f(0), f(1)]
    }

    fn bbox_cells(&self, t: &[usize; 3]) -> ([usize; 2], [usize; 2]) {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for &v in t {
            for k in 0..2 {
                lo[k] = lo[k].min(self.pos[v][k]);
                hi[k] = hi[k].max(self.pos[v][k]);
            }
        }
        (self.cell_of(lo), self.cell_of(hi))
    }

    /// The triangle containing `p` and its barycentric coordinates (tolerance 1e-9 relative
    /// to the triangle, so points on shared edges find one of their triangles), or None.
    pub fn locate(&self, p: [f64; 2]) -> Option<(usize, [f64; 3])> {
        let c = self.cell_of(p);
        let cell = c[1] * self.dims[0] + c[0];
        let mut best: Option<(usize, [f64; 3], f64)> = None;
        for &t in &self.items[self.start[cell]..self.start[cell + 1]] {
            let b = barycentric(self.pos, &self.tris[t], p);
            let worst = b[0].min(b[1]).min(b[2]);
            if worst >= -1e-9 && best.is_none_or(|(_, _, w)| worst > w) {
                best = Some((t, b, worst));
            }
        }
        best.map(|(t, b, _)| (t, b))
    }
}

/// Barycentric coordinates of `p` in triangle `t` (NaN-free for non-degenerate triangles).
pub fn barycentric(pos: &[[f64; 2]], t: &[usize; 3], p: [f64; 2]) -> [f64; 3] {
    let (a, b, c) = (pos[t[0]], pos[t[1]], pos[t[2]]);
    let det = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
    if det == 0.0 {
        return [f64::NEG_INFINITY; 3];
    }
    let l1 = ((p[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (p[1] - a[1])) / det;
    let l2 = ((b[0] - a[0]) * (p[1] - a[1]) - (p[0] - a[0]) * (b[1] - a[1])) / det;
    [1.0 - l1 - l2, l1, l2]
}

/// Index of the point of `pos` nearest to `p` (lowest index on ties); None if `pos` is empty.
pub fn nearest(pos: &[[f64; 2]], p: [f64; 2]) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (i, q) in pos.iter().enumerate() {
        let d = (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2);
        if best.is_none_or(|(_, b)| d < b) {
            best = Some((i, d));
        }
    }
    best.map(|b| b.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn locates_every_point_of_a_grid_mesh_exactly() {
        // 4 × 3 grid of unit squares split into triangles.
        let (nx, ny) = (5, 4);
        let pos: Vec<[f64; 2]> = (0..ny)
            .flat_map(|j| (0..nx).map(move |i| [i as f64, j as f64 * 1.5]))
            .collect();
        let mut tris = Vec::new();
        for j in 0..ny - 1 {
            for i in 0..nx - 1 {
                let v = j * nx + i;
                tris.push([v, v + 1, v + nx + 1]);
                tris.push([v, v + nx + 1, v + nx]);
            }
        }
        let l = Locator::new(&pos, &tris);
        for k in 0..200 {
            let p = [
                (k as f64 * 0.618).fract() * 4.0,
                (k as f64 * 0.414).fract() * 4.5,
            ];
            let (t, b) = l.locate(p).expect("inside");
            let q = (0..3).fold([0.0; 2], |acc, i| {
                [
                    acc[0] + b[i] * pos[tris[t][i]][0],
                    acc[1] + b[i] * pos[tris[t][i]][1],
                ]
            });
            assert!((q[0] - p[0]).abs() < 1e-12 && (q[1] - p[1]).abs() < 1e-12);
            assert!(b.iter().all(|&x| x >= -1e-9));
        }
        assert!(l.locate([-0.5, 1.0]).is_none());
        assert!(l.locate([4.0 + 1e-3, 1.0]).is_none());
        assert_eq!(nearest(&pos, [3.9, 0.1]), Some(4));
    }
}
