//! The output frame: where reported positions live (positions, exports, S, modes, targets).
//!
//! The solver fixes rigid motions with a 3-2-1 gauge per anchor-free component (`gauge`), so its
//! positions carry an arbitrary rigid motion: which vertices the gauge holds. Users get every
//! anchor-free component placed by one rule that depends on its shape and layout only:
//!
//! > the deployed rod network is placed where it best overlays its flat layout: the rigid motion
//! > (proper rotation R, translation) minimizing Σ w_i |X_i − L_i|² over the component's rod
//! > vertices, L_i = (layout_i, 0), w_i = the vertex's rest rod length (half of each incident
//! > simulated rod edge, from the layout the scene was built from).
//!
//! So its length-weighted rod centroid sits over the layout's, at z = 0, and it is turned as
//! little as possible away from how it was drawn: the best-fit overlay of a rod network on its
//! flat layout is upright (a dome is not tilted, a saddle is level), buckling keeps its side of
//! the layout (a proper rotation cannot flip a dome without mirroring its footprint), and the
//! rule is independent of the gauge, of the mesh resolution (length weights, to discretization
//! error) and equivariant under a rigid motion of the layout (rotate the drawing, the result
//! rotates with it). It is smooth in the shape, so successive states (edits, steps) move only by
//! what the shape changes, and S in this frame is the derivative of what is reported.
//!
//! Components with an anchor are reported as solved: the anchors' frame is the world; those
//! whose anchors lie on one line can still turn about it and are turned upright (`Axis`). A
//! component whose rod network is collinear (a single straight rod) has no unique rotation; it
//! is only translated (rotation as solved).
//!
//! Solution (weighted Kabsch): with a_i = x_i − c_x, ℓ_i = L_i − c_L (weighted centroids),
//! H = Σ w a_i ℓ_iᵀ = U Σ Vᵀ, R = V diag(1, 1, det(V Uᵀ)) Uᵀ; X = R (x − c_x) + c_L for every
//! vertex of the component.
//!
//! Linearization (for S): the optimum satisfies Σ w Y_i × ℓ_i = 0 (Y_i = X_i − c_L; the
//! derivative of the objective along R → exp([ε]×) R is −2 ε·Σ w Y_i × ℓ_i). Differentiating it
//! with δY_i = δφ × Y_i + R(δx_i − δc_x) gives
//! A δφ = −Σ w [(R δx_i) × ℓ_i + Y_i × δL_i], A = Σ w (Y_i ℓ_iᵀ − (Y_i·ℓ_i) I),
//! and δX_i = δφ × Y_i + R δx_i + δc_L − R δc_x for every vertex of the component.

use crate::model::system::Model;
use nalgebra::{Matrix3, Vector3};

/// Singular-value ratio σ₂/σ₁ of the cross-covariance below which the rotation is not unique
/// (a collinear rod network): such a component is only translated.
const COLLINEAR: f64 = 1e-9;

/// One connected component of the model.
#[derive(Clone, Debug)]
struct Part {
    /// Every vertex of the component (moved by its placement).
    vertices: Vec<usize>,
    /// Rod vertices and their weights (rest rod length), Σ w = `wsum`.
    frame: Vec<(usize, f64)>,
    wsum: f64,
    /// Held by anchors: reported as solved, or turned about the anchors' line (`Axis`).
    anchored: bool,
    /// The part's anchored vertices.
    anchors: Vec<usize>,
}

/// The placement of one component: X = r (x − cx) + cl; `rotates` is false where the rotation
/// is not unique (collinear rods; r = I).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    pub r: Matrix3<f64>,
    pub cx: Vector3<f64>,
    pub cl: Vector3<f64>,
    rotates: bool,
    /// A⁻¹ of the linearization (zero when not rotating).
    a_inv: Matrix3<f64>,
    /// Anchors on one line: the part is turned about it instead (`cx = cl` = anchor a1).
    axis: Option<Axis>,
}

/// A part whose anchors lie on one line (e.g. two pins) can still turn about that line: it is
/// turned so that its weighted rod centroid lies in the vertical plane through the line, above
/// it for `initial: up` (below for `down`; on its side as solved for `initial.z`).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Axis {
    /// The first anchored vertex and the one farthest from it, |x_a2 − x_a1| = s.
    a1: usize,
    a2: usize,
    s: f64,
    /// Unit line direction u, horizontal normal h = u × ẑ/|u × ẑ| (|u × ẑ| = hn).
    u: Vector3<f64>,
    h: Vector3<f64>,
    hn: f64,
    /// Weighted rod centroid offset from a1, output frame.
    d: Vector3<f64>,
}

