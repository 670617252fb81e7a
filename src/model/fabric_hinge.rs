//! Discrete-shell hinge bending (Grinspun, Hirani, Desbrun & Schröder 2003, "Discrete
//! Shells"), flat rest state (rest dihedral θ̄ = 0), as the weak fabric bending term of the
//! paper §4.3 and docs/DESIGN.md §5 Fabric.
//!
//! # Conventions
//! * `x0, x1`: the shared edge; `x2`: opposite vertex of triangle A = (x0, x1, x2);
//!   `x3`: opposite vertex of triangle B = (x1, x0, x3). Both triangles are thus consistently
//!   oriented (the edge is traversed 0→1 in A and 1→0 in B) when the mesh is.
//! * Normals `n_A = (x1 − x0) × (x2 − x0)`, `n_B = (x0 − x1) × (x3 − x1)`, `ê = (x1 − x0)/|x1 − x0|`.
//! * Signed dihedral angle `θ = atan2(ê · (n_B × n_A), n_A · n_B) ∈ (−π, π]`; θ = 0 when flat,
//!   θ > 0 when the wings fold towards the side the normals point to (the surface curves
//!   towards its normal, i.e. the centre of curvature is on the +n side). Equivalently
//!   `n̂_A = R(ê, θ) n̂_B`. The energy is even in θ, so the sign only matters for θ̄ ≠ 0.
//! * Rest coordinates `r0..r3 ∈ R²` in the same vertex roles (layout / s).
//! * Vectors of 12 are `(x0, x1, x2, x3)` stacked; vectors of 8 are `(r0, r1, r2, r3)` stacked.
//!
//! # Energy and the constant c
//! `E = k · c · (θ − θ̄)² · |ē|² / (Ā_A + Ā_B)` with θ̄ = 0 and [`CYLINDER_CONSTANT`] `c = ½`, so
//! that `k = D = E t³ / (12(1 − ν²))` reproduces the continuum plate energy `½ D κ² · area` of a
//! cylinder of curvature κ = 1/R. Derivation (small elements on a surface z = ½ uᵀQu): for an
//! edge of length l along local axis u with opposite vertices at (u₂, v₂), (u₃, v₃) relative to
//! the edge start, the jump of the piecewise-linear interpolant's slope gives
//! `θ ≈ ½Q_uu [u₂(u₂−l)/v₂ − u₃(u₃−l)/v₃] + Q_uv (u₂ − u₃) + ½Q_vv (v₂ − v₃)`.
//!
//! * Right-triangle grid a × b, cylinder axis along a grid line: only edges parallel to the
//!   axis bend, θ = b/R exactly (consecutive chords of the circle turn by the central angle),
//!   one such edge per cell; per hinge `E = k c a² (b/R)² / (ab) = k c ab κ²`, per cell area ab
//!   this is `k c κ²` → c = ½.
//! * Equilateral mesh (side a), any orientation: `θ = a(3Q_vv − Q_uu)/(2√3)` per edge, summing the
//!   three edge directions gives `k c (tr²Q + 2(κ₁−κ₂)²)/3` per area = `k c κ²` for a cylinder at
//!   every orientation → c = ½ again.
//!
//! Hinges across the cylinder axis (edges perpendicular to it, running around the cylinder):
//! in the aligned right-triangle grid they — and the diagonals — stay exactly flat (both
//! triangles contain a ruling) and all energy sits in the axial edges. That is a property of
//! that grid, not a rule: in the equilateral lattice an edge across the axis bends the *other*
//! way, θ = −aκ/(2√3), while the two edges at ±60° carry θ = +aκ/√3; only the sum is calibrated.
//! Caveats (not errors of this element, properties of the model): the right-triangle grid is
//! anisotropic — with the axis perpendicular to the diagonals the energy is 3× the continuum
//! value (`[(Q_yy+Q_xy)² + (Q_xx+Q_xy)² + 4Q_xy²]/κ²`); and for doubly curved surfaces the
//! hinge energy misses the Gaussian-curvature term (sphere, equilateral mesh: ⅔ D κ² vs
//! D(1+ν)κ²). Grinspun et al. write `3|ē|²/(Ā_A+Ā_B)` with a free stiffness; this is the same
//! energy with k_theirs = k c / 3.
//!
//! # Robustness
//! θ uses atan2 (accurate at 0 and near ±π); the gradient uses the classical per-wing formula
//! `∂θ/∂x2 = n_A |e| / |n_A|²` (= n̂_A / h_A) etc., and the Hessian its exact derivative, so
//! the flat state needs no special case: there the energy gradient is exactly 0 (θ = 0) and
//! the Hessian is `2 k c w ∇θ ∇θᵀ`. Valid for |θ| < π and non-degenerate triangles; at
//! θ = ±π (a completely folded hinge) θ is discontinuous.

use crate::model::frames::skew;
use nalgebra::{Matrix3, SMatrix, SVector, Vector2, Vector3};

/// `c` in `E = k c θ² |ē|²/(Ā_A + Ā_B)`: ½, so that `k = D` gives `½ D κ²` per area on a
/// cylinder for regular meshes (right-triangle grid aligned with the axis, equilateral at any
/// orientation). See the module documentation for the derivation.
pub const CYLINDER_CONSTANT: f64 = 0.5;

