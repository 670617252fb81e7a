//! Rigid-junction coupling of one rod end (sheet §4), evaluated at `ω = 0`.
//!
//! DOFs `y = (ω ∈ R³, x_a ∈ R³, θ, x_b ∈ R³) ∈ R¹⁰` (offsets 0..3, 3..6, 6, 7..10). The real end
//! edge is `e = x_b − x_a` with twist θ. `first_end = true`: the junction vertex is `x_a = x_0`
//! (real edge `e^0`, stencil order (virtual, real)); `first_end = false`: the junction vertex is
//! `x_b = x_n` (real edge `e^{n−1}`, stencil order (real, virtual)).
//!
//! The junction rotation is `R = exp([ω]×) R_prev`. The virtual edge has tangent `t_v = R t_b`
//! and material frame `(R d1_b, R d2_b)`, `d2_b = t_b × d1_b`, and the coupling energy is the
//! ordinary §1.5 vertex energy between virtual and real edge:
//! `E_J = 1/(2 l̄_J) Σ_{j∈{v,r}} Σ_k B^j_k (Δκ^{(j)}_k)² + β_J (m_J − m̄_J)²/l̄_J`,
//! `m_J = θ + m_ref,J` (first end) or `−θ + m_ref,J` (last end).
//!
//! **Base-point rule.** [`gradient`], [`hessian`] and the mixed derivatives are exact at the base:
//! `ω = 0` and `state` consistent with the real edge of `y` (re-centre each accepted iterate:
//! [`accept`] folds ω into `R_prev`). The line-search energy is [`energy_transported`].
//! Index pairs written `[virtual, real]` (fields `bend`, `kappa_bar`) are in that order for both
//! ends; they are permuted into stencil order internally.

use crate::model::frames::{
    exp_so3, reference_twist_increment, skew, tangent_rotation, transport_director,
};
use crate::model::rod_bend_twist::{Local, StencilRest, M8};
use nalgebra::{Matrix3, SMatrix, SVector, Vector2, Vector3};

/// Junction-attachment DOF vector `y = (ω, x_a, θ, x_b)`.
pub type V10 = SVector<f64, 10>;
/// 10×10 attachment matrix.
pub type M10 = SMatrix<f64, 10, 10>;

/// Constant data of one (rod, end) attachment (sheet §4 "Data per attachment").
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Attachment {
    /// Body-frame unit tangent `t̄_b` of the virtual edge, oriented along the rod's edge
    /// direction (into the rod at a first end, out of it at a last end).
    pub t_body: Vector3<f64>,
    /// Body-frame unit director `d̄1_b ⟂ t̄_b`; `d̄2_b = t̄_b × d̄1_b`.
    pub d1_body: Vector3<f64>,
    /// `[virtual, real]` bending stiffnesses `(B1, B2)`.
    pub bend: [[f64; 2]; 2],
    /// Twist stiffness `β_J`.
    pub beta: f64,
    /// Bending and twist length `l̄_J` (typically `ℓ̄_end = |ē|`: see
    /// [`Attachment::from_rest_edge`]).
    pub l_bar: f64,
    /// `[virtual, real]` rest curvatures `(κ̄1, κ̄2)`.
    pub kappa_bar: [[f64; 2]; 2],
    /// Rest twist `m̄_J`.
    pub m_bar: f64,
    /// `true`: junction at the rod's first vertex `x_0`; `false`: at its last vertex `x_n`.
    pub first_end: bool,
}

/// Time-parallel state of one attachment at the base point (sheet §4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttachmentState {
    /// Last accepted junction rotation.
    pub r_prev: Matrix3<f64>,
    /// Reference director of the real end edge (⟂ its tangent at the base).
    pub a1_end: Vector3<f64>,
    /// Unwrapped reference twist `m_ref,J` (never reduced mod 2π).
    pub m_ref: f64,
}

