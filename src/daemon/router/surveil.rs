//! A surveil mission's messages: fleet telemetry into its slots, and targets from
//! `MAV_CMD_DO_SET_ROI_LOCATION` / `MAV_CMD_DO_SET_ROI_NONE`, checked and answered.

use std::net::SocketAddr;
use std::sync::atomic::Ordering;

use mavlink::dialects::common::{
    MavCmd, MavFrame, MavMessage, MavModeFlag, MavResult, MavSeverity,
};
use tokio::sync::{mpsc, watch};

use super::{MAX_ROLL, checked_state, for_us, refuse};
use crate::config::MAX_TARGET;
use crate::daemon::surveil::{FleetTelemetry, TargetFix};
use crate::daemon::{Dest, Outgoing, Shared, messages};

/// One message of a surveil mission: fleet telemetry into its slot, target commands checked
/// and answered, goals refused.
#[allow(clippy::too_many_arguments)]
pub(super) async fn surveil_message(
    shared: &Shared,
    index: usize,
    from: SocketAddr,
    h: mavlink::MavHeader,
    msg: MavMessage,
    fleet: &watch::Sender<FleetTelemetry>,
    target: &watch::Sender<Option<TargetFix>>,
    out: &mpsc::Sender<Outgoing>,
) {
    let id = &shared.config.mavlink;
    let slot = u8::try_from(h.system_id)
        .ok()
        .and_then(|s| fleet.borrow().index_of(s))
        .filter(|_| h.component_id == id.autopilot_component);
    let sender = (index, from);
    match msg {
        MavMessage::LOCAL_POSITION_NED(p) => {
            let Some(i) = slot else {
                shared.counters.foreign.fetch_add(1, Ordering::Relaxed);
                return;
            };
            let Some(state) = checked_state(&p) else {
                shared
                    .counters
                    .bad_telemetry
                    .fetch_add(1, Ordering::Relaxed);
                return;
            };
            if let Ok(mut v) = shared.vehicles.lock() {
                if let Some(a) = v.get_mut(i) {
                    *a = Some(sender);
                }
            }
            shared.notify.ready();
            fleet.send_modify(|f| {
                if let Some(v) = f.get_mut(i) {
                    v.state = state;
                    v.at = Some(shared.now());
                }
            });
        }
        MavMessage::ATTITUDE(a) => {
            let Some(i) = slot else {
                shared.counters.foreign.fetch_add(1, Ordering::Relaxed);
                return;
            };
            let (roll, yaw) = (f64::from(a.roll), f64::from(a.yaw));
            if !(roll.is_finite() && yaw.is_finite() && roll.abs() <= MAX_ROLL)
                || yaw.abs() > 2.0 * std::f64::consts::PI
            {
                shared
                    .counters
                    .bad_telemetry
                    .fetch_add(1, Ordering::Relaxed);
                return;
            }
            fleet.send_modify(|f| {
                if let Some(v) = f.get_mut(i) {
                    v.roll = roll;
                    v.yaw = yaw;
                    v.attitude_at = Some(shared.now());
                }
            });
        }
        MavMessage::HEARTBEAT(hb) => {
            let Some(i) = slot else {
                shared.counters.foreign.fetch_add(1, Ordering::Relaxed);
                return;
            };
            fleet.send_modify(|f| {
                if let Some(v) = f.get_mut(i) {
                    v.armed = hb
                        .base_mode
                        .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED);
                    v.custom_mode = hb.custom_mode;
                }
            });
        }
        MavMessage::COMMAND_INT(c) if for_us(shared, c.target_system, c.target_component) => {
            let p = [f64::from(c.x) * 1e-4, f64::from(c.y) * 1e-4];
            let frame = (c.frame == MavFrame::MAV_FRAME_LOCAL_NED).then_some(p);
            answer_target(shared, c.command, frame, target, out, sender).await;
        }
        MavMessage::COMMAND_LONG(c) if for_us(shared, c.target_system, c.target_component) => {
            // COMMAND_LONG has no frame: params 5-6 are taken as local metres (north, east).
            let p = [f64::from(c.param5), f64::from(c.param6)];
            answer_target(shared, c.command, Some(p), target, out, sender).await;
        }
        _ => {}
    }
}

