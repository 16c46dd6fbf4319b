//! What one [`super::VehicleControl::tick`] takes ([`Observation`], [`Guide`]) and gives
//! ([`Tick`], with its [`Events`] and [`Track`]): plain data, re-exported by the parent.
//! It imports only its parent's siblings' types and the model crate.

use super::headway::HeadwayChange;
use super::jump::PositionStep;
use super::off_path::OffPathChange;
use super::uncertain::UncertainChange;
use super::{Attitude, Change, EngageCommand, Identity, StreamRequest, VtolState, WithheldChange};
use crate::geometry::Vec3;
use crate::mpc::reference::PathReference;
use crate::surveil::Reference;
use crate::vehicle::State;

/// The newest telemetry of the vehicle, as the core needs it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Observation {
    /// Position and velocity, z up.
    pub state: State,
    /// When it was measured, simulated seconds (`None`: never).
    pub at: Option<f64>,
    /// Heading (radians from north), for the airframe split when too slow for a track.
    pub heading: f64,
    /// Armed, from the heartbeat.
    pub armed: bool,
    /// The autopilot's custom mode, from the heartbeat.
    pub custom_mode: u32,
    /// Who the autopilot is, from the heartbeat (`None`: none heard yet).
    pub identity: Option<Identity>,
    /// LOCAL_POSITION_NED's rate now, Hz (`None`: not measured yet).
    pub position_rate_hz: Option<f64>,
    /// The autopilot's home (HOME_POSITION), z up in the frame of `state` (`None`: not
    /// heard, or not placed): an ArduCopter take-off is measured above it.
    pub home_z: Option<f64>,
    /// A VTOL's fresh `EXTENDED_SYS_STATE.vtol_state` (`None`: none, or too old).
    pub vtol_state: Option<VtolState>,
    /// The autopilot's fresh wind estimate, the air's velocity, m/s, z up (`None`: none, or
    /// older than [`WIND_MAX_AGE_S`]).
    pub wind: Option<Vec3>,
    /// The estimator's reset count (ODOMETRY `reset_counter`; `None`: the stack sends none).
    pub resets: Option<u8>,
    /// The estimator's fresh horizontal standard deviation of the position, metres (ODOMETRY's
    /// covariance; `None`: not given, or older than [`SIGMA_MAX_AGE_S`]).
    pub position_sigma: Option<f64>,
    /// The autopilot's EKF says it has no horizontal position (ArduPilot's fresh
    /// EKF_STATUS_REPORT flags; `None`: not said, or older than [`SIGMA_MAX_AGE_S`]).
    pub position_lost: Option<bool>,
    /// An estimator report (PX4 ODOMETRY, ArduPilot EKF_STATUS_REPORT) came within
    /// [`SIGMA_MAX_AGE_S`], whatever it said: it need not be asked for.
    pub estimator_report: bool,
    /// The fresh attitude (ATTITUDE, within [`ATTITUDE_MAX_AGE_S`]; `None`: none).
    pub attitude: Option<Attitude>,
    /// The autopilot's own land detector: a fresh `EXTENDED_SYS_STATE.landed_state` of
    /// ON_GROUND (true) or IN_AIR, TAKEOFF, LANDING (false); `None`: UNDEFINED, none, or
    /// older than [`LANDED_STATE_MAX_AGE_S`].
    pub on_ground: Option<bool>,
}

/// A landed state older than this (simulated seconds) is not judged by: PX4 sends it at
/// 1 Hz in Normal mode (`Mavlink::configure_streams_to_default`).
pub const LANDED_STATE_MAX_AGE_S: f64 = 3.0;

/// An attitude older than this (simulated seconds) tells nothing of how the vehicle leans now.
pub const ATTITUDE_MAX_AGE_S: f64 = 0.5;

/// An estimator's deviation older than this (simulated seconds) is not judged by.
pub const SIGMA_MAX_AGE_S: f64 = 2.0;

