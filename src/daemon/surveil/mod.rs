//! The `surveil` mission: a fixed-wing fleet keeps a ground target in its side cameras.
//!
//! ```text
//! link rx ──► router ──► watch<FleetTelemetry> ──┬──► control (fast, one MPC per vehicle)
//!                │                                │        └──► SET_POSITION_TARGET_LOCAL_NED
//!                └──► watch<target> ──► planner thread (guidance + airframe rollout)   to each sysid
//!                                              └──► watch<Arc<FleetPlan>> ──► control
//! ```
//!
//! The planner thread turns the fleet's telemetry into model states every guidance period,
//! flies the guidance law forward on the airframe model ([`rollout`]) and publishes one
//! reference per vehicle; the control loop tracks each with the same MPC as a goto mission,
//! limits the command to the airframe and sends it to that vehicle's system id.
//!
//! May import: the daemon's shared state, `anchor`, `control`, `messages`, `telemetry` and the
//! library's `surveil` core.

pub mod control;
pub mod planner;
pub mod wind;

use std::sync::Arc;

use crate::config::GuidanceKind;
use crate::control::{ControlSettings, Hold};
pub use crate::daemon::telemetry::FleetTelemetry;
use crate::mpc::MpcConfig;
use crate::surveil::{
    Backend, FleetPlanner, Guidance, Networks, OrbitBaseline, PlannerConfig, Scenario,
};
pub use crate::surveil::{Reference, airframe_limit, airframe_profile};
use skylane_model::fixed_wing::FwLimits;

/// The guidance law of `kind` for `scenario`: the one place a new law is plugged in. Called
/// again whenever the target, the world or the set of vehicles with fresh telemetry changes.
pub fn guidance(kind: GuidanceKind, scenario: &Scenario) -> Box<dyn Guidance + Send> {
    match kind {
        GuidanceKind::Optimizer => {
            let planner = Networks::shipped()
                .map_err(|e| e.to_string())
                .and_then(|n| {
                    FleetPlanner::new(
                        PlannerConfig::default(),
                        Backend::Networks(Box::new(n)),
                        scenario,
                    )
                    .map_err(|e| e.to_string())
                });
            match planner {
                Ok(p) => Box::new(p),
                Err(e) => {
                    // Config validation rules this out; never leave the fleet without a law.
                    tracing::error!("surveil optimizer unavailable ({e}); flying the orbit law");
                    Box::new(OrbitBaseline::new(scenario))
                }
            }
        }
        GuidanceKind::Orbit => Box::new(OrbitBaseline::new(scenario)),
    }
}

/// How each fleet vehicle is controlled: the surveillance airframe's MPC limits and split,
/// nothing sent without a reference.
pub fn fleet_settings(mpc: &MpcConfig, stale_after_s: f64, auto_engage: bool) -> ControlSettings {
    let limits = FwLimits::default();
    ControlSettings {
        profile: airframe_profile(&limits),
        mpc: mpc.clone(),
        stale_after_s,
        auto_engage,
        autopilot: crate::control::AutopilotChoice::Auto,
        hold: Hold::Silent,
        airframe: Some(limits),
    }
}

/// Where the target is: `pos` (north, east) at simulated time `at`, moving at `vel`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetFix {
    /// Position at `at`, metres.
    pub pos: [f64; 2],
    /// Velocity, m/s.
    pub vel: [f64; 2],
    /// Simulated time of the fix (daemon clock), seconds.
    pub at: f64,
}

/// The references of one rollout, one slot per fleet vehicle (`None`: no reference, the
/// vehicle gets no setpoints).
#[derive(Debug, Clone, PartialEq)]
pub struct FleetPlan {
    /// Per fleet vehicle.
    pub refs: Vec<Option<Reference>>,
}

/// The fleet plan as the channel carries it.
pub type SharedPlan = Option<Arc<FleetPlan>>;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::World;

    #[test]
    fn orbit_guidance_flies_one_circle_per_vehicle() {
        let sc = Scenario::new(2, [0.0, 0.0], [0.0, 0.0], &World::from_boxes(0.0, []));
        let mut g = guidance(GuidanceKind::Orbit, &sc);
        assert_eq!(g.controls(0.0, &sc.starts, &sc).len(), 2);
        assert!(g.period() > 0.0);
    }
}

#[cfg(test)]
mod closed_loop_tests;