/// Plate bending stiffness `D = E t³ / (12 (1 − ν²))` (N·mm for E in MPa and t in mm);
/// docs/DESIGN.md §3 `membrane.bending` multiplies it.
pub fn plate_bending_stiffness(young: f64, poisson: f64, thickness: f64) -> f64 {
    young * thickness.powi(3) / (12.0 * (1.0 - poisson * poisson))
}

/// Rest data of a hinge: `|ē|² = |r1 − r0|²` and `Ā_A + Ā_B` (areas of (r0,r1,r2) and (r1,r0,r3)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HingeRest {
    /// `|r1 − r0|²` (mm²).
    pub edge_len_sq: f64,
    /// `Ā_A + Ā_B` (mm²).
    pub area_sum: f64,
}

impl HingeRest {
    /// `|ē|² / (Ā_A + Ā_B)` (dimensionless).
    #[inline]
    pub fn weight(&self) -> f64 {
        self.edge_len_sq / self.area_sum
    }
}

#[inline]
fn cross2(a: &Vector2<f64>, b: &Vector2<f64>) -> f64 {
    a.x * b.y - a.y * b.x
}

/// Rest data: `|ē|² = |r1 − r0|²`, `Ā_A = ½|(r1−r0)×(r2−r0)|`, `Ā_B = ½|(r0−r1)×(r3−r1)|`.
pub fn rest(
    r0: &Vector2<f64>,
    r1: &Vector2<f64>,
    r2: &Vector2<f64>,
    r3: &Vector2<f64>,
) -> HingeRest {
    let e = r1 - r0;
    let aa = 0.5 * cross2(&e, &(r2 - r0)).abs();
    let ab = 0.5 * cross2(&(r0 - r1), &(r3 - r1)).abs();
    HingeRest {
        edge_len_sq: e.norm_squared(),
        area_sum: aa + ab,
    }
}

/// Signed dihedral angle `θ = atan2(ê · (n_B × n_A), n_A · n_B)` (see module conventions).
pub fn dihedral_angle(
    x0: &Vector3<f64>,
    x1: &Vector3<f64>,
    x2: &Vector3<f64>,
    x3: &Vector3<f64>,
) -> f64 {
    let e = x1 - x0;
    let na = e.cross(&(x2 - x0));
    let nb = (x0 - x1).cross(&(x3 - x1));
    let y = e.dot(&nb.cross(&na)) / e.norm();
    y.atan2(na.dot(&nb))
}

/// Gradient and Hessian (9, 9×9) of one wing's contribution to θ, for the wing triangle
/// `(p0, p1, p2)` with the hinge edge `p0 → p1` and `n = (p1 − p0) × (p2 − p0)`:
/// `w = l n/|n|²` (= n̂/h), `α = (p2 − p0)·(p1 − p0)/l²`, `g = (−(1−α) w, −α w, w)`.
/// θ = f(x0,x1,x2) + f'(x0,x1,x3) locally, so ∇θ and ∇²θ are sums of two such wings.
#[inline]
fn wing(
    p0: &Vector3<f64>,
    p1: &Vector3<f64>,
    p2: &Vector3<f64>,
) -> (SVector<f64, 9>, SMatrix<f64, 9, 9>) {
    let WingGeometry {
        e,
        d,
        l2,
        l,
        n,
        m,
        w,
        alpha,
        g,
    } = wing_geometry(p0, p1, p2);

    // ∂w/∂p_b = n ⊗ ∇_b l / m + (l/m)(I − 2 n nᵀ/m) ∂n/∂p_b
    let eh = e / l;
    let grad_l = [-eh, eh, Vector3::zeros()];
    let dn = [skew(&(p2 - p1)), skew(&(p0 - p2)), skew(&(p1 - p0))];
    let proj = (Matrix3::identity() - (2.0 / m) * n * n.transpose()) * (l / m);
    let ga2 = e / l2;
    let ga1 = d / l2 - (2.0 * alpha / l2) * e;
    let grad_alpha = [-ga1 - ga2, ga1, ga2];

    let mut h = SMatrix::<f64, 9, 9>::zeros();
    for b in 0..3 {
        let dw = n * grad_l[b].transpose() / m + proj * dn[b];
        let wa = w * grad_alpha[b].transpose();
        h.fixed_view_mut::<3, 3>(0, 3 * b)
            .copy_from(&(-(1.0 - alpha) * dw + wa));
        h.fixed_view_mut::<3, 3>(3, 3 * b)
            .copy_from(&(-alpha * dw - wa));
        h.fixed_view_mut::<3, 3>(6, 3 * b).copy_from(&dw);
    }
    (g, h)
}

#[inline]
fn scatter(
    idx: [usize; 3],
    g: &SVector<f64, 9>,
    h: &SMatrix<f64, 9, 9>,
    gout: &mut SVector<f64, 12>,
    hout: &mut SMatrix<f64, 12, 12>,
) {
    for a in 0..3 {
        for i in 0..3 {
            gout[3 * idx[a] + i] += g[3 * a + i];
        }
        for b in 0..3 {
            let blk = h.fixed_view::<3, 3>(3 * a, 3 * b).into_owned();
            let mut dst = hout.fixed_view_mut::<3, 3>(3 * idx[a], 3 * idx[b]);
            dst += blk;
        }
    }
}

