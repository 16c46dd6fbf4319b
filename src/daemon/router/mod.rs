//! Link receive: datagrams (or a stream link's whole frames) to messages, each routed by the pure [`route::route`] and its
//! [`Effects`] carried out here (the only I/O: watches, addresses, the send queue, counters,
//! the signing streams). Telemetry from the configured autopilot (goto) or from every fleet
//! system id (surveil) goes into its `watch`; goals (`MAV_CMD_NAV_WAYPOINT`, local frame) and
//! targets (`MAV_CMD_DO_SET_ROI_LOCATION` / `_NONE`) from a GCS are checked and answered.
//! Everything else, and everything from other systems, is dropped and counted. With
//! `mavlink.signing` a frame must carry a valid, fresh signature (unsigned telemetry by
//! policy); goals, targets and mode/arm commands to us are taken only from
//! `mavlink.gcs_systems` (others: DENIED and a STATUSTEXT).
//!
//! May import: the daemon's shared state, `anchor`, `autopilot_mission` (its news type),
//! `fence`, `link`, `messages`, `signing`, `surveil`, `tasks`. Inside, `route.rs` is the top: it
//! imports `goals`, `mission` and `surveil`, which import only `effects`, `reports`,
//! `admission`, `commands` and `place` (`tests/module_graph.rs` checks there is no circle).

use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::Ordering;

use tokio::sync::{mpsc, watch};
use tokio_util::sync::CancellationToken;

use super::autopilot_mission::MissionNews;
use super::fence::{Fence, FenceNews};
use super::goal_index::GoalIndex;
use super::surveil::{FleetTelemetry, TargetFix};
use super::tasks::save_signing_streams;
use super::{Dest, Outgoing, Shared, Telemetry, link, messages, signing};
use crate::config::MissionKind;
use crate::geometry::Vec3;
use crate::world::World;
use mavlink::dialects::ardupilotmega::{MavCmd, MavResult};

mod admission;
mod commands;
mod effects;
mod goals;
mod mission;
mod place;
mod reports;
mod route;
mod surveil;

pub use admission::is_telemetry;
pub use effects::{Context, Count, Effects, Reply, Report, Slot};
pub use route::route;

/// The channels a receive task feeds.
pub struct Channels {
    /// Telemetry of the autopilot (goto).
    pub tel: watch::Sender<Telemetry>,
    /// Goal (goto).
    pub goal: watch::Sender<Option<Vec3>>,
    /// The world flown, to check goals.
    pub world: watch::Receiver<Arc<World>>,
    /// The flown world's buildings indexed for the goals' check, shared by every link.
    pub goals: Arc<GoalIndex>,
    /// The autopilot's geofence, to check goals.
    pub fence: watch::Receiver<Arc<Fence>>,
    /// Geofence news for the fence task.
    pub fence_news: mpsc::Sender<FenceNews>,
    /// Mission news for the mission task (`mission.source: autopilot`).
    pub mission_news: mpsc::Sender<MissionNews>,
    /// Telemetry of the fleet (surveil).
    pub fleet: watch::Sender<FleetTelemetry>,
    /// The surveillance target (surveil).
    pub target: watch::Sender<Option<TargetFix>>,
    /// Outgoing messages.
    pub out: mpsc::Sender<Outgoing>,
}

/// Receives on link `index` until cancelled.
pub async fn receive(shared: Arc<Shared>, index: usize, ch: Channels, cancel: CancellationToken) {
    let mut buf = vec![0u8; 65536];
    let mut msgs = Vec::new();
    let mut undecoded = link::Undecoded::default();
    let mut refusals = Refusals::default();
    loop {
        let got = tokio::select! {
            _ = cancel.cancelled() => break,
            r = shared.links[index].recv(&mut buf) => match r {
                Ok(x) => x,
                Err(_) => continue,
            },
        };
        let (n, from) = (got.len, got.from);
        shared.links[index].heard(from);
        msgs.clear();
        let d = link::decode_with(
            &buf[..n],
            |f| {
                shared.log_frame(f);
                match &shared.verifier {
                    Some(v) => v.verify(f, signing::now()),
                    None => signing::Auth::Unsigned,
                }
            },
            &mut msgs,
            &mut undecoded,
        );
        shared
            .counters
            .bad_frames
            .fetch_add(d.mavlink1 + d.bad + got.resyncs, Ordering::Relaxed);
        for (h, item, auth) in undecoded.items.drain(..) {
            let fx = decide(&shared, &ch, |ctx| {
                goals::raw_fence_item(ctx, h.system_id, h.component_id, &item, auth)
                    .or_else(|| mission::raw_item(ctx, h.system_id, h.component_id, &item, auth))
            });
            match fx {
                Some(fx) => {
                    let requester = (u8::try_from(h.system_id).unwrap_or(0), h.component_id);
                    apply(&shared, &ch, (index, from), requester, fx, &mut refusals).await;
                }
                None => {
                    shared.counters.bad_frames.fetch_add(1, Ordering::Relaxed);
                }
            }
        }
        for (h, msg, auth) in msgs.drain(..) {
            let fx = decide(&shared, &ch, |ctx| route(ctx, &h, &msg, auth));
            let requester = (u8::try_from(h.system_id).unwrap_or(0), h.component_id);
            apply(&shared, &ch, (index, from), requester, fx, &mut refusals).await;
        }
    }
}

