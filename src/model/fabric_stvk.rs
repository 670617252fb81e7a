//! Constant-strain triangle (CST) with a St-Venant–Kirchhoff, orthotropic plane-stress
//! material on the Green strain (paper §4.3; orthotropic StVK after Li & Barbič 2014;
//! docs/DESIGN.md §3 `"model": "stvk"` and §5 Fabric).
//!
//! Conventions
//! * Rest triangle `r0, r1, r2 ∈ R²` (the caller passes layout / s), deformed `x0, x1, x2 ∈ R³`.
//! * `Dm = [r1 − r0, r2 − r0]` (2×2), `Ds = [x1 − x0, x2 − x0]` (3×2), `F = Ds Dm⁻¹` (3×2).
//!   Either rest orientation is accepted (area = ½|det Dm|).
//! * Green strain `E = ½(FᵀF − I)`, Voigt `e = (E11, E22, γ12 = 2 E12)`.
//! * Second Piola–Kirchhoff stress `s = C e`, Voigt `(S11, S22, S12)`.
//! * Energy `W = t · Ā · ½ eᵀ C e` (t thickness in mm, Ā rest area in mm², C in MPa → N·mm).
//! * Vectors of 9 are `(x0, x1, x2)` stacked; vectors of 6 are `(r0, r1, r2)` stacked.

use nalgebra::{Matrix2, Matrix3, Matrix3x2, SMatrix, SVector, Vector2, Vector3};
use std::fmt;

/// Why a plane-stress material was rejected.
#[derive(Debug, Clone, PartialEq)]
pub enum MaterialError {
    /// A parameter that must be finite is not (`name`, `value`).
    NotFinite { name: &'static str, value: f64 },
    /// A modulus that must be strictly positive is not (`name`, `value`).
    NotPositive { name: &'static str, value: f64 },
    /// The constitutive matrix is not positive definite: `1 − ν12 ν21 ≤ 0`
    /// (equivalently ν12² ≥ E1/E2), with ν21 = ν12 E2/E1.
    NotPositiveDefinite {
        nu12: f64,
        nu21: f64,
        e1: f64,
        e2: f64,
    },
}

impl fmt::Display for MaterialError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MaterialError::NotFinite { name, value } => {
                write!(f, "material parameter `{name}` must be finite, got {value}")
            }
            MaterialError::NotPositive { name, value } => {
                write!(f, "material parameter `{name}` must be > 0, got {value}")
            }
            MaterialError::NotPositiveDefinite { nu12, nu21, e1, e2 } => write!(
                f,
                "plane-stress matrix is not positive definite: 1 - nu12*nu21 = {} <= 0 \
                 (nu12 = {nu12}, nu21 = nu12*E2/E1 = {nu21}, E1 = {e1}, E2 = {e2}; \
                 need nu12^2 < E1/E2 = {})",
                1.0 - nu12 * nu21,
                e1 / e2
            ),
        }
    }
}

impl std::error::Error for MaterialError {}

/// Plane-stress constitutive matrix in Voigt notation with engineering shear:
/// `(S11, S22, S12) = c · (E11, E22, 2 E12)`, in the layout (rest-plane) axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneStress {
    /// Symmetric positive-definite 3×3 matrix (MPa).
    pub c: Matrix3<f64>,
}

fn check_finite(name: &'static str, value: f64) -> Result<(), MaterialError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(MaterialError::NotFinite { name, value })
    }
}

fn check_positive(name: &'static str, value: f64) -> Result<(), MaterialError> {
    check_finite(name, value)?;
    if value > 0.0 {
        Ok(())
    } else {
        Err(MaterialError::NotPositive { name, value })
    }
}

/// Voigt strain transformation `T_ε(φ)`: material-axis strain `e_m = T_ε e` for material axis 1
/// at angle φ (counter-clockwise from layout x), engineering shear in both.
///
/// With `c = cos φ, s = sin φ` and the material axes `a1 = (c, s)`, `a2 = (−s, c)`:
/// `E_m11 = a1ᵀEa1`, `E_m22 = a2ᵀEa2`, `γ_m = 2 a1ᵀEa2`, i.e.
/// `T_ε = [[c², s², cs], [s², c², −cs], [−2cs, 2cs, c² − s²]]` (standard laminate theory).
pub fn strain_rotation(phi: f64) -> Matrix3<f64> {
    let (s, c) = phi.sin_cos();
    Matrix3::new(
        c * c,
        s * s,
        c * s,
        s * s,
        c * c,
        -c * s,
        -2.0 * c * s,
        2.0 * c * s,
        c * c - s * s,
    )
}