/// Exact gradient and Hessian of the dihedral angle θ (12, 12×12), not symmetrized.
///
/// Per wing (see [`dihedral_gradient`] for the formula), differentiated exactly:
/// `∂w/∂p_b = n ⊗ ∇_b l / |n|² + (l/|n|²)(I − 2n̂n̂ᵀ)[∂n/∂p_b]`, `∂n/∂p_0 = [p2 − p1]×`,
/// `∂n/∂p_1 = [p0 − p2]×`, `∂n/∂p_2 = [p1 − p0]×`; `∇l = (−ê, ê, 0)`;
/// `∇α = (−∇₁α − ∇₂α, (p2−p0)/l² − 2α e/l², e/l²)`.
#[inline]
fn theta_derivatives(
    x0: &Vector3<f64>,
    x1: &Vector3<f64>,
    x2: &Vector3<f64>,
    x3: &Vector3<f64>,
) -> (SVector<f64, 12>, SMatrix<f64, 12, 12>) {
    let mut g = SVector::<f64, 12>::zeros();
    let mut h = SMatrix::<f64, 12, 12>::zeros();
    let (ga, ha) = wing(x0, x1, x2);
    scatter([0, 1, 2], &ga, &ha, &mut g, &mut h);
    let (gb, hb) = wing(x1, x0, x3);
    scatter([1, 0, 3], &gb, &hb, &mut g, &mut h);
    (g, h)
}

/// Exact gradient of θ (Bridson et al. 2003 / Tamstorf & Grinspun 2013 form, in this crate's
/// sign convention): with `e = x1 − x0`, `l = |e|`, `w_A = l n_A/|n_A|²`, `w_B = l n_B/|n_B|²`,
/// `α_A = (x2−x0)·e/l²`, `α_B = (x3−x0)·e/l²`:
/// `∂θ/∂x2 = w_A`, `∂θ/∂x3 = w_B`, `∂θ/∂x0 = −(1−α_A) w_A − (1−α_B) w_B`,
/// `∂θ/∂x1 = −α_A w_A − α_B w_B`.
pub fn dihedral_gradient(
    x0: &Vector3<f64>,
    x1: &Vector3<f64>,
    x2: &Vector3<f64>,
    x3: &Vector3<f64>,
) -> SVector<f64, 12> {
    // The gradient half of `theta_derivatives`, same arithmetic (bit-identical), without the
    // two 9×9 wing Hessians: a gradient-only assembly needs no second derivatives.
    let mut g = SVector::<f64, 12>::zeros();
    for (idx, (p0, p1, p2)) in [([0, 1, 2], (x0, x1, x2)), ([1, 0, 3], (x1, x0, x3))] {
        let wg = wing_gradient(p0, p1, p2);
        for a in 0..3 {
            for i in 0..3 {
                g[3 * idx[a] + i] += wg[3 * a + i];
            }
        }
    }
    g
}

/// The gradient part of [`wing`].
#[inline]
fn wing_gradient(p0: &Vector3<f64>, p1: &Vector3<f64>, p2: &Vector3<f64>) -> SVector<f64, 9> {
    wing_geometry(p0, p1, p2).g
}

/// One wing's quantities (see [`wing`]) and its gradient g.
struct WingGeometry {
    e: Vector3<f64>,
    d: Vector3<f64>,
    l2: f64,
    l: f64,
    n: Vector3<f64>,
    m: f64,
    w: Vector3<f64>,
    alpha: f64,
    g: SVector<f64, 9>,
}

#[inline]
fn wing_geometry(p0: &Vector3<f64>, p1: &Vector3<f64>, p2: &Vector3<f64>) -> WingGeometry {
    let e = p1 - p0;
    let d = p2 - p0;
    let l2 = e.norm_squared();
    let l = l2.sqrt();
    let n = e.cross(&d);
    let m = n.norm_squared();
    let w = n * (l / m);
    let alpha = d.dot(&e) / l2;
    let mut g = SVector::<f64, 9>::zeros();
    g.fixed_rows_mut::<3>(0).copy_from(&(-(1.0 - alpha) * w));
    g.fixed_rows_mut::<3>(3).copy_from(&(-alpha * w));
    g.fixed_rows_mut::<3>(6).copy_from(&w);
    WingGeometry {
        e,
        d,
        l2,
        l,
        n,
        m,
        w,
        alpha,
        g,
    }
}

/// Exact Hessian of θ (symmetrized), the derivative of [`dihedral_gradient`]; it has no
/// x2–x3 coupling (each wing depends on its own triangle only).
pub fn dihedral_hessian(
    x0: &Vector3<f64>,
    x1: &Vector3<f64>,
    x2: &Vector3<f64>,
    x3: &Vector3<f64>,
) -> SMatrix<f64, 12, 12> {
    let h = theta_derivatives(x0, x1, x2, x3).1;
    0.5 * (h + h.transpose())
}

/// Hinge energy `E = k c θ² |ē|²/(Ā_A + Ā_B)`, c = [`CYLINDER_CONSTANT`] = ½, θ̄ = 0
/// (Grinspun et al. 2003 discrete shells; constant derived in the module docs).
/// `k` is the bending stiffness (N·mm), normally `bending · D`.
pub fn energy(
    x0: &Vector3<f64>,
    x1: &Vector3<f64>,
    x2: &Vector3<f64>,
    x3: &Vector3<f64>,
    rest: &HingeRest,
    k: f64,
) -> f64 {
    let th = dihedral_angle(x0, x1, x2, x3);
    k * CYLINDER_CONSTANT * rest.weight() * th * th
}

