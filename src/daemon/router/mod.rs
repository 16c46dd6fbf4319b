//! Link receive: datagrams to messages, telemetry from the configured autopilot into the
//! `watch`, goals from a GCS (COMMAND_INT/LONG `MAV_CMD_NAV_WAYPOINT` in the local frame)
//! checked and answered. A surveil mission instead takes telemetry from every fleet system id
//! (LOCAL_POSITION_NED, ATTITUDE, HEARTBEAT) into the fleet's `watch`, and targets from
//! `MAV_CMD_DO_SET_ROI_LOCATION` / `MAV_CMD_DO_SET_ROI_NONE`. Everything else, and everything
//! from other systems, is dropped and counted. Nothing here trusts a number it has not checked.
//! Before any of that, with `mavlink.signing` on, a frame must carry a valid, fresh signature
//! (unsigned telemetry by policy); and goals, targets and mode/arm commands to us are taken
//! only from `mavlink.gcs_systems` (others: DENIED and a STATUSTEXT).

use std::sync::Arc;
use std::sync::atomic::Ordering;

use mavlink::dialects::common::{
    COMMAND_INT_DATA, COMMAND_LONG_DATA, MavCmd, MavFrame, MavMessage, MavModeFlag, MavResult,
};
use tokio::sync::{mpsc, watch};
use tokio_util::sync::CancellationToken;

use super::signing::Auth;
use super::surveil::{FleetTelemetry, TargetFix};
use super::tasks::save_signing_streams;
use super::{Outgoing, Shared, Telemetry, link};
use crate::config::MissionKind;
use crate::geometry::Vec3;
use crate::vehicle::State;
use crate::world::World;

mod admission;
mod commands;
mod surveil;

use admission::{admitted, check_signature, for_us, is_telemetry, refused_commander};
use commands::{answer_goal, is_roi, refuse};
use surveil::surveil_message;

/// Largest plausible position magnitude (m) and speed (m/s) in telemetry.
const MAX_POS: f64 = 1.0e6;
const MAX_SPEED: f64 = 300.0;

/// Largest plausible bank or pitch in ATTITUDE, radians.
const MAX_ROLL: f64 = std::f64::consts::FRAC_PI_2;

/// The channels a receive task feeds.
pub struct Channels {
    /// Telemetry of the autopilot (goto).
    pub tel: watch::Sender<Telemetry>,
    /// Goal (goto).
    pub goal: watch::Sender<Option<Vec3>>,
    /// The world, to check goals.
    pub world: watch::Receiver<Arc<World>>,
    /// Telemetry of the fleet (surveil).
    pub fleet: watch::Sender<FleetTelemetry>,
    /// The surveillance target (surveil).
    pub target: watch::Sender<Option<TargetFix>>,
    /// Outgoing messages.
    pub out: mpsc::Sender<Outgoing>,
}

