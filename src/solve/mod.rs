//! Sparse assembly, the faer Cholesky wrapper, and the Newton solver for static equilibrium.

pub mod cholesky;
pub mod lanczos;
pub mod newton;
pub mod psd;
pub mod sparse;
