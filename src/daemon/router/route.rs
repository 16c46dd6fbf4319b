//! The routing decision for one received message, pure: a function of the message, its
//! header and signature verdict, the time and the daemon's state (config, world, fleet), and
//! its result is a list of [`Effects`] (telemetry to store, a new goal or target, ACKs and
//! STATUSTEXTs, a counter), which the receive task carries out. Every command path is tested
//! here without sockets.

use mavlink::MavHeader;
use mavlink::dialects::ardupilotmega::{
    COMMAND_INT_DATA, COMMAND_LONG_DATA, GLOBAL_POSITION_INT_DATA, LOCAL_POSITION_NED_DATA,
    MavAutopilot, MavCmd, MavMessage, MavMissionResult, MavModeFlag, MavResult, MavSeverity,
    MavType,
};

use super::admission::{
    admit, for_us, for_us_only, is_mission_reply, is_telemetry, refused_commander, refused_item,
};
use super::commands::{is_goal, is_roi};
use super::goals::{
    command_answer, fence_news, goal, goal_for_us, guided_item, mission_refusal, unsupported,
};
use super::place;
use super::surveil::surveil_message;
use crate::config::{Config, MissionKind};
use crate::control::dialect::stack_of;
use crate::daemon::Telemetry;
use crate::daemon::fence::{Fence, FenceNews};
use crate::daemon::signing::Auth;
use crate::daemon::surveil::FleetTelemetry;
use crate::daemon::surveil::TargetFix;
use crate::geometry::Vec3;
use crate::vehicle::State;
use crate::world::World;
use skylane_model::geo::GeoPoint;

/// Largest plausible position magnitude (m) and speed (m/s) in telemetry.
const MAX_POS: f64 = 1.0e6;
const MAX_SPEED: f64 = 300.0;

/// Largest plausible bank or pitch in ATTITUDE, radians.
pub(super) const MAX_ROLL: f64 = std::f64::consts::FRAC_PI_2;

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
    /// ATTITUDE roll and yaw, radians.
    Attitude {
        /// Bank.
        roll: f64,
        /// Heading.
        yaw: f64,
    },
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
}