/// Exact gradient `∇E = 2 k c w θ ∇θ`, `w = |ē|²/(Ā_A + Ā_B)`, ∇θ from [`dihedral_gradient`].
/// Exactly zero at a flat hinge.
pub fn gradient(
    x0: &Vector3<f64>,
    x1: &Vector3<f64>,
    x2: &Vector3<f64>,
    x3: &Vector3<f64>,
    rest: &HingeRest,
    k: f64,
) -> SVector<f64, 12> {
    let th = dihedral_angle(x0, x1, x2, x3);
    (2.0 * k * CYLINDER_CONSTANT * rest.weight() * th) * dihedral_gradient(x0, x1, x2, x3)
}

/// Exact Hessian `∇²E = 2 k c w (∇θ ∇θᵀ + θ ∇²θ)` (not Gauss–Newton; finite and equal to
/// `2 k c w ∇θ∇θᵀ` at a flat hinge; indefinite in general when θ ≠ 0).
pub fn hessian(
    x0: &Vector3<f64>,
    x1: &Vector3<f64>,
    x2: &Vector3<f64>,
    x3: &Vector3<f64>,
    rest: &HingeRest,
    k: f64,
) -> SMatrix<f64, 12, 12> {
    energy_gradient_hessian(x0, x1, x2, x3, rest, k).2
}

/// [`energy`], [`gradient`] and [`hessian`] at once (θ and its derivatives computed once;
/// bit-identical to the three calls). Why: the assembly called the three separately and
/// evaluated the wing Hessians twice per hinge (the hinges were ⅓ of a Car-size assembly).
pub fn energy_gradient_hessian(
    x0: &Vector3<f64>,
    x1: &Vector3<f64>,
    x2: &Vector3<f64>,
    x3: &Vector3<f64>,
    rest: &HingeRest,
    k: f64,
) -> (f64, SVector<f64, 12>, SMatrix<f64, 12, 12>) {
    let th = dihedral_angle(x0, x1, x2, x3);
    let (g, h) = theta_derivatives(x0, x1, x2, x3);
    let c = k * CYLINDER_CONSTANT * rest.weight();
    let energy = c * th * th;
    let grad = (2.0 * c * th) * g;
    let hs = 0.5 * (h + h.transpose());
    let hess = (2.0 * c) * (g * g.transpose() + th * hs);
    (energy, grad, hess)
}

/// `∂(signed area of (p0,p1,p2))/∂p_a = ½ perp(p_{a+1} − p_{a+2})`, perp(d) = (d_y, −d_x).
#[inline]
fn signed_area_gradient(p: [&Vector2<f64>; 3]) -> (f64, [Vector2<f64>; 3]) {
    let a = 0.5 * cross2(&(p[1] - p[0]), &(p[2] - p[0]));
    let perp = |d: Vector2<f64>| Vector2::new(0.5 * d.y, -0.5 * d.x);
    (a, [perp(p[1] - p[2]), perp(p[2] - p[0]), perp(p[0] - p[1])])
}

