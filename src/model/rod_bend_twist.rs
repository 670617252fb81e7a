//! Bending + twisting energy of one interior rod vertex i, on the 11-DOF stencil
//! `q = (x_{i-1}, θ^{i-1}, x_i, θ^i, x_{i+1})` (offsets 0..3, 3, 4..7, 7, 8..11; sheet §1.1).
//!
//! `E = 1/(2 l̄) Σ_{j∈{0,1}} Σ_{k=1,2} B^j_k (κ^{(j)}_k − κ̄^{(j)}_k)² + β (m − m̄)²/l̄`
//! (sheet §1.5), with `κb = 2 t0 × t1/(1 + t0·t1)`, `κ^{(j)} = (κb·m2^j, −κb·m1^j)` (§1.3),
//! `m = θ^i − θ^{i−1} + m_ref` (§1.4), `a2 = t × a1`, `m1 = cos θ a1 + sin θ a2`, `m2 = t × m1`.
//! Edge index j = 0 is edge i−1, j = 1 is edge i.
//!
//! **Base-point rule (sheet §1.6, §2.3).** [`gradient`] and [`hessian`] are the exact gradient
//! and Hessian of the line-search energy `E_k(z)` ([`energy_transported`]: frames transported
//! from the base tangents, `m_ref` unwrapped from the base value) **at the base point only**,
//! i.e. when `f` holds frames that are consistent with the tangents of `q`. Off the base they
//! are the gradient/Hessian of a different function (re-based frames).

use crate::model::frames::{
    planar_tangent, skew, tangent_rotation, transport_director, unwrap_reference_twist,
};
use nalgebra::{Matrix3, SMatrix, SVector, Vector2, Vector3};

pub(crate) type V6 = SVector<f64, 6>;
pub(crate) type V8 = SVector<f64, 8>;
pub(crate) type M6 = SMatrix<f64, 6, 6>;
pub(crate) type M8 = SMatrix<f64, 8, 8>;
/// Stencil DOF vector `q = (x_{i-1}, θ^{i-1}, x_i, θ^i, x_{i+1})`.
pub type V11 = SVector<f64, 11>;
/// 11×11 stencil matrix.
pub type M11 = SMatrix<f64, 11, 11>;

/// Rest data and stiffnesses of one vertex stencil (sheet §1.5, §3).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StencilRest {
    /// `kappa_bar[j] = (κ̄1, κ̄2)` measured against edge j's material frame (j = 0: edge i−1).
    pub kappa_bar: [[f64; 2]; 2],
    /// Rest twist `m̄`.
    pub m_bar: f64,
    /// `l̄ = ℓ̄_{i−1} + ℓ̄_i` (twice the Voronoi length).
    pub l_bar: f64,
    /// `bend[j] = (B1, B2)` of edge j: `B1` pairs with κ1 (curving toward m1; in-plane for the
    /// planar rest rod), `B2` with κ2.
    pub bend: [[f64; 2]; 2],
    /// Twist stiffness `β = GJ`.
    pub beta: f64,
}

/// Time-parallel frame state of one stencil at its base point (sheet §1.2, §1.4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StencilFrames {
    /// Reference directors `a1` of edges i−1 and i (each ⟂ its edge tangent), at the base point.
    pub a1: [Vector3<f64>; 2],
    /// Unwrapped reference twist at vertex i, consistent with `a1` and the base tangents.
    pub m_ref: f64,
}

impl StencilFrames {
    /// Rest-state initialisation (sheet §1.4): `a1^j = d̄1^j = ẑ × t̄^j`, `m_ref` unwrapped from 0
    /// (gives 0 for the planar rest rod). θ must be 0 at the rest state.
    pub fn from_layout(r_prev: &Vector2<f64>, r_mid: &Vector2<f64>, r_next: &Vector2<f64>) -> Self {
        let z = Vector3::z();
        let t0 = planar_tangent(r_prev, r_mid);
        let t1 = planar_tangent(r_mid, r_next);
        let a1 = [z.cross(&t0), z.cross(&t1)];
        StencilFrames {
            a1,
            m_ref: unwrap_reference_twist(0.0, &t0, &a1[0], &t1, &a1[1]),
        }
    }
}

