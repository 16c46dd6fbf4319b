//! Turning a scenario into something flyable: the planning clearance a profile needs, the
//! plan, the corner check for a fixed-wing, its loiter circle and the initial velocity. Shared
//! by `simulate` and the daemon's planner task.

use super::Scenario;
use crate::geometry::Vec3;
use crate::mpc::MpcError;
use crate::mpc::fillet::{TRACKING_MARGIN, TurnTooSharp, cut, min_radius};
use crate::mpc::reference::{Loiter, PathReference};
use crate::planner::{Plan, PlanError, Planner, PlannerConfig};
use crate::vehicle::{Profile, ProfileError, ProfileKind};
use crate::world::World;

/// Why a scenario cannot be flown.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FlightError {
    /// The planner refused.
    #[error(transparent)]
    Plan(#[from] PlanError),
    /// The planner refused with the larger fixed-wing clearance.
    #[error("with the fixed-wing's planning clearance of {clearance:.1} m: {cause}")]
    FixedWingPlan {
        /// Clearance used.
        clearance: f64,
        /// The planner's error; in the message, not a `source()`, so a chain prints it once.
        cause: PlanError,
    },
    /// A corner too sharp for the fixed-wing's minimum turn radius.
    #[error(
        "fixed-wing cannot fly the {angle_deg:.0} degree turn at waypoint [{:.1}, {:.1}, {:.1}]: {}",
        at[0], at[1], at[2],
        match short_leg_m {
            Some(room) => format!("with only {room:.0} m of leg to turn on it would overshoot; it needs a buffer of at least {needed_m:.1} m (the planning clearance is {clearance_m:.1} m)"),
            None => format!("at its minimum turn radius it needs a buffer of at least {needed_m:.1} m (the planning clearance is {clearance_m:.1} m)"),
        }
    )]
    TurnTooSharp {
        /// The waypoint.
        at: [f64; 3],
        /// Deflection.
        angle_deg: f64,
        /// Buffer needed.
        needed_m: f64,
        /// Buffer used.
        clearance_m: f64,
        /// Leg room when that is what is short.
        short_leg_m: Option<f64>,
    },
    /// A goal closer to the ground than the fixed-wing's clearance.
    #[error(
        "fixed-wing goal at {z:.1} m is below its ground clearance of {clearance:.1} m: it \
         would overshoot into the ground while descending and loitering there"
    )]
    GoalTooLow {
        /// Goal altitude.
        z: f64,
        /// Clearance needed.
        clearance: f64,
    },
    /// No free circle for the loiter at the goal.
    #[error(
        "no room for the fixed-wing's loiter circle (radius {radius_m:.0} m) through the goal in any direction; a fixed-wing needs open space around its goal"
    )]
    NoLoiterRoom {
        /// Loiter radius.
        radius_m: f64,
    },
    /// The vehicle profile is out of range.
    #[error(transparent)]
    Profile(#[from] ProfileError),
    /// The controller cannot be built from the settings.
    #[error(transparent)]
    Mpc(#[from] MpcError),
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
    reference: PathReference,
}

impl FlightPlan {
    /// A fresh reference for this plan (corners rounded, at the start of the path).
    pub fn reference(&self) -> PathReference {
        self.reference.clone()
    }

    /// Length of the path, metres.
    pub fn path_length(&self) -> f64 {
        self.plan.length
    }
}

/// The buffer a fixed-wing needs so that a right-angle corner at its minimum corner speed
/// stays inside it.
pub fn fixed_wing_clearance(profile: &Profile) -> f64 {
    cut(min_radius(profile), std::f64::consts::FRAC_PI_2) + TRACKING_MARGIN
}

/// The one rule for a goal `profile` can never fly, whatever the path to it, in a world whose
/// buffer is `world_buffer`: a fixed-wing goal below its ground clearance (the larger of the
/// buffer and [`fixed_wing_clearance`]). [`prepare`] (so `simulate` and the planner task),
/// the preflight of `run` and `check-config`, and a ground station's goal all apply it.
pub fn check_goal(profile: &Profile, world_buffer: f64, goal: &Vec3) -> Result<(), FlightError> {
    if profile.kind != ProfileKind::FixedWing {
        return Ok(());
    }
    let clearance = world_buffer.max(fixed_wing_clearance(profile));
    if goal.z < clearance {
        return Err(FlightError::GoalTooLow {
            z: goal.z,
            clearance,
        });
    }
    Ok(())
}

/// The planning buffer `profile` flies with in a world whose buffer is `world_buffer`: the
/// world's, or the larger fixed-wing clearance ([`fixed_wing_clearance`]).
pub fn planning_buffer(profile: &Profile, world_buffer: f64) -> f64 {
    if profile.kind == ProfileKind::FixedWing {
        world_buffer.max(fixed_wing_clearance(profile))
    } else {
        world_buffer
    }
}

/// A world prepared for planning at one buffer: the [`Planner`] (its spatial index over every
/// buffered building) built once, and every plan made from it. The daemon's planner task keeps
/// one across replans and builds a new one only when the world or the buffer changes; a stray
/// replan in a 32,000-building city then costs the plan, not the city's index.
#[derive(Debug, Clone)]
pub struct Prepared {
    planner: Planner,
    /// The world file's buffer (the planner's may be the larger fixed-wing clearance).
    world_buffer: f64,
}

impl Prepared {
    /// Prepares `world` for `profile` (validated by the caller) with the planner settings.
    pub fn new(mut world: World, profile: &Profile, planner: &PlannerConfig) -> Self {
        let world_buffer = world.buffer;
        world.buffer = planning_buffer(profile, world_buffer);
        Prepared {
            planner: Planner::new(world, planner.clone()),
            world_buffer,
        }
    }

    /// The buffer planned with.
    pub fn buffer(&self) -> f64 {
        self.planner.world().buffer
    }

    /// Whether this is the preparation `profile` needs with `config` in a world whose buffer
    /// is `world_buffer` (the world itself is the caller's to compare).
    pub fn fits(&self, profile: &Profile, world_buffer: f64, config: &PlannerConfig) -> bool {
        self.world_buffer.to_bits() == world_buffer.to_bits()
            && self.buffer().to_bits() == planning_buffer(profile, world_buffer).to_bits()
            && self.planner.config() == config
    }

    /// Plans from `start` to `goal` for `profile` (which must be the one prepared for, or one
    /// with the same [`planning_buffer`]); `initial_velocity` as [`Scenario`]'s.
    pub fn fly(
        &self,
        start: Vec3,
        goal: Vec3,
        initial_velocity: Option<Vec3>,
        profile: Profile,
    ) -> Result<FlightPlan, FlightError> {
        profile.validate()?;
        check_goal(&profile, self.world_buffer, &goal)?;
        fly(self, start, goal, initial_velocity, profile)
    }
}

/// Plans `scenario` for `profile`.
pub fn prepare(
    scenario: &Scenario,
    profile: Profile,
    planner: &PlannerConfig,
) -> Result<FlightPlan, FlightError> {
    profile.validate()?;
    check_goal(&profile, scenario.world.buffer, &scenario.goal)?;
    let prepared = Prepared::new(scenario.world.clone(), &profile, planner);
    fly(
        &prepared,
        scenario.start,
        scenario.goal,
        scenario.initial_velocity,
        profile,
    )
}

/// The plan, the loiter and the reference from a prepared world (profile and goal checked).
fn fly(
    prepared: &Prepared,
    start: Vec3,
    goal: Vec3,
    initial_velocity: Option<Vec3>,
    profile: Profile,
) -> Result<FlightPlan, FlightError> {
    let fixed_wing = profile.kind == ProfileKind::FixedWing;
    let planner = &prepared.planner;
    let buffer = prepared.buffer();
    let plan = planner.plan(start, goal).map_err(|e| {
        if fixed_wing && buffer > prepared.world_buffer {
            FlightError::FixedWingPlan {
                clearance: buffer,
                cause: e,
            }
        } else {
            FlightError::Plan(e)
        }
    })?;
    let mut loiter = None;
    if fixed_wing {
        let n = plan.path.len();
        let tangent = plan.path[n - 1] - plan.path[n - 2];
        // Circles through the goal, tangent to the last leg first, then turned up to 60
        // degrees from it (the entry is then a corner the buffer still covers), either side.
        let flat = Vec3::new(tangent.x, tangent.y, 0.0);
        let flat = if flat.norm() > 1e-9 {
            flat.normalize()
        } else {
            Vec3::x()
        };
        loiter = [0.0f64, 30.0, -30.0, 60.0, -60.0]
            .into_iter()
            .flat_map(|deg| {
                let (sn, cs) = deg.to_radians().sin_cos();
                let t = Vec3::new(flat.x * cs - flat.y * sn, flat.x * sn + flat.y * cs, 0.0);
                [1.0, -1.0].map(|side| Loiter::new(&profile, goal, t, side))
            })
            .find(|l| {
                let ring = l.polygon(48);
                ring.windows(2).all(|w| planner.segment_free(&w[0], &w[1]))
            });
        if loiter.is_none() {
            let l = Loiter::new(&profile, goal, tangent, 1.0);
            return Err(FlightError::NoLoiterRoom { radius_m: l.radius });
        }
    }
    let initial_velocity = match (initial_velocity, fixed_wing) {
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
    let reference = PathReference::new(&plan.path, &profile, buffer, loiter)
        .map_err(|t| turn_error(t, buffer))?;
    Ok(FlightPlan {
        profile,
        buffer,
        plan,
        loiter,
        initial_velocity,
        reference,
    })
}

fn turn_error(t: TurnTooSharp, clearance: f64) -> FlightError {
    FlightError::TurnTooSharp {
        at: [t.at.x, t.at.y, t.at.z],
        angle_deg: t.angle_deg,
        needed_m: t.needed_m,
        clearance_m: clearance,
        short_leg_m: t.short_leg_m,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sharp_turns_are_refused_with_the_buffer_they_need() {
        let fw = Profile::fixed_wing();
        let clearance = fixed_wing_clearance(&fw);
        let hairpin = [
            Vec3::new(0., 0., 50.),
            Vec3::new(500., 0., 50.),
            Vec3::new(0., 100., 50.),
        ];
        let t = crate::mpc::fillet::round_corners(&hairpin, &fw, clearance).unwrap_err();
        let e = turn_error(t, clearance).to_string();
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
