//! A surveil mission's messages, pure: fleet telemetry into its slots, and targets from
//! `MAV_CMD_DO_SET_ROI_LOCATION` / `MAV_CMD_DO_SET_ROI_NONE`, checked and answered.

use mavlink::MavHeader;
use mavlink::dialects::ardupilotmega::{MavCmd, MavMessage, MavResult, MavSeverity};
use skylane_model::geo::GeoPoint;

use super::admission::for_us;
use super::commands::target_verdict;
use super::effects::{Context, Count, Effects, Reply, Report, Slot};
use super::place::{self, Place, Unplaceable};
use super::reports::{
    ardupilot_wind, attitude, autopilot_says, extended, global, heartbeat, located, position,
    wind_cov,
};
use crate::daemon::anchor::Anchor;
use crate::daemon::surveil::TargetFix;

/// One message of a surveil mission: fleet telemetry into its slot, target commands checked
/// and answered, goals refused.
pub(super) fn surveil_message(ctx: &Context<'_>, h: &MavHeader, msg: &MavMessage) -> Effects {
    let id = &ctx.config.mavlink;
    let slot = u8::try_from(h.system_id)
        .ok()
        .and_then(|s| ctx.fleet.index_of(s))
        .filter(|_| h.component_id == id.autopilot_component)
        .map(Slot::Vehicle);
    let counted = |count| Effects {
        count: Some(count),
        ..Effects::default()
    };
    match msg {
        MavMessage::LOCAL_POSITION_NED(p) => match slot {
            Some(s) => position(s, p),
            None => counted(Count::Foreign),
        },
        MavMessage::GLOBAL_POSITION_INT(g) => match slot {
            Some(s) => global(s, g),
            None => counted(Count::Foreign),
        },
        MavMessage::GPS_GLOBAL_ORIGIN(o) => match slot {
            Some(s) => located(s, o.latitude, o.longitude, o.altitude, Report::Origin),
            None => counted(Count::Foreign),
        },
        MavMessage::HOME_POSITION(o) => match slot {
            Some(s) => located(s, o.latitude, o.longitude, o.altitude, Report::Home),
            None => counted(Count::Foreign),
        },
        MavMessage::ATTITUDE(a) => match slot {
            Some(s) => attitude(s, a),
            None => counted(Count::Foreign),
        },
        MavMessage::HEARTBEAT(hb) => match slot {
            Some(s) => Effects {
                report: Some((s, heartbeat(hb))),
                ..Effects::default()
            },
            None => counted(Count::Foreign),
        },
        MavMessage::WIND_COV(w) => match slot {
            Some(s) => wind_cov(s, w),
            None => counted(Count::Foreign),
        },
        MavMessage::WIND(w) => match slot {
            Some(s) => ardupilot_wind(s, w),
            None => counted(Count::Foreign),
        },
        MavMessage::EXTENDED_SYS_STATE(e) => Effects {
            report: slot.map(|s| (s, extended(e))),
            ..Effects::default()
        },
        MavMessage::COMMAND_INT(c) if for_us(id, c.target_system, c.target_component) => {
            let place = place::from_int(c.frame, c.x, c.y, c.z);
            answer_target(ctx, msg, c.command, place)
        }
        MavMessage::COMMAND_LONG(c) if for_us(id, c.target_system, c.target_component) => {
            let place = place::from_long(c.param5, c.param6, c.param7);
            answer_target(ctx, msg, c.command, Ok(place))
        }
        _ if slot.is_some() => autopilot_says(id, msg, false, h.system_id),
        _ => Effects::default(),
    }
}

/// A target's (north, east) in world coordinates. Its height does not matter, so a height
/// above an unknown home is taken as none. A local target is in the first fleet vehicle's
/// local frame; a global one goes through the world's origin (or that vehicle's EKF origin).
fn target_xy(
    ctx: &Context<'_>,
    place: Result<Place, Unplaceable>,
) -> Result<[f64; 2], Unplaceable> {
    let place = match place? {
        Place::AboveHome { lat, lon, .. } => Place::Global(GeoPoint { lat, lon, alt: 0.0 }),
        p => p,
    };
    let v = ctx.fleet.vehicles().first();
    let anchor = v.map_or_else(|| Anchor::new(ctx.world.origin), |v| v.anchor);
    place::to_world(place, &anchor, None)
        .map(|w| [w.x, w.y])
        .map_err(|why| {
            (
                MavResult::MAV_RESULT_DENIED,
                format!("target refused: {why}"),
            )
        })
}

/// A target command checked and answered: ACCEPTED (and the fleet turns to the new target,
/// moving at `surveil.target_velocity` from now), DENIED or UNSUPPORTED. Other commands are
/// not ours to answer.
fn answer_target(
    ctx: &Context<'_>,
    msg: &MavMessage,
    command: MavCmd,
    place: Result<Place, Unplaceable>,
) -> Effects {
    if !matches!(
        command,
        MavCmd::MAV_CMD_DO_SET_ROI_LOCATION
            | MavCmd::MAV_CMD_DO_SET_ROI_NONE
            | MavCmd::MAV_CMD_NAV_WAYPOINT
            | MavCmd::MAV_CMD_DO_REPOSITION
    ) {
        return super::goals::unsupported(&ctx.config.mavlink, msg);
    }
    let xy = match command {
        MavCmd::MAV_CMD_DO_SET_ROI_LOCATION => target_xy(ctx, place),
        _ => Ok([0.0; 2]),
    };
    match target_verdict(command, xy) {
        Ok(fix) => {
            let fix = fix.map(|pos| TargetFix {
                pos,
                vel: ctx.config.surveil.target_velocity,
                at: ctx.now,
            });
            let text = match fix {
                Some(f) => format!("New surveil target {:.0},{:.0}", f.pos[0], f.pos[1]),
                None => "Surveil target cleared, vehicles loiter".into(),
            };
            Effects {
                count: Some(Count::GoalsAccepted),
                target: Some(fix),
                replies: vec![
                    Reply::Ack(command, MavResult::MAV_RESULT_ACCEPTED),
                    Reply::Text(MavSeverity::MAV_SEVERITY_INFO, text),
                ],
                ..Effects::default()
            }
        }
        Err((result, why)) => Effects::refusal(Some(Count::GoalsDenied), command, result, &why),
    }
}
