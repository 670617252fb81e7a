//! kps — Kirchhoff-Plateau Surfaces: planar rod networks printed onto pre-stretched fabric
//! that deploy into 3D shapes (Pérez, Otaduy, Thomaszewski, SIGGRAPH 2017).
//!
//! Data flows `design → mesh → model → solve → …`; `ffi` is the C ABI on top (see DESIGN.md).

pub mod design;
pub mod error;
pub mod export;
pub mod ffi;
pub mod mesh;
pub mod scene;
pub mod solve;

pub use design::Design;
pub use error::{Error, ErrorKind, Result};
pub use scene::Scene;
