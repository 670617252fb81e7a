//! The C ABI. This layer only translates: it checks arguments, looks up handles, converts
//! errors to status codes and copies data; numerics never see C types.
//!
//! Conventions (docs/DESIGN.md §8): every fallible call returns [`KpsStatus`]; out-parameters are
//! written only on success; no panic crosses the boundary; handles are opaque ids checked in a
//! registry (never dereferenced), so freed, foreign or garbage handles are rejected.

// Exports take raw pointers from C by design; each use is checked and documented at the
// point of dereference, so the lint that wants them `unsafe fn` does not apply.
#![allow(clippy::not_unsafe_ptr_arg_deref)]

mod design;
mod design_edit;
mod edit;
mod fabrication;
mod guard;
mod guidance;
mod handles;
mod scene;
mod sensitivity;
mod solve;
mod states;
mod status;
mod version;

pub use design::*;
pub use design_edit::*;
pub use edit::*;
pub use fabrication::*;
pub use guidance::*;
pub use scene::*;
pub use sensitivity::*;
pub use solve::*;
pub use states::*;
pub use status::*;
pub use version::*;