impl Attachment {
    /// Rest attachment of a rigid, clamp-like joint (sheet §4 "Orientation", with `R0 = I`):
    /// `ē = x̄_b − x̄_a` is the planar rest end-edge vector (the rod's edge direction at both
    /// ends), `t_body = ē/|ē|` (3D, z = 0), `d1_body = ẑ × t_body` (the rest end frame, so
    /// `d2_body = ẑ`), `κ̄ = 0`, `m̄ = 0`, `l̄_J = |ē|`.
    ///
    /// Why `l̄_J = |ē|` and not `2|ē|`: an uncut rod vertex between edges of rest lengths ℓ̄₀, ℓ̄₁
    /// has `l̄ = ℓ̄₀ + ℓ̄₁` and carries the whole turning angle φ, `E ≈ B φ²/l̄`. Cut by a junction,
    /// the two attachments carry φ₀ + φ₁ = φ with `E ≈ B φ₀²/l̄_J0 + B φ₁²/l̄_J1`, whose minimum over
    /// the split is `B φ²/(l̄_J0 + l̄_J1)`: the uncut energy exactly when each `l̄_J` is its own end
    /// edge's length (the same holds for twist and for any number of rod ends). With `2|ē|` the
    /// junction vertex is half as stiff, a first-order error in every equilibrium.
    ///
    /// With a junction rest rotation `R0 ≠ I` the body vectors would be `R0ᵀ t̄`, `R0ᵀ d̄1`; here
    /// `R0 = I` by definition and the current `R_prev` carries everything since.
    pub fn from_rest_edge(
        e_bar: &Vector2<f64>,
        first_end: bool,
        bend: [[f64; 2]; 2],
        beta: f64,
    ) -> Self {
        let l = e_bar.norm();
        let t = Vector3::new(e_bar.x / l, e_bar.y / l, 0.0);
        Attachment {
            t_body: t,
            d1_body: Vector3::z().cross(&t),
            bend,
            beta,
            l_bar: l,
            kappa_bar: [[0.0; 2]; 2],
            m_bar: 0.0,
            first_end,
        }
    }

    #[inline]
    fn iv(&self) -> usize {
        if self.first_end {
            0
        } else {
            1
        }
    }

    /// Rest data permuted into stencil order.
    pub(crate) fn stencil_rest(&self) -> StencilRest {
        let (v, r) = (0, 1);
        let (kb, b) = if self.first_end {
            (
                [self.kappa_bar[v], self.kappa_bar[r]],
                [self.bend[v], self.bend[r]],
            )
        } else {
            (
                [self.kappa_bar[r], self.kappa_bar[v]],
                [self.bend[r], self.bend[v]],
            )
        };
        StencilRest {
            kappa_bar: kb,
            m_bar: self.m_bar,
            l_bar: self.l_bar,
            bend: b,
            beta: self.beta,
        }
    }
}

#[inline]
fn omega(y: &V10) -> Vector3<f64> {
    y.fixed_rows::<3>(0).into_owned()
}

/// Real end edge `e = x_b − x_a` of `y`.
#[inline]
pub fn real_edge(y: &V10) -> Vector3<f64> {
    y.fixed_rows::<3>(7).into_owned() - y.fixed_rows::<3>(3).into_owned()
}

/// Raw reference-twist increment between virtual frame (`r t_b`, `r d1_b`) and real frame
/// (`t_r`, `a1_r`), in stencil order (sheet §1.4, §4).
fn twist_increment(
    att: &Attachment,
    r: &Matrix3<f64>,
    t_r: &Vector3<f64>,
    a1_r: &Vector3<f64>,
    m_old: f64,
) -> f64 {
    let tv = r * att.t_body;
    let av = r * att.d1_body;
    if att.first_end {
        reference_twist_increment(m_old, &tv, &av, t_r, a1_r)
    } else {
        reference_twist_increment(m_old, t_r, a1_r, &tv, &av)
    }
}

impl AttachmentState {
    /// Rest state (sheet §1.4, §4): `R_prev = R0 = I`, `a1_end = d̄1` of the rest end edge
    /// (`= d1_body` for [`Attachment::from_rest_edge`]), `m_ref = 0` unwrapped from 0 (zero for the
    /// rest geometry, where virtual and real frames coincide).
    pub fn at_rest(att: &Attachment) -> Self {
        let mut s = AttachmentState {
            r_prev: Matrix3::identity(),
            a1_end: att.d1_body,
            m_ref: 0.0,
        };
        s.m_ref = twist_increment(att, &s.r_prev, &att.t_body, &att.d1_body, 0.0);
        s
    }

