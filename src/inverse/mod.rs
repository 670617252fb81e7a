//! Inverse design (paper §5.3; docs/DESIGN.md §7): edit sessions with the interactive first-order
//! target (eq. 7), progressive steps towards a goal and the nonlinear result optimization
//! (eq. 8, SQP), and the nonlinear stretch compensation (§5.1).

pub mod advance;
pub mod edit;
pub mod result;
pub mod stretch;
mod tally;