impl Effects {
    fn counted(count: Count) -> Self {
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
    pub world: &'a World,
    /// The fleet's slots (surveil).
    pub fleet: &'a FleetTelemetry,
    /// The goto mission's vehicle (its anchor and home place a global goal).
    pub vehicle: &'a Telemetry,
    /// The autopilot's geofence (goals inside an exclusion or outside an inclusion: DENIED).
    pub fence: &'a Fence,
    /// Simulated time on the daemon's clock.
    pub now: f64,
}

/// The decision on one message.
pub fn route(ctx: &Context<'_>, h: &MavHeader, msg: &MavMessage, auth: Auth) -> Effects {
    let cfg = ctx.config;
    let id = &cfg.mavlink;
    let from_autopilot =
        h.system_id == u32::from(id.autopilot_system) && h.component_id == id.autopilot_component;
    let telemetry = is_telemetry(msg) || (from_autopilot && is_mission_reply(msg));
    if let Err(count) = admit(cfg.mavlink.signing.as_ref(), telemetry, auth) {
        return Effects::counted(count);
    }
    // Before acting on it: after a restart this frame must be a replay.
    let save_streams = auth == Auth::Valid && !telemetry;
    let mut fx = if refused_item(&cfg.mavlink, h.system_id, msg) {
        let why = format!("mission item from system {} refused", h.system_id);
        let mut fx = mission_refusal(MavMissionResult::MAV_MISSION_DENIED, &why);
        fx.count = Some(Count::CommandsRefused);
        fx.warn = Some(format!("{why}: not in mavlink.gcs_systems"));
        fx
    } else if let Some(c) = refused_commander(&cfg.mavlink, h.system_id, msg) {
        let why = format!("command from system {} refused", h.system_id);
        let mut fx = Effects::refusal(
            Some(Count::CommandsRefused),
            c,
            MavResult::MAV_RESULT_DENIED,
            &why,
        );
        fx.warn = Some(format!("{why} ({c:?}): not in mavlink.gcs_systems"));
        fx
    } else if cfg.mission.kind == MissionKind::Surveil {
        surveil_message(ctx, h, msg)
    } else {
        goto_message(ctx, h, msg)
    };
    fx.save_streams = save_streams;
    fx
}

/// A goto mission's message.
fn goto_message(ctx: &Context<'_>, h: &MavHeader, msg: &MavMessage) -> Effects {
    let id = &ctx.config.mavlink;
    let identity = ctx.vehicle.identity;
    let stack = identity.and_then(|i| stack_of(id.autopilot, i.autopilot));
    let from_autopilot =
        h.system_id == u32::from(id.autopilot_system) && h.component_id == id.autopilot_component;
    match msg {
        MavMessage::LOCAL_POSITION_NED(p) if from_autopilot => position(Slot::Autopilot, p),
        MavMessage::GLOBAL_POSITION_INT(g) if from_autopilot => global(Slot::Autopilot, g),
        MavMessage::GPS_GLOBAL_ORIGIN(o) if from_autopilot => located(
            Slot::Autopilot,
            o.latitude,
            o.longitude,
            o.altitude,
            Report::Origin,
        ),
        MavMessage::HOME_POSITION(o) if from_autopilot => located(
            Slot::Autopilot,
            o.latitude,
            o.longitude,
            o.altitude,
            Report::Home,
        ),
        MavMessage::HEARTBEAT(hb) if from_autopilot => Effects {
            report: Some((Slot::Autopilot, heartbeat(hb))),
            ..Effects::default()
        },
        _ if from_autopilot && fence_news(id, msg, stack).is_some() => Effects {
            fence: fence_news(id, msg, stack),
            ..Effects::default()
        },
        MavMessage::COMMAND_INT(c)
            if is_goal(c.command)
                && goal_for_us(id, c.command, c.target_system, c.target_component) =>
        {
            let place = place::from_int(c.frame, c.x, c.y, c.z);
            command_answer(c.command, goal(ctx, place))
        }
        MavMessage::COMMAND_LONG(c)
            if is_goal(c.command)
                && goal_for_us(id, c.command, c.target_system, c.target_component) =>
        {
            let place = place::from_long(c.param5, c.param6, c.param7);
            command_answer(c.command, goal(ctx, Ok(place)))
        }
        MavMessage::MISSION_ITEM_INT(m) if for_us_only(id, m.target_system, m.target_component) => {
            guided_item(ctx, m)
        }
        MavMessage::MISSION_COUNT(m)
            if m.target_system == id.autopilot_system && m.target_component == id.component =>
        {
            mission_refusal(
                MavMissionResult::MAV_MISSION_UNSUPPORTED,
                "skylane takes no mission: send a goal (DO_REPOSITION, or MISSION_ITEM_INT with \
                 current = 2)",
            )
        }
        MavMessage::COMMAND_INT(COMMAND_INT_DATA {
            command,
            target_system,
            target_component,
            ..
        })
        | MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            command,
            target_system,
            target_component,
            ..
        }) if is_roi(*command) && for_us(id, *target_system, *target_component) => {
            let why = "surveil targets need mission.kind surveil";
            Effects::refusal(None, *command, MavResult::MAV_RESULT_UNSUPPORTED, why)
        }
        _ if from_autopilot => autopilot_says(msg),
        MavMessage::LOCAL_POSITION_NED(_) | MavMessage::HEARTBEAT(_) => {
            Effects::counted(Count::Foreign)
        }
        _ => unsupported(id, msg),
    }
}