/// Local stencil quantities in edge coordinates `y = (e0, e1, θ0, θ1) ∈ R⁸` (sheet §2.1),
/// evaluated at a base point.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Local {
    pub l: [f64; 2],
    pub t: [Vector3<f64>; 2],
    pub c: f64,
    pub chi: f64,
    pub kb: Vector3<f64>,
    pub m1: [Vector3<f64>; 2],
    pub m2: [Vector3<f64>; 2],
    /// `kappa[j][k]`
    pub kappa: [[f64; 2]; 2],
    /// `∇_y κ^{(j)}_k`
    pub grad_kappa: [[V8; 2]; 2],
    pub m: f64,
    /// `∇_y m`
    pub grad_m: V8,
}

impl Local {
    pub(crate) fn new(
        e0: &Vector3<f64>,
        e1: &Vector3<f64>,
        th: [f64; 2],
        a1: &[Vector3<f64>; 2],
        m_ref: f64,
    ) -> Self {
        let l = [e0.norm(), e1.norm()];
        let t = [e0 / l[0], e1 / l[1]];
        let c = t[0].dot(&t[1]);
        let chi = l[0] * l[1] * (1.0 + c);
        // κb = 2 t0 × t1 / (1 + c)   (sheet §1.3)
        let kb = t[0].cross(&t[1]) * (2.0 / (1.0 + c));
        let mut m1 = [Vector3::zeros(); 2];
        let mut m2 = [Vector3::zeros(); 2];
        let mut kappa = [[0.0; 2]; 2];
        for j in 0..2 {
            let a2 = t[j].cross(&a1[j]);
            let (s, co) = th[j].sin_cos();
            m1[j] = a1[j] * co + a2 * s;
            m2[j] = t[j].cross(&m1[j]);
            kappa[j] = [kb.dot(&m2[j]), -kb.dot(&m1[j])];
        }
        let mut loc = Local {
            l,
            t,
            c,
            chi,
            kb,
            m1,
            m2,
            kappa,
            grad_kappa: [[V8::zeros(); 2]; 2],
            m: th[1] - th[0] + m_ref,
            grad_m: V8::zeros(),
        };
        for j in 0..2 {
            // κ1 = f_{m2}, ∂θ_j κ1 = κ2 ;  κ2 = f_{−m1}, ∂θ_j κ2 = −κ1   (sheet §2.4)
            let g1 = loc.grad_fu(&m2[j], kappa[j][0]);
            let g2 = loc.grad_fu(&(-m1[j]), kappa[j][1]);
            let mut v1 = V8::zeros();
            let mut v2 = V8::zeros();
            v1.fixed_rows_mut::<6>(0).copy_from(&g1);
            v2.fixed_rows_mut::<6>(0).copy_from(&g2);
            v1[6 + j] = kappa[j][1];
            v2[6 + j] = -kappa[j][0];
            loc.grad_kappa[j] = [v1, v2];
        }
        // ∇m = (κb/(2ℓ0), κb/(2ℓ1), −1, +1)   (sheet §2.5)
        loc.grad_m
            .fixed_rows_mut::<3>(0)
            .copy_from(&(kb / (2.0 * l[0])));
        loc.grad_m
            .fixed_rows_mut::<3>(3)
            .copy_from(&(kb / (2.0 * l[1])));
        loc.grad_m[6] = -1.0;
        loc.grad_m[7] = 1.0;
        loc
    }

