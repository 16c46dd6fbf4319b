//! The geofence task (goto missions): downloads the autopilot's fence with the mission
//! protocol ([`download`]) once the autopilot is heard and its points can be placed, again when
//! the autopilot reports a new fence (PX4: MISSION_CURRENT's `fence_id`; then every
//! [`BACKSTOP_S`]) and, without a fence id (ArduPilot), every [`REFRESH_S`], turns it into volumes ([`volumes`]) and
//! publishes the world the daemon flies: the world file's buildings and the fence's boxes.
//! The router judges goals against the [`Fence`] itself. A fence that cannot be read keeps the
//! last good one and is said (journal, STATUSTEXT).

pub mod download;
pub mod volumes;

use std::sync::Arc;

use mavlink::dialects::ardupilotmega::MavSeverity;
use tokio::sync::{mpsc, watch};
use tokio_util::sync::CancellationToken;

pub use download::FenceItem;
use download::{Ask, Download, Step};
pub use volumes::Fence;

use super::{Dest, Outgoing, Shared, Telemetry, messages};
use crate::world::World;

/// Seconds between downloads when nothing says the fence changed.
pub const REFRESH_S: f64 = 30.0;
/// With a fence id (PX4), seconds between downloads all the same.
pub const BACKSTOP_S: f64 = 300.0;
/// Seconds between looks at the download's timeouts.
const TICK_S: f64 = 0.25;

/// What the router hears about the fence from the autopilot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FenceNews {
    /// MISSION_COUNT (fence): items and the fence id (`opaque_id`).
    Count(u16, u32),
    /// MISSION_ITEM_INT (fence) number `seq`.
    Item(u16, FenceItem),
    /// A MISSION_ACK (fence) that is not ACCEPTED.
    Refused,
    /// MISSION_CURRENT's `fence_id` (0: none or not supported).
    Current(u32),
}

/// The channels the task uses.
pub struct FenceChannels {
    /// The autopilot's telemetry (heard yet? the anchor).
    pub tel: watch::Receiver<Telemetry>,
    /// The world file's world (SIGHUP replaces it).
    pub base: watch::Receiver<Arc<World>>,
    /// The world flown: buildings and the fence's volumes.
    pub flown: watch::Sender<Arc<World>>,
    /// The fence, for the router's goal checks.
    pub fence: watch::Sender<Arc<Fence>>,
    /// What the router hears.
    pub news: mpsc::Receiver<FenceNews>,
    /// Outgoing messages.
    pub out: mpsc::Sender<Outgoing>,
}

/// Runs until cancelled.
pub async fn run(shared: Arc<Shared>, mut ch: FenceChannels, cancel: CancellationToken) {
    let target = (
        shared.config.mavlink.autopilot_system,
        shared.config.mavlink.autopilot_component,
    );
    let mut dl = Download::default();
    let mut items: Option<(Vec<FenceItem>, u32)> = None;
    let mut fence = Fence::default();
    let mut unanswered = false;
    let (mut seen_id, mut asked_for) = (false, None);
    let mut placed_epoch = None;
    let mut next_refresh = 0.0;
    let mut tick = tokio::time::interval(shared.wall(TICK_S));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    loop {
        let now = shared.now();
        let step = tokio::select! {
            _ = cancel.cancelled() => break,
            n = ch.news.recv() => match n {
                Some(FenceNews::Count(count, id)) => dl.on_count(count, id, now),
                Some(FenceNews::Item(seq, item)) => dl.on_item(seq, item, now),
                Some(FenceNews::Refused) => dl.on_refusal(now),
                Some(FenceNews::Current(id)) => {
                    // PX4 names its fence: download when the name changes, once per name.
                    seen_id |= id != 0;
                    let known = items.as_ref().map(|(_, k)| *k);
                    let placeable = ch.tel.borrow().anchor.can_place();
                    if id != 0 && known != Some(id) && asked_for != Some(id) && placeable {
                        asked_for = Some(id);
                        dl.start(now)
                    } else {
                        Step::default()
                    }
                }
                None => break,
            },
            _ = tick.tick() => {
                let t = *ch.tel.borrow();
                if t.heartbeat_at.is_some() && t.anchor.can_place() && now >= next_refresh && !dl.busy() {
                    // Polling is for stacks without a fence id (ArduPilot); with one, a slow
                    // backstop (PX4 serves one transfer at a time: a poll could make a ground
                    // station's upload wait).
                    next_refresh = now + if seen_id { BACKSTOP_S } else { REFRESH_S };
                    dl.start(now)
                } else {
                    dl.tick(now)
                }
            }
            r = ch.base.changed() => {
                if r.is_err() { break; }
                // The world file changed: the same fence on the new buildings.
                publish(&ch, &fence);
                Step::default()
            }
        };
        if let Some(ask) = step.ask {
            let msg = match ask {
                Ask::List => messages::fence_request_list(target),
                Ask::Item(seq) => messages::fence_request_item(seq, target),
                Ask::Ack => messages::fence_ack(target),
            };
            shared.queue(&ch.out, Dest::Autopilot, msg);
        }
        if step.gave_up && !unanswered {
            // Said once: an autopilot without fence support would otherwise fill the journal.
            unanswered = true;
            tracing::warn!(
                "geofence: the autopilot did not answer the fence download (no fence \
                 support?); flying without its fence, trying again every {} s",
                download::RETRY_AFTER_S
            );
        }
        if let Some(done) = step.done {
            if items.as_ref() != Some(&done) {
                items = Some(done);
                placed_epoch = None;
            }
        }
        let epoch = ch.tel.borrow().anchor.epoch();
        if let (Some((list, _)), true) = (&items, placed_epoch != Some(epoch)) {
            placed_epoch = Some(epoch);
            let anchor = ch.tel.borrow().anchor;
            match Fence::from_items(list, &anchor) {
                Ok(f) => {
                    tracing::info!(
                        "geofence from the autopilot: {} exclusion and {} inclusion zones ({} \
                         items); planning around them",
                        f.exclusions.len(),
                        f.inclusions.len(),
                        list.len()
                    );
                    if !f.is_empty() {
                        let text = format!(
                            "skylane: geofence {} excl, {} incl",
                            f.exclusions.len(),
                            f.inclusions.len()
                        );
                        shared.say(&ch.out, MavSeverity::MAV_SEVERITY_INFO, &text);
                    }
                    fence = f;
                    publish(&ch, &fence);
                }
                Err(e) => {
                    tracing::warn!("geofence not taken, keeping the last one: {e}");
                    let text = "skylane: geofence unreadable, see log";
                    shared.say(&ch.out, MavSeverity::MAV_SEVERITY_WARNING, text);
                }
            }
        }
    }
}

/// Publishes the world with `fence`'s volumes, and the fence.
fn publish(ch: &FenceChannels, fence: &Fence) {
    let mut world = (**ch.base.borrow()).clone();
    world.obstacles.extend(fence.obstacles());
    ch.fence.send_replace(Arc::new(fence.clone()));
    ch.flown.send_replace(Arc::new(world));
}
