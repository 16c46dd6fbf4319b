//! The routing decision for one received message, pure: a function of the message, its
//! header and signature verdict, the time and the daemon's state (config, world, fleet), and
//! its result is a list of [`Effects`] (telemetry to store, a new goal or target, ACKs and
//! STATUSTEXTs, a counter), which the receive task carries out. Every command path is tested
//! here without sockets. The top of the router's module graph: it imports the goal and
//! surveil answers, which import only [`super::effects`], [`super::reports`] and the leaves.

use mavlink::MavHeader;
use mavlink::dialects::ardupilotmega::{
    COMMAND_INT_DATA, COMMAND_LONG_DATA, MavMessage, MavMissionResult, MavResult,
};

use super::admission::{
    admit, for_us, for_us_only, is_mission_reply, is_telemetry, refused_commander, refused_item,
};
use super::commands::{is_goal, is_roi};
use super::effects::{Context, Count, Effects, Report, Slot};
use super::goals::{
    command_answer, fence_news, goal, goal_for_us, guided_item, mission_refusal, unsupported,
};
use super::mission;
use super::place;
use super::reports::{
    ardupilot_wind, attitude, autopilot_says, extended, global, has_horizontal_position, heartbeat,
    horizontal_sigma, located, position, wind_cov,
};
use super::surveil::surveil_message;
use crate::config::MissionKind;
use crate::control::dialect::stack_of;
use crate::daemon::signing::Auth;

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
    // The autopilot's items in our own mission download are not a ground station's goals.
    let our_download = from_autopilot && mission::news(ctx, msg).is_some();
    let mut fx = if refused_item(&cfg.mavlink, h.system_id, msg) && !our_download {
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
        MavMessage::EXTENDED_SYS_STATE(e) if from_autopilot => Effects {
            report: Some((Slot::Autopilot, extended(e))),
            ..Effects::default()
        },
        MavMessage::WIND_COV(w) if from_autopilot => wind_cov(Slot::Autopilot, w),
        MavMessage::ATTITUDE(a) if from_autopilot => attitude(Slot::Autopilot, a),
        MavMessage::ODOMETRY(o) if from_autopilot => Effects {
            report: Some((
                Slot::Autopilot,
                Report::Odometry {
                    resets: o.reset_counter,
                    horizontal_sigma: horizontal_sigma(&o.pose_covariance),
                },
            )),
            ..Effects::default()
        },
        MavMessage::WIND(w) if from_autopilot => ardupilot_wind(Slot::Autopilot, w),
        MavMessage::EKF_STATUS_REPORT(e) if from_autopilot => Effects {
            report: Some((
                Slot::Autopilot,
                Report::EkfStatus {
                    horizontal_position: has_horizontal_position(e.flags),
                },
            )),
            ..Effects::default()
        },
        // Before the goal paths: the autopilot's answers to our downloads are not goals.
        _ if from_autopilot
            && (fence_news(id, msg, stack).is_some() || mission::news(ctx, msg).is_some()) =>
        {
            Effects {
                fence: fence_news(id, msg, stack),
                mission: mission::news(ctx, msg),
                ..Effects::default()
            }
        }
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
        _ if from_autopilot => autopilot_says(id, msg, true, h.system_id),
        MavMessage::LOCAL_POSITION_NED(_) | MavMessage::HEARTBEAT(_) => {
            Effects::counted(Count::Foreign)
        }
        _ => unsupported(id, msg),
    }
}

#[cfg(test)]
mod ack_tests;
#[cfg(test)]
mod attitude_tests;
#[cfg(test)]
mod fence_tests;
#[cfg(test)]
mod global_tests;
#[cfg(test)]
mod mission_tests;
#[cfg(test)]
mod tests;