/// Per rod vertex v, `f(v, emit)` calls `emit(j, (∂x̄_v/∂p_j, ∂ȳ_v/∂p_j))` for its nonzero columns.
pub type LayoutDerivative<'a> = dyn Fn(usize, &mut dyn FnMut(usize, [f64; 2])) + 'a;

/// The output-frame rule of a scene's topology (weights fixed when the scene is built).
#[derive(Clone, Debug)]
pub struct OutputFrame {
    parts: Vec<Part>,
    n_vertices: usize,
    /// Side of a part turned about its anchors' line: +1 up, −1 down, 0 as solved.
    up: f64,
}

/// Placements of all components at one state (None: anchored, reported as solved).
#[derive(Clone, Debug, PartialEq)]
pub struct Placements {
    per_part: Vec<Option<Placement>>,
}

/// The derivative of output positions, δX_v = R δx_v + δφ_j × Y_v + τ_j for parameter j
/// (module doc), in a compact form: per component R, per vertex Y_v, per column and component
/// (δφ_j, τ_j). Anchored components pass δx through.
#[derive(Clone, Debug)]
pub struct FrameJacobian {
    part: Vec<u32>,
    r: Vec<Matrix3<f64>>,
    y: Vec<Vector3<f64>>,
    cols: Vec<(Vector3<f64>, Vector3<f64>)>,
    n_parts: usize,
}

impl FrameJacobian {
    /// Entry (row, j) of the output-frame derivative, given the solver-frame derivative's
    /// column j as `dx(row)` (only the rows of that vertex are read).
    #[inline]
    pub fn entry(&self, row: usize, j: usize, dx: impl Fn(usize) -> f64) -> f64 {
        let (v, k) = (row / 3, row % 3);
        let c = self.part[v];
        if c == u32::MAX {
            return dx(row);
        }
        let c = c as usize;
        let r = &self.r[c];
        let rd = r[(k, 0)] * dx(3 * v) + r[(k, 1)] * dx(3 * v + 1) + r[(k, 2)] * dx(3 * v + 2);
        let (dphi, tau) = &self.cols[j * self.n_parts + c];
        rd + dphi.cross(&self.y[v])[k] + tau[k]
    }

    /// The output-frame change Σ_j S_out[:, j] dp_j (3V) from the solver-frame change
    /// `dx` = Σ_j S[:, j] dp_j (its first 3V entries are read).
    pub fn combine(&self, dp: &[f64], dx: &[f64], out: &mut [f64]) {
        let mut sum = vec![(Vector3::zeros(), Vector3::zeros()); self.n_parts];
        for (j, &d) in dp.iter().enumerate() {
            if d != 0.0 {
                for (c, s) in sum.iter_mut().enumerate() {
                    let (dphi, tau) = &self.cols[j * self.n_parts + c];
                    s.0 += dphi * d;
                    s.1 += tau * d;
                }
            }
        }
        for (v, o) in out.chunks_exact_mut(3).enumerate() {
            let d = Vector3::new(dx[3 * v], dx[3 * v + 1], dx[3 * v + 2]);
            let c = self.part[v];
            let y = if c == u32::MAX {
                d
            } else {
                let (phi, tau) = &sum[c as usize];
                self.r[c as usize] * d + phi.cross(&self.y[v]) + tau
            };
            o.copy_from_slice(y.as_slice());
        }
    }

    /// Column j (3V) of the output-frame derivative from the solver-frame column `dx` (3V).
    pub fn column(&self, j: usize, dx: &[f64], out: &mut [f64]) {
        for (row, o) in out.iter_mut().enumerate() {
            *o = self.entry(row, j, |i| dx[i]);
        }
    }
}

fn v3(p: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(p[0], p[1], p[2])
}

fn l3(p: &[f64; 2]) -> Vector3<f64> {
    Vector3::new(p[0], p[1], 0.0)
}