    /// `∇_{(e0,e1)} f_u` for a fixed `u`, `f_u = u·κb` (sheet §2.2):
    /// `(2 t1×u − f(t0+t1))/(ℓ0(1+c))`, `(−2 t0×u − f(t0+t1))/(ℓ1(1+c))`.
    pub(crate) fn grad_fu(&self, u: &Vector3<f64>, f: f64) -> V6 {
        let s = self.t[0] + self.t[1];
        let d = 1.0 + self.c;
        let g0 = (self.t[1].cross(u) * 2.0 - s * f) / (self.l[0] * d);
        let g1 = (self.t[0].cross(u) * -2.0 - s * f) / (self.l[1] * d);
        let mut g = V6::zeros();
        g.fixed_rows_mut::<3>(0).copy_from(&g0);
        g.fixed_rows_mut::<3>(3).copy_from(&g1);
        g
    }

    /// Fixed-vector Hessian `H^fix_u = (N_u − f H_χ − ∇f ∇χᵀ − ∇χ ∇fᵀ)/χ` (sheet §2.2).
    fn hess_fix(&self, u: &Vector3<f64>, f: f64, gf: &V6) -> M6 {
        let [l0, l1] = self.l;
        let [t0, t1] = self.t;
        let s = t0 + t1;
        let id = Matrix3::identity();
        let su = skew(u) * 2.0;
        let mut n = M6::zeros();
        n.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-su));
        n.fixed_view_mut::<3, 3>(3, 0).copy_from(&su);
        let mut hc = M6::zeros();
        hc.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&((id - t0 * t0.transpose()) * (l1 / l0)));
        hc.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&((id - t1 * t1.transpose()) * (l0 / l1)));
        hc.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(id + t0 * t1.transpose()));
        hc.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&(id + t1 * t0.transpose()));
        let mut gchi = V6::zeros();
        gchi.fixed_rows_mut::<3>(0).copy_from(&(s * l1));
        gchi.fixed_rows_mut::<3>(3).copy_from(&(s * l0));
        (n - hc * f - gf * gchi.transpose() - gchi * gf.transpose()) / self.chi
    }

    /// Exact Hessian `H[κ^{(j)}_k]` in y (sheet §2.4): `H^fix_u` plus the frame term
    /// `(κb uᵀ + u κbᵀ)/(2ℓ_j²)` in the (e_j, e_j) block, e–θ_j couplings `∇_e κ2` (k = 1) or
    /// `−∇_e κ1` (k = 2), and `∂²_{θ_j} κ_k = −κ_k`.
    pub(crate) fn hess_kappa(&self, j: usize, k: usize) -> M8 {
        let (u, f) = if k == 0 {
            (self.m2[j], self.kappa[j][0])
        } else {
            (-self.m1[j], self.kappa[j][1])
        };
        let gf: V6 = self.grad_kappa[j][k].fixed_rows::<6>(0).into_owned();
        let mut h6 = self.hess_fix(&u, f, &gf);
        let ft =
            (self.kb * u.transpose() + u * self.kb.transpose()) / (2.0 * self.l[j] * self.l[j]);
        let mut blk = h6.fixed_view_mut::<3, 3>(3 * j, 3 * j);
        blk += ft;
        let mut h = M8::zeros();
        h.fixed_view_mut::<6, 6>(0, 0).copy_from(&h6);
        let other: V6 = if k == 0 {
            self.grad_kappa[j][1].fixed_rows::<6>(0).into_owned()
        } else {
            -self.grad_kappa[j][0].fixed_rows::<6>(0).into_owned()
        };
        h.fixed_view_mut::<6, 1>(0, 6 + j).copy_from(&other);
        h.fixed_view_mut::<1, 6>(6 + j, 0)
            .copy_from(&other.transpose());
        h[(6 + j, 6 + j)] = -self.kappa[j][k];
        h
    }

    /// Exact reference-twist Hessian `H[m] = sym(G)` in closed form (sheet §2.5), with
    /// `t̃ = (t0 + t1)/(1 + c)`; only the ee block is non-zero.
    pub(crate) fn hess_m(&self) -> M8 {
        let [l0, l1] = self.l;
        let [t0, t1] = self.t;
        let kb = self.kb;
        let tt = (t0 + t1) / (1.0 + self.c);
        let a0 = t0 + tt;
        let a1 = t1 + tt;
        let h00 = (kb * a0.transpose() + a0 * kb.transpose()) * (-1.0 / (4.0 * l0 * l0));
        let h11 = (kb * a1.transpose() + a1 * kb.transpose()) * (-1.0 / (4.0 * l1 * l1));
        let h01 = (skew(&tt) * 2.0 - kb * tt.transpose() - tt * kb.transpose()) / (4.0 * l0 * l1);
        let mut h = M8::zeros();
        h.fixed_view_mut::<3, 3>(0, 0).copy_from(&h00);
        h.fixed_view_mut::<3, 3>(3, 3).copy_from(&h11);
        h.fixed_view_mut::<3, 3>(0, 3).copy_from(&h01);
        h.fixed_view_mut::<3, 3>(3, 0).copy_from(&h01.transpose());
        h
    }

    /// Energy (sheet §1.5).
    pub(crate) fn energy(&self, r: &StencilRest) -> f64 {
        let mut eb = 0.0;
        for j in 0..2 {
            for k in 0..2 {
                let d = self.kappa[j][k] - r.kappa_bar[j][k];
                eb += r.bend[j][k] * d * d;
            }
        }
        let dm = self.m - r.m_bar;
        eb / (2.0 * r.l_bar) + r.beta * dm * dm / r.l_bar
    }

    /// Bending part of the gradient in y: `(1/l̄) Σ B Δκ ∇κ` (sheet §2.6).
    pub(crate) fn grad_bend(&self, r: &StencilRest) -> V8 {
        let mut g = V8::zeros();
        for j in 0..2 {
            for k in 0..2 {
                g +=
                    self.grad_kappa[j][k] * (r.bend[j][k] * (self.kappa[j][k] - r.kappa_bar[j][k]));
            }
        }
        g / r.l_bar
    }

    /// Twist part of the gradient in y: `(2β/l̄) Δm ∇m` (sheet §2.6).
    pub(crate) fn grad_twist(&self, r: &StencilRest) -> V8 {
        self.grad_m * (2.0 * r.beta * (self.m - r.m_bar) / r.l_bar)
    }

    pub(crate) fn gradient(&self, r: &StencilRest) -> V8 {
        self.grad_bend(r) + self.grad_twist(r)
    }

    /// `H_y = (1/l̄) Σ B (∇κ∇κᵀ + Δκ H[κ]) + (2β/l̄)(∇m∇mᵀ + Δm H[m])` (sheet §2.6), symmetrised
    /// to round-off.
    pub(crate) fn hessian(&self, r: &StencilRest) -> M8 {
        let mut h = M8::zeros();
        for j in 0..2 {
            for k in 0..2 {
                let g = &self.grad_kappa[j][k];
                let d = self.kappa[j][k] - r.kappa_bar[j][k];
                h += (g * g.transpose() + self.hess_kappa(j, k) * d) * r.bend[j][k];
            }
        }
        h /= r.l_bar;
        let dm = self.m - r.m_bar;
        h +=
            (self.grad_m * self.grad_m.transpose() + self.hess_m() * dm) * (2.0 * r.beta / r.l_bar);
        (h + h.transpose()) * 0.5
    }

    /// Stiffness derivatives of the y-gradient, columns `∂g/∂B^0_1, ∂g/∂B^0_2, ∂g/∂B^1_1,
    /// ∂g/∂B^1_2, ∂g/∂β`: `Δκ^{(j)}_k ∇κ^{(j)}_k / l̄` and `2 Δm ∇m / l̄` (sheet §3).
    pub(crate) fn d_gradient_d_stiffness(&self, r: &StencilRest) -> SMatrix<f64, 8, 5> {
        let mut out = SMatrix::<f64, 8, 5>::zeros();
        for j in 0..2 {
            for k in 0..2 {
                let d = self.kappa[j][k] - r.kappa_bar[j][k];
                out.set_column(2 * j + k, &(self.grad_kappa[j][k] * (d / r.l_bar)));
            }
        }
        out.set_column(4, &(self.grad_m * (2.0 * (self.m - r.m_bar) / r.l_bar)));
        out
    }
}

