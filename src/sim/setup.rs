//! Turning a scenario into something flyable: the planning clearance a profile needs, the
//! plan, the corner check for a fixed-wing, its loiter circle and the initial velocity. Shared
//! by `simulate` and, later, the daemon's planner task.

use super::Scenario;
use crate::geometry::Vec3;
use crate::mpc::reference::{Loiter, PathReference, corner_cut};
use crate::planner::{Plan, PlanError, Planner, PlannerConfig};
use crate::vehicle::{Profile, ProfileKind};

/// Extra margin (metres) kept between a fixed-wing's corner cut and the buffer's edge, for
/// tracking error.
pub const TRACKING_MARGIN: f64 = 5.0;

/// Why a scenario cannot be flown.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The planner refused.
    #[error("{0}")]
    Plan(#[from] PlanError),
    /// The planner refused with the larger fixed-wing clearance.
    #[error("with the fixed-wing's planning clearance of {clearance:.1} m: {source}")]
    FixedWingPlan {
        /// Clearance used.
        clearance: f64,
        /// The planner's error.
        source: PlanError,
    },
    /// A corner too sharp for the fixed-wing's minimum turn radius.
    #[error(
        "fixed-wing cannot fly the {angle_deg:.0} degree turn at waypoint [{:.1}, {:.1}, {:.1}]: at its minimum speed it cuts the corner by {cut_m:.1} m; it needs a buffer of at least {needed_m:.1} m (the planning clearance is {clearance_m:.1} m)",
        at[0], at[1], at[2]
    )]
    TurnTooSharp {
        /// The waypoint.
        at: [f64; 3],
        /// Deflection.
        angle_deg: f64,
        /// Corner cut at the minimum corner speed.
        cut_m: f64,
        /// Buffer needed.
        needed_m: f64,
        /// Buffer used.
        clearance_m: f64,
    },
    /// No free circle for the loiter at the goal.
    #[error(
        "no room for the fixed-wing's loiter circle (radius {radius_m:.0} m) through the goal on either side"
    )]
    NoLoiterRoom {
        /// Loiter radius.
        radius_m: f64,
    },
    /// Bad settings.
    #[error("{0}")]
    Config(String),
}

/// A plan ready to fly.
#[derive(Debug, Clone)]
pub struct FlightPlan {
    /// The airframe.
    pub profile: Profile,
    /// Planning buffer (metres).
    pub buffer: f64,
    /// The upper layer's plan.
    pub plan: Plan,
    /// The loiter at the goal (fixed-wing).
    pub loiter: Option<Loiter>,
    /// Velocity at the start.
    pub initial_velocity: Vec3,
}

impl FlightPlan {
    /// A fresh reference for this plan.
    pub fn reference(&self) -> PathReference {
        PathReference::new(&self.plan.path, &self.profile, self.buffer, self.loiter)
    }

    /// Length of the path, metres.
    pub fn path_length(&self) -> f64 {
        self.plan.length
    }
}

/// The buffer a fixed-wing needs so that a right-angle corner at its minimum corner speed
/// stays inside it.
pub fn fixed_wing_clearance(profile: &Profile) -> f64 {
    corner_cut(profile.v_min * 1.05, std::f64::consts::FRAC_PI_2, profile) + TRACKING_MARGIN
}

/// Plans `scenario` for `profile`.
pub fn prepare(
    scenario: &Scenario,
    profile: Profile,
    planner: &PlannerConfig,
) -> Result<FlightPlan, SimError> {
    profile.validate().map_err(SimError::Config)?;
    let fixed_wing = profile.kind == ProfileKind::FixedWing;
    let mut world = scenario.world.clone();
    if fixed_wing {
        world.buffer = world.buffer.max(fixed_wing_clearance(&profile));
    }
    let buffer = world.buffer;
    let planner = Planner::new(world, planner.clone());
    let plan = planner.plan(scenario.start, scenario.goal).map_err(|e| {
        if fixed_wing && buffer > scenario.world.buffer {
            SimError::FixedWingPlan {
                clearance: buffer,
                source: e,
            }
        } else {
            SimError::Plan(e)
        }
    })?;
    let mut loiter = None;
    if fixed_wing {
        check_turns(&plan.path, &profile, buffer)?;
        let n = plan.path.len();
        let tangent = plan.path[n - 1] - plan.path[n - 2];
        loiter = [1.0, -1.0]
            .into_iter()
            .map(|side| Loiter::new(&profile, scenario.goal, tangent, side))
            .find(|l| {
                let ring = l.polygon(48);
                ring.windows(2).all(|w| planner.segment_free(&w[0], &w[1]))
            });
        if loiter.is_none() {
            let l = Loiter::new(&profile, scenario.goal, tangent, 1.0);
            return Err(SimError::NoLoiterRoom { radius_m: l.radius });
        }
    }
    let initial_velocity = match (scenario.initial_velocity, fixed_wing) {
        (Some(v), _) => v,
        (None, false) => Vec3::zeros(),
        (None, true) => {
            let d = plan.path[1] - plan.path[0];
            if d.norm() > 1e-9 {
                d.normalize() * profile.cruise
            } else {
                Vec3::x() * profile.cruise
            }
        }
    };
    Ok(FlightPlan {
        profile,
        buffer,
        plan,
        loiter,
        initial_velocity,
    })
}

fn check_turns(path: &[Vec3], profile: &Profile, buffer: f64) -> Result<(), SimError> {
    let v_floor = profile.v_min * 1.05;
    for w in path.windows(3) {
        let (u, v) = (w[1] - w[0], w[2] - w[1]);
        if u.norm() < 1e-9 || v.norm() < 1e-9 {
            continue;
        }
        let phi = (u.dot(&v) / (u.norm() * v.norm())).clamp(-1.0, 1.0).acos();
        let cut = corner_cut(v_floor, phi, profile);
        if cut + TRACKING_MARGIN > buffer {
            return Err(SimError::TurnTooSharp {
                at: [w[1].x, w[1].y, w[1].z],
                angle_deg: phi.to_degrees(),
                cut_m: cut,
                needed_m: cut + TRACKING_MARGIN,
                clearance_m: buffer,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sharp_turns_are_refused_with_the_buffer_they_need() {
        let fw = Profile::fixed_wing();
        let clearance = fixed_wing_clearance(&fw);
        let right_angle = [
            Vec3::new(0., 0., 50.),
            Vec3::new(500., 0., 50.),
            Vec3::new(500., 500., 50.),
        ];
        assert!(check_turns(&right_angle, &fw, clearance).is_ok());
        let hairpin = [
            Vec3::new(0., 0., 50.),
            Vec3::new(500., 0., 50.),
            Vec3::new(0., 100., 50.),
        ];
        let e = check_turns(&hairpin, &fw, clearance)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("needs a buffer of at least") && e.contains("[500.0, 0.0, 50.0]"),
            "{e}"
        );
    }

    #[test]
    fn fixed_wing_clearance_fits_a_right_angle_at_minimum_speed() {
        let fw = Profile::fixed_wing();
        let c = fixed_wing_clearance(&fw);
        assert!(c > 30.0 && c < 60.0, "{c}");
    }
}
