//! The goal answers, pure: a goal command or guided mission item placed, checked against the
//! fence and the world, and answered (COMMAND_ACK or MISSION_ACK, with a STATUSTEXT); the
//! autopilot's fence-download answers told apart from a ground station's; any other command to
//! our component answered UNSUPPORTED.

use mavlink::dialects::ardupilotmega::{
    MISSION_ITEM_INT_DATA, MavCmd, MavMessage, MavMissionResult, MavMissionType, MavParamType,
    MavResult, MavSeverity, MavSysStatusSensor,
};

use super::admission::{admit, for_us, for_us_only};
use super::commands::goal_verdict;
use super::effects::{Context, Count, Effects, Reply};
use super::place::{self, Place, Unplaceable};
use crate::config::MavlinkConfig;
use crate::control::dialect::Stack;
use crate::daemon::fence::{FenceItem, FenceNews};
use crate::daemon::link::RawMissionItem;
use crate::daemon::signing::Auth;
use crate::geometry::Vec3;

/// A goal command for us: DO_REPOSITION, which the autopilot would act on too, only to our
/// component; NAV_WAYPOINT (no autopilot takes it as a command) to ours or to every one.
pub(super) fn goal_for_us(id: &MavlinkConfig, cmd: MavCmd, system: u8, component: u8) -> bool {
    match cmd {
        MavCmd::MAV_CMD_DO_REPOSITION => for_us_only(id, system, component),
        _ => for_us(id, system, component),
    }
}

/// The autopilot's answers to our geofence download (mission type FENCE, addressed to us:
/// not its answers to a ground station), MISSION_CURRENT's fence id, its parameter values
/// (read as `stack` encodes them; none before the stack is known), and what it publishes of
/// its run-time fence switch (SYS_STATUS's geofence `enabled` bit, FENCE_STATUS).
pub(super) fn fence_news(
    id: &MavlinkConfig,
    msg: &MavMessage,
    stack: Option<Stack>,
) -> Option<FenceNews> {
    let fence = MavMissionType::MAV_MISSION_TYPE_FENCE;
    let to_us = |s: u8, c: u8| for_us_only(id, s, c);
    match msg {
        MavMessage::MISSION_COUNT(m)
            if m.mission_type == fence && to_us(m.target_system, m.target_component) =>
        {
            Some(FenceNews::Count(m.count, m.opaque_id))
        }
        MavMessage::MISSION_ITEM_INT(m)
            if m.mission_type == fence && to_us(m.target_system, m.target_component) =>
        {
            Some(FenceNews::Item(
                m.seq,
                FenceItem {
                    command: m.command as u16,
                    frame: m.frame as u8,
                    param1: m.param1,
                    x: m.x,
                    y: m.y,
                    z: m.z,
                },
            ))
        }
        MavMessage::MISSION_ACK(m)
            if m.mission_type == fence
                && m.mavtype != MavMissionResult::MAV_MISSION_ACCEPTED
                && to_us(m.target_system, m.target_component) =>
        {
            Some(FenceNews::Refused)
        }
        MavMessage::MISSION_CURRENT(m) => Some(FenceNews::Current(m.fence_id)),
        MavMessage::SYS_STATUS(m) => Some(FenceNews::SysStatus(
            m.onboard_control_sensors_enabled
                .contains(MavSysStatusSensor::MAV_SYS_STATUS_GEOFENCE),
        )),
        MavMessage::FENCE_STATUS(_) => Some(FenceNews::FenceStatus),
        MavMessage::PARAM_VALUE(m) => {
            let value = param_number(m.param_value, m.param_type, stack?)?;
            Some(FenceNews::Param(m.param_id.into(), value))
        }
        _ => None,
    }
}

/// A fence item the dialect could not decode (a command or frame it does not know, e.g.
/// ArduPilot's home circle 5005), from the autopilot to us in our fence download: its numbers
/// as fence news, so the fence task reads it or says it cannot, and holds. `None` for any
/// other such item (from someone else, another mission type, refused by the signing policy):
/// the caller counts it as a bad frame, as before.
pub(super) fn raw_fence_item(
    ctx: &Context<'_>,
    system: u32,
    component: u8,
    item: &RawMissionItem,
    auth: Auth,
) -> Option<Effects> {
    let id = &ctx.config.mavlink;
    let from_autopilot =
        system == u32::from(id.autopilot_system) && component == id.autopilot_component;
    let fence = MavMissionType::MAV_MISSION_TYPE_FENCE as u8;
    let ours = for_us_only(id, item.target_system, item.target_component);
    if !(from_autopilot && ours && item.mission_type == fence) {
        return None;
    }
    admit(id.signing.as_ref(), true, auth).ok()?;
    Some(Effects {
        fence: Some(FenceNews::Item(
            item.seq,
            FenceItem {
                command: item.command,
                frame: item.frame,
                param1: item.params[0],
                x: item.x,
                y: item.y,
                z: item.z,
            },
        )),
        ..Effects::default()
    })
}