/// `f`'s decision in the router's [`Context`]: the daemon's state as it is now.
fn decide<R>(shared: &Shared, ch: &Channels, f: impl FnOnce(&Context<'_>) -> R) -> R {
    let world = ch.world.borrow().clone();
    let fleet = *ch.fleet.borrow();
    let vehicle = *ch.tel.borrow();
    let fence = ch.fence.borrow().clone();
    f(&Context {
        config: &shared.config,
        world: &world,
        goals: &ch.goals,
        fleet: &fleet,
        vehicle: &vehicle,
        fence: &fence,
        now: shared.now(),
    })
}

/// Carries out what the router decided.
async fn apply(
    shared: &Arc<Shared>,
    ch: &Channels,
    sender: (usize, SocketAddr),
    requester: (u8, u8),
    fx: Effects,
    refusals: &mut Refusals,
) {
    if fx.save_streams {
        // To the page cache: an fsync here could stall this link's telemetry for seconds.
        save_signing_streams(shared, false).await;
    }
    if let Some(c) = fx.count {
        counter(shared, c).fetch_add(1, Ordering::Relaxed);
    }
    let repeated = fx
        .refused
        .is_some_and(|(cmd, result)| !refusals.say(requester.0, cmd, result, shared.now()));
    if let Some(w) = fx.warn.as_ref().filter(|_| !repeated) {
        tracing::warn!("{w}");
    }
    if let Some((slot, report)) = fx.report {
        let now = shared.now();
        if matches!(report, Report::Position(_)) {
            shared.counters.positions.fetch_add(1, Ordering::Relaxed);
            let heard = match slot {
                Slot::Autopilot => shared.autopilot.lock().ok().map(|mut a| *a = Some(sender)),
                Slot::Vehicle(i) => shared
                    .vehicles
                    .lock()
                    .ok()
                    .and_then(|mut v| v.get_mut(i).map(|a| *a = Some(sender))),
            };
            if heard.is_some() {
                shared.notify.ready();
            }
        }
        let mut news = None;
        match slot {
            Slot::Autopilot => ch.tel.send_modify(|t| {
                news = t.news(&report, shared.config.mavlink.autopilot);
                t.apply(&report, now);
            }),
            Slot::Vehicle(i) => ch.fleet.send_modify(|f| {
                if let Some(v) = f.get_mut(i) {
                    news = v.news(&report, shared.config.mavlink.autopilot);
                    v.apply(&report, now);
                }
            }),
        }
        if let Some(n) = news {
            tracing::info!("{n}");
        }
    }
    if let Some((MavCmd::MAV_CMD_DO_REPOSITION, result)) = fx.refused {
        if shared.config.mission.kind == MissionKind::Goto {
            let n = (result as u32).saturating_add(1);
            shared.carrot_refused.store(n, Ordering::Relaxed);
        } else if let Some(i) = ch.fleet.borrow().index_of(requester.0) {
            // The fleet loop holds that slot's carrots (bit i: at most MAX_FLEET, 8, slots).
            let bit = 1u32
                .checked_shl(u32::try_from(i).unwrap_or(u32::MAX))
                .unwrap_or(0);
            shared
                .fleet_carrots_refused
                .fetch_or(bit, Ordering::Relaxed);
        }
    }
    if let Some(n) = fx.fence {
        // The fence task is slow to matter: a full queue drops the news (a retry follows).
        let _ = ch.fence_news.try_send(n);
    }
    if let Some(n) = fx.mission {
        // Likewise (a download re-asks what it missed); no mission task: dropped.
        let _ = ch.mission_news.try_send(n);
    }
    if let Some(g) = fx.goal {
        shared.goal_reached.store(false, Ordering::Relaxed);
        ch.goal.send_replace(Some(g));
        shared.goal_tag.handed();
        shared.engage_requests.fetch_add(1, Ordering::Relaxed);
    }
    if let Some(t) = fx.target {
        if t.is_some() {
            shared.engage_requests.fetch_add(1, Ordering::Relaxed);
        }
        ch.target.send_replace(t);
    }
    for r in fx.replies {
        let (dest, msg) = match r {
            Reply::Ack(cmd, result) => (
                Dest::Peer(sender.0, sender.1),
                messages::ack(cmd, result, requester),
            ),
            Reply::MissionAck(result) => (
                Dest::Peer(sender.0, sender.1),
                messages::mission_ack(result, requester),
            ),
            Reply::Text(sev, text) => (Dest::All, messages::statustext(sev, &text)),
        };
        let _ = ch.out.send(Outgoing { dest, msg }).await;
    }
}

/// Seconds between two journal lines of the same refusal (command and result).
const REFUSAL_SAID_EVERY_S: f64 = 10.0;

/// The refusals of our commands a link has journalled, per vehicle (system id): the same
/// vehicle refusing the same command with the same result is said once per
/// [`REFUSAL_SAID_EVERY_S`] (a PX4 asked for its EKF origin before it has one DENIES every
/// ask); a new result, or another vehicle on a shared link, is said at once.
#[derive(Debug, Default)]
struct Refusals(Vec<(u8, MavCmd, MavResult, f64)>);

impl Refusals {
    /// True if `sysid`'s refusal of `cmd` with `result` at `now` is to be said.
    fn say(&mut self, sysid: u8, cmd: MavCmd, result: MavResult, now: f64) -> bool {
        match self
            .0
            .iter_mut()
            .find(|(s, c, _, _)| *s == sysid && *c == cmd)
        {
            Some((_, _, r, at)) if *r == result && now - *at < REFUSAL_SAID_EVERY_S => false,
            Some(said) => {
                *said = (sysid, cmd, result, now);
                true
            }
            None => {
                self.0.push((sysid, cmd, result, now));
                true
            }
        }
    }
}

/// The counter a [`Count`] goes to.
fn counter(shared: &Shared, c: Count) -> &std::sync::atomic::AtomicU64 {
    let k = &shared.counters;
    match c {
        Count::Foreign => &k.foreign,
        Count::BadTelemetry => &k.bad_telemetry,
        Count::UnsignedRefused => &k.unsigned_refused,
        Count::BadSignatures => &k.bad_signatures,
        Count::Replayed => &k.replayed,
        Count::CommandsRefused => &k.commands_refused,
        Count::GoalsAccepted => &k.goals_accepted,
        Count::GoalsDenied => &k.goals_denied,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_repeated_refusal_is_said_once_per_ten_seconds_a_new_result_at_once() {
        let mut r = Refusals::default();
        let ask = MavCmd::MAV_CMD_REQUEST_MESSAGE;
        let (denied, failed) = (MavResult::MAV_RESULT_DENIED, MavResult::MAV_RESULT_FAILED);
        assert!(r.say(1, ask, denied, 0.0));
        assert!(!r.say(1, ask, denied, 2.0));
        assert!(
            r.say(1, MavCmd::MAV_CMD_NAV_TAKEOFF, denied, 2.0),
            "another command"
        );
        assert!(r.say(1, ask, failed, 3.0), "another result");
        assert!(!r.say(1, ask, failed, 12.9));
        assert!(r.say(1, ask, failed, 13.0));
    }

    #[test]
    fn one_vehicles_refusal_does_not_hide_anothers_and_names_its_system() {
        let mut r = Refusals::default();
        let carrot = MavCmd::MAV_CMD_DO_REPOSITION;
        let denied = MavResult::MAV_RESULT_DENIED;
        assert!(r.say(1, carrot, denied, 0.0));
        assert!(
            r.say(2, carrot, denied, 1.0),
            "vehicle 2 on the same link: said"
        );
        assert!(!r.say(1, carrot, denied, 2.0));
        assert!(!r.say(2, carrot, denied, 3.0));
        // The line names the system that refused.
        let cfg = crate::config::MavlinkConfig::default();
        let ack = mavlink::dialects::ardupilotmega::MavMessage::COMMAND_ACK(
            mavlink::dialects::ardupilotmega::COMMAND_ACK_DATA {
                command: carrot,
                result: denied,
                ..Default::default()
            },
        );
        let warn = reports::autopilot_says(&cfg, &ack, false, 2)
            .warn
            .unwrap_or_default();
        assert!(
            warn.contains("(system 2) refused MAV_CMD_DO_REPOSITION"),
            "{warn}"
        );
    }
}