/// Constant map `D` (8×11) from q to `y = (e0, e1, θ0, θ1)` (sheet §2.1).
pub(crate) fn d_matrix() -> SMatrix<f64, 8, 11> {
    let mut d = SMatrix::<f64, 8, 11>::zeros();
    for a in 0..3 {
        d[(a, a)] = -1.0;
        d[(a, 4 + a)] = 1.0;
        d[(3 + a, 4 + a)] = -1.0;
        d[(3 + a, 8 + a)] = 1.0;
    }
    d[(6, 3)] = 1.0;
    d[(7, 7)] = 1.0;
    d
}

/// `∇_q = Dᵀ ∇_y`: `∂x_{i−1} = −∂e0`, `∂x_i = ∂e0 − ∂e1`, `∂x_{i+1} = ∂e1` (sheet §2.1).
pub(crate) fn grad_to_q(g: &V8) -> V11 {
    let mut out = V11::zeros();
    let g0 = g.fixed_rows::<3>(0);
    let g1 = g.fixed_rows::<3>(3);
    out.fixed_rows_mut::<3>(0).copy_from(&(-g0));
    out[3] = g[6];
    out.fixed_rows_mut::<3>(4).copy_from(&(g0 - g1));
    out[7] = g[7];
    out.fixed_rows_mut::<3>(8).copy_from(&g1);
    out
}