    /// State from an arbitrary consistent configuration: `m_ref` is the reference twist between
    /// the virtual frame of `r_prev` and `(t(y), a1_end)`, unwrapped from 0 (i.e. in (−π, π]).
    pub fn new(att: &Attachment, r_prev: Matrix3<f64>, a1_end: Vector3<f64>, y: &V10) -> Self {
        let t = real_edge(y).normalize();
        AttachmentState {
            r_prev,
            a1_end,
            m_ref: twist_increment(att, &r_prev, &t, &a1_end, 0.0),
        }
    }

    /// The same state seen with a changed body frame (rest edit, e.g. a moved rest end edge):
    /// `m_ref` re-unwrapped continuously from the current value against the new virtual frame
    /// `R_prev d1_body'`. [`d_gradient_d_rest_edge`] differentiates along exactly this rule.
    pub fn with_body_frame(&self, att_new: &Attachment, y: &V10) -> Self {
        let t = real_edge(y).normalize();
        let m = self.m_ref + twist_increment(att_new, &self.r_prev, &t, &self.a1_end, self.m_ref);
        AttachmentState { m_ref: m, ..*self }
    }
}

/// Frames at a trial point: `R = exp([ω]×) R_prev`, `a1_end` transported from the base real
/// tangent, `m_ref` unwrapped from the base value (sheet §1.6, §4).
fn trial_state(
    y_trial: &V10,
    y_base: &V10,
    att: &Attachment,
    state: &AttachmentState,
) -> AttachmentState {
    let w = omega(y_trial);
    let eb = real_edge(y_base);
    let en = real_edge(y_trial);
    if w == Vector3::zeros() && eb == en {
        return *state;
    }
    let r = if w == Vector3::zeros() {
        state.r_prev
    } else {
        exp_so3(&w) * state.r_prev
    };
    let tn = en.normalize();
    let a1 = transport_director(&eb.normalize(), &tn, &state.a1_end);
    // Unwrapped reference twist: the old value plus its increment (`unwrap_reference_twist`).
    let m = state.m_ref + twist_increment(att, &r, &tn, &a1, state.m_ref);
    AttachmentState {
        r_prev: r,
        a1_end: a1,
        m_ref: m,
    }
}

/// Stencil quantities with the virtual edge as a regular edge of length 1 (`e_v = R t_b`,
/// `θ_v = 0`, frame `R d1_b`), sheet §4 rule 2.
fn local(y: &V10, att: &Attachment, s: &AttachmentState) -> Local {
    let tv = s.r_prev * att.t_body;
    let av = s.r_prev * att.d1_body;
    let e = real_edge(y);
    if att.first_end {
        Local::new(&tv, &e, [0.0, y[6]], &[av, s.a1_end], s.m_ref)
    } else {
        Local::new(&e, &tv, [y[6], 0.0], &[s.a1_end, av], s.m_ref)
    }
}

/// Linear map `M` (8×10) from `δy` to the stencil edge coordinates: virtual rows
/// `W = (−[e_v]×; t_vᵀ)` in the ω columns (sheet §4), real rows `e = x_b − x_a`, θ.
fn map(att: &Attachment, ev: &Vector3<f64>) -> SMatrix<f64, 8, 10> {
    let iv = att.iv();
    let ir = 1 - iv;
    let mut m = SMatrix::<f64, 8, 10>::zeros();
    m.fixed_view_mut::<3, 3>(3 * iv, 0).copy_from(&(-skew(ev)));
    m.fixed_view_mut::<1, 3>(6 + iv, 0)
        .copy_from(&ev.transpose());
    for a in 0..3 {
        m[(3 * ir + a, 3 + a)] = -1.0;
        m[(3 * ir + a, 7 + a)] = 1.0;
    }
    m[(6 + ir, 6)] = 1.0;
    m
}

/// Coupling energy `E_J` (sheet §4) at `y` with the state's frames; ω is honoured
/// (`R = exp([ω]×) R_prev`, `m_ref` unwrapped from the stored value), the real-edge director is
/// used as stored. Equals [`energy_transported`]`(y, y, …)`.
pub fn energy(y: &V10, att: &Attachment, state: &AttachmentState) -> f64 {
    energy_transported(y, y, att, state)
}

