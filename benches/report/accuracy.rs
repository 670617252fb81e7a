//! Shape error between two resolutions of one design: the deformed surfaces are compared at the
//! same layout points (the reference mesh's vertices, located barycentrically in the coarse
//! layout mesh), after the best rigid alignment (Kabsch), since each resolution's 3-2-1 gauge
//! picks different vertices.

use nalgebra::Vector3;

pub struct Solution {
    pub layout: Vec<[f64; 2]>,
    pub positions: Vec<[f64; 3]>,
    pub triangles: Vec<[usize; 3]>,
}

struct Grid {
    lo: [f64; 2],
    cell: f64,
    nx: usize,
    ny: usize,
    bins: Vec<Vec<usize>>,
}

fn bary(l: &[[f64; 2]], t: &[usize; 3], p: [f64; 2]) -> [f64; 3] {
    let (a, b, c) = (l[t[0]], l[t[1]], l[t[2]]);
    let det = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
    let l1 = ((p[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (p[1] - a[1])) / det;
    let l2 = ((b[0] - a[0]) * (p[1] - a[1]) - (p[0] - a[0]) * (b[1] - a[1])) / det;
    [1.0 - l1 - l2, l1, l2]
}

impl Grid {
    fn new(s: &Solution) -> Grid {
        let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
        for p in &s.layout {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let area = (hi[0] - lo[0]) * (hi[1] - lo[1]);
        let cell = (area / s.triangles.len().max(1) as f64).sqrt().max(1e-9) * 2.0;
        let nx = ((hi[0] - lo[0]) / cell).ceil() as usize + 1;
        let ny = ((hi[1] - lo[1]) / cell).ceil() as usize + 1;
        let mut bins = vec![Vec::new(); nx * ny];
        for (i, t) in s.triangles.iter().enumerate() {
            let (mut a, mut b) = ([f64::MAX; 2], [f64::MIN; 2]);
            for &v in t {
                for k in 0..2 {
                    a[k] = a[k].min(s.layout[v][k]);
                    b[k] = b[k].max(s.layout[v][k]);
                }
            }
            let (i0, i1) = (
                ((a[0] - lo[0]) / cell) as usize,
                ((b[0] - lo[0]) / cell) as usize,
            );
            let (j0, j1) = (
                ((a[1] - lo[1]) / cell) as usize,
                ((b[1] - lo[1]) / cell) as usize,
            );
            for ix in i0..=i1.min(nx - 1) {
                for jy in j0..=j1.min(ny - 1) {
                    bins[jy * nx + ix].push(i);
                }
            }
        }
        Grid {
            lo,
            cell,
            nx,
            ny,
            bins,
        }
    }

    /// The triangle whose barycentric coordinates of p have the largest minimum (p inside: ≥ 0).
    fn locate(&self, s: &Solution, p: [f64; 2]) -> (usize, [f64; 3]) {
        let ix = (((p[0] - self.lo[0]) / self.cell).max(0.0) as usize).min(self.nx - 1);
        let jy = (((p[1] - self.lo[1]) / self.cell).max(0.0) as usize).min(self.ny - 1);
        let mut best = (usize::MAX, [0.0; 3], f64::MIN);
        for r in 0..4usize {
            for x in ix.saturating_sub(r)..=(ix + r).min(self.nx - 1) {
                for y in jy.saturating_sub(r)..=(jy + r).min(self.ny - 1) {
                    for &t in &self.bins[y * self.nx + x] {
                        let b = bary(&s.layout, &s.triangles[t], p);
                        let m = b[0].min(b[1]).min(b[2]);
                        if m > best.2 {
                            best = (t, b, m);
                        }
                    }
                }
            }
            if best.2 >= -1e-9 {
                break;
            }
        }
        let mut b = best.1.map(|v| v.max(0.0));
        let sum = b[0] + b[1] + b[2];
        b.iter_mut().for_each(|v| *v /= sum);
        (best.0, b)
    }
}

/// (RMS, max) distance between `coarse` interpolated at the reference's layout vertices and the
/// reference's deformed vertices, after rigid alignment, both divided by `diameter`.
pub fn shape_error(coarse: &Solution, reference: &Solution, diameter: f64) -> (f64, f64) {
    let g = Grid::new(coarse);
    let n = reference.layout.len();
    let mut a = Vec::with_capacity(n);
    for p in &reference.layout {
        let (t, b) = g.locate(coarse, *p);
        let tri = coarse.triangles[t];
        let mut x = Vector3::zeros();
        for k in 0..3 {
            let q = coarse.positions[tri[k]];
            x += b[k] * Vector3::new(q[0], q[1], q[2]);
        }
        a.push(x);
    }
    let bvec: Vec<Vector3<f64>> = reference
        .positions
        .iter()
        .map(|q| Vector3::new(q[0], q[1], q[2]))
        .collect();
    let flat = |v: &[Vector3<f64>]| v.iter().flat_map(|p| [p.x, p.y, p.z]).collect::<Vec<f64>>();
    let (r, ca, cb) = kps::align::kabsch(&flat(&a), &flat(&bvec));
    let (ca, cb) = (Vector3::from(ca), Vector3::from(cb));
    let (mut s2, mut mx) = (0.0, 0.0f64);
    for i in 0..n {
        let e = (r * (a[i] - ca) + cb - bvec[i]).norm();
        s2 += e * e;
        mx = mx.max(e);
    }
    ((s2 / n as f64).sqrt() / diameter, mx / diameter)
}