impl OutputFrame {
    /// The rule for `model` with rest layout `layout` (the weights' source) and the anchored
    /// vertices `anchored`. A component without simulated rod edges (all ghost) weighs its
    /// vertices by fabric area (`Model::vertex_weight`), or uniformly if it has none.
    /// `up` (+1 `initial: up`, −1 `down`, 0 `initial.z`) picks the side of parts whose anchors
    /// leave a turn about one line free.
    pub fn new(model: &Model, layout: &[[f64; 2]], anchored: &[usize], up: f64) -> Self {
        let nv = model.n_vertices;
        let mut w = vec![0.0; nv];
        for &[a, b] in &model.edge_v {
            let l = (layout[a][0] - layout[b][0]).hypot(layout[a][1] - layout[b][1]);
            w[a] += 0.5 * l;
            w[b] += 0.5 * l;
        }
        let mut held = vec![false; model.n_components];
        for &v in anchored {
            held[model.component[v]] = true;
        }
        let mut parts: Vec<Part> = (0..model.n_components)
            .map(|c| Part {
                vertices: Vec::new(),
                frame: Vec::new(),
                wsum: 0.0,
                anchored: held[c],
                anchors: Vec::new(),
            })
            .collect();
        for v in 0..nv {
            parts[model.component[v]].vertices.push(v);
        }
        let mut sorted = anchored.to_vec();
        sorted.sort_unstable();
        sorted.dedup();
        for v in sorted {
            parts[model.component[v]].anchors.push(v);
        }
        for p in &mut parts {
            let pick = |f: &dyn Fn(usize) -> f64| -> Vec<(usize, f64)> {
                p.vertices
                    .iter()
                    .map(|&v| (v, f(v)))
                    .filter(|&(_, x)| x > 0.0)
                    .collect()
            };
            let mut frame = pick(&|v| w[v]);
            if frame.is_empty() {
                frame = pick(&|v| model.vertex_weight.get(v).copied().unwrap_or(0.0));
            }
            if frame.is_empty() {
                frame = p.vertices.iter().map(|&v| (v, 1.0)).collect();
            }
            p.wsum = frame.iter().map(|f| f.1).sum();
            p.frame = frame;
        }
        OutputFrame {
            parts,
            n_vertices: nv,
            up,
        }
    }

    /// The placements at solver positions `x` for the current rest layout `layout`.
    pub fn place(&self, x: &[[f64; 3]], layout: &[[f64; 2]]) -> Placements {
        let per_part = self
            .parts
            .iter()
            .map(|p| {
                if p.anchored {
                    place_on_axis(p, x, self.up)
                } else {
                    Some(place_part(p, x, layout))
                }
            })
            .collect();
        Placements { per_part }
    }

    /// Per vertex, the rotation `apply` turns it by (identity where a part is reported as
    /// solved): directions attached to the shape (rod material frames) map with it.
    pub fn rotations(&self, pl: &Placements) -> Vec<Matrix3<f64>> {
        let mut out = vec![Matrix3::identity(); self.n_vertices];
        for (p, q) in self.parts.iter().zip(&pl.per_part) {
            if let Some(q) = q {
                for &v in &p.vertices {
                    out[v] = q.r;
                }
            }
        }
        out
    }

    /// Positions `x` (solver frame) in the output frame.
    pub fn apply(&self, pl: &Placements, x: &[[f64; 3]]) -> Vec<[f64; 3]> {
        let mut out = x.to_vec();
        for (p, q) in self.parts.iter().zip(&pl.per_part) {
            if let Some(q) = q {
                for &v in &p.vertices {
                    let y = q.r * (v3(&x[v]) - q.cx) + q.cl;
                    out[v] = [y.x, y.y, y.z];
                }
            }
        }
        out
    }