impl PlaneStress {
    /// Isotropic plane stress: `C = E/(1−ν²) [[1, ν, 0], [ν, 1, 0], [0, 0, (1−ν)/2]]`
    /// (standard; docs/DESIGN.md §3 `"stvk"` isotropic). Requires `E > 0` and `|ν| < 1`
    /// (positive definiteness of the plane-stress matrix).
    pub fn isotropic(young: f64, poisson: f64) -> Result<Self, MaterialError> {
        check_positive("young", young)?;
        check_finite("poisson", poisson)?;
        if !(poisson.abs() < 1.0) {
            return Err(MaterialError::NotPositiveDefinite {
                nu12: poisson,
                nu21: poisson,
                e1: young,
                e2: young,
            });
        }
        let f = young / (1.0 - poisson * poisson);
        Ok(Self {
            c: Matrix3::new(
                f,
                f * poisson,
                0.0,
                f * poisson,
                f,
                0.0,
                0.0,
                0.0,
                f * 0.5 * (1.0 - poisson),
            ),
        })
    }

    /// Orthotropic plane stress with material axis 1 at `direction_rad` (counter-clockwise from
    /// the layout x axis), Li & Barbič 2014 / classical laminate theory.
    ///
    /// In material axes the compliance is `[[1/E1, −ν12/E1, 0], [−ν21/E2, 1/E2, 0], [0, 0, 1/G12]]`
    /// with reciprocity `ν21 = ν12 E2/E1`, so
    /// `C_m = [[E1, ν12 E2, 0], [ν12 E2, E2, 0], [0, 0, G12 (1−ν12ν21)]] / (1 − ν12 ν21)`
    /// (the shear entry is simply G12). In layout axes `C = T_εᵀ C_m T_ε` with
    /// [`strain_rotation`] — the energy density ½ e_mᵀ C_m e_m is then frame independent.
    /// Positive definite iff E1, E2, G12 > 0 and `1 − ν12 ν21 > 0` (ν12² < E1/E2).
    pub fn orthotropic(
        e1: f64,
        e2: f64,
        nu12: f64,
        g12: f64,
        direction_rad: f64,
    ) -> Result<Self, MaterialError> {
        check_positive("young[0] (E1)", e1)?;
        check_positive("young[1] (E2)", e2)?;
        check_positive("shear (G12)", g12)?;
        check_finite("poisson (nu12)", nu12)?;
        check_finite("direction", direction_rad)?;
        let nu21 = nu12 * e2 / e1;
        let det = 1.0 - nu12 * nu21;
        if !(det > 0.0) {
            return Err(MaterialError::NotPositiveDefinite { nu12, nu21, e1, e2 });
        }
        let cm = Matrix3::new(
            e1 / det,
            nu12 * e2 / det,
            0.0,
            nu12 * e2 / det,
            e2 / det,
            0.0,
            0.0,
            0.0,
            g12,
        );
        let t = strain_rotation(direction_rad);
        let mut c = t.transpose() * cm * t;
        // exact symmetry (the product is symmetric up to roundoff)
        c = 0.5 * (c + c.transpose());
        Ok(Self { c })
    }

    /// Second Piola–Kirchhoff stress in Voigt form `s = C e`, `e = (E11, E22, 2E12)`,
    /// result `(S11, S22, S12)` in MPa.
    #[inline]
    pub fn stress(&self, e: &Vector3<f64>) -> Vector3<f64> {
        self.c * e
    }
}

/// Precomputed rest data of a CST: `Dm⁻¹` and the rest area `Ā = ½|det Dm|`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CstRest {
    /// Inverse of `Dm = [r1 − r0, r2 − r0]`.
    pub dm_inv: Matrix2<f64>,
    /// Rest area `½|det Dm|` (mm²).
    pub area: f64,
}

#[inline]
fn dm_of(r0: &Vector2<f64>, r1: &Vector2<f64>, r2: &Vector2<f64>) -> Matrix2<f64> {
    Matrix2::from_columns(&[r1 - r0, r2 - r0])
}

#[inline]
fn inv2(m: &Matrix2<f64>) -> (Matrix2<f64>, f64) {
    let det = m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)];
    let inv = Matrix2::new(m[(1, 1)], -m[(0, 1)], -m[(1, 0)], m[(0, 0)]) / det;
    (inv, det)
}