#[inline]
fn x_of(q: &V11, k: usize) -> Vector3<f64> {
    q.fixed_rows::<3>(4 * k).into_owned()
}

/// Edge vectors `(e0, e1) = (x_i − x_{i−1}, x_{i+1} − x_i)` of a stencil.
#[inline]
pub fn edges(q: &V11) -> (Vector3<f64>, Vector3<f64>) {
    (x_of(q, 1) - x_of(q, 0), x_of(q, 2) - x_of(q, 1))
}

pub(crate) fn local(q: &V11, f: &StencilFrames) -> Local {
    let (e0, e1) = edges(q);
    Local::new(&e0, &e1, [q[3], q[7]], &f.a1, f.m_ref)
}

/// Vertex energy `E_b + E_t` (sheet §1.5) with the frames `f` used as they are (θ from q).
/// Meaningful when `f` is consistent with q's tangents (the base point).
pub fn energy(q: &V11, f: &StencilFrames, r: &StencilRest) -> f64 {
    local(q, f).energy(r)
}

/// Frames carried from the base to a new configuration (sheet §1.6 items 3–4):
/// `a1^j ← P_{t^j_base}^{t^j_new}(a1^j)` and `m_ref` unwrapped from `f_base.m_ref` (§1.4).
/// This is both the trial-point frame rule of the line search and the accept update.
///
/// If both edge vectors are bitwise unchanged, `f_base` is returned as is (so
/// `energy_transported(q, q, f) == energy(q, f)` exactly, not just to round-off).
pub fn transport_frames(q_base: &V11, f_base: &StencilFrames, q_new: &V11) -> StencilFrames {
    let (b0, b1) = edges(q_base);
    let (n0, n1) = edges(q_new);
    if b0 == n0 && b1 == n1 {
        return *f_base;
    }
    let (tb0, tb1, tn0, tn1) = (
        b0.normalize(),
        b1.normalize(),
        n0.normalize(),
        n1.normalize(),
    );
    let a0 = transport_director(&tb0, &tn0, &f_base.a1[0]);
    let a1 = transport_director(&tb1, &tn1, &f_base.a1[1]);
    StencilFrames {
        a1: [a0, a1],
        m_ref: unwrap_reference_twist(f_base.m_ref, &tn0, &a0, &tn1, &a1),
    }
}