/// What the autopilot tells us that the journal should show: a COMMAND_ACK refusing one of
/// our commands (arm, mode, stream rate), with the stack's result, and a STATUSTEXT of
/// WARNING or worse (PX4's "Arming denied: ...", ArduPilot's "PreArm: ..." come as CRITICAL).
pub(super) fn autopilot_says(msg: &MavMessage) -> Effects {
    let warn = match msg {
        MavMessage::COMMAND_ACK(a)
            if matches!(
                a.command,
                MavCmd::MAV_CMD_DO_SET_MODE
                    | MavCmd::MAV_CMD_COMPONENT_ARM_DISARM
                    | MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL
            ) && !matches!(
                a.result,
                MavResult::MAV_RESULT_ACCEPTED | MavResult::MAV_RESULT_IN_PROGRESS
            ) =>
        {
            Some(format!(
                "autopilot answered {:?} with {:?}",
                a.command, a.result
            ))
        }
        MavMessage::STATUSTEXT(t)
            if (t.severity as u32) <= MavSeverity::MAV_SEVERITY_WARNING as u32 =>
        {
            let text = String::from_utf8_lossy(t.text.as_ref());
            Some(format!("autopilot says: {}", text.trim_end_matches('\0')))
        }
        _ => None,
    };
    Effects {
        warn,
        ..Effects::default()
    }
}

/// A position for `slot`, if every number is finite and plausible.
pub(super) fn position(slot: Slot, p: &LOCAL_POSITION_NED_DATA) -> Effects {
    let state = State {
        pos: Vec3::new(f64::from(p.x), f64::from(p.y), -f64::from(p.z)),
        vel: Vec3::new(f64::from(p.vx), f64::from(p.vy), -f64::from(p.vz)),
    };
    if state.is_finite() && state.pos.norm() <= MAX_POS && state.vel.norm() <= MAX_SPEED {
        Effects {
            report: Some((slot, Report::Position(state))),
            ..Effects::default()
        }
    } else {
        Effects::counted(Count::BadTelemetry)
    }
}

/// A global position for `slot`, if it is on the Earth (a 0, 0 fix means none yet).
pub(super) fn global(slot: Slot, g: &GLOBAL_POSITION_INT_DATA) -> Effects {
    let (lat, lon, alt) = (
        f64::from(g.lat) * 1e-7,
        f64::from(g.lon) * 1e-7,
        f64::from(g.alt) * 1e-3,
    );
    let none = g.lat == 0 && g.lon == 0;
    if lat.abs() <= 89.0 && lon.abs() <= 180.0 && alt.abs() <= 20_000.0 && !none {
        Effects {
            report: Some((slot, Report::Global { lat, lon, alt })),
            ..Effects::default()
        }
    } else {
        Effects::counted(Count::BadTelemetry)
    }
}

/// A position on the Earth (degrees × 1e7, millimetres AMSL) as `report`, if it is on the
/// Earth and not the 0, 0 of "none yet".
pub(super) fn located(
    slot: Slot,
    lat: i32,
    lon: i32,
    alt_mm: i32,
    report: fn(GeoPoint) -> Report,
) -> Effects {
    let p = GeoPoint {
        lat: f64::from(lat) * 1e-7,
        lon: f64::from(lon) * 1e-7,
        alt: f64::from(alt_mm) * 1e-3,
    };
    let none = lat == 0 && lon == 0;
    if p.is_valid() && p.lat.abs() <= 89.0 && p.alt.abs() <= 20_000.0 && !none {
        Effects {
            report: Some((slot, report(p))),
            ..Effects::default()
        }
    } else {
        Effects::counted(Count::BadTelemetry)
    }
}

/// HEARTBEAT's armed flag and custom mode.
pub(super) fn heartbeat(hb: &mavlink::dialects::ardupilotmega::HEARTBEAT_DATA) -> Report {
    Report::Heartbeat {
        armed: hb
            .base_mode
            .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED),
        custom_mode: hb.custom_mode,
        mav_type: hb.mavtype,
        autopilot: hb.autopilot,
    }
}

#[cfg(test)]
mod fence_tests;
#[cfg(test)]
mod global_tests;
#[cfg(test)]
mod tests;