/// Rest data of the triangle `(r0, r1, r2)`: `Dm = [r1 − r0, r2 − r0]`, `dm_inv = Dm⁻¹`,
/// `area = ½|det Dm|` (standard CST, e.g. Sifakis & Barbič 2012 course notes).
/// A degenerate rest triangle gives non-finite `dm_inv`; the caller must reject it.
pub fn rest(r0: &Vector2<f64>, r1: &Vector2<f64>, r2: &Vector2<f64>) -> CstRest {
    let (dm_inv, det) = inv2(&dm_of(r0, r1, r2));
    CstRest {
        dm_inv,
        area: 0.5 * det.abs(),
    }
}

#[inline]
fn deformation_gradient(
    x0: &Vector3<f64>,
    x1: &Vector3<f64>,
    x2: &Vector3<f64>,
    dm_inv: &Matrix2<f64>,
) -> Matrix3x2<f64> {
    Matrix3x2::from_columns(&[x1 - x0, x2 - x0]) * dm_inv
}

#[inline]
fn green_voigt(f: &Matrix3x2<f64>) -> Vector3<f64> {
    let f1 = f.column(0);
    let f2 = f.column(1);
    Vector3::new(
        0.5 * (f1.dot(&f1) - 1.0),
        0.5 * (f2.dot(&f2) - 1.0),
        f1.dot(&f2),
    )
}

/// Green strain in Voigt form `e = (E11, E22, 2E12)` with `E = ½(FᵀF − I)`, in rest (layout) axes.
pub fn green_strain(
    x0: &Vector3<f64>,
    x1: &Vector3<f64>,
    x2: &Vector3<f64>,
    rest: &CstRest,
) -> Vector3<f64> {
    green_voigt(&deformation_gradient(x0, x1, x2, &rest.dm_inv))
}

/// `B = ∂e/∂(f1, f2)` (3×6) for the columns f1, f2 of F:
/// rows `[f1ᵀ, 0]`, `[0, f2ᵀ]`, `[f2ᵀ, f1ᵀ]`.
#[inline]
fn strain_jacobian(f: &Matrix3x2<f64>) -> SMatrix<f64, 3, 6> {
    let mut b = SMatrix::<f64, 3, 6>::zeros();
    for i in 0..3 {
        b[(0, i)] = f[(i, 0)];
        b[(1, 3 + i)] = f[(i, 1)];
        b[(2, i)] = f[(i, 1)];
        b[(2, 3 + i)] = f[(i, 0)];
    }
    b
}

/// `G` (6×9) with `vec F = (f1; f2) = G (x0; x1; x2)`: block (α, a) = `g_{aα} I₃` where
/// `g_1 = Dm⁻¹[0, :]`, `g_2 = Dm⁻¹[1, :]`, `g_0 = −g_1 − g_2`.
#[inline]
fn shape_matrix(dm_inv: &Matrix2<f64>) -> SMatrix<f64, 6, 9> {
    let mut g = SMatrix::<f64, 6, 9>::zeros();
    for alpha in 0..2 {
        let g1 = dm_inv[(0, alpha)];
        let g2 = dm_inv[(1, alpha)];
        let gs = [-g1 - g2, g1, g2];
        for (a, ga) in gs.iter().enumerate() {
            for i in 0..3 {
                g[(3 * alpha + i, 3 * a + i)] = *ga;
            }
        }
    }
    g
}

/// `∂²ψ/∂f²` (6×6) of `ψ = ½ eᵀCe`: `Bᵀ C B + S ⊗ I₃` with `S = [[s0, s2], [s2, s1]]`.
#[inline]
fn psi_hessian(f: &Matrix3x2<f64>, c: &Matrix3<f64>) -> SMatrix<f64, 6, 6> {
    let b = strain_jacobian(f);
    let s = c * green_voigt(f);
    let mut h = b.transpose() * c * b;
    let sm = [[s[0], s[2]], [s[2], s[1]]];
    for al in 0..2 {
        for be in 0..2 {
            for i in 0..3 {
                h[(3 * al + i, 3 * be + i)] += sm[al][be];
            }
        }
    }
    h
}

#[cfg(test)]
fn stack9(x0: &Vector3<f64>, x1: &Vector3<f64>, x2: &Vector3<f64>) -> SVector<f64, 9> {
    let mut x = SVector::<f64, 9>::zeros();
    x.fixed_rows_mut::<3>(0).copy_from(x0);
    x.fixed_rows_mut::<3>(3).copy_from(x1);
    x.fixed_rows_mut::<3>(6).copy_from(x2);
    x
}

