//! The design: what a user draws (control points, rods, widths, fabric, materials), its JSON
//! format (docs/DESIGN.md §3), validation, the rod topology derived from it and the Catmull-Rom
//! sampling with the constant map H (rest rod vertices = H q).

pub mod domain;
mod duplicate_keys;
pub mod edit;
mod geometry;
pub use geometry::units_warning;
pub use geometry::{MAX_FABRIC_VERTICES, MAX_ROD_VERTICES};
mod json;
pub mod spline;
pub mod topology;

pub use json::{from_json, to_json};

use crate::error::{Error, Result};

/// Format version this build reads and writes.
pub const FORMAT_VERSION: u64 = 1;

/// Per-control-point widths as written in the file: one number for all, or one per point.
/// Kept as written so that `from_json(to_json(d)) == d` holds exactly.
#[derive(Clone, Debug, PartialEq)]
pub enum Widths {
    Uniform(f64),
    PerPoint(Vec<f64>),
}

impl Widths {
    /// Width at control point `i`.
    pub fn at(&self, i: usize) -> f64 {
        match self {
            Widths::Uniform(w) => *w,
            Widths::PerPoint(v) => v[i],
        }
    }
    /// Expanded to `n` values.
    pub fn expand(&self, n: usize) -> Vec<f64> {
        (0..n).map(|i| self.at(i)).collect()
    }
}

/// One rod of the design file: a Catmull-Rom spline through `points`.
#[derive(Clone, Debug, PartialEq)]
pub struct Rod {
    pub points: Vec<usize>,
    pub closed: bool,
    /// Membrane boundary and control geometry only; no rod mechanics (paper §5.1).
    pub ghost: bool,
}

#[derive(Clone, Debug, PartialEq)]
pub struct RodMaterial {
    /// Young's modulus E in MPa.
    pub young: f64,
    /// Poisson ratio (shear modulus G = E / (2 (1 + ν))).
    pub poisson: f64,
}

/// Fabric constitutive model (docs/DESIGN.md §3).
#[derive(Clone, Debug, PartialEq)]
pub enum FabricMaterial {
    /// St-Venant-Kirchhoff plane stress. Isotropic when `young` has one value.
    Stvk {
        young: StvkYoung,
        poisson: f64,
        /// G12 in MPa; required (and only allowed) for orthotropic materials.
        shear: Option<f64>,
        /// Material axis 1 in the layout, degrees; orthotropic only.
        direction: Option<f64>,
    },
    /// Soap film: energy σ · deformed area, σ in N/mm.
    Tension { tension: f64 },
}

#[derive(Clone, Debug, PartialEq)]
pub enum StvkYoung {
    Isotropic(f64),
    Orthotropic([f64; 2]),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Membrane {
    /// Uniform isotropic pre-stretch s: fabric rest geometry = layout / s.
    pub stretch: f64,
    /// Fabric thickness in mm.
    pub thickness: f64,
    pub material: FabricMaterial,
    /// Multiplier of the plate stiffness of the weak hinge-bending term; 0 disables it.
    pub bending: f64,
    /// Seed points of regions without fabric.
    pub holes: Vec<[f64; 2]>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Resolution {
    /// Target rod edge length in mm.
    pub rod_edge: f64,
    /// Target fabric edge length in mm.
    pub membrane_edge: f64,
}

/// A set of vertices picked by control points, whole rods or a layout polygon.
#[derive(Clone, Debug, PartialEq)]
pub enum Selection {
    Points(Vec<usize>),
    Rods(Vec<usize>),
    Region(Vec<[f64; 2]>),
}

/// A physical support: the selected vertices are held at layout + offset.
#[derive(Clone, Debug, PartialEq)]
pub struct Anchor {
    pub selection: Selection,
    pub offset: [f64; 3],
}

/// How Newton leaves the unstable flat state.
#[derive(Clone, Debug, PartialEq)]
pub enum Initial {
    Up,
    Down,
    /// Out-of-plane offsets of the control points (interpolated like widths).
    Z(Vec<f64>),
}

/// A complete, validated design (docs/DESIGN.md §3). Construct with [`from_json`] or validate a
/// hand-built value with [`Design::validate`].
#[derive(Clone, Debug, PartialEq)]
pub struct Design {
    pub name: String,
    pub control_points: Vec<[f64; 2]>,
    pub width_normal: Widths,
    pub width_binormal: Widths,
    pub width_bounds: [f64; 2],
    pub rods: Vec<Rod>,
    pub splits: Vec<usize>,
    pub rod_material: RodMaterial,
    pub membrane: Option<Membrane>,
    pub resolution: Resolution,
    pub anchors: Vec<Anchor>,
    pub constraints: Vec<Selection>,
    pub initial: Initial,
}

impl Design {
    /// Number of design parameters: 2 Q positions + Q normal widths + Q binormal widths.
    pub fn parameter_count(&self) -> usize {
        4 * self.control_points.len()
    }

    /// p = (q₁x, q₁y, …, q_Qx, q_Qy, w_n₁ … w_nQ, w_b₁ … w_bQ) (docs/DESIGN.md §8).
    pub fn parameters(&self) -> Vec<f64> {
        let q = self.control_points.len();
        let mut p = Vec::with_capacity(4 * q);
        for c in &self.control_points {
            p.extend_from_slice(c);
        }
        p.extend(self.width_normal.expand(q));
        p.extend(self.width_binormal.expand(q));
        p
    }

    /// A copy with parameters `p` (validated; `self` is never modified).
    pub fn with_parameters(&self, p: &[f64]) -> Result<Design> {
        let q = self.control_points.len();
        if p.len() != 4 * q {
            return Err(Error::invalid_argument(format!(
                "parameters: expected {} values (4 per control point), got {}",
                4 * q,
                p.len()
            )));
        }
        if let Some(i) = p.iter().position(|v| !v.is_finite()) {
            return Err(Error::invalid_argument(format!(
                "parameters[{i}]: not a finite number ({})",
                p[i]
            )));
        }
        let d = self.with_parameters_unchecked(p);
        d.validate()?;
        Ok(d)
    }

    /// `with_parameters` without the validation (p must hold 4Q values). For designs the
    /// library derives internally and never meshes or returns, e.g. the mirrored design of
    /// a first-order warm start: the geometric check builds a constrained Delaunay
    /// triangulation of all rods (≈ 10 ms at Car size).
    pub(crate) fn with_parameters_unchecked(&self, p: &[f64]) -> Design {
        let q = self.control_points.len();
        debug_assert_eq!(p.len(), 4 * q);
        let mut d = self.clone();
        for (k, c) in d.control_points.iter_mut().enumerate() {
            *c = [p[2 * k], p[2 * k + 1]];
        }
        d.width_normal = Widths::PerPoint(p[2 * q..3 * q].to_vec());
        d.width_binormal = Widths::PerPoint(p[3 * q..4 * q].to_vec());
        d
    }

    /// Full validation: structure, ranges, then geometry (coincident points, crossings, domain).
    pub fn validate(&self) -> Result<()> {
        json::validate_values(self)?;
        geometry::validate_geometry(self)
    }
}
