//! What a controller exposes between steps: its parts, its last step, its backend.

use super::{Controller, ControllerSettings, SocConstraint, StepOutput};
use crate::model::Model;
use crate::path::Path;
use crate::plan::Plan;
use crate::qp::QpBackend;

impl std::fmt::Debug for Controller<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Controller")
            .field("path", &self.path)
            .field("backend", &self.backend.name())
            .field("k", &self.k)
            .field("block", &self.block)
            .field("consecutive_failures", &self.consecutive_failures)
            .field("settings", &self.settings)
            .finish_non_exhaustive()
    }
}

impl Controller<'_> {
    /// What the last [`Controller::step`] returned.
    pub fn last_output(&self) -> &StepOutput {
        &self.out
    }

    /// The linearised contraction constraint (20)-(21) in force at the last step (None without
    /// the constraint or before the first step).
    pub fn last_constraint(&self) -> Option<&SocConstraint> {
        self.block.and(self.soc.as_ref())
    }

    /// The prediction model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The path.
    pub fn path(&self) -> &dyn Path {
        &*self.path
    }

    /// The settings.
    pub fn settings(&self) -> &ControllerSettings {
        &self.settings
    }

    /// The current warm start û*_k, v̂*_k.
    pub fn warm_start(&self) -> &Plan {
        &self.warm
    }

    /// The time index k of the next step.
    pub fn k(&self) -> usize {
        self.k
    }

    /// Consecutive QP failures so far.
    pub fn consecutive_failures(&self) -> usize {
        self.consecutive_failures
    }

    /// The QP backend (its [`QpBackend::name`]; [`Controller::backend_as`] reaches its own type).
    pub fn backend(&self) -> &dyn QpBackend {
        self.backend.as_ref()
    }

    /// The QP backend, mutable.
    pub fn backend_mut(&mut self) -> &mut dyn QpBackend {
        self.backend.as_mut()
    }

    /// The backend as its own type `B`, for what only `B` has (the Riccati backend's counters:
    /// `controller.backend_as::<RiccatiBackend>()?.qcqp_fallbacks()`); None if the backend is
    /// another type or does not offer itself ([`QpBackend::as_any`]).
    pub fn backend_as<B: QpBackend + 'static>(&self) -> Option<&B> {
        self.backend.as_any()?.downcast_ref()
    }

    /// [`Controller::backend_as`], mutable.
    pub fn backend_as_mut<B: QpBackend + 'static>(&mut self) -> Option<&mut B> {
        self.backend.as_any_mut()?.downcast_mut()
    }
}