/// Line-search energy `E_k(y_trial)` (sheet §1.6, §4): `R = exp([ω_trial]×) R_prev`, the real
/// director transported from the real tangent of `y_base` to that of `y_trial`, `m_ref`
/// unwrapped from `state.m_ref`. `y_base` must have `ω = 0` (only its real edge is used).
/// Gradient and Hessian at `y_trial = y_base` are [`gradient`], [`hessian`].
pub fn energy_transported(
    y_trial: &V10,
    y_base: &V10,
    att: &Attachment,
    state: &AttachmentState,
) -> f64 {
    let s = trial_state(y_trial, y_base, att, state);
    let mut y = *y_trial;
    y.fixed_rows_mut::<3>(0).fill(0.0);
    local(&y, att, &s).energy(&att.stencil_rest())
}

/// Exact gradient at `ω = 0` (sheet §4): `∇_ω E_J = e_v × g_{e_v} + g_{θ_v} t_v` (`−∇_ω E_J` is the
/// moment the attachment applies to the junction), real-edge rows `∓g_{e_r}` at `x_a`/`x_b`
/// and `g_{θ_r}` at θ; here `g = M ᵀ g_stencil`. Requires `ω = 0` in `y` (debug-asserted).
pub fn gradient(y: &V10, att: &Attachment, state: &AttachmentState) -> V10 {
    debug_assert!(
        omega(y) == Vector3::zeros(),
        "junction derivatives are valid at ω = 0 only"
    );
    let loc = local(y, att, state);
    let ev = state.r_prev * att.t_body;
    map(att, &ev).transpose() * loc.gradient(&att.stencil_rest())
}

/// Exact, symmetric Hessian at `ω = 0` (sheet §4):
/// `H = Mᵀ H_stencil M` plus, in the ωω block, `½(g_{e_v} e_vᵀ + e_v g_{e_v}ᵀ) − (g_{e_v}·e_v) I`
/// (second derivative of `exp([ω]×) e_v`; θ_v has no second-order term). This gives
/// `∇²_ωω = Wᵀ H_vv W + …` and `∇²_{ω,(x,θ)} = Wᵀ H_{v,r} D_r`.
pub fn hessian(y: &V10, att: &Attachment, state: &AttachmentState) -> M10 {
    gradient_hessian(y, att, state).1
}

/// Gradient and Hessian together (see [`gradient`], [`hessian`]).
pub fn gradient_hessian(y: &V10, att: &Attachment, state: &AttachmentState) -> (V10, M10) {
    debug_assert!(
        omega(y) == Vector3::zeros(),
        "junction derivatives are valid at ω = 0 only"
    );
    let loc = local(y, att, state);
    let rest = att.stencil_rest();
    let ev = state.r_prev * att.t_body;
    let m = map(att, &ev);
    let g8 = loc.gradient(&rest);
    let h8: M8 = loc.hessian(&rest);
    let mut h = m.transpose() * h8 * m;
    let gv: Vector3<f64> = g8.fixed_rows::<3>(3 * att.iv()).into_owned();
    let so = (gv * ev.transpose() + ev * gv.transpose()) * 0.5 - Matrix3::identity() * gv.dot(&ev);
    let mut blk = h.fixed_view_mut::<3, 3>(0, 0);
    blk += so;
    (m.transpose() * g8, (h + h.transpose()) * 0.5)
}

