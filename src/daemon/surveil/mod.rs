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

pub mod control;
pub mod planner;
pub mod rollout;
pub mod telemetry;

use std::sync::Arc;

use skylane_model::fixed_wing::{FwLimits, G};

use crate::config::GuidanceKind;
use crate::geometry::Vec3;
/// The MPC's limits for the surveillance airframe (in the surveil core, where the config reads
/// them too).
pub use crate::surveil::mpc_profile as profile;
use crate::surveil::{
    Backend, FleetPlanner, Guidance, Networks, OrbitBaseline, PlannerConfig, Scenario,
};
pub use rollout::Reference;
pub use telemetry::{FleetTelemetry, VehicleTelemetry};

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

/// The acceleration command limited to what the fixed-wing can fly: horizontal only, the
/// along-track part within `±accel_max`, the cross-track part within `±g tan(bank_max)`;
/// the track is the velocity's direction (or `heading` when slower than
/// [`telemetry::MIN_TRACK_SPEED`]). Non-finite input gives zero.
pub fn airframe_limit(acc: &Vec3, vel: &Vec3, heading: f64, lim: &FwLimits) -> Vec3 {
    if !acc.iter().all(|c| c.is_finite()) {
        return Vec3::zeros();
    }
    let speed = vel.x.hypot(vel.y);
    let psi = if speed >= telemetry::MIN_TRACK_SPEED && speed.is_finite() {
        vel.y.atan2(vel.x)
    } else if heading.is_finite() {
        heading
    } else {
        return Vec3::zeros();
    };
    let (s, c) = psi.sin_cos();
    let (t, n) = (Vec3::new(c, s, 0.0), Vec3::new(-s, c, 0.0));
    let cross_max = G * lim.bank_max.tan();
    let along = acc.dot(&t).clamp(-lim.accel_max, lim.accel_max);
    let cross = acc.dot(&n).clamp(-cross_max, cross_max);
    t * along + n * cross
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::World;

    #[test]
    fn airframe_limit_splits_along_and_across_the_track() {
        let lim = FwLimits::default();
        let east = Vec3::new(0.0, 22.0, 0.0);
        // Heading east: +y is along, -x is to the right wing.
        let a = airframe_limit(&Vec3::new(-3.0, 1.0, 2.0), &east, 0.0, &lim);
        assert!((a - Vec3::new(-3.0, 1.0, 0.0)).norm() < 1e-12, "{a:?}");
        let a = airframe_limit(&Vec3::new(-50.0, 9.0, 0.0), &east, 0.0, &lim);
        let cross_max = G * 30f64.to_radians().tan();
        assert!(
            (a - Vec3::new(-cross_max, 1.5, 0.0)).norm() < 1e-12,
            "{a:?}"
        );
        assert!(a.norm() <= profile(&lim).a_max + 1e-12);
        // Too slow for a track: the heading decides.
        let a = airframe_limit(&Vec3::new(5.0, 0.0, 0.0), &Vec3::zeros(), 0.0, &lim);
        assert!((a - Vec3::new(1.5, 0.0, 0.0)).norm() < 1e-12);
        for bad in [f64::NAN, f64::INFINITY] {
            assert_eq!(
                airframe_limit(&Vec3::new(bad, 0.0, 0.0), &east, 0.0, &lim),
                Vec3::zeros()
            );
            assert_eq!(
                airframe_limit(&Vec3::new(1.0, 0.0, 0.0), &Vec3::zeros(), bad, &lim),
                Vec3::zeros()
            );
        }
    }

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