/// Receives on link `index` until cancelled.
pub async fn receive(shared: Arc<Shared>, index: usize, ch: Channels, cancel: CancellationToken) {
    let Channels {
        tel,
        goal,
        world,
        fleet,
        target,
        out,
    } = ch;
    let surveil = shared.config.mission.kind == MissionKind::Surveil;
    let mut buf = vec![0u8; 65536];
    let mut msgs = Vec::new();
    loop {
        let (n, from) = tokio::select! {
            _ = cancel.cancelled() => break,
            r = shared.links[index].socket.recv_from(&mut buf) => match r {
                Ok(x) => x,
                Err(_) => continue,
            },
        };
        shared.links[index].heard(from);
        msgs.clear();
        let d = link::decode_with(
            &buf[..n],
            |f| {
                shared.log_frame(f);
                check_signature(&shared, f)
            },
            &mut msgs,
        );
        shared
            .counters
            .bad_frames
            .fetch_add(d.mavlink1 + d.bad, Ordering::Relaxed);
        for (h, msg, auth) in msgs.drain(..) {
            if !admitted(&shared, &msg, auth) {
                continue;
            }
            if auth == Auth::Valid && !is_telemetry(&msg) {
                // Before acting on it: after a restart this frame must be a replay. (To the
                // page cache: an fsync here could stall this link's telemetry for seconds.)
                save_signing_streams(&shared, false).await;
            }
            if let Some(c) = refused_commander(&shared, h.system_id, &msg) {
                shared
                    .counters
                    .commands_refused
                    .fetch_add(1, Ordering::Relaxed);
                let why = format!("command from system {} refused", h.system_id);
                tracing::warn!("{why} ({c:?}): not in mavlink.gcs_systems");
                refuse(&out, (index, from), c, MavResult::MAV_RESULT_DENIED, &why).await;
                continue;
            }
            let id = &shared.config.mavlink;
            if surveil {
                surveil_message(&shared, index, from, h, msg, &fleet, &target, &out).await;
                continue;
            }
            let from_autopilot = h.system_id == u32::from(id.autopilot_system)
                && h.component_id == id.autopilot_component;
            match msg {
                MavMessage::LOCAL_POSITION_NED(p) if from_autopilot => {
                    let Some(state) = checked_state(&p) else {
                        shared
                            .counters
                            .bad_telemetry
                            .fetch_add(1, Ordering::Relaxed);
                        continue;
                    };
                    if let Ok(mut a) = shared.autopilot.lock() {
                        *a = Some((index, from));
                    }
                    shared.notify.ready();
                    tel.send_modify(|t| {
                        t.state = state;
                        t.at = Some(shared.now());
                    });
                }
                MavMessage::HEARTBEAT(hb) if from_autopilot => {
                    tel.send_modify(|t| {
                        t.armed = hb
                            .base_mode
                            .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED);
                        t.custom_mode = hb.custom_mode;
                    });
                }
                MavMessage::COMMAND_INT(c)
                    if c.command == MavCmd::MAV_CMD_NAV_WAYPOINT
                        && for_us(&shared, c.target_system, c.target_component) =>
                {
                    let local = c.frame == MavFrame::MAV_FRAME_LOCAL_NED;
                    let p = Vec3::new(
                        f64::from(c.x) * 1e-4,
                        f64::from(c.y) * 1e-4,
                        -f64::from(c.z),
                    );
                    answer_goal(&shared, local, p, &goal, &world, &out, (index, from)).await;
                }
                MavMessage::COMMAND_LONG(c)
                    if c.command == MavCmd::MAV_CMD_NAV_WAYPOINT
                        && for_us(&shared, c.target_system, c.target_component) =>
                {
                    // COMMAND_LONG has no frame: params 5-7 are taken as local NED metres.
                    let p = Vec3::new(
                        f64::from(c.param5),
                        f64::from(c.param6),
                        -f64::from(c.param7),
                    );
                    answer_goal(&shared, true, p, &goal, &world, &out, (index, from)).await;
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
                }) if is_roi(command) && for_us(&shared, target_system, target_component) => {
                    let why = "surveil targets need mission.kind surveil";
                    let unsupported = MavResult::MAV_RESULT_UNSUPPORTED;
                    refuse(&out, (index, from), command, unsupported, why).await;
                }
                _ if from_autopilot => {}
                MavMessage::LOCAL_POSITION_NED(_) | MavMessage::HEARTBEAT(_) => {
                    shared.counters.foreign.fetch_add(1, Ordering::Relaxed);
                }
                _ => {}
            }
        }
    }
}

/// LOCAL_POSITION_NED as a z-up state, if every number is finite and plausible.
fn checked_state(p: &mavlink::dialects::common::LOCAL_POSITION_NED_DATA) -> Option<State> {
    let state = State {
        pos: Vec3::new(f64::from(p.x), f64::from(p.y), -f64::from(p.z)),
        vel: Vec3::new(f64::from(p.vx), f64::from(p.vy), -f64::from(p.vz)),
    };
    (state.is_finite() && state.pos.norm() <= MAX_POS && state.vel.norm() <= MAX_SPEED)
        .then_some(state)
}
