//! Link receive: datagrams to messages, telemetry from the configured autopilot into the
//! `watch`, goals from a GCS (COMMAND_INT/LONG `MAV_CMD_NAV_WAYPOINT` in the local frame)
//! checked and answered. Everything else, and everything from other systems, is dropped and
//! counted. Nothing here trusts a number it has not checked.

use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Instant;

use mavlink::dialects::common::{
    MavCmd, MavFrame, MavMessage, MavModeFlag, MavResult, MavSeverity,
};
use tokio::sync::{mpsc, watch};
use tokio_util::sync::CancellationToken;

use super::{Dest, Outgoing, Shared, Telemetry, link, messages};
use crate::geometry::Vec3;
use crate::planner::{Planner, PlannerConfig};
use crate::vehicle::State;
use crate::world::World;

/// Largest plausible position magnitude (m) and speed (m/s) in telemetry.
const MAX_POS: f64 = 1.0e6;
const MAX_SPEED: f64 = 300.0;

/// Receives on link `index` until cancelled.
pub async fn receive(
    shared: Arc<Shared>,
    index: usize,
    tel: watch::Sender<Telemetry>,
    goal: watch::Sender<Option<Vec3>>,
    world: watch::Receiver<Arc<World>>,
    out: mpsc::Sender<Outgoing>,
    cancel: CancellationToken,
) {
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
        let d = link::decode(&buf[..n], &mut msgs);
        shared
            .counters
            .bad_frames
            .fetch_add(d.mavlink1 + d.bad, Ordering::Relaxed);
        for (h, msg) in msgs.drain(..) {
            let id = &shared.config.mavlink;
            let from_autopilot = h.system_id == u32::from(id.autopilot_system)
                && h.component_id == id.autopilot_component;
            match msg {
                MavMessage::LOCAL_POSITION_NED(p) if from_autopilot => {
                    let state = State {
                        pos: Vec3::new(f64::from(p.x), f64::from(p.y), -f64::from(p.z)),
                        vel: Vec3::new(f64::from(p.vx), f64::from(p.vy), -f64::from(p.vz)),
                    };
                    if !state.is_finite()
                        || state.pos.norm() > MAX_POS
                        || state.vel.norm() > MAX_SPEED
                    {
                        shared
                            .counters
                            .bad_telemetry
                            .fetch_add(1, Ordering::Relaxed);
                        continue;
                    }
                    if let Ok(mut a) = shared.autopilot.lock() {
                        *a = Some((index, from));
                    }
                    shared.notify.ready();
                    tel.send_modify(|t| {
                        t.state = state;
                        t.at = Some(Instant::now());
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
                _ if from_autopilot => {}
                MavMessage::LOCAL_POSITION_NED(_) | MavMessage::HEARTBEAT(_) => {
                    shared.counters.foreign.fetch_add(1, Ordering::Relaxed);
                }
                _ => {}
            }
        }
    }
}

fn for_us(shared: &Shared, system: u8, component: u8) -> bool {
    let id = &shared.config.mavlink;
    system == id.autopilot_system && (component == id.component || component == 0)
}

/// Checks a goal from a GCS and answers it: ACCEPTED (and the planner replans) or DENIED with
/// a STATUSTEXT saying why.
async fn answer_goal(
    shared: &Shared,
    local: bool,
    p: Vec3,
    goal: &watch::Sender<Option<Vec3>>,
    world: &watch::Receiver<Arc<World>>,
    out: &mpsc::Sender<Outgoing>,
    sender: (usize, SocketAddr),
) {
    let verdict = if !local {
        Err("goal refused: only MAV_FRAME_LOCAL_NED is supported".to_string())
    } else {
        let w = world.borrow().clone();
        let planner = Planner::new((*w).clone(), PlannerConfig::default());
        planner
            .check_point("goal", &p)
            .map_err(|e| format!("goal refused: {e}"))
    };
    let dest = Dest::Peer(sender.0, sender.1);
    match verdict {
        Ok(()) => {
            shared
                .counters
                .goals_accepted
                .fetch_add(1, Ordering::Relaxed);
            shared.goal_reached.store(false, Ordering::Relaxed);
            goal.send_replace(Some(p));
            let _ = out
                .send(Outgoing {
                    dest,
                    msg: messages::ack(
                        MavCmd::MAV_CMD_NAV_WAYPOINT,
                        MavResult::MAV_RESULT_ACCEPTED,
                    ),
                })
                .await;
            let text = format!("New goal {:.0},{:.0},{:.0}", p.x, p.y, p.z);
            let _ = out
                .send(Outgoing {
                    dest: Dest::All,
                    msg: messages::statustext(MavSeverity::MAV_SEVERITY_INFO, &text),
                })
                .await;
        }
        Err(why) => {
            shared.counters.goals_denied.fetch_add(1, Ordering::Relaxed);
            let _ = out
                .send(Outgoing {
                    dest,
                    msg: messages::ack(MavCmd::MAV_CMD_NAV_WAYPOINT, MavResult::MAV_RESULT_DENIED),
                })
                .await;
            let _ = out
                .send(Outgoing {
                    dest: Dest::All,
                    msg: messages::statustext(MavSeverity::MAV_SEVERITY_WARNING, &why),
                })
                .await;
        }
    }
}