/// Mixed derivative `∂(∇_x E)/∂r̄` (12×8) w.r.t. the rest coordinates `(r0, r1, r2, r3)`.
///
/// Only the weight `W = k c |ē|²/(Ā_A + Ā_B)` depends on the rest state, so
/// `∂∇E/∂r̄ = 2 θ ∇θ ⊗ ∇_r̄ W`, `∇_r̄ W = W (∇|ē|²/|ē|² − ∇(Ā_A+Ā_B)/(Ā_A+Ā_B))`,
/// `∇_{r0}|ē|² = −2(r1−r0)`, `∇_{r1}|ē|² = 2(r1−r0)`, and `∇Ā = sign(A_s) ∇A_s` with the
/// signed-area gradient `∂A_s/∂p_a = ½ perp(p_{a+1} − p_{a+2})`, perp(d) = (d_y, −d_x).
#[allow(clippy::too_many_arguments)]
pub fn d_gradient_d_rest(
    x0: &Vector3<f64>,
    x1: &Vector3<f64>,
    x2: &Vector3<f64>,
    x3: &Vector3<f64>,
    r0: &Vector2<f64>,
    r1: &Vector2<f64>,
    r2: &Vector2<f64>,
    r3: &Vector2<f64>,
    k: f64,
) -> SMatrix<f64, 12, 8> {
    let th = dihedral_angle(x0, x1, x2, x3);
    let gt = dihedral_gradient(x0, x1, x2, x3);
    let e = r1 - r0;
    let l2 = e.norm_squared();
    let (sa, ga) = signed_area_gradient([r0, r1, r2]);
    let (sb, gb) = signed_area_gradient([r1, r0, r3]);
    let area = sa.abs() + sb.abs();
    let w = k * CYLINDER_CONSTANT * l2 / area;
    // ∇_r̄ of |ē|² and of the area sum, 4 vertices × 2
    let mut dl2 = [Vector2::zeros(); 4];
    dl2[0] = -2.0 * e;
    dl2[1] = 2.0 * e;
    let mut darea = [Vector2::zeros(); 4];
    let (s_a, s_b) = (sa.signum(), sb.signum());
    darea[0] += s_a * ga[0];
    darea[1] += s_a * ga[1];
    darea[2] += s_a * ga[2];
    darea[1] += s_b * gb[0];
    darea[0] += s_b * gb[1];
    darea[3] += s_b * gb[2];
    let mut dw = SVector::<f64, 8>::zeros();
    for v in 0..4 {
        let d = w * (dl2[v] / l2 - darea[v] / area);
        dw[2 * v] = d.x;
        dw[2 * v + 1] = d.y;
    }
    (2.0 * th * gt) * dw.transpose()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::testutil_membrane::*;
    use nalgebra::{Matrix2, Rotation3, Unit};

    struct Case {
        r: [Vector2<f64>; 4],
        x: [Vector3<f64>; 4],
        k: f64,
        fold: f64,
        flat: bool,
    }

    /// Random hinge rest quad: r0, r1 the edge, r2 left (A ccw), r3 right; angles ≥ 15°.
    fn random_rest(rng: &mut Rng) -> [Vector2<f64>; 4] {
        loop {
            let l = rng.range(0.5, 2.0);
            let r0 = Vector2::new(0.0, 0.0);
            let r1 = Vector2::new(l, 0.0);
            let r2 = Vector2::new(rng.range(-0.5, 1.5) * l, rng.range(0.2, 1.5) * l);
            let r3 = Vector2::new(rng.range(-0.5, 1.5) * l, -rng.range(0.2, 1.5) * l);
            if min_angle(&[r0, r1, r2]) >= 15f64.to_radians()
                && min_angle(&[r1, r0, r3]) >= 15f64.to_radians()
            {
                let q = rot2(rng.range(0.0, 6.3));
                let o = Vector2::new(rng.range(-3.0, 3.0), rng.range(-3.0, 3.0));
                return [r0, r1, r2, r3].map(|p| q * p + o);
            }
        }
    }

    /// Deform: in-plane stretch (0.7–1.8), fold wing B about the edge by `fold`, rigid motion.
    fn deform(rng: &mut Rng, r: &[Vector2<f64>; 4], fold: f64, rigid: bool) -> [Vector3<f64>; 4] {
        let f2 = rot2(rng.range(0.0, 6.3))
            * Matrix2::new(rng.range(0.7, 1.8), 0.0, 0.0, rng.range(0.7, 1.8))
            * rot2(rng.range(0.0, 6.3));
        let y = r.map(|p| {
            let q = f2 * p;
            Vector3::new(q.x, q.y, 0.0)
        });
        // rotating x3 about the axis ê = (y1 − y0) by −fold moves it towards +n_A for fold > 0
        let axis = Unit::new_normalize(y[1] - y[0]);
        let rot_b = Rotation3::from_axis_angle(&axis, -fold);
        let x3 = y[0] + rot_b * (y[3] - y[0]);
        let mut x = [y[0], y[1], y[2], x3];
        if rigid {
            let rot = random_rotation(rng);
            let t = Vector3::new(
                rng.range(-5.0, 5.0),
                rng.range(-5.0, 5.0),
                rng.range(-5.0, 5.0),
            );
            x = x.map(|p| rot * p + t);
        }
        x
    }

    fn cases() -> Vec<Case> {
        let mut rng = Rng::new(0x0b1e_55ed);
        let mut v = Vec::new();
        for i in 0..48 {
            let r = random_rest(&mut rng);
            let k = rng.range(1e-3, 2.0);
            let (fold, flat) = match i % 8 {
                0 => (0.0, true),  // exactly flat, z = 0
                1 => (0.0, false), // flat up to roundoff, rotated
                2 => (170f64.to_radians(), false),
                3 => (-170f64.to_radians(), false),
                4 => (
                    if i % 16 == 4 { 179f64 } else { -179f64 }.to_radians(),
                    false,
                ), // near ±π
                _ => (rng.range(-170.0, 170.0).to_radians(), false),
            };
            let x = deform(&mut rng, &r, fold, !flat);
            v.push(Case {
                r,
                x,
                k,
                fold,
                flat,
            });
        }
        v
    }

    #[test]
    fn angle_convention_and_value() {
        // x3 moved to the +n_A side → θ > 0
        let x0 = Vector3::new(0.0, 0.0, 0.0);
        let x1 = Vector3::new(1.0, 0.0, 0.0);
        let x2 = Vector3::new(0.3, 1.0, 0.0);
        let x3 = Vector3::new(0.6, -1.0, 0.2);
        assert!(dihedral_angle(&x0, &x1, &x2, &x3) > 0.0);
        let x3 = Vector3::new(0.6, -1.0, -0.2);
        assert!(dihedral_angle(&x0, &x1, &x2, &x3) < 0.0);
        for c in cases() {
            let th = dihedral_angle(&c.x[0], &c.x[1], &c.x[2], &c.x[3]);
            assert!((th - c.fold).abs() < 1e-12, "{th} vs {}", c.fold);
            if c.flat {
                assert_eq!(th, 0.0);
            }
        }
    }

    #[test]
    fn gradient_matches_fd() {
        let mut worst: f64 = 0.0;
        let mut worst_flat: f64 = 0.0;
        let mut worst_theta: f64 = 0.0;
        let mut hist = [0usize; 5];
        for c in cases() {
            let rest = rest(&c.r[0], &c.r[1], &c.r[2], &c.r[3]);
            let xv = stack12(&c.x);
            let e = |v: &SVector<f64, 12>| {
                let [a, b, d, f] = unstack12(v);
                energy(&a, &b, &d, &f, &rest, c.k)
            };
            let g = gradient(&c.x[0], &c.x[1], &c.x[2], &c.x[3], &rest, c.k);
            // θ's own gradient against FD of θ
            let t = |v: &SVector<f64, 12>| {
                let [a, b, d, f] = unstack12(v);
                dihedral_angle(&a, &b, &d, &f)
            };
            let gt = dihedral_gradient(&c.x[0], &c.x[1], &c.x[2], &c.x[3]);
            worst_theta = worst_theta.max(fd_gradient_best_index(&t, &xv, &gt, gt.norm()).0);
            if c.fold.abs() < 1e-300 {
                if c.flat {
                    assert!(
                        g.iter().all(|v| *v == 0.0),
                        "flat gradient must be exactly 0"
                    );
                }
                // relative to the gradient scale ‖H‖·L of a unit-size perturbation
                let h = hessian(&c.x[0], &c.x[1], &c.x[2], &c.x[3], &rest, c.k);
                let scale = h.norm() * (c.x[1] - c.x[0]).norm();
                let (err, _) = fd_gradient_best_index(&e, &xv, &g, scale);
                worst_flat = worst_flat.max(err);
            } else {
                let (err, hi) = fd_gradient_best_index(&e, &xv, &g, g.norm());
                hist[hi] += 1;
                worst = worst.max(err);
            }
        }
        report("hinge gradient (folded)", worst, &hist);
        println!("hinge gradient at flat (rel. to ‖H‖·L): {worst_flat:.2e}; dθ/dx vs FD: {worst_theta:.2e}");
        assert!(worst <= 1e-6 && worst_flat <= 1e-6 && worst_theta <= 1e-6);
    }

    #[test]
    fn hessian_matches_fd_and_symmetric() {
        let mut worst: f64 = 0.0;
        let mut worst_flat: f64 = 0.0;
        let mut worst_sym_raw: f64 = 0.0;
        let mut worst_theta: f64 = 0.0;
        let mut hist = [0usize; 5];
        for c in cases() {
            let rest = rest(&c.r[0], &c.r[1], &c.r[2], &c.r[3]);
            let xv = stack12(&c.x);
            let gf = |v: &SVector<f64, 12>| {
                let [a, b, d, f] = unstack12(v);
                gradient(&a, &b, &d, &f, &rest, c.k)
            };
            let h = hessian(&c.x[0], &c.x[1], &c.x[2], &c.x[3], &rest, c.k);
            assert!(h.iter().all(|v| v.is_finite()));
            let (err, hi) = fd_jacobian_best_index(&gf, &xv, &h);
            hist[hi] += 1;
            if c.fold == 0.0 {
                worst_flat = worst_flat.max(err);
            }
            worst = worst.max(err);
            assert_eq!(h, h.transpose());
            // the unsymmetrized analytic ∇²θ must already be symmetric (derivation check)
            let (_, hr) = theta_derivatives(&c.x[0], &c.x[1], &c.x[2], &c.x[3]);
            worst_sym_raw = worst_sym_raw.max((hr - hr.transpose()).norm() / hr.norm());
            let tg = |v: &SVector<f64, 12>| {
                let [a, b, d, f] = unstack12(v);
                dihedral_gradient(&a, &b, &d, &f)
            };
            let ht = dihedral_hessian(&c.x[0], &c.x[1], &c.x[2], &c.x[3]);
            worst_theta = worst_theta.max(fd_jacobian_best_index(&tg, &xv, &ht).0);
        }
        report("hinge hessian", worst, &hist);
        println!(
            "hinge hessian at flat: {worst_flat:.2e}; ∇²θ vs FD: {worst_theta:.2e}; raw ∇²θ asymmetry {worst_sym_raw:.2e}"
        );
        assert!(worst <= 1e-6 && worst_theta <= 1e-6);
        assert!(worst_sym_raw <= 1e-12);
    }

    #[test]
    fn d_gradient_d_rest_matches_fd() {
        let mut worst: f64 = 0.0;
        let mut hist = [0usize; 5];
        for c in cases() {
            if c.fold.abs() < 1e-3 {
                // θ ≈ 0 → ∂∇E/∂r̄ = 0 (exactly 0 for the exactly-flat cases)
                let m = d_gradient_d_rest(
                    &c.x[0], &c.x[1], &c.x[2], &c.x[3], &c.r[0], &c.r[1], &c.r[2], &c.r[3], c.k,
                );
                if c.flat {
                    assert!(m.iter().all(|v| *v == 0.0));
                }
                continue;
            }
            let rv = stack8(&c.r);
            let gf = |v: &SVector<f64, 8>| {
                let [a, b, d, f] = unstack8(v);
                let rest = rest(&a, &b, &d, &f);
                gradient(&c.x[0], &c.x[1], &c.x[2], &c.x[3], &rest, c.k)
            };
            let m = d_gradient_d_rest(
                &c.x[0], &c.x[1], &c.x[2], &c.x[3], &c.r[0], &c.r[1], &c.r[2], &c.r[3], c.k,
            );
            let (err, hi) = fd_jacobian_best_index(&gf, &rv, &m);
            hist[hi] += 1;
            worst = worst.max(err);
        }
        report("hinge d_gradient_d_rest", worst, &hist);
        assert!(worst <= 1e-6);
    }

    #[test]
    fn rigid_invariance() {
        let mut rng = Rng::new(4242);
        let mut we: f64 = 0.0;
        let mut wm: f64 = 0.0;
        for c in cases() {
            if c.fold == 0.0 {
                continue;
            }
            let rest = rest(&c.r[0], &c.r[1], &c.r[2], &c.r[3]);
            let rot = random_rotation(&mut rng);
            let t = Vector3::new(
                rng.range(-9.0, 9.0),
                rng.range(-9.0, 9.0),
                rng.range(-9.0, 9.0),
            );
            let y = c.x.map(|p| rot * p + t);
            let e0 = energy(&c.x[0], &c.x[1], &c.x[2], &c.x[3], &rest, c.k);
            let e1 = energy(&y[0], &y[1], &y[2], &y[3], &rest, c.k);
            we = we.max((e1 - e0).abs() / e0);
            let g = gradient(&c.x[0], &c.x[1], &c.x[2], &c.x[3], &rest, c.k);
            wm = wm.max(rigid_mode_residual(&c.x, &g));
        }
        println!("hinge rigid: energy rel {we:.2e}, gradient·rigid modes rel {wm:.2e}");
        assert!(we <= 1e-12 && wm <= 1e-12);
    }

    #[test]
    fn flat_hessian_is_rank_one_and_correct() {
        let x0 = Vector3::new(0.0, 0.0, 0.0);
        let x1 = Vector3::new(2.0, 0.0, 0.0);
        let x2 = Vector3::new(0.7, 1.3, 0.0);
        let x3 = Vector3::new(1.1, -0.9, 0.0);
        let rest = HingeRest {
            edge_len_sq: 4.0,
            area_sum: 2.2,
        };
        let h = hessian(&x0, &x1, &x2, &x3, &rest, 1.0);
        // ∂θ/∂x2 = n̂/h_A = z/1.3, ∂θ/∂x3 = z/0.9; ∂²E/∂z2² = 2 c w (1/1.3)²
        let w = rest.weight();
        assert!((h[(8, 8)] - 2.0 * 0.5 * w / (1.3 * 1.3)).abs() < 1e-14);
        assert!((h[(11, 11)] - 2.0 * 0.5 * w / (0.9 * 0.9)).abs() < 1e-14);
        assert!((h[(8, 11)] - 2.0 * 0.5 * w / (1.3 * 0.9)).abs() < 1e-14);
        let ev = h.symmetric_eigen().eigenvalues;
        let mut sorted: Vec<f64> = ev.iter().cloned().collect();
        sorted.sort_by(|a, b| a.partial_cmp(b).unwrap());
        assert!(sorted[..11].iter().all(|v| v.abs() < 1e-13 * sorted[11]));
    }

    // ---------- cylinder calibration of c ----------

    /// Isometric map of the rest plane onto a cylinder of radius `rad` whose axis is the
    /// rest direction `axis` (unit); the surface curves towards +z.
    fn cyl(p: &Vector2<f64>, axis: &Vector2<f64>, rad: f64) -> Vector3<f64> {
        let around = Vector2::new(-axis.y, axis.x);
        let s = p.dot(axis);
        let q = p.dot(&around);
        Vector3::new(s, rad * (q / rad).sin(), rad * (1.0 - (q / rad).cos()))
    }

    /// Interior hinges (x0, x1, x2, x3 vertex ids) of a ccw triangle list.
    fn hinges(tris: &[[usize; 3]]) -> Vec<[usize; 4]> {
        use std::collections::HashMap;
        let mut dir: HashMap<(usize, usize), usize> = HashMap::new();
        for t in tris {
            for k in 0..3 {
                dir.insert((t[k], t[(k + 1) % 3]), t[(k + 2) % 3]);
            }
        }
        let mut out = Vec::new();
        for (&(i, j), &opp) in &dir {
            if i < j {
                if let Some(&opp_b) = dir.get(&(j, i)) {
                    out.push([i, j, opp, opp_b]);
                }
            }
        }
        out.sort();
        out
    }

    #[test]
    fn cylinder_strip_right_triangle_grid() {
        // Strip of m × n cells (a along the axis, b around), each cell split by a diagonal.
        let (m, n, a, b, rad) = (30usize, 50usize, 1.3, 0.9, 20.0);
        let (young, nu, t) = (0.0472, 0.3, 0.5);
        let dd = plate_bending_stiffness(young, nu, t);
        let id = |i: usize, j: usize| i * (n + 1) + j;
        let mut pts = vec![Vector2::zeros(); (m + 1) * (n + 1)];
        for i in 0..=m {
            for j in 0..=n {
                pts[id(i, j)] = Vector2::new(i as f64 * a, j as f64 * b);
            }
        }
        let mut tris = Vec::new();
        for i in 0..m {
            for j in 0..n {
                tris.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                tris.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        let axis = Vector2::new(1.0, 0.0);
        let x: Vec<Vector3<f64>> = pts.iter().map(|p| cyl(p, &axis, rad)).collect();
        let mut total = 0.0;
        let mut bending = 0;
        for h in hinges(&tris) {
            let rs = rest(&pts[h[0]], &pts[h[1]], &pts[h[2]], &pts[h[3]]);
            let th = dihedral_angle(&x[h[0]], &x[h[1]], &x[h[2]], &x[h[3]]);
            let axial = (pts[h[1]] - pts[h[0]]).y == 0.0;
            if axial {
                bending += 1;
                // consecutive chords of the circle turn by the central angle b/R exactly
                let exact = b / rad;
                assert!(
                    (th - exact).abs() < 1e-12,
                    "axial hinge θ = {th}, expected {exact}"
                );
            } else {
                // edges across (perpendicular to) the axis and the diagonals stay flat
                assert!(th.abs() < 1e-12, "non-axial hinge θ = {th}");
            }
            total += energy(&x[h[0]], &x[h[1]], &x[h[2]], &x[h[3]], &rs, dd);
        }
        assert_eq!(bending, m * (n - 1));
        let area = m as f64 * a * n as f64 * b;
        let continuum = 0.5 * dd / (rad * rad) * area;
        let ratio = total / continuum;
        // predicted: only the n−1 interior axial rows carry energy (θ = b/R exactly)
        let predicted = (n as f64 - 1.0) / n as f64;
        println!(
            "cylinder strip (right-triangle grid, axis along grid, R/b = {:.1}, {n} rows): \
             E_hinges / (½Dκ²A) = {ratio:.6} (predicted (n−1)/n = {predicted:.6})",
            rad / b
        );
        assert!((ratio - predicted).abs() < 1e-10);
        assert!((ratio - 1.0).abs() < 0.025);
    }

    /// Energy per rest area of a periodic lattice bent onto a cylinder, from one representative
    /// hinge per edge class (all hinges of a class are congruent on the cylinder).
    fn lattice_density(
        classes: &[[Vector2<f64>; 4]],
        cell_area: f64,
        axis: &Vector2<f64>,
        rad: f64,
        k: f64,
    ) -> f64 {
        let mut e = 0.0;
        for c in classes {
            let x = c.map(|p| cyl(&p, axis, rad));
            let rs = rest(&c[0], &c[1], &c[2], &c[3]);
            e += energy(&x[0], &x[1], &x[2], &x[3], &rs, k);
        }
        e / cell_area
    }

    #[test]
    fn cylinder_equilateral_lattice_any_orientation() {
        let a = 0.5;
        let rad = 25.0;
        let a1 = Vector2::new(a, 0.0);
        let a2 = Vector2::new(0.5 * a, 0.5 * 3f64.sqrt() * a);
        let z = Vector2::zeros();
        let classes = [
            [z, a1, a2, a1 - a2],
            [z, a2, a2 - a1, a1],
            [a1, a2, z, a1 + a2],
        ];
        let cell = 0.5 * 3f64.sqrt() * a * a;
        let mut worst: f64 = 0.0;
        for k in 0..24 {
            let psi = k as f64 * 0.27;
            let axis = Vector2::new(psi.cos(), psi.sin());
            let dens = lattice_density(&classes, cell, &axis, rad, 1.0);
            let ratio = dens / (0.5 / (rad * rad));
            worst = worst.max((ratio - 1.0).abs());
        }
        println!("cylinder, equilateral lattice (R/a = {}), 24 orientations: max |ratio − 1| = {worst:.2e}", rad / a);
        // edge a1 across the axis (axis ⟂ a1): θ = −aκ/(2√3); the other two: +aκ/√3
        let axis = Vector2::new(0.0, 1.0);
        let th: Vec<f64> = classes
            .iter()
            .map(|c| {
                let x = c.map(|p| cyl(&p, &axis, rad));
                dihedral_angle(&x[0], &x[1], &x[2], &x[3])
            })
            .collect();
        let s3 = 3f64.sqrt();
        println!("  edge across the axis θ·R/a = {:.5} (−1/(2√3) = {:.5}); ±60° edges {:.5}, {:.5} (1/√3 = {:.5})",
            th[0] * rad / a, -0.5 / s3, th[1] * rad / a, th[2] * rad / a, 1.0 / s3);
        assert!((th[0] * rad / a + 0.5 / s3).abs() < 1e-3);
        assert!(
            (th[1] * rad / a - 1.0 / s3).abs() < 1e-3 && (th[2] * rad / a - 1.0 / s3).abs() < 1e-3
        );
        assert!(worst < 2e-3);
    }

    #[test]
    fn cylinder_right_grid_orientation_dependence() {
        // Documented anisotropy of the right-triangle grid: ratio(β) =
        // (s² + cs)² + (c² + cs)² + 4c²s², β the curvature direction (⟂ axis).
        let a = 0.5;
        let rad = 25.0;
        let z = Vector2::zeros();
        let ex = Vector2::new(a, 0.0);
        let ey = Vector2::new(0.0, a);
        // cells split along (0,0)–(a,a); classes: horizontal, vertical, diagonal edge
        let classes = [
            [z, ex, ex + ey, -ey],
            [ey, z, ex + ey, -ex],
            [z, ex + ey, ey, ex],
        ];
        let mut worst: f64 = 0.0;
        let mut at45 = 0.0;
        for k in 0..24 {
            let beta = k as f64 * 0.27;
            let (s, c) = beta.sin_cos();
            let axis = Vector2::new(-s, c);
            let dens = lattice_density(&classes, a * a, &axis, rad, 1.0);
            let ratio = dens / (0.5 / (rad * rad));
            let predicted = (s * s + c * s).powi(2) + (c * c + c * s).powi(2) + 4.0 * c * c * s * s;
            worst = worst.max((ratio - predicted).abs() / predicted);
            if k == 0 {
                assert!((ratio - 1.0).abs() < 2e-3);
            }
        }
        {
            let beta = std::f64::consts::FRAC_PI_4;
            let axis = Vector2::new(-beta.sin(), beta.cos());
            at45 += lattice_density(&classes, a * a, &axis, rad, 1.0) / (0.5 / (rad * rad));
        }
        println!("right-triangle grid: ratio vs predicted anisotropy max rel dev {worst:.2e}; axis ⟂ diagonals: ratio {at45:.4}");
        assert!(worst < 2e-3);
        assert!((at45 - 3.0).abs() < 1e-2);
    }
}
