//! The Newton solver for static equilibrium (its linear algebra is in `crate::linalg`).

pub mod newton;
