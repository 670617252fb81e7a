//! What a scene derives from its design and state and keeps until they change: the rest
//! Jacobian and the ∂g/∂x̄ pattern (per topology), S and its output-frame derivative, the
//! other stable states found (per state), and the storage S reuses.

use super::states::{FoundState, StateSearchReport};
use crate::design::Design;
use crate::model::output_frame::FrameJacobian;
use crate::sensitivity::rest_force::RestForcePattern;
use crate::sensitivity::rest_map::RestJacobian;
use crate::sensitivity::Sensitivity;

#[derive(Default)]
pub(super) struct Caches {
    /// ∂x̄/∂q, constant per topology (built on first use).
    pub rest_jacobian: Option<RestJacobian>,
    /// Block pattern of ∂g/∂x̄ (per topology, built on first use).
    pub rest_force_pattern: Option<RestForcePattern>,
    /// S at the current state (cleared whenever the state or the design changes).
    pub sensitivity: Option<Sensitivity>,
    /// Storage of the last dropped S (S itself, the right-hand-side block).
    pub sensitivity_buffers: Option<(faer::Mat<f64>, faer::Mat<f64>)>,
    /// The S a forward edit left behind, with the design and DOFs it belongs to: a restore
    /// to exactly that equilibrium (an SQP or compensation trial rejected) gets it back, so
    /// the next trial's warm start is again z + S Δp instead of the push-forward.
    pub retired_sensitivity: Option<(Design, Vec<f64>, Sensitivity)>,
    /// The output-frame derivative of the reported positions at the cached S.
    pub frame_jacobian: Option<FrameJacobian>,
    /// Other stable states of the last `find_states` (states.rs; cleared with S whenever
    /// the state or the design changes).
    pub found_states: Vec<FoundState>,
    /// The report of that search (None: no search since the last change).
    pub state_search: Option<StateSearchReport>,
}

impl Caches {
    /// Invalidate what belongs to the state and design at hand (S, its frame derivative, the
    /// found states), keeping S's storage for the next computation (S and the solve's
    /// right-hand sides are dense n_dofs × 4Q: first-touching them costs ~40 ms each at Car
    /// size).
    pub fn drop_state(&mut self) {
        self.frame_jacobian = None;
        self.found_states.clear();
        self.state_search = None;
        if let Some(s) = self.sensitivity.take() {
            self.sensitivity_buffers = Some(s.into_buffers());
        }
    }

    /// Keep the cached S of the equilibrium (`design`, `z`) a forward edit leaves
    /// (`retired_sensitivity`); the one retired before gives its storage to the next
    /// computation.
    pub fn retire(&mut self, design: &Design, z: &[f64]) {
        if let Some(s) = self.sensitivity.take() {
            if let Some((_, _, old)) = self.retired_sensitivity.take() {
                self.sensitivity_buffers = Some(old.into_buffers());
            }
            self.retired_sensitivity = Some((design.clone(), z.to_vec(), s));
        }
    }

    /// The retired S back as the cached one if it belongs to exactly (`design`, `z`).
    pub fn reinstate(&mut self, design: &Design, z: &[f64]) {
        if let Some((rd, rz, s)) = self.retired_sensitivity.take() {
            if rd == *design && rz == z {
                self.sensitivity = Some(s);
            } else {
                self.retired_sensitivity = Some((rd, rz, s));
            }
        }
    }

    /// Storage for a new S: the dropped one's, else the retired one's.
    pub fn spare(&mut self) -> Option<(faer::Mat<f64>, faer::Mat<f64>)> {
        self.sensitivity_buffers.take().or_else(|| {
            self.retired_sensitivity
                .take()
                .map(|(_, _, s)| s.into_buffers())
        })
    }
}