    /// The output-frame derivative of the positions with respect to `np` parameters, given the
    /// solver-frame derivative `dx(row, j)` (row = 3v + axis) and, per frame vertex v, the
    /// layout derivative: `dlayout(v, emit)` calls `emit(j, (∂x̄_v/∂p_j, ∂ȳ_v/∂p_j))` for its
    /// nonzero columns. `x_out` = the output positions at the placement `pl`.
    pub fn jacobian(
        &self,
        pl: &Placements,
        x_out: &[[f64; 3]],
        layout: &[[f64; 2]],
        np: usize,
        dx: &dyn Fn(usize, usize) -> f64,
        dlayout: &LayoutDerivative,
    ) -> FrameJacobian {
        let n_parts = self.parts.len();
        let mut part = vec![u32::MAX; self.n_vertices];
        let mut r = vec![Matrix3::identity(); n_parts];
        let mut y = vec![Vector3::zeros(); self.n_vertices];
        let mut cols = vec![(Vector3::zeros(), Vector3::zeros()); np * n_parts];
        for (c, (p, q)) in self.parts.iter().zip(&pl.per_part).enumerate() {
            let Some(q) = q else { continue };
            r[c] = q.r;
            for &v in &p.vertices {
                part[v] = c as u32;
                y[v] = v3(&x_out[v]) - q.cl;
            }
            if let Some(ax) = &q.axis {
                axis_columns(p, q, ax, np, dx, &mut cols, n_parts, c);
                continue;
            }
            // Per column: Σ w δx_v, Σ w δL_v, and the rotation's right-hand side.
            let mut dcx = vec![Vector3::zeros(); np];
            let mut dcl = vec![Vector3::zeros(); np];
            let mut rhs = vec![Vector3::zeros(); np];
            for &(v, w) in &p.frame {
                let l = l3(&layout[v]) - q.cl;
                for j in 0..np {
                    let d = Vector3::new(dx(3 * v, j), dx(3 * v + 1, j), dx(3 * v + 2, j));
                    dcx[j] += w * d;
                    if q.rotates {
                        rhs[j] -= w * (q.r * d).cross(&l);
                    }
                }
                dlayout(v, &mut |j, d| {
                    let d = Vector3::new(d[0], d[1], 0.0);
                    dcl[j] += w * d;
                    if q.rotates {
                        rhs[j] -= w * y[v].cross(&d);
                    }
                });
            }
            for j in 0..np {
                let dphi = q.a_inv * rhs[j];
                let tau = (dcl[j] - q.r * dcx[j]) / p.wsum;
                cols[j * n_parts + c] = (dphi, tau);
            }
        }
        FrameJacobian {
            part,
            r,
            y,
            cols,
            n_parts,
        }
    }

    /// Whether any component is placed by the rule (has no anchor).
    pub fn moves_anything(&self) -> bool {
        self.parts
            .iter()
            .any(|p| !p.anchored || p.anchors.len() >= 2)
    }
}

fn place_part(p: &Part, x: &[[f64; 3]], layout: &[[f64; 2]]) -> Placement {
    let (mut cx, mut cl) = (Vector3::zeros(), Vector3::zeros());
    for &(v, w) in &p.frame {
        cx += w * v3(&x[v]);
        cl += w * l3(&layout[v]);
    }
    cx /= p.wsum;
    cl /= p.wsum;
    let mut h = Matrix3::zeros();
    for &(v, w) in &p.frame {
        h += w * (v3(&x[v]) - cx) * (l3(&layout[v]) - cl).transpose();
    }
    let svd = h.svd(true, true);
    let (u, vt) = (svd.u.expect("u"), svd.v_t.expect("v_t"));
    let sv = svd.singular_values;
    // (the reflection fix below goes on the smallest singular value's pair, wherever it is)
    let k_min = (0..3).min_by(|&a, &b| sv[a].total_cmp(&sv[b])).expect("3");
    let mut s = [sv[0], sv[1], sv[2]];
    s.sort_by(|a, b| b.total_cmp(a));
    if !(s[1] > COLLINEAR * s[0]) {
        return Placement {
            r: Matrix3::identity(),
            cx,
            cl,
            rotates: false,
            a_inv: Matrix3::zeros(),
            axis: None,
        };
    }
    let mut d = Matrix3::identity();
    if (vt.transpose() * u.transpose()).determinant() < 0.0 {
        d[(k_min, k_min)] = -1.0;
    }
    let r = vt.transpose() * d * u.transpose();
    let mut a = Matrix3::zeros();
    for &(v, w) in &p.frame {
        let y = r * (v3(&x[v]) - cx);
        let l = l3(&layout[v]) - cl;
        a += w * (y * l.transpose() - Matrix3::identity() * y.dot(&l));
    }
    Placement {
        r,
        cx,
        cl,
        rotates: true,
        a_inv: a.try_inverse().unwrap_or_else(Matrix3::zeros),
        axis: None,
    }
}

