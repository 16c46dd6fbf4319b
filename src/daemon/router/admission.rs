//! Who may talk to us, pure: the signing policy (valid and fresh, or unsigned telemetry by
//! policy) and the ground-station allowlist for commands.

use mavlink::dialects::ardupilotmega::{MavCmd, MavMessage};

use super::effects::Count;
use crate::config::{MavlinkConfig, SigningConfig};
use crate::daemon::signing::Auth;

/// Reports from a vehicle: with `accept_unsigned_telemetry` these may come unsigned. Anything
/// else (commands, SET_MODE, mission items, setpoints, parameters) must be signed.
pub fn is_telemetry(msg: &MavMessage) -> bool {
    matches!(
        msg,
        MavMessage::MISSION_CURRENT(_)
            | MavMessage::HEARTBEAT(_)
            | MavMessage::LOCAL_POSITION_NED(_)
            | MavMessage::ATTITUDE(_)
            | MavMessage::GLOBAL_POSITION_INT(_)
            | MavMessage::SYS_STATUS(_)
            | MavMessage::FENCE_STATUS(_)
            | MavMessage::EXTENDED_SYS_STATE(_)
            | MavMessage::WIND_COV(_)
            | MavMessage::ODOMETRY(_)
            | MavMessage::WIND(_)
            | MavMessage::HOME_POSITION(_)
            | MavMessage::GPS_GLOBAL_ORIGIN(_)
            | MavMessage::AUTOPILOT_VERSION(_)
            | MavMessage::STATUSTEXT(_)
            | MavMessage::COMMAND_ACK(_)
    )
}

/// The autopilot's answers in a mission transfer we started (the geofence download) and to our
/// parameter reads: its reports, like telemetry, not commands.
pub fn is_mission_reply(msg: &MavMessage) -> bool {
    matches!(
        msg,
        MavMessage::MISSION_COUNT(_)
            | MavMessage::MISSION_ITEM_INT(_)
            | MavMessage::MISSION_ACK(_)
            | MavMessage::PARAM_VALUE(_)
    )
}

/// The signing policy (`telemetry`: the frame is a report, [`is_telemetry`] or the autopilot's
/// [`is_mission_reply`]): with signing off (`None`) everything passes; with it on a frame passes
/// if its signature is valid and fresh, or it is unsigned telemetry and the policy takes that.
/// A refusal names the counter it goes to.
pub fn admit(policy: Option<&SigningConfig>, telemetry: bool, auth: Auth) -> Result<(), Count> {
    let Some(policy) = policy else {
        return Ok(());
    };
    match auth {
        Auth::Valid => Ok(()),
        Auth::Unsigned if policy.accept_unsigned_telemetry && telemetry => Ok(()),
        Auth::Unsigned => Err(Count::UnsignedRefused),
        Auth::BadSignature => Err(Count::BadSignatures),
        Auth::Replayed => Err(Count::Replayed),
    }
}

/// A command we would act on (a goal, a target) or a mode/arm command to our component, from
/// a system not in `mavlink.gcs_systems`: the command, to be DENIED.
pub fn refused_commander(ids: &MavlinkConfig, system: u32, msg: &MavMessage) -> Option<MavCmd> {
    let (command, target, component) = match msg {
        MavMessage::COMMAND_INT(c) => (c.command, c.target_system, c.target_component),
        MavMessage::COMMAND_LONG(c) => (c.command, c.target_system, c.target_component),
        _ => return None,
    };
    let guarded = match command {
        MavCmd::MAV_CMD_NAV_WAYPOINT
        | MavCmd::MAV_CMD_DO_REPOSITION
        | MavCmd::MAV_CMD_DO_SET_ROI_LOCATION
        | MavCmd::MAV_CMD_DO_SET_ROI_NONE => for_us(ids, target, component),
        // Sent to the autopilot (or broadcast) they are the autopilot's to answer.
        MavCmd::MAV_CMD_COMPONENT_ARM_DISARM | MavCmd::MAV_CMD_DO_SET_MODE => {
            target == ids.autopilot_system && component == ids.component
        }
        _ => false,
    };
    let listed = u8::try_from(system).is_ok_and(|s| ids.gcs_systems.contains(&s));
    (guarded && !listed).then_some(command)
}

/// A guided MISSION_ITEM_INT (a mission's, not the autopilot's fence answers) to our
/// component from a system not in `mavlink.gcs_systems`.
pub fn refused_item(ids: &MavlinkConfig, system: u32, msg: &MavMessage) -> bool {
    let MavMessage::MISSION_ITEM_INT(m) = msg else {
        return false;
    };
    if m.mission_type != mavlink::dialects::ardupilotmega::MavMissionType::MAV_MISSION_TYPE_MISSION
    {
        return false;
    }
    let listed = u8::try_from(system).is_ok_and(|s| ids.gcs_systems.contains(&s));
    for_us_only(ids, m.target_system, m.target_component) && !listed
}

/// Addressed to our component alone (not broadcast): what a goal the autopilot would also act
/// on (DO_REPOSITION, a guided mission item) must be, so that only one of us flies it.
pub fn for_us_only(ids: &MavlinkConfig, system: u8, component: u8) -> bool {
    system == ids.autopilot_system && component == ids.component
}

/// Addressed to us: our system id and our component (or every component).
pub fn for_us(ids: &MavlinkConfig, system: u8, component: u8) -> bool {
    system == ids.autopilot_system && (component == ids.component || component == 0)
}