/// Mixed derivative `∂∇_y E_J/∂(ē_x, ē_y)` (10×2) w.r.t. the planar rest end-edge vector, for
/// an attachment built by [`Attachment::from_rest_edge`]`(ē)` (body frame `t_b = ē/|ē|`,
/// `d1_b = ẑ × t_b`; κ̄, m̄ held fixed) whose `l̄_J` is proportional to `|ē|` (`l̄_J = |ē|` there),
/// and `m_ref` following the body frame continuously ([`AttachmentState::with_body_frame`]).
///
/// An in-plane change of ē rotates the body frame about body ẑ by `δα`, `∂α/∂ē = (−ē_y, ē_x)/|ē|²`;
/// since `R_prev Rot_ẑ(δα) = Rot_n(δα) R_prev` with `n = R_prev ẑ`, this is a re-centred
/// junction rotation `ω = δα n`. The re-centred (left-trivialised) gradient moves as
/// `∂g/∂α = H[:, ω] n + (½ n × g_ω in the ω rows)` (the `−½[g]×` term of sheet §4 "At general ω").
/// The `l̄_J` dependence gives `−(g/l̄_J) ⊗ ∂l̄_J/∂ē`, `∂l̄_J/∂ē = l̄_J ē/|ē|²` (`= ē/|ē|` for
/// `l̄_J = |ē|`).
pub fn d_gradient_d_rest_edge(
    y: &V10,
    att: &Attachment,
    state: &AttachmentState,
    e_bar: &Vector2<f64>,
) -> SMatrix<f64, 10, 2> {
    let (g, h) = gradient_hessian(y, att, state);
    let n = state.r_prev * Vector3::z();
    let mut col = h.fixed_view::<10, 3>(0, 0) * n;
    let gw: Vector3<f64> = g.fixed_rows::<3>(0).into_owned();
    let mut top = col.fixed_rows_mut::<3>(0);
    top += n.cross(&gw) * 0.5;
    let l2 = e_bar.norm_squared();
    let da = Vector2::new(-e_bar.y, e_bar.x) / l2;
    let dl = e_bar * (att.l_bar / l2);
    col * da.transpose() - g * dl.transpose() / att.l_bar
}

/// Stiffness derivatives of the gradient at `ω = 0`, columns `∂g/∂B^v_1, ∂g/∂B^v_2, ∂g/∂B^r_1,
/// ∂g/∂B^r_2, ∂g/∂β_J` (sheet §3 applied to the §4 stencil; mapped with `Mᵀ`).
pub fn d_gradient_d_stiffness(
    y: &V10,
    att: &Attachment,
    state: &AttachmentState,
) -> SMatrix<f64, 10, 5> {
    let loc = local(y, att, state);
    let ev = state.r_prev * att.t_body;
    let d = map(att, &ev).transpose() * loc.d_gradient_d_stiffness(&att.stencil_rest());
    if att.first_end {
        d
    } else {
        let mut out = d;
        out.fixed_columns_mut::<2>(0)
            .copy_from(&d.fixed_columns::<2>(2));
        out.fixed_columns_mut::<2>(2)
            .copy_from(&d.fixed_columns::<2>(0));
        out
    }
}

/// Accept a step (sheet §1.6 items 4 and 6): `R_prev ← exp([ω]×) R_prev` with ω from `y_new`,
/// `a1_end` transported from the real tangent of `y_base` to that of `y_new`, `m_ref` unwrapped.
/// The caller then sets ω ← 0 in its DOF vector (θ unchanged). Energies agree bit-for-bit:
/// `energy(y_new with ω = 0, accept(..)) == energy_transported(y_new, y_base, ..)`.
pub fn accept(
    att: &Attachment,
    state: &AttachmentState,
    y_base: &V10,
    y_new: &V10,
) -> AttachmentState {
    trial_state(y_new, y_base, att, state)
}

/// Step-limit data (sheet §1.6 item 5) for a trial step: `(largest tangent rotation of the real
/// and the virtual edge, |raw m_ref unwrapping increment|)`. Reject or shorten the step when the
/// first exceeds about π/4 or the second about π/2.
pub fn step_limits(
    att: &Attachment,
    state: &AttachmentState,
    y_base: &V10,
    y_trial: &V10,
) -> (f64, f64) {
    let w = omega(y_trial);
    let r = exp_so3(&w) * state.r_prev;
    let tb = real_edge(y_base).normalize();
    let tn = real_edge(y_trial).normalize();
    let rot = tangent_rotation(&tb, &tn).max(tangent_rotation(
        &(state.r_prev * att.t_body),
        &(r * att.t_body),
    ));
    let a1 = transport_director(&tb, &tn, &state.a1_end);
    (rot, twist_increment(att, &r, &tn, &a1, state.m_ref).abs())
}

#[cfg(test)]
mod tests;
