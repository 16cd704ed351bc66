//! Adapters to the recovery planners (ellipse, linear) used by the selection stage.
//!
//! Selection order on the break cycle: ellipse (fully constrained after the failure,
//! `v_f <= v_f,max`, verified plan), else linear, else the fallback of [`crate::plan`].

use nalgebra::Vector3;

use crate::kin::CableMask;
use crate::params::RobotParams;
use crate::plan::Plan;

/// The planners available to the core (built at construction; no allocation per cycle).
#[derive(Debug, Clone, Default)]
pub struct RecoveryPlanners {
    _private: (),
}

impl RecoveryPlanners {
    /// No planner: every break goes to the fallback.
    pub fn none() -> Self {
        Self::default()
    }

    /// Tries the planners in order; `None` when none produced a verified plan.
    pub fn plan(
        &mut self,
        _robot: &RobotParams,
        _failed: usize,
        _healthy: CableMask,
        _p_f: &Vector3<f64>,
        _v_f: &Vector3<f64>,
    ) -> Option<Plan> {
        None
    }

    /// Ellipse `v_f,max` at `p` if cable `failed` broke (NaN when unavailable).
    pub fn vf_max(&self, _robot: &RobotParams, _failed: usize, _p: &Vector3<f64>) -> f64 {
        f64::NAN
    }
}