/// The verdict on a surveil command: the new target (`Some(None)` clears it) or the result
/// and the reason to refuse it.
pub(super) fn target_verdict(
    command: MavCmd,
    local: Option<[f64; 2]>,
) -> Result<Option<[f64; 2]>, (MavResult, String)> {
    match command {
        MavCmd::MAV_CMD_DO_SET_ROI_NONE => Ok(None),
        MavCmd::MAV_CMD_DO_SET_ROI_LOCATION => {
            let Some(p) = local else {
                return Err((
                    MavResult::MAV_RESULT_UNSUPPORTED,
                    "target refused: only MAV_FRAME_LOCAL_NED is supported".into(),
                ));
            };
            if !p.iter().all(|c| c.is_finite() && c.abs() <= MAX_TARGET) {
                return Err((
                    MavResult::MAV_RESULT_DENIED,
                    format!("target refused: {:?} not within ±{MAX_TARGET} m", p),
                ));
            }
            Ok(Some(p))
        }
        MavCmd::MAV_CMD_NAV_WAYPOINT => Err((
            MavResult::MAV_RESULT_UNSUPPORTED,
            "goal refused: a surveil mission takes ROI targets".into(),
        )),
        _ => Err((MavResult::MAV_RESULT_UNSUPPORTED, String::new())),
    }
}

/// Checks a target command from a GCS and answers it: ACCEPTED (and the fleet turns to the
/// new target, moving at `surveil.target_velocity` from now), DENIED or UNSUPPORTED.
pub(super) async fn answer_target(
    shared: &Shared,
    command: MavCmd,
    local: Option<[f64; 2]>,
    target: &watch::Sender<Option<TargetFix>>,
    out: &mpsc::Sender<Outgoing>,
    sender: (usize, SocketAddr),
) {
    if !matches!(
        command,
        MavCmd::MAV_CMD_DO_SET_ROI_LOCATION
            | MavCmd::MAV_CMD_DO_SET_ROI_NONE
            | MavCmd::MAV_CMD_NAV_WAYPOINT
    ) {
        return;
    }
    match target_verdict(command, local) {
        Ok(fix) => {
            shared
                .counters
                .goals_accepted
                .fetch_add(1, Ordering::Relaxed);
            let fix = fix.map(|pos| TargetFix {
                pos,
                vel: shared.config.surveil.target_velocity,
                at: shared.now(),
            });
            target.send_replace(fix);
            let _ = out
                .send(Outgoing {
                    dest: Dest::Peer(sender.0, sender.1),
                    msg: messages::ack(command, MavResult::MAV_RESULT_ACCEPTED),
                })
                .await;
            let text = match fix {
                Some(f) => format!("New surveil target {:.0},{:.0}", f.pos[0], f.pos[1]),
                None => "Surveil target cleared, vehicles loiter".into(),
            };
            let _ = out
                .send(Outgoing {
                    dest: Dest::All,
                    msg: messages::statustext(MavSeverity::MAV_SEVERITY_INFO, &text),
                })
                .await;
        }
        Err((result, why)) => {
            shared.counters.goals_denied.fetch_add(1, Ordering::Relaxed);
            refuse(out, sender, command, result, &why).await;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roi_in_the_local_frame_is_a_target_and_anything_else_is_refused() {
        let roi = MavCmd::MAV_CMD_DO_SET_ROI_LOCATION;
        assert_eq!(
            target_verdict(roi, Some([300.0, -20.5])),
            Ok(Some([300.0, -20.5]))
        );
        assert_eq!(
            target_verdict(MavCmd::MAV_CMD_DO_SET_ROI_NONE, None),
            Ok(None)
        );
        let (r, why) = target_verdict(roi, None).unwrap_err();
        assert_eq!(r, MavResult::MAV_RESULT_UNSUPPORTED);
        assert!(why.contains("MAV_FRAME_LOCAL_NED"), "{why}");
        for bad in [[f64::NAN, 0.0], [0.0, f64::INFINITY], [2e6, 0.0]] {
            let (r, _) = target_verdict(roi, Some(bad)).unwrap_err();
            assert_eq!(r, MavResult::MAV_RESULT_DENIED, "{bad:?}");
        }
        let (r, _) = target_verdict(MavCmd::MAV_CMD_NAV_WAYPOINT, Some([0.0, 0.0])).unwrap_err();
        assert_eq!(r, MavResult::MAV_RESULT_UNSUPPORTED);
    }
}
