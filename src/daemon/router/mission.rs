//! The autopilot's answers to our mission download, pure (`mission.source: autopilot` only):
//! MISSION_COUNT, MISSION_ITEM_INT and a refusing MISSION_ACK of `mission_type` MISSION
//! addressed to us (not its answers to a ground station), and MISSION_CURRENT, as
//! [`MissionNews`] for the mission task. Taken before the goal paths, so the autopilot's
//! items are never answered as a ground station's guided goals.

use mavlink::dialects::ardupilotmega::{
    MISSION_ITEM_INT_DATA, MavMessage, MavMissionResult, MavMissionType,
};

use super::admission::{admit, for_us_only};
use super::effects::{Context, Effects};
use crate::config::{MavlinkConfig, MissionSource};
use crate::daemon::autopilot_mission::MissionNews;
use crate::daemon::link::RawMissionItem;
use crate::daemon::signing::Auth;

/// The mission news in `msg` from the autopilot, if skylane flies its mission.
pub(super) fn news(ctx: &Context<'_>, msg: &MavMessage) -> Option<MissionNews> {
    if ctx.config.mission.source != MissionSource::Autopilot {
        return None;
    }
    let id = &ctx.config.mavlink;
    let mission = MavMissionType::MAV_MISSION_TYPE_MISSION;
    let to_us = |s: u8, c: u8| for_us_only(id, s, c);
    match msg {
        MavMessage::MISSION_COUNT(m)
            if m.mission_type == mission && to_us(m.target_system, m.target_component) =>
        {
            Some(MissionNews::Count(m.count, m.opaque_id))
        }
        MavMessage::MISSION_ITEM_INT(m)
            if m.mission_type == mission && to_us(m.target_system, m.target_component) =>
        {
            Some(MissionNews::Item(raw(m)))
        }
        MavMessage::MISSION_ACK(m)
            if m.mission_type == mission
                && m.mavtype != MavMissionResult::MAV_MISSION_ACCEPTED
                && to_us(m.target_system, m.target_component) =>
        {
            Some(MissionNews::Refused)
        }
        MavMessage::MISSION_CURRENT(m) => Some(MissionNews::Current {
            seq: m.seq,
            total: m.total,
            id: m.mission_id,
        }),
        _ => None,
    }
}

/// A decoded MISSION_ITEM_INT's numbers.
fn raw(m: &MISSION_ITEM_INT_DATA) -> RawMissionItem {
    RawMissionItem {
        params: [m.param1, m.param2, m.param3, m.param4],
        x: m.x,
        y: m.y,
        z: m.z,
        seq: m.seq,
        command: m.command as u16,
        target_system: m.target_system,
        target_component: m.target_component,
        frame: m.frame as u8,
        mission_type: m.mission_type as u8,
    }
}

/// A mission item the dialect could not decode (a command it does not know), from the
/// autopilot to us in our mission download: its numbers as mission news, so the mission task
/// reads it (and refuses the mission by its number). `None` for any other such item.
pub(super) fn raw_item(
    ctx: &Context<'_>,
    system: u32,
    component: u8,
    item: &RawMissionItem,
    auth: Auth,
) -> Option<Effects> {
    let id: &MavlinkConfig = &ctx.config.mavlink;
    let from_autopilot =
        system == u32::from(id.autopilot_system) && component == id.autopilot_component;
    let mission = MavMissionType::MAV_MISSION_TYPE_MISSION as u8;
    let ours = for_us_only(id, item.target_system, item.target_component);
    if ctx.config.mission.source != MissionSource::Autopilot
        || !(from_autopilot && ours && item.mission_type == mission)
    {
        return None;
    }
    admit(id.signing.as_ref(), true, auth).ok()?;
    Some(Effects {
        mission: Some(MissionNews::Item(*item)),
        ..Effects::default()
    })
}
