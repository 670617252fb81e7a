//! The mechanical model (docs/DESIGN.md §5, paper §4.4): one file per energy term, each with
//! energy, exact gradient, exact Hessian and the mixed derivatives with respect to rest
//! geometry and stiffness, on fixed-size nalgebra types; frames for discrete elastic rods.

pub mod fabric_hinge;
pub mod fabric_stvk;
pub mod fabric_tension;
pub mod frames;
pub mod gauge;
pub mod junction;
pub mod materials;
pub mod output_frame;
pub mod rod_bend_twist;
pub mod rod_stretch;
pub mod system;
pub mod terms;

#[cfg(test)]
mod rod_demo_tests;
#[cfg(test)]
pub(crate) mod testutil_membrane;
#[cfg(test)]
pub(crate) mod testutil_rod;