/// Strain energy `W = t · Ā · ½ eᵀ C e`, `e` the Voigt Green strain of
/// `F = [x1 − x0, x2 − x0] Dm⁻¹` (paper §4.3, StVK plane stress; Li & Barbič 2014).
pub fn energy(
    x0: &Vector3<f64>,
    x1: &Vector3<f64>,
    x2: &Vector3<f64>,
    rest: &CstRest,
    mat: &PlaneStress,
    thickness: f64,
) -> f64 {
    let e = green_voigt(&deformation_gradient(x0, x1, x2, &rest.dm_inv));
    thickness * rest.area * 0.5 * e.dot(&(mat.c * e))
}

/// Exact gradient `∂W/∂x = t Ā Gᵀ Bᵀ C e`; per vertex `∂W/∂x_a = t Ā P g_a`, with the first
/// Piola stress `P = F S` (3×2) and `g_a` the shape-function gradients (rows of Dm⁻¹,
/// `g_0 = −g_1 − g_2`). Standard CST (Sifakis & Barbič 2012).
pub fn gradient(
    x0: &Vector3<f64>,
    x1: &Vector3<f64>,
    x2: &Vector3<f64>,
    rest: &CstRest,
    mat: &PlaneStress,
    thickness: f64,
) -> SVector<f64, 9> {
    let f = deformation_gradient(x0, x1, x2, &rest.dm_inv);
    let s = mat.c * green_voigt(&f);
    let p = strain_jacobian(&f).transpose() * s; // = vec(F S)
    (thickness * rest.area) * (shape_matrix(&rest.dm_inv).transpose() * p)
}

/// Exact Hessian `∂²W/∂x² = t Ā Gᵀ (Bᵀ C B + S ⊗ I₃) G` (material + geometric stiffness,
/// not Gauss–Newton: indefinite under compression, as it must be).
pub fn hessian(
    x0: &Vector3<f64>,
    x1: &Vector3<f64>,
    x2: &Vector3<f64>,
    rest: &CstRest,
    mat: &PlaneStress,
    thickness: f64,
) -> SMatrix<f64, 9, 9> {
    let f = deformation_gradient(x0, x1, x2, &rest.dm_inv);
    let g = shape_matrix(&rest.dm_inv);
    let h = g.transpose() * psi_hessian(&f, &mat.c) * g;
    let h = (thickness * rest.area) * h;
    0.5 * (h + h.transpose())
}

/// Mixed derivative `∂(∂W/∂x)/∂r̄` (9×6) with respect to the rest coordinates `(r0, r1, r2)`.
///
/// With `grad = t Ā Gᵀ p`, `p = Bᵀ C e(F)`, `F = Ds Dm⁻¹`, for each rest coordinate
/// `δDm = e_j (Z e_c)ᵀ` (`Z = [[−1, 1, 0], [−1, 0, 1]]`),
/// `δDm⁻¹ = −Dm⁻¹ δDm Dm⁻¹`, `δĀ = Ā tr(Dm⁻¹ δDm)`, `δF = Ds δDm⁻¹` and
/// `δgrad = t (δĀ Gᵀ p + Ā δGᵀ p + Ā Gᵀ ψ'' vec δF)` (chain rule, this crate's derivation).
#[allow(clippy::too_many_arguments)]
pub fn d_gradient_d_rest(
    x0: &Vector3<f64>,
    x1: &Vector3<f64>,
    x2: &Vector3<f64>,
    r0: &Vector2<f64>,
    r1: &Vector2<f64>,
    r2: &Vector2<f64>,
    mat: &PlaneStress,
    thickness: f64,
) -> SMatrix<f64, 9, 6> {
    let dm = dm_of(r0, r1, r2);
    let (dm_inv, det) = inv2(&dm);
    let area = 0.5 * det.abs();
    let ds = Matrix3x2::from_columns(&[x1 - x0, x2 - x0]);
    let f = ds * dm_inv;
    let s = mat.c * green_voigt(&f);
    let p = strain_jacobian(&f).transpose() * s;
    let hpsi = psi_hessian(&f, &mat.c);
    let g = shape_matrix(&dm_inv);
    let gt_p = g.transpose() * p;
    let z = [
        Vector2::new(-1.0, -1.0),
        Vector2::new(1.0, 0.0),
        Vector2::new(0.0, 1.0),
    ];
    let mut out = SMatrix::<f64, 9, 6>::zeros();
    for (cvert, zc) in z.iter().enumerate() {
        for j in 0..2 {
            let mut d_dm = Matrix2::zeros();
            d_dm[(j, 0)] = zc[0];
            d_dm[(j, 1)] = zc[1];
            let d_inv = -(dm_inv * d_dm * dm_inv);
            let d_area = area * (dm_inv * d_dm).trace();
            let d_f = ds * d_inv;
            let mut d_fvec = SVector::<f64, 6>::zeros();
            for i in 0..3 {
                d_fvec[i] = d_f[(i, 0)];
                d_fvec[3 + i] = d_f[(i, 1)];
            }
            let d_g = shape_matrix(&d_inv); // linear in Dm⁻¹
            let col = d_area * gt_p
                + area * (d_g.transpose() * p)
                + area * (g.transpose() * (hpsi * d_fvec));
            out.set_column(2 * cvert + j, &(thickness * col));
        }
    }
    out
}

