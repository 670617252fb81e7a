//! kps — Kirchhoff-Plateau Surfaces: planar rod networks printed onto pre-stretched fabric
//! that deploy into 3D shapes (Pérez, Otaduy, Thomaszewski, SIGGRAPH 2017).
//!
//! Data flows `design → mesh → model → solve → …`; `ffi` is the C ABI on top (see docs/DESIGN.md).

// Negated float comparisons (`!(x > 0.0)`) are deliberate: they also reject NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Index loops over parallel per-vertex arrays read clearer than zipped iterators here.
#![allow(clippy::needless_range_loop)]

pub mod align;
pub mod design;
pub mod error;
pub mod export;
pub mod ffi;
pub mod inverse;
pub mod linalg;
pub mod mesh;
pub mod model;
pub mod scene;
pub mod sensitivity;
pub mod solve;

pub use design::Design;
pub use error::{Error, ErrorKind, Result};
pub use scene::Scene;