/// A wind estimate older than this (simulated seconds) is not flown by: a fixed-wing's speed
/// limits then bound its ground speed, as in still air.
pub const WIND_MAX_AGE_S: f64 = 5.0;

/// What the vehicle follows this tick.
#[derive(Debug)]
pub enum Guide<'a> {
    /// Nothing: hold ([`super::Hold`]).
    None,
    /// A goto plan's path reference and its goal.
    Path(&'a mut PathReference, Vec3),
    /// A surveillance rollout (time-indexed).
    Rollout(&'a Reference),
}

/// What happened in a tick (each true at most on the tick it happened, except `fresh` and
/// `at_goal`, which are states).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Events {
    /// Telemetry was fresh this tick.
    pub fresh: bool,
    /// Telemetry just went stale: setpoints stop.
    pub went_stale: bool,
    /// Telemetry just came back: setpoints resume.
    pub resumed: bool,
    /// The MPC fell back to the unconstrained optimum projected on the limits.
    pub fallback: bool,
    /// A command failed the last check (not finite, or beyond `a_max`) and was not sent.
    pub refused: bool,
    /// The path is finished and the vehicle is at its goal ([`crate::flight::arrived`]).
    pub at_goal: bool,
    /// What engaging found this tick (engaged, an override, the pilot handing back, a
    /// refusal).
    pub engage: Change,
    /// The autopilot flies our take-off: no setpoint is sent (a state).
    pub taking_off: bool,
    /// A VTOL's setpoints just stopped (why) or started again ([`super::vtol`]).
    pub withheld: WithheldChange,
    /// The air just left no headway (the vehicle holds) or room again ([`super::headway`]).
    pub headway: HeadwayChange,
    /// The position estimate just stepped, and how the vehicle holds for it
    /// ([`super::jump`]).
    pub position_jump: Option<PositionStep>,
    /// The stack just reported an estimator reset (ODOMETRY's `reset_counter` changed): a
    /// step near it is the estimator's own correction.
    pub estimator_reset: bool,
    /// The estimator's reported deviation just went over what the buffer holds (the vehicle
    /// holds) or back under it ([`super::uncertain`]).
    pub uncertain: UncertainChange,
    /// A multicopter's estimator report, asked for, has not come ([`super::streams`]): the
    /// uncertain estimate is not judged (said once).
    pub estimator_unheard: bool,
    /// The vehicle was just pushed beyond the margin its buffer leaves, or is back near its
    /// path ([`super::off_path`]).
    pub off_path: OffPathChange,
    /// skylane just took over from the autopilot's own controller with the air's push its
    /// lean showed, m/s² (`None`: not this tick, or nothing was read from a lean).
    pub push_at_takeover: Option<Vec3>,
    /// The vehicle holds where it is for want of headway or after a position step, instead of
    /// flying its path (a state).
    pub holding: bool,
}

/// Where a setpoint puts the vehicle one model step ahead on the MPC's trajectory, for a
/// stack that flies a position and velocity ([`super::SetpointKind::Track`]); z up.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Track {
    /// Position, metres.
    pub pos: Vec3,
    /// Velocity, m/s.
    pub vel: Vec3,
}

/// One tick's outcome.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Tick {
    /// The acceleration setpoint to send (finite, `|a| <= a_max`), if any.
    pub setpoint: Option<Vec3>,
    /// With the setpoint, for a [`super::SetpointKind::Track`] stack: the position and velocity it
    /// leads to.
    pub track: Option<Track>,
    /// Instead of a setpoint, for a [`super::SetpointKind::Carrot`] stack in its control mode: the
    /// point ahead on the reference (z up) to fly to.
    pub carrot: Option<Vec3>,
    /// With the carrot: the horizon's last point, on the plan itself (nearer than the
    /// carrot), to fly instead when the carrot is outside the geofence.
    pub carrot_on_plan: Option<Vec3>,
    /// An engage command to send, if one is due.
    pub command: Option<EngageCommand>,
    /// Telemetry to ask the autopilot for, if due.
    pub streams: Option<StreamRequest>,
    /// What happened.
    pub events: Events,
}
