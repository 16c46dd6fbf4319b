//! What a routing decision is made of, pure data: the [`Context`] the router reads besides the
//! message, and the [`Effects`] it returns (a [`Count`], a [`Report`] for a [`Slot`],
//! [`Reply`]s, a goal or target, fence news). Every other router module builds these; this one
//! imports none of them (only the daemon's state types).

use std::sync::Arc;

use mavlink::dialects::ardupilotmega::{
    MavAutopilot, MavCmd, MavLandedState, MavMissionResult, MavResult, MavSeverity, MavType,
    MavVtolState,
};
use skylane_model::geo::GeoPoint;

use crate::config::Config;
use crate::control::Attitude;
use crate::daemon::Telemetry;
use crate::daemon::autopilot_mission::MissionNews;
use crate::daemon::fence::{Fence, FenceNews};
use crate::daemon::goal_index::GoalIndex;
use crate::daemon::surveil::{FleetTelemetry, TargetFix};
use crate::geometry::Vec3;
use crate::vehicle::State;
use crate::world::World;

/// A counter the router bumps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Count {
    /// Telemetry from a system that is not ours.
    Foreign,
    /// A position or attitude with a non-finite or absurd number.
    BadTelemetry,
    /// Signing on: an unsigned frame that must be signed.
    UnsignedRefused,
    /// Signing on: a wrong signature.
    BadSignatures,
    /// Signing on: an old or repeated timestamp.
    Replayed,
    /// A command from a system not in `mavlink.gcs_systems`.
    CommandsRefused,
    /// A goal or target accepted.
    GoalsAccepted,
    /// A goal or target refused.
    GoalsDenied,
}

/// Whose telemetry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Slot {
    /// The goto mission's autopilot.
    Autopilot,
    /// Fleet vehicle `i` (surveil; `surveil.fleet` order).
    Vehicle(usize),
}

/// A checked piece of telemetry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Report {
    /// LOCAL_POSITION_NED as a z-up state.
    Position(State),
    /// GLOBAL_POSITION_INT: latitude and longitude (degrees), altitude above mean sea level
    /// (metres).
    Global {
        /// Latitude, degrees.
        lat: f64,
        /// Longitude, degrees.
        lon: f64,
        /// Altitude AMSL, metres.
        alt: f64,
    },
    /// GPS_GLOBAL_ORIGIN: the autopilot's EKF origin.
    Origin(GeoPoint),
    /// HOME_POSITION's position on the Earth.
    Home(GeoPoint),
    /// ATTITUDE roll, pitch and yaw, radians.
    Attitude(Attitude),
    /// HEARTBEAT's armed flag, custom mode, vehicle type and autopilot.
    Heartbeat {
        /// Armed.
        armed: bool,
        /// Custom mode.
        custom_mode: u32,
        /// MAV_TYPE.
        mav_type: MavType,
        /// MAV_AUTOPILOT.
        autopilot: MavAutopilot,
    },
    /// EXTENDED_SYS_STATE: a VTOL's `vtol_state` and the autopilot's `landed_state`.
    Extended {
        /// `vtol_state` (UNDEFINED from a vehicle that is not a VTOL).
        vtol: MavVtolState,
        /// `landed_state`, the autopilot's own land detector.
        landed: MavLandedState,
    },
    /// ODOMETRY (PX4): `reset_counter`, how many times the estimator reset, and the position's
    /// horizontal standard deviation from its covariance, metres (`None`: not given).
    Odometry {
        /// `reset_counter`.
        resets: u8,
        /// The larger of the north and east standard deviations.
        horizontal_sigma: Option<f64>,
    },
    /// ArduPilot's EKF_STATUS_REPORT: whether its EKF has a horizontal position (relative or
    /// absolute, not in constant-position mode).
    EkfStatus {
        /// It has one.
        horizontal_position: bool,
    },
    /// The autopilot's wind estimate (WIND_COV, ArduPilot's WIND): the air's velocity, m/s,
    /// z up.
    Wind(Vec3),
}

/// A message to send back.
#[derive(Debug, Clone, PartialEq)]
pub enum Reply {
    /// COMMAND_ACK to the sender.
    Ack(MavCmd, MavResult),
    /// MISSION_ACK (mission type 0) to the sender.
    MissionAck(MavMissionResult),
    /// STATUSTEXT to every peer.
    Text(MavSeverity, String),
}

/// What to do about one message.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Effects {
    /// A counter to bump.
    pub count: Option<Count>,
    /// Telemetry to store (a position also tells where that vehicle is heard).
    pub report: Option<(Slot, Report)>,
    /// A new goal (goto).
    pub goal: Option<Vec3>,
    /// A new target, or `Some(None)` to clear it (surveil).
    pub target: Option<Option<TargetFix>>,
    /// Replies, in order.
    pub replies: Vec<Reply>,
    /// Save the signing streams before acting (a signed command).
    pub save_streams: bool,
    /// A warning for the log.
    pub warn: Option<String>,
    /// News of the autopilot's geofence (goto).
    pub fence: Option<FenceNews>,
    /// News of the autopilot's mission (goto, `mission.source: autopilot`).
    pub mission: Option<MissionNews>,
    /// The autopilot refused one of our commands (its COMMAND_ACK): the command and result,
    /// for the control loop to act on (a refused carrot holds).
    pub refused: Option<(MavCmd, MavResult)>,
}

impl Effects {
    pub(super) fn counted(count: Count) -> Self {
        Effects {
            count: Some(count),
            ..Effects::default()
        }
    }

    /// A refusal: `result` to the sender and `why` as a warning STATUSTEXT.
    pub(super) fn refusal(count: Option<Count>, cmd: MavCmd, result: MavResult, why: &str) -> Self {
        Effects {
            count,
            replies: vec![
                Reply::Ack(cmd, result),
                Reply::Text(MavSeverity::MAV_SEVERITY_WARNING, why.into()),
            ],
            ..Effects::default()
        }
    }
}

/// What the router knows besides the message.
#[derive(Debug, Clone, Copy)]
pub struct Context<'a> {
    /// The config.
    pub config: &'a Config,
    /// The world, to check goals.
    pub world: &'a Arc<World>,
    /// The world's buildings indexed for the goals' check (built once per world).
    pub goals: &'a GoalIndex,
    /// The fleet's slots (surveil).
    pub fleet: &'a FleetTelemetry,
    /// The goto mission's vehicle (its anchor and home place a global goal).
    pub vehicle: &'a Telemetry,
    /// The autopilot's geofence (goals inside an exclusion or outside an inclusion: DENIED).
    pub fence: &'a Fence,
    /// Simulated time on the daemon's clock.
    pub now: f64,
}
