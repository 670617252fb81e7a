//! Linear algebra and (in the mechanics issue) Newton: the sparse Cholesky wrapper.

pub mod cholesky;