/// The placement of an anchored part whose anchors lie on one (non-vertical) line: a turn by θ
/// about it (`Axis`); None when the anchors hold the part fully (≥ 3 not on a line), are one
/// point, the line is vertical, or the centroid lies on the line.
fn place_on_axis(p: &Part, x: &[[f64; 3]], up: f64) -> Option<Placement> {
    let a1 = *p.anchors.first()?;
    let p1 = v3(&x[a1]);
    let a2 = *p
        .anchors
        .iter()
        .max_by(|&&a, &&b| (v3(&x[a]) - p1).norm().total_cmp(&(v3(&x[b]) - p1).norm()))?;
    let s = (v3(&x[a2]) - p1).norm();
    let scale = p
        .frame
        .iter()
        .map(|&(v, _)| (v3(&x[v]) - p1).norm())
        .fold(0.0, f64::max);
    if !(s > 1e-9 * scale) {
        return None;
    }
    let u = (v3(&x[a2]) - p1) / s;
    let off_line = |v: usize| {
        let d = v3(&x[v]) - p1;
        (d - u * d.dot(&u)).norm()
    };
    if p.anchors.iter().any(|&v| off_line(v) > 1e-9 * s) {
        return None;
    }
    let hz = u.cross(&Vector3::z());
    let hn = hz.norm();
    if !(hn > 1e-6) {
        return None;
    }
    let h = hz / hn;
    let mut d0 = Vector3::zeros();
    for &(v, w) in &p.frame {
        d0 += w * (v3(&x[v]) - p1);
    }
    d0 /= p.wsum;
    let dperp = d0 - u * d0.dot(&u);
    if !(dperp.norm() > 1e-12 * scale) {
        return None;
    }
    let zp = (Vector3::z() - u * u.z).normalize();
    let side = if up != 0.0 {
        up.signum()
    } else if zp.dot(&dperp) < 0.0 {
        -1.0
    } else {
        1.0
    };
    let t = zp * side;
    let theta = u.dot(&dperp.cross(&t)).atan2(dperp.dot(&t));
    let r =
        nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_unchecked(u), theta).into_inner();
    Some(Placement {
        r,
        cx: p1,
        cl: p1,
        rotates: false,
        a_inv: Matrix3::zeros(),
        axis: Some(Axis {
            a1,
            a2,
            s,
            u,
            h,
            hn,
            d: r * d0,
        }),
    })
}