/// A PARAM_VALUE's number: a float as sent; an integer as `stack` packs it, PX4 its bytes in the
/// float's (`MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE`), ArduPilot cast to float
/// (`..._PARAM_ENCODE_C_CAST`). `None` if not finite.
fn param_number(value: f32, ty: MavParamType, stack: Stack) -> Option<f64> {
    use MavParamType::*;
    let bits = value.to_bits();
    let n = match (stack, ty) {
        (_, MAV_PARAM_TYPE_REAL32 | MAV_PARAM_TYPE_REAL64) | (Stack::ArduPilot, _) => {
            f64::from(value)
        }
        (Stack::Px4, MAV_PARAM_TYPE_UINT8) => f64::from(bits as u8),
        (Stack::Px4, MAV_PARAM_TYPE_INT8) => f64::from(bits as u8 as i8),
        (Stack::Px4, MAV_PARAM_TYPE_UINT16) => f64::from(bits as u16),
        (Stack::Px4, MAV_PARAM_TYPE_INT16) => f64::from(bits as u16 as i16),
        (Stack::Px4, MAV_PARAM_TYPE_UINT32) => f64::from(bits),
        (Stack::Px4, _) => f64::from(bits as i32),
    };
    n.is_finite().then_some(n)
}

/// Any other command addressed to our component (not broadcast): UNSUPPORTED, since the
/// command protocol asks for an answer.
pub(super) fn unsupported(id: &MavlinkConfig, msg: &MavMessage) -> Effects {
    let (command, system, component) = match msg {
        MavMessage::COMMAND_INT(c) => (c.command, c.target_system, c.target_component),
        MavMessage::COMMAND_LONG(c) => (c.command, c.target_system, c.target_component),
        _ => return Effects::default(),
    };
    if system != id.autopilot_system || component != id.component {
        return Effects::default();
    }
    Effects {
        replies: vec![Reply::Ack(command, MavResult::MAV_RESULT_UNSUPPORTED)],
        ..Effects::default()
    }
}

/// A goal's place turned into an accepted world point, or the result and reason to refuse.
pub(super) fn goal(
    ctx: &Context<'_>,
    place: Result<Place, Unplaceable>,
) -> Result<Vec3, Unplaceable> {
    let denied = |why: String| (MavResult::MAV_RESULT_DENIED, format!("goal refused: {why}"));
    let (result, why) = match place {
        Ok(p) => {
            let v = ctx.vehicle;
            let w = place::to_world(p, &v.anchor, v.home).map_err(|e| denied(e.to_string()))?;
            if let Some(why) = ctx.fence.breach(&w) {
                return Err(denied(why));
            }
            return goal_verdict(w, ctx.world, ctx.goals, &ctx.config.profile())
                .map_err(|e| (MavResult::MAV_RESULT_DENIED, e.to_string()));
        }
        Err(e) => e,
    };
    Err((result, format!("goal refused: {why}")))
}

/// The effects of a goal verdict: the new goal and its announcement, or a refusal; answered
/// with `ack` (a COMMAND_ACK or a MISSION_ACK of the verdict).
fn goal_effects(verdict: Result<Vec3, Unplaceable>, ack: impl Fn(MavResult) -> Reply) -> Effects {
    match verdict {
        Ok(g) => Effects {
            count: Some(Count::GoalsAccepted),
            goal: Some(g),
            replies: vec![
                ack(MavResult::MAV_RESULT_ACCEPTED),
                Reply::Text(
                    MavSeverity::MAV_SEVERITY_INFO,
                    format!("New goal {:.0},{:.0},{:.0}", g.x, g.y, g.z),
                ),
            ],
            ..Effects::default()
        },
        Err((result, why)) => Effects {
            count: Some(Count::GoalsDenied),
            replies: vec![
                ack(result),
                Reply::Text(MavSeverity::MAV_SEVERITY_WARNING, why),
            ],
            ..Effects::default()
        },
    }
}

/// A goal command answered with COMMAND_ACK.
pub(super) fn command_answer(cmd: MavCmd, verdict: Result<Vec3, Unplaceable>) -> Effects {
    goal_effects(verdict, |r| Reply::Ack(cmd, r))
}

/// A MISSION_ITEM_INT to us: with `current = 2` a guided "fly here" (NAV_WAYPOINT) goal,
/// answered with MISSION_ACK as ArduPilot and QGroundControl do; otherwise refused (skylane
/// holds no mission).
pub(super) fn guided_item(ctx: &Context<'_>, m: &MISSION_ITEM_INT_DATA) -> Effects {
    if m.mission_type != MavMissionType::MAV_MISSION_TYPE_MISSION {
        return mission_refusal(
            MavMissionResult::MAV_MISSION_UNSUPPORTED,
            "no fence or rally",
        );
    }
    if m.current != 2 || m.command != MavCmd::MAV_CMD_NAV_WAYPOINT {
        let why = "skylane takes only a guided NAV_WAYPOINT (MISSION_ITEM_INT current = 2)";
        return mission_refusal(MavMissionResult::MAV_MISSION_UNSUPPORTED, why);
    }
    let verdict = goal(ctx, place::from_int(m.frame, m.x, m.y, m.z));
    goal_effects(verdict, |r| {
        Reply::MissionAck(match r {
            MavResult::MAV_RESULT_ACCEPTED => MavMissionResult::MAV_MISSION_ACCEPTED,
            MavResult::MAV_RESULT_COMMAND_UNSUPPORTED_MAV_FRAME => {
                MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME
            }
            _ => MavMissionResult::MAV_MISSION_DENIED,
        })
    })
}

/// A MISSION_ACK refusal with the reason as a warning.
pub(super) fn mission_refusal(result: MavMissionResult, why: &str) -> Effects {
    Effects {
        replies: vec![
            Reply::MissionAck(result),
            Reply::Text(MavSeverity::MAV_SEVERITY_WARNING, why.into()),
        ],
        ..Effects::default()
    }
}