/// Line-search energy `E_k(q_trial)` of sheet §1.6: frames transported from the **base**
/// tangents (of `q_base`) to the trial tangents and `m_ref` unwrapped from the base value;
/// `= energy(q_trial, transport_frames(q_base, f_base, q_trial), r)`. Its gradient and Hessian
/// at `q_trial = q_base` are [`gradient`] and [`hessian`].
pub fn energy_transported(
    q_trial: &V11,
    q_base: &V11,
    f_base: &StencilFrames,
    r: &StencilRest,
) -> f64 {
    energy(q_trial, &transport_frames(q_base, f_base, q_trial), r)
}

/// Exact gradient at the base point (sheet §2.4–§2.6, mapped with `D`, §2.1):
/// `∇_y E = (1/l̄) Σ_{j,k} B^j_k Δκ^{(j)}_k ∇κ^{(j)}_k + (2β/l̄) Δm ∇m`, `∇_q E = Dᵀ ∇_y E`.
pub fn gradient(q: &V11, f: &StencilFrames, r: &StencilRest) -> V11 {
    grad_to_q(&local(q, f).gradient(r))
}

/// Exact, symmetric Hessian at the base point (sheet §2.4–§2.6):
/// `H_y = (1/l̄) Σ B(∇κ∇κᵀ + Δκ H[κ]) + (2β/l̄)(∇m∇mᵀ + Δm H[m])`, `H[κ]` with the ½ frame term,
/// `H[m] = sym(G)`; `H_q = Dᵀ H_y D`.
pub fn hessian(q: &V11, f: &StencilFrames, r: &StencilRest) -> M11 {
    let d = d_matrix();
    let h = d.transpose() * local(q, f).hessian(r) * d;
    (h + h.transpose()) * 0.5
}

/// Gradient and Hessian together (one frame evaluation); same as [`gradient`], [`hessian`].
pub fn gradient_hessian(q: &V11, f: &StencilFrames, r: &StencilRest) -> (V11, M11) {
    let loc = local(q, f);
    let d = d_matrix();
    let h = d.transpose() * loc.hessian(r) * d;
    (grad_to_q(&loc.gradient(r)), (h + h.transpose()) * 0.5)
}

/// Planar rest data of a stencil from its three layout points (sheet §3): rest frame
/// `d̄2 = ẑ`, `d̄1 = ẑ × t̄`; `κ̄^{(j)} = (κ̄1, 0)` for both edges with
/// `κ̄1 = κ̄b·ẑ = 2 (t̄0 × t̄1)·ẑ/(1 + t̄0·t̄1) = 2 tan(φ̄/2)` (φ̄ signed, positive for a left turn);
/// `m̄ = 0`; `l̄ = ℓ̄0 + ℓ̄1`.
pub fn rest_from_layout(
    r_prev: &Vector2<f64>,
    r_mid: &Vector2<f64>,
    r_next: &Vector2<f64>,
    bend: [[f64; 2]; 2],
    beta: f64,
) -> StencilRest {
    let e0 = r_mid - r_prev;
    let e1 = r_next - r_mid;
    let (l0, l1) = (e0.norm(), e1.norm());
    let (t0, t1) = (e0 / l0, e1 / l1);
    let k1 = 2.0 * (t0.x * t1.y - t0.y * t1.x) / (1.0 + t0.dot(&t1));
    StencilRest {
        kappa_bar: [[k1, 0.0], [k1, 0.0]],
        m_bar: 0.0,
        l_bar: l0 + l1,
        bend,
        beta,
    }
}