/// Principal stretches `(λ_max, λ_min)`: singular values of `F` (3×2), i.e. square roots of the
/// eigenvalues of `FᵀF = [[a, b], [b, d]]`:
/// `λ² = (a+d)/2 ± √(((a−d)/2)² + b²)`. `λ_min < 1` means the fabric is compressed (sagging).
pub fn principal_stretches(
    x0: &Vector3<f64>,
    x1: &Vector3<f64>,
    x2: &Vector3<f64>,
    rest: &CstRest,
) -> (f64, f64) {
    let f = deformation_gradient(x0, x1, x2, &rest.dm_inv);
    let a = f.column(0).norm_squared();
    let d = f.column(1).norm_squared();
    let b = f.column(0).dot(&f.column(1));
    let mean = 0.5 * (a + d);
    let rad = (0.25 * (a - d) * (a - d) + b * b).sqrt();
    let lmax = mean + rad;
    // λ_min² = det/λ_max² is cancellation-free
    let det = (a * d - b * b).max(0.0);
    let lmin = if lmax > 0.0 { det / lmax } else { 0.0 };
    (lmax.sqrt(), lmin.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::testutil_membrane::*;

    struct Case {
        r: [Vector2<f64>; 3],
        x: [Vector3<f64>; 3],
        mat: PlaneStress,
        t: f64,
    }

    fn random_case(rng: &mut Rng) -> Case {
        let r = random_rest_triangle(rng);
        // deformed: F = R3 · [U diag(l1, l2) Vᵀ ; 0], stretches in 0.7..1.8
        let l1 = rng.range(0.7, 1.8);
        let l2 = rng.range(0.7, 1.8);
        let a = rng.range(0.0, std::f64::consts::TAU);
        let b = rng.range(0.0, std::f64::consts::TAU);
        let u = rot2(a);
        let v = rot2(b);
        let f2 = u * Matrix2::new(l1, 0.0, 0.0, l2) * v.transpose();
        let rot = random_rotation(rng);
        let trans = Vector3::new(
            rng.range(-5.0, 5.0),
            rng.range(-5.0, 5.0),
            rng.range(-5.0, 5.0),
        );
        let x = r.map(|ri| {
            let p = f2 * ri;
            rot * Vector3::new(p.x, p.y, 0.0) + trans
        });
        let mat = if rng.uniform() < 0.5 {
            PlaneStress::isotropic(rng.range(0.01, 2.0), rng.range(-0.3, 0.49)).unwrap()
        } else {
            let e1 = rng.range(0.01, 2.0);
            let e2 = rng.range(0.01, 2.0);
            let numax = (e1 / e2).sqrt() * 0.9;
            PlaneStress::orthotropic(
                e1,
                e2,
                rng.range(-0.5, 1.0) * numax,
                rng.range(0.005, 1.0),
                rng.range(-4.0, 4.0),
            )
            .unwrap()
        };
        Case {
            r,
            x,
            mat,
            t: rng.range(0.1, 1.0),
        }
    }

    fn cases() -> Vec<Case> {
        let mut rng = Rng::new(0x5eed_1234_abcd);
        (0..40).map(|_| random_case(&mut rng)).collect()
    }

    #[test]
    fn gradient_matches_fd() {
        let mut worst: f64 = 0.0;
        let mut hist = [0usize; 5];
        for c in cases() {
            let rest = rest(&c.r[0], &c.r[1], &c.r[2]);
            let x = stack9(&c.x[0], &c.x[1], &c.x[2]);
            let e = |v: &SVector<f64, 9>| {
                let [a, b, d] = unstack9(v);
                energy(&a, &b, &d, &rest, &c.mat, c.t)
            };
            let g = gradient(&c.x[0], &c.x[1], &c.x[2], &rest, &c.mat, c.t);
            let (err, hi) = fd_gradient_best_index(&e, &x, &g, g.norm());
            hist[hi] += 1;
            worst = worst.max(err);
        }
        report("stvk gradient", worst, &hist);
        assert!(worst <= 1e-6, "worst {worst}");
    }

    #[test]
    fn hessian_matches_fd_and_symmetric() {
        let mut worst: f64 = 0.0;
        let mut worst_sym: f64 = 0.0;
        let mut hist = [0usize; 5];
        let mut saw_indefinite = false;
        for c in cases() {
            let rest = rest(&c.r[0], &c.r[1], &c.r[2]);
            let x = stack9(&c.x[0], &c.x[1], &c.x[2]);
            let gf = |v: &SVector<f64, 9>| {
                let [a, b, d] = unstack9(v);
                gradient(&a, &b, &d, &rest, &c.mat, c.t)
            };
            let h = hessian(&c.x[0], &c.x[1], &c.x[2], &rest, &c.mat, c.t);
            let (err, hi) = fd_jacobian_best_index(&gf, &x, &h);
            hist[hi] += 1;
            worst = worst.max(err);
            worst_sym = worst_sym.max((h - h.transpose()).norm() / h.norm());
            let ev = h.symmetric_eigen().eigenvalues;
            if ev.min() < -1e-9 * ev.max() {
                saw_indefinite = true;
            }
        }
        report("stvk hessian", worst, &hist);
        println!("stvk hessian asymmetry {worst_sym:.2e}, saw indefinite: {saw_indefinite}");
        assert!(worst <= 1e-6, "worst {worst}");
        assert!(worst_sym <= 1e-12);
        assert!(
            saw_indefinite,
            "compressed cases should give an indefinite exact Hessian"
        );
    }

    #[test]
    fn d_gradient_d_rest_matches_fd() {
        let mut worst: f64 = 0.0;
        let mut hist = [0usize; 5];
        for c in cases() {
            let r = stack6(&c.r);
            let gf = |rv: &SVector<f64, 6>| {
                let [a, b, d] = unstack6(rv);
                let rest = rest(&a, &b, &d);
                gradient(&c.x[0], &c.x[1], &c.x[2], &rest, &c.mat, c.t)
            };
            let m = d_gradient_d_rest(
                &c.x[0], &c.x[1], &c.x[2], &c.r[0], &c.r[1], &c.r[2], &c.mat, c.t,
            );
            let (err, hi) = fd_jacobian_best_index(&gf, &r, &m);
            hist[hi] += 1;
            worst = worst.max(err);
        }
        report("stvk d_gradient_d_rest", worst, &hist);
        assert!(worst <= 1e-6, "worst {worst}");
    }

    #[test]
    fn rigid_invariance() {
        let mut rng = Rng::new(77);
        let mut worst_e: f64 = 0.0;
        let mut worst_modes: f64 = 0.0;
        for c in cases() {
            let rest = rest(&c.r[0], &c.r[1], &c.r[2]);
            let e0 = energy(&c.x[0], &c.x[1], &c.x[2], &rest, &c.mat, c.t);
            let rot = random_rotation(&mut rng);
            let tr = Vector3::new(
                rng.range(-9.0, 9.0),
                rng.range(-9.0, 9.0),
                rng.range(-9.0, 9.0),
            );
            let y = c.x.map(|p| rot * p + tr);
            let e1 = energy(&y[0], &y[1], &y[2], &rest, &c.mat, c.t);
            worst_e = worst_e.max((e1 - e0).abs() / e0.abs());
            let g = gradient(&c.x[0], &c.x[1], &c.x[2], &rest, &c.mat, c.t);
            worst_modes = worst_modes.max(rigid_mode_residual(&c.x, &g));
        }
        println!(
            "stvk rigid: energy rel {worst_e:.2e}, gradient·rigid modes rel {worst_modes:.2e}"
        );
        assert!(worst_e <= 1e-12);
        assert!(worst_modes <= 1e-12);
    }

    #[test]
    fn zero_at_rotation() {
        let mut rng = Rng::new(99);
        for _ in 0..20 {
            let r = random_rest_triangle(&mut rng);
            let rot = random_rotation(&mut rng);
            let tr = Vector3::new(
                rng.range(-9.0, 9.0),
                rng.range(-9.0, 9.0),
                rng.range(-9.0, 9.0),
            );
            let x = r.map(|p| rot * Vector3::new(p.x, p.y, 0.0) + tr);
            let mat = PlaneStress::orthotropic(1.0, 0.5, 0.3, 0.2, 0.7).unwrap();
            let rs = rest(&r[0], &r[1], &r[2]);
            let e = energy(&x[0], &x[1], &x[2], &rs, &mat, 0.5);
            let g = gradient(&x[0], &x[1], &x[2], &rs, &mat, 0.5);
            // scale: energy of a 10% strain
            let scale = 0.5 * rs.area * mat.c.norm() * 0.01;
            let len = (x[1] - x[0]).norm();
            assert!(e.abs() <= 1e-12 * scale, "e {e}");
            assert!(g.norm() <= 1e-12 * scale / len * 10.0, "g {}", g.norm());
            let (a, b) = principal_stretches(&x[0], &x[1], &x[2], &rs);
            assert!((a - 1.0).abs() < 1e-12 && (b - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn principal_stretches_match_construction() {
        let mut rng = Rng::new(5);
        for _ in 0..20 {
            let r = random_rest_triangle(&mut rng);
            let l1 = rng.range(0.7, 1.8);
            let l2 = rng.range(0.7, 1.8);
            let u = rot2(rng.range(0.0, 6.3));
            let v = rot2(rng.range(0.0, 6.3));
            let f2 = u * Matrix2::new(l1, 0.0, 0.0, l2) * v.transpose();
            let rot = random_rotation(&mut rng);
            let x = r.map(|p| {
                let q = f2 * p;
                rot * Vector3::new(q.x, q.y, 0.0)
            });
            let rs = rest(&r[0], &r[1], &r[2]);
            let (a, b) = principal_stretches(&x[0], &x[1], &x[2], &rs);
            assert!((a - l1.max(l2)).abs() < 1e-12 && (b - l1.min(l2)).abs() < 1e-12);
        }
    }

    #[test]
    fn isotropic_equals_orthotropic_any_direction() {
        let mut rng = Rng::new(3);
        for _ in 0..30 {
            let e = rng.range(0.01, 5000.0);
            let nu = rng.range(-0.5, 0.49);
            let iso = PlaneStress::isotropic(e, nu).unwrap();
            let ort =
                PlaneStress::orthotropic(e, e, nu, e / (2.0 * (1.0 + nu)), rng.range(-10.0, 10.0))
                    .unwrap();
            assert!((iso.c - ort.c).norm() <= 1e-12 * iso.c.norm());
        }
    }

    #[test]
    fn rotated_orthotropic_stress_matches_hand_rotation() {
        let (e1, e2, nu12, g12) = (2.0, 0.5, 0.4, 0.3);
        for k in 0..12 {
            let phi = -3.0 + 0.55 * k as f64;
            let mat = PlaneStress::orthotropic(e1, e2, nu12, g12, phi).unwrap();
            let (s, c) = phi.sin_cos();
            let rm = Matrix2::new(c, -s, s, c); // columns a1, a2
                                                // (1) uniaxial stress σ along material axis 1: strain = C⁻¹ s must be
                                                //     ε_11 = σ/E1, ε_22 = −ν12 σ/E1, γ = 0 in material axes.
            let sigma = 0.7;
            let s_tensor = rm * Matrix2::new(sigma, 0.0, 0.0, 0.0) * rm.transpose();
            let s_voigt = Vector3::new(s_tensor[(0, 0)], s_tensor[(1, 1)], s_tensor[(0, 1)]);
            let e_voigt = mat.c.try_inverse().unwrap() * s_voigt;
            let e_t = Matrix2::new(e_voigt[0], 0.5 * e_voigt[2], 0.5 * e_voigt[2], e_voigt[1]);
            let e_m = rm.transpose() * e_t * rm;
            assert!((e_m[(0, 0)] - sigma / e1).abs() < 1e-13);
            assert!((e_m[(1, 1)] + nu12 * sigma / e1).abs() < 1e-13);
            assert!(e_m[(0, 1)].abs() < 1e-13);
            // (2) uniaxial stress σ along material axis 2: ε_11 = −ν21 σ/E2 = −ν12 σ/E1
            let s_tensor = rm * Matrix2::new(0.0, 0.0, 0.0, sigma) * rm.transpose();
            let s_voigt = Vector3::new(s_tensor[(0, 0)], s_tensor[(1, 1)], s_tensor[(0, 1)]);
            let e_voigt = mat.c.try_inverse().unwrap() * s_voigt;
            let e_t = Matrix2::new(e_voigt[0], 0.5 * e_voigt[2], 0.5 * e_voigt[2], e_voigt[1]);
            let e_m = rm.transpose() * e_t * rm;
            assert!((e_m[(1, 1)] - sigma / e2).abs() < 1e-13);
            assert!((e_m[(0, 0)] + nu12 * sigma / e1).abs() < 1e-13);
            // (3) pure shear strain in material axes → S_m12 = G12 γ, rotated by hand
            let gamma = 0.05;
            let e_mt = Matrix2::new(0.0, 0.5 * gamma, 0.5 * gamma, 0.0);
            let e_t = rm * e_mt * rm.transpose();
            let s_v = mat.stress(&Vector3::new(e_t[(0, 0)], e_t[(1, 1)], 2.0 * e_t[(0, 1)]));
            let s_t = Matrix2::new(s_v[0], s_v[2], s_v[2], s_v[1]);
            let s_m = rm.transpose() * s_t * rm;
            assert!((s_m[(0, 1)] - g12 * gamma).abs() < 1e-14);
            assert!(s_m[(0, 0)].abs() < 1e-14 && s_m[(1, 1)].abs() < 1e-14);
        }
    }

    #[test]
    fn uniaxial_stretch_of_element_along_rotated_axis() {
        // Stretch an element by λ along material axis 1 (in plane), zero lateral stretch:
        // E_m = diag(½(λ²−1), 0) → S_m11 = E1/(1−ν12ν21) E_m11, S_m22 = ν12 E2/(1−ν12ν21) E_m11.
        let (e1, e2, nu12, g12) = (1.5, 0.4, 0.25, 0.2);
        let phi = 0.9;
        let mat = PlaneStress::orthotropic(e1, e2, nu12, g12, phi).unwrap();
        let (s, c) = phi.sin_cos();
        let a1 = Vector2::new(c, s);
        let lam = 1.3;
        let f2 = Matrix2::identity() + (lam - 1.0) * a1 * a1.transpose();
        let r = [
            Vector2::new(0.0, 0.0),
            Vector2::new(1.0, 0.1),
            Vector2::new(0.2, 0.9),
        ];
        let x = r.map(|p| {
            let q = f2 * p;
            Vector3::new(q.x, q.y, 0.0)
        });
        let rs = rest(&r[0], &r[1], &r[2]);
        let e = green_strain(&x[0], &x[1], &x[2], &rs);
        let sv = mat.stress(&e);
        let st = Matrix2::new(sv[0], sv[2], sv[2], sv[1]);
        let rm = Matrix2::new(c, -s, s, c);
        let sm = rm.transpose() * st * rm;
        let em = 0.5 * (lam * lam - 1.0);
        let det = 1.0 - nu12 * nu12 * e2 / e1;
        assert!((sm[(0, 0)] - e1 / det * em).abs() < 1e-13);
        assert!((sm[(1, 1)] - nu12 * e2 / det * em).abs() < 1e-13);
        assert!(sm[(0, 1)].abs() < 1e-13);
        // energy = t A ½ S:E
        let w = energy(&x[0], &x[1], &x[2], &rs, &mat, 0.5);
        assert!((w - 0.5 * rs.area * 0.5 * e1 / det * em * em).abs() < 1e-13);
    }

    #[test]
    fn material_validation() {
        assert!(PlaneStress::isotropic(1.0, 0.3).is_ok());
        assert!(matches!(
            PlaneStress::isotropic(-1.0, 0.3),
            Err(MaterialError::NotPositive { .. })
        ));
        assert!(matches!(
            PlaneStress::isotropic(1.0, 1.0),
            Err(MaterialError::NotPositiveDefinite { .. })
        ));
        assert!(matches!(
            PlaneStress::isotropic(f64::NAN, 0.3),
            Err(MaterialError::NotFinite { .. })
        ));
        // ν12² < E1/E2 required: E1/E2 = 0.25 → ν12 = 0.6 fails, 0.4 passes
        assert!(PlaneStress::orthotropic(1.0, 4.0, 0.4, 0.3, 0.0).is_ok());
        let err = PlaneStress::orthotropic(1.0, 4.0, 0.6, 0.3, 0.0).unwrap_err();
        assert!(matches!(err, MaterialError::NotPositiveDefinite { .. }));
        println!("{err}");
        assert!(matches!(
            PlaneStress::orthotropic(1.0, 1.0, 0.3, 0.0, 0.0),
            Err(MaterialError::NotPositive {
                name: "shear (G12)",
                ..
            })
        ));
        // every accepted random material is PD with the right reciprocity
        let mut rng = Rng::new(11);
        for _ in 0..200 {
            let e1 = rng.range(0.01, 3.0);
            let e2 = rng.range(0.01, 3.0);
            let nu = rng.range(-2.0, 2.0);
            match PlaneStress::orthotropic(e1, e2, nu, 0.1, rng.range(-3.0, 3.0)) {
                Ok(m) => {
                    assert!(nu * nu < e1 / e2);
                    assert!(m.c.symmetric_eigen().eigenvalues.min() > 0.0);
                }
                Err(_) => assert!(nu * nu >= e1 / e2),
            }
        }
    }
}
