//! Linear algebra below every other folder: sparse assembly with a fixed pattern, the faer
//! Cholesky wrapper, Lanczos, and the PSD projection of element Hessians. It uses no other
//! module of the crate except the error type.

pub mod cholesky;
pub mod lanczos;
pub mod psd;
pub mod sparse;