/// Mixed derivative `∂∇_q E/∂(r̄_prev, r̄_mid, r̄_next)` (11×6, columns x,y of each planar rest
/// vertex), through the rest data of [`rest_from_layout`] (sheet §3). In-plane rest
/// perturbations change only `κ̄1` and `l̄` (κ̄2, m̄ stay 0), so
///
/// `∂∇E/∂r̄ = −(1/l̄) Σ_j B^j_1 ∇_q κ^{(j)}_1 ⊗ ∇_r̄ κ̄1 − (1/l̄) ∇_q E ⊗ ∇_r̄ l̄`,
///
/// `∇_{ē0} κ̄1 = (2 t̄1×ẑ − κ̄1(t̄0+t̄1))/(ℓ̄0(1+c̄))`, `∇_{ē1} κ̄1 = (−2 t̄0×ẑ − κ̄1(t̄0+t̄1))/(ℓ̄1(1+c̄))`,
/// `∇_r̄ l̄ = (−t̄0, t̄0 − t̄1, t̄1)`, chained with `∂r̄_prev = −∂ē0`, `∂r̄_mid = ∂ē0 − ∂ē1`,
/// `∂r̄_next = ∂ē1`. Base-point rule as for [`gradient`].
pub fn d_gradient_d_rest(
    q: &V11,
    f: &StencilFrames,
    bend: [[f64; 2]; 2],
    beta: f64,
    r_prev: &Vector2<f64>,
    r_mid: &Vector2<f64>,
    r_next: &Vector2<f64>,
) -> SMatrix<f64, 11, 6> {
    let r = rest_from_layout(r_prev, r_mid, r_next, bend, beta);
    let loc = local(q, f);
    let g = grad_to_q(&loc.gradient(&r));
    let e0 = r_mid - r_prev;
    let e1 = r_next - r_mid;
    let (l0, l1) = (e0.norm(), e1.norm());
    let (t0, t1) = (e0 / l0, e1 / l1);
    let cb = t0.dot(&t1);
    let k1 = r.kappa_bar[0][0];
    let s = t0 + t1;
    // t × ẑ = (t_y, −t_x) in the plane
    let g0 = (Vector2::new(t1.y, -t1.x) * 2.0 - s * k1) / (l0 * (1.0 + cb));
    let g1 = (Vector2::new(t0.y, -t0.x) * -2.0 - s * k1) / (l1 * (1.0 + cb));
    let mut dk = SVector::<f64, 6>::zeros();
    dk.fixed_rows_mut::<2>(0).copy_from(&(-g0));
    dk.fixed_rows_mut::<2>(2).copy_from(&(g0 - g1));
    dk.fixed_rows_mut::<2>(4).copy_from(&g1);
    let mut dl = SVector::<f64, 6>::zeros();
    dl.fixed_rows_mut::<2>(0).copy_from(&(-t0));
    dl.fixed_rows_mut::<2>(2).copy_from(&(t0 - t1));
    dl.fixed_rows_mut::<2>(4).copy_from(&t1);
    let gk = grad_to_q(&(loc.grad_kappa[0][0] * bend[0][0] + loc.grad_kappa[1][0] * bend[1][0]));
    (gk * dk.transpose() + g * dl.transpose()) * (-1.0 / r.l_bar)
}

/// Stiffness derivatives of the gradient (sheet §3; the gradient is linear in each stiffness),
/// columns `∂∇E/∂B^0_1, ∂∇E/∂B^0_2, ∂∇E/∂B^1_1, ∂∇E/∂B^1_2, ∂∇E/∂β`:
/// `Dᵀ ∇κ^{(j)}_k Δκ^{(j)}_k/l̄` and `Dᵀ ∇m · 2Δm/l̄`. Base-point rule as for [`gradient`].
pub fn d_gradient_d_stiffness(q: &V11, f: &StencilFrames, r: &StencilRest) -> SMatrix<f64, 11, 5> {
    d_matrix().transpose() * local(q, f).d_gradient_d_stiffness(r)
}

/// Largest tangent rotation of the two stencil edges between `q_old` and `q_new` (step limit,
/// sheet §1.6 item 5: keep below about π/4).
pub fn max_tangent_rotation(q_old: &V11, q_new: &V11) -> f64 {
    let (a0, a1) = edges(q_old);
    let (b0, b1) = edges(q_new);
    tangent_rotation(&a0.normalize(), &b0.normalize())
        .max(tangent_rotation(&a1.normalize(), &b1.normalize()))
}

#[cfg(test)]
mod tests;