/// Per column j of an axis placement (module doc of `Axis`): X = R(x − a₁) + a₁ with R the turn
/// about u = (a₂ − a₁)/s. The anchors map to themselves, which fixes the rotation's part normal
/// to u: s δφ⊥ × u = (I − R)(δa₂ − δa₁), δφ⊥ = u × (I − R)(δa₂ − δa₁)/s. The turn δθ about u
/// keeps h·D = 0 (D the weighted centroid offset): 0 = δh·D + h·(δθ u × D + δφ⊥ × D + R(δx̄ − δa₁)),
/// δu = (I − uuᵀ)(δa₂ − δa₁)/s, δh = (I − hhᵀ)(δu × ẑ)/|u × ẑ|. Then δX = δφ × (X − a₁) + R δx
/// + (δa₁ − R δa₁).
#[allow(clippy::too_many_arguments)]
fn axis_columns(
    p: &Part,
    q: &Placement,
    ax: &Axis,
    np: usize,
    dx: &dyn Fn(usize, usize) -> f64,
    cols: &mut [(Vector3<f64>, Vector3<f64>)],
    n_parts: usize,
    c: usize,
) {
    let (u, h, d, r) = (ax.u, ax.h, ax.d, q.r);
    let huxd = h.dot(&u.cross(&d));
    for j in 0..np {
        let dv = |v: usize| Vector3::new(dx(3 * v, j), dx(3 * v + 1, j), dx(3 * v + 2, j));
        let (da1, da2) = (dv(ax.a1), dv(ax.a2));
        let mut dxbar = Vector3::zeros();
        for &(v, w) in &p.frame {
            dxbar += w * dv(v);
        }
        dxbar /= p.wsum;
        let e = da2 - da1;
        let dphi_perp = u.cross(&(e - r * e)) / ax.s;
        let du = (e - u * u.dot(&e)) / ax.s;
        let dhz = du.cross(&Vector3::z());
        let dh = (dhz - h * h.dot(&dhz)) / ax.hn;
        let dtheta = if huxd != 0.0 {
            -(dh.dot(&d) + h.dot(&dphi_perp.cross(&d)) + h.dot(&(r * (dxbar - da1)))) / huxd
        } else {
            0.0
        };
        cols[j * n_parts + c] = (u * dtheta + dphi_perp, da1 - r * da1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A part made by hand: 40 points of a bent, noisy curve, weights varying.
    fn sample() -> (Part, Vec<[f64; 3]>, Vec<[f64; 2]>) {
        let n = 40;
        let layout: Vec<[f64; 2]> = (0..n)
            .map(|i| {
                let t = i as f64 / n as f64 * std::f64::consts::TAU;
                [30.0 * t.cos() + 3.0, 20.0 * t.sin() - 1.0]
            })
            .collect();
        let x: Vec<[f64; 3]> = layout
            .iter()
            .enumerate()
            .map(|(i, l)| {
                let z = 0.02 * (l[0] * l[0] - l[1] * l[1]) + (i as f64 * 0.7).sin();
                [0.9 * l[0] + 0.1 * z, 0.95 * l[1], z]
            })
            .collect();
        let frame: Vec<(usize, f64)> = (0..n).map(|i| (i, 1.0 + (i % 3) as f64)).collect();
        let wsum = frame.iter().map(|f| f.1).sum();
        let part = Part {
            vertices: (0..n).collect(),
            frame,
            wsum,
            anchored: false,
            anchors: Vec::new(),
        };
        (part, x, layout)
    }

    fn frame_of(p: Part) -> OutputFrame {
        let n = p.vertices.len();
        OutputFrame {
            parts: vec![p],
            n_vertices: n,
            up: 1.0,
        }
    }

    fn rigid(x: &[[f64; 3]], r: &Matrix3<f64>, t: Vector3<f64>) -> Vec<[f64; 3]> {
        x.iter()
            .map(|p| {
                let y = r * v3(p) + t;
                [y.x, y.y, y.z]
            })
            .collect()
    }

    /// Largest difference between column j of `jac` and central differences (step h) of
    /// place + apply along x + t·dx(·, j), layout + t·dl(·, j); with the largest FD entry.
    #[allow(clippy::too_many_arguments)]
    fn fd_column_error(
        f: &OutputFrame,
        jac: &FrameJacobian,
        x: &[[f64; 3]],
        layout: &[[f64; 2]],
        dx: &dyn Fn(usize, usize) -> f64,
        dl: &dyn Fn(usize, usize) -> [f64; 2],
        j: usize,
        h: f64,
    ) -> (f64, f64) {
        let n = x.len();
        let at = |t: f64| {
            let xs: Vec<[f64; 3]> = (0..n)
                .map(|v| [0, 1, 2].map(|k| x[v][k] + t * dx(3 * v + k, j)))
                .collect();
            let ls: Vec<[f64; 2]> = (0..n)
                .map(|v| {
                    [
                        layout[v][0] + t * dl(v, j)[0],
                        layout[v][1] + t * dl(v, j)[1],
                    ]
                })
                .collect();
            f.apply(&f.place(&xs, &ls), &xs)
        };
        let col: Vec<f64> = (0..3 * n).map(|i| dx(i, j)).collect();
        let mut an = vec![0.0; 3 * n];
        jac.column(j, &col, &mut an);
        let (a, b) = (at(h), at(-h));
        let (mut err, mut scale) = (0.0f64, 0.0f64);
        for v in 0..n {
            for k in 0..3 {
                let fd = (a[v][k] - b[v][k]) / (2.0 * h);
                err = err.max((fd - an[3 * v + k]).abs());
                scale = scale.max(fd.abs());
            }
        }
        (err, scale)
    }

    /// The rule: centroid over the layout's, zero net moment Σ w Y × ℓ (the optimality
    /// condition), and independence of a rigid motion of the input (the gauge).
    #[test]
    fn placement_is_optimal_and_gauge_independent() {
        let (p, x, layout) = sample();
        let f = frame_of(p.clone());
        let out = f.apply(&f.place(&x, &layout), &x);
        let q = nalgebra::Rotation3::from_scaled_axis(Vector3::new(0.4, -1.1, 0.7)).into_inner();
        let x2 = rigid(&x, &q, Vector3::new(5.0, -7.0, 11.0));
        let out2 = f.apply(&f.place(&x2, &layout), &x2);
        let (mut c, mut cl, mut m) = (Vector3::zeros(), Vector3::zeros(), Vector3::zeros());
        for &(v, w) in &p.frame {
            c += w * v3(&out[v]);
            cl += w * l3(&layout[v]);
        }
        c /= p.wsum;
        cl /= p.wsum;
        for &(v, w) in &p.frame {
            m += w * (v3(&out[v]) - c).cross(&(l3(&layout[v]) - cl));
        }
        assert!((c - cl).norm() < 1e-12, "centroid {c} vs {cl}");
        assert!(m.norm() < 1e-9 * p.wsum, "net moment {m}");
        let dev = out
            .iter()
            .zip(&out2)
            .map(|(a, b)| (v3(a) - v3(b)).norm())
            .fold(0.0, f64::max);
        assert!(dev < 1e-11, "gauge dependence {dev}");
    }

    /// The Jacobian against central differences of `place` + `apply`, for two parameters that
    /// change the positions and the layout together.
    #[test]
    fn jacobian_matches_central_differences() {
        let (p, x, layout) = sample();
        let f = frame_of(p);
        let dx = |i: usize, j: usize| ((i * (7 + j) % 11) as f64 - 5.0) * 0.1;
        let dl = |v: usize, j: usize| {
            [
                ((v * (3 + j) % 5) as f64 - 2.0) * 0.2,
                ((v % (4 + j)) as f64 - 1.5) * 0.3,
            ]
        };
        let pl = f.place(&x, &layout);
        let x_out = f.apply(&pl, &x);
        let jac = f.jacobian(&pl, &x_out, &layout, 2, &dx, &|v, emit| {
            emit(0, dl(v, 0));
            emit(1, dl(v, 1));
        });
        let h = 1e-5;
        for j in 0..2 {
            let (err, scale) = fd_column_error(&f, &jac, &x, &layout, &dx, &dl, j, h);
            assert!(
                err < 1e-7 * scale,
                "column {j}: error {err} (scale {scale})"
            );
        }
    }

    /// A part pinned at two vertices (an elastica-like arch between pins at vertices 0 and
    /// n−1, turned off vertical): placed upright (centroid straight above the pin line, h·D = 0,
    /// on the +z side) with the pins where they were, and its Jacobian — pins moving too —
    /// against central differences.
    #[test]
    fn pinned_line_part_is_upright_and_its_jacobian_matches() {
        let n = 41;
        let tilt: f64 = 0.6; // the arch leans 0.6 rad away from vertical
        let x: Vec<[f64; 3]> = (0..n)
            .map(|i| {
                let t = i as f64 / (n - 1) as f64;
                let hgt = 30.0 * (std::f64::consts::PI * t).sin();
                [
                    70.0 * t,
                    hgt * tilt.sin(),
                    hgt * tilt.cos() + 0.3 * (i as f64).sin(),
                ]
            })
            .collect();
        let layout: Vec<[f64; 2]> = (0..n)
            .map(|i| [100.0 * i as f64 / (n - 1) as f64, 0.0])
            .collect();
        let frame: Vec<(usize, f64)> = (0..n).map(|i| (i, 1.0 + 0.1 * (i % 2) as f64)).collect();
        let wsum = frame.iter().map(|f| f.1).sum();
        let f = OutputFrame {
            parts: vec![Part {
                vertices: (0..n).collect(),
                frame: frame.clone(),
                wsum,
                anchored: true,
                anchors: vec![0, n - 1],
            }],
            n_vertices: n,
            up: 1.0,
        };
        let pl = f.place(&x, &layout);
        let out = f.apply(&pl, &x);
        let mut d = Vector3::zeros();
        for &(v, w) in &frame {
            d += w * (v3(&out[v]) - v3(&out[0]));
        }
        assert!(
            d.y.abs() < 1e-9 * d.norm() && d.z > 0.0,
            "centroid offset {d}"
        );
        assert!((v3(&out[0]) - v3(&x[0])).norm() < 1e-12);
        assert!((v3(&out[n - 1]) - v3(&x[n - 1])).norm() < 1e-12);
        let dx = |i: usize, j: usize| ((i * (5 + j) % 13) as f64 - 6.0) * 0.05;
        let jac = f.jacobian(&pl, &out, &layout, 2, &dx, &|_, _| {});
        let h = 1e-6;
        for j in 0..2 {
            let (err, scale) = fd_column_error(&f, &jac, &x, &layout, &dx, &|_, _| [0.0; 2], j, h);
            assert!(
                err < 1e-6 * scale,
                "column {j}: error {err} (scale {scale})"
            );
        }
    }
}
