//! The geofence task (goto missions): downloads the autopilot's fence with the mission
//! protocol ([`download`]) once the autopilot is heard and its points can be placed (or, a
//! world without origin and no EKF origin within `mavlink.origin_wait_s`, once the local frame
//! is flown: [`super::anchor::OriginWait`]), again when
//! the autopilot reports a new fence (PX4: MISSION_CURRENT's `fence_id`; then every
//! [`BACKSTOP_S`]) and, without a fence id (ArduPilot), every [`REFRESH_S`], turns it into volumes ([`volumes`]) and
//! publishes the world the daemon flies: the world file's buildings and the fence's boxes.
//! The stack's altitude and distance limits, parameters around home, are read beside it
//! ([`limits`]) and placed once home is known. The router judges goals against the [`Fence`]
//! itself. A fence that cannot be read keeps the last good one and is said (journal,
//! STATUSTEXT).
//!
//! Without an origin to place them by (no GPS), the fence's latitudes and longitudes are not
//! placed: said (journal, STATUSTEXT), the local frame flown without them, and placed as soon as
//! an EKF origin arrives.
//!
//! May import: the daemon's shared state (`daemon/mod.rs`), `anchor`, `messages`, `waits` and
//! the library's cores; the router reads its [`Fence`].

pub mod download;
pub mod limits;
pub mod volumes;

use std::sync::Arc;
use std::sync::atomic::Ordering;

use mavlink::dialects::ardupilotmega::MavSeverity;
use tokio::sync::{mpsc, watch};
use tokio_util::sync::CancellationToken;

pub use download::FenceItem;
use download::{Ask, Download, Step};
use limits::{LimitReader, Limits};
pub use volumes::{Fence, FenceError};

use super::anchor::{LocalFrame, OriginWait};
use super::waits::FenceStage;
use super::{Dest, Outgoing, Shared, Telemetry, messages};
use crate::config::FencePolicy;
use crate::control::dialect::stack_of;
use crate::world::World;

/// Seconds between downloads when nothing says the fence changed.
pub const REFRESH_S: f64 = 30.0;
/// With a fence id (PX4), seconds between downloads all the same.
pub const BACKSTOP_S: f64 = 300.0;
/// Seconds between looks at the download's timeouts.
const TICK_S: f64 = 0.25;
/// Seconds between the journal lines and STATUSTEXTs of a fence not understood.
pub const SAY_EVERY_S: f64 = 10.0;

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
    /// A PARAM_VALUE: the name's bytes and the number.
    Param([u8; 16], f64),
    /// SYS_STATUS: whether its `MAV_SYS_STATUS_GEOFENCE` enabled bit is set.
    SysStatus(bool),
    /// A FENCE_STATUS (ArduPilot sends it only while its fence is on).
    FenceStatus,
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
    let mut reader: Option<LimitReader> = None;
    let (mut gave_up, mut settled) = (false, false);
    // Why the fence is not understood (the daemon holds), and when that was last said.
    let mut blocked: Option<String> = None;
    let mut said_at = f64::NEG_INFINITY;
    let policy = shared.config.mavlink.fence;
    let (mut placed, mut version) = (None, 0u64);
    // The limits last journalled (said when first read and on every change).
    let mut said_limits: Option<Limits> = None;
    let mut next_refresh = 0.0;
    let mut bounded = OriginWait::new(shared.config.mavlink.origin_wait_s);
    // The fence version last said to be unused (no GPS): said once per fence.
    let mut unplaced_said: Option<u64> = None;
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
                Some(FenceNews::Param(name, value)) => {
                    if let (Some(r), Ok(name)) = (reader.as_mut(), std::str::from_utf8(&name)) {
                        r.on_value(name.trim_end_matches('\0'), value);
                    }
                    Step::default()
                }
                Some(FenceNews::SysStatus(enabled)) => {
                    if let Some(r) = reader.as_mut() {
                        r.on_sys_status(enabled);
                    }
                    Step::default()
                }
                Some(FenceNews::FenceStatus) => {
                    if let Some(r) = reader.as_mut() {
                        r.on_fence_status(now);
                    }
                    Step::default()
                }
                Some(FenceNews::Current(id)) => {
                    // PX4 names its fence: download when the name changes, once per name.
                    seen_id |= id != 0;
                    let known = items.as_ref().map(|(_, k)| *k);
                    let placeable = placeable(&shared, &ch.tel.borrow());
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
                let stack = t.identity.and_then(|i| {
                    stack_of(shared.config.mavlink.autopilot, i.autopilot)
                });
                if stack.is_some() && reader.as_ref().map(LimitReader::stack) != stack {
                    reader = stack.map(LimitReader::new);
                }
                if let (Some(r), Some(_)) = (reader.as_mut(), t.heartbeat_at) {
                    for name in r.due(now) {
                        let msg = messages::param_request_read(name, target);
                        shared.queue(&ch.out, Dest::Autopilot, msg);
                    }
                }
                local_frame(&shared, &ch, bounded.at(now, t.heartbeat_at.is_some(), &t.anchor));
                if t.heartbeat_at.is_some() && placeable(&shared, &t) && now >= next_refresh && !dl.busy() {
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
        gave_up |= step.gave_up;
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
                version += 1;
            }
        }
        let t = *ch.tel.borrow();
        let limits = reader.as_ref().and_then(|r| r.limits(now));
        if let Some(l) = limits.filter(|l| said_limits != Some(*l)) {
            said_limits = Some(l);
            tracing::info!("geofence limits read: {}", describe(&l));
        }
        let key = Some((t.anchor.epoch(), t.home, limits, version));
        if placed != key && (items.is_some() || limits.is_some_and(|l| l != Limits::default())) {
            placed = key;
            let list = items.as_ref().map_or(&[][..], |(list, _)| &list[..]);
            match place(list, limits, &t) {
                // No GPS: its latitudes and longitudes cannot be placed; flown without it.
                Err(FenceError::Unplaced) if !t.anchor.can_place() => {
                    if unplaced_said.replace(version) != Some(version) {
                        unplaced(&shared, &ch, list.len());
                    }
                    blocked = None;
                }
                // The same fence again (home heard again, say): nothing new to fly or say.
                Ok(f) if f == fence && settled && blocked.is_none() => {}
                Ok(f) => {
                    // No GPS: the altitude and radius limits around home are not flown.
                    if limits_dropped(limits, &t) && unplaced_said.replace(version) != Some(version)
                    {
                        let text = "skylane: no GPS, geofence not used";
                        shared.say(&ch.out, MavSeverity::MAV_SEVERITY_WARNING, text);
                    }
                    announce(&shared, &ch, &f, list.len());
                    blocked = not_understood(&f, policy);
                    fence = f;
                    publish(&ch, &fence);
                }
                Err(e) => {
                    // Never "no fence": the zones of the last good fence stay, and the
                    // daemon holds until this one is read.
                    tracing::warn!("geofence not taken, keeping the last one: {e}");
                    blocked = Some(format!("geofence unreadable: {e}"));
                }
            }
            said_at = f64::NEG_INFINITY;
        }
        shared
            .fence_blocked
            .store(blocked.is_some(), Ordering::Relaxed);
        let stage = if items.is_some() || gave_up {
            FenceStage::Limits
        } else {
            FenceStage::Download
        };
        shared.fence_stage.store(stage.to_u8(), Ordering::Relaxed);
        if let Some(why) = &blocked {
            if now - said_at >= SAY_EVERY_S {
                said_at = now;
                tracing::warn!("not flying: {why}");
                let text = format!("skylane: holding, {why}");
                shared.say(&ch.out, MavSeverity::MAV_SEVERITY_CRITICAL, &text);
            }
        }
        let known = items.is_some() && blocked.is_none();
        if !settled && (known || gave_up) && limits.is_some() {
            // Known and understood, or unanswered: the goto mission may engage
            // (`Shared::fence_settled`).
            settled = true;
            shared.fence_settled.store(true, Ordering::Relaxed);
        }
    }
}

/// Whether the fence's points can be placed for `t`: an origin is known, or the local frame is
/// flown without one (no GPS: an empty fence places, any other is said and left out).
fn placeable(shared: &Shared, t: &Telemetry) -> bool {
    t.anchor.can_place() || shared.local_frame.load(Ordering::Relaxed)
}

/// Starts flying the local frame (`Shared::local_frame`) once the bounded wait for the EKF
/// origin is over, said once; an EKF origin that comes later ends it (the fence is placed).
fn local_frame(shared: &Shared, ch: &FenceChannels, at: LocalFrame) {
    let flown = at == LocalFrame::Flown;
    if shared.local_frame.swap(flown, Ordering::Relaxed) == flown {
        return;
    }
    if flown {
        tracing::warn!(
            "no EKF origin from the autopilot after mavlink.origin_wait_s ({} s; no GPS?): the \
             world has no origin, so it is flown in the autopilot's local frame as it is; the \
             autopilot's geofence cannot be placed without a global position",
            shared.config.mavlink.origin_wait_s
        );
        let text = "skylane: no EKF origin, flying local frame";
        shared.say(&ch.out, MavSeverity::MAV_SEVERITY_WARNING, text);
    } else {
        tracing::info!("EKF origin heard: the autopilot's geofence is placed and flown");
    }
}

/// Says that the autopilot's fence of `items` items is not used: no global position.
fn unplaced(shared: &Shared, ch: &FenceChannels, items: usize) {
    tracing::warn!(
        "geofence not used: the autopilot's fence ({items} items) holds latitudes and \
         longitudes, and without an EKF origin (no GPS) they cannot be placed in the local \
         frame; the autopilot itself cannot enforce it without a global position either. \
         Flying the local frame without it; it is placed once an EKF origin arrives"
    );
    let text = "skylane: no GPS, geofence not used";
    shared.say(&ch.out, MavSeverity::MAV_SEVERITY_WARNING, text);
}

/// Why `f` is not understood under `policy`, journalling each item skylane cannot read;
/// `None` when every item was read (or the rest may be ignored).
fn not_understood(f: &Fence, policy: FencePolicy) -> Option<String> {
    for u in &f.unread {
        tracing::warn!(
            "geofence item {}: command {} is not one skylane can interpret{}",
            u.item,
            u.command,
            match policy {
                FencePolicy::Strict => "; the fence is not understood (mavlink.fence: strict)",
                FencePolicy::IgnoreUnknown => "; left out (mavlink.fence: ignore_unknown)",
            }
        );
    }
    let first = f.unread.first()?;
    (policy == FencePolicy::Strict).then(|| {
        format!(
            "fence item {} (command {}) not understood{}",
            first.item,
            first.command,
            match f.unread.len() {
                1 => String::new(),
                n => format!(" and {} more", n - 1),
            }
        )
    })
}

/// The fence of `items` with the stack's `limits` around home, placed by `t`'s anchor.
fn place(items: &[FenceItem], limits: Option<Limits>, t: &Telemetry) -> Result<Fence, FenceError> {
    let home = t.home.and_then(|h| t.anchor.global_to_world(&h));
    let fence = Fence::from_items(items, &t.anchor, home)?;
    let Some(limits) = limits.filter(|l| *l != Limits::default()) else {
        return Ok(fence);
    };
    match home {
        Some(home) => Ok(fence.with_limits(limits, home)),
        None => {
            tracing::warn!(
                "geofence not used: its limits ({}) are around the autopilot's home, not known \
                 (no GPS?); flown without them until home is heard",
                describe(&limits)
            );
            Ok(fence)
        }
    }
}

/// The stack's altitude/radius `limits` cannot be placed: no home in the world (no GPS).
fn limits_dropped(limits: Option<Limits>, t: &Telemetry) -> bool {
    limits.is_some_and(|l| l != Limits::default())
        && t.home.and_then(|h| t.anchor.global_to_world(&h)).is_none()
}

/// The limits in words, for the journal.
fn describe(l: &Limits) -> String {
    let metres = |v: Option<f64>| v.map_or_else(|| "none".to_string(), |v| format!("{v:.0} m"));
    format!(
        "ceiling {} above home, radius {} from home, inclusion zones: {}",
        metres(l.ceiling),
        metres(l.radius),
        if l.inclusion_union {
            "any one"
        } else {
            "every one"
        }
    )
}

/// Says what fence is flown (journal; STATUSTEXT unless empty).
fn announce(shared: &Shared, ch: &FenceChannels, f: &Fence, items: usize) {
    let ceiling = f
        .ceiling
        .map_or(String::new(), |c| format!(", ceiling z {c:.1}"));
    let circle = match &f.home_circle {
        Some(volumes::Shape::Circle(_, r)) => format!(", {r:.0} m from home"),
        _ => String::new(),
    };
    tracing::info!(
        "geofence from the autopilot: {} exclusion and {} inclusion zones ({items} items){ceiling}{circle}; planning around them",
        f.exclusions.len(),
        f.inclusions.len(),
    );
    if !f.is_empty() {
        let text = format!(
            "skylane: geofence {} excl, {} incl{}",
            f.exclusions.len(),
            f.inclusions.len(),
            f.ceiling
                .map_or(String::new(), |c| format!(", ceil {c:.0}")),
        );
        shared.say(&ch.out, MavSeverity::MAV_SEVERITY_INFO, &text);
    }
}

/// Publishes the world with `fence`'s volumes, and the fence.
fn publish(ch: &FenceChannels, fence: &Fence) {
    let mut world = (**ch.base.borrow()).clone();
    world.obstacles.extend(fence.obstacles());
    world.ceiling = fence.ceiling;
    ch.fence.send_replace(Arc::new(fence.clone()));
    ch.flown.send_replace(Arc::new(world));
}

#[cfg(test)]
mod local_tests;
#[cfg(test)]
mod tests {
    use super::volumes::Unread;
    use super::*;

    #[test]
    fn fence_limits_dropped_without_gps_are_warned_as_geofence_not_used() {
        let t = Telemetry::default();
        let l = Limits {
            ceiling: Some(100.0),
            ..Limits::default()
        };
        assert!(limits_dropped(Some(l), &t), "no home placed: dropped, said");
        assert!(!limits_dropped(None, &t));
        assert!(!limits_dropped(Some(Limits::default()), &t));
    }

    #[test]
    fn inclusion_zones_follow_the_stacks_rule_every_one_unless_fence_options_bit_1() {
        use crate::geometry::Vec3;
        // Two overlapping squares: A is x 0..100, B is x 50..150 (y 0..100 both).
        let square = |x0: f64| {
            volumes::Shape::Polygon(vec![
                [x0, 0.0],
                [x0 + 100.0, 0.0],
                [x0 + 100.0, 100.0],
                [x0, 100.0],
            ])
        };
        let f = Fence {
            inclusions: vec![square(0.0), square(50.0)],
            ..Fence::default()
        };
        let only_a = Vec3::new(20.0, 50.0, 10.0);
        let both = Vec3::new(75.0, 50.0, 10.0);
        let neither = Vec3::new(200.0, 50.0, 10.0);
        // PX4 (Geofence::isInsidePolygonOrCircle) and ArduPilot by default: every one.
        assert!(f.breach(&only_a).unwrap().contains("inclusion zone 2"));
        assert_eq!(f.breach(&both), None);
        // ArduPilot with FENCE_OPTIONS bit 1 (AC_PolyFence_loader::breached): any one.
        let limits = Limits {
            inclusion_union: true,
            ..Limits::default()
        };
        let u = f.with_limits(limits, Vec3::zeros());
        assert_eq!(u.breach(&only_a), None);
        assert_eq!(u.breach(&both), None);
        let why = u.breach(&neither).unwrap();
        assert_eq!(why, "outside every one of the geofence's inclusion zones");
    }

    #[test]
    fn a_fence_with_an_item_skylane_cannot_read_is_not_understood_unless_ignored() {
        let mut f = Fence::default();
        assert_eq!(not_understood(&f, FencePolicy::Strict), None);
        f.unread = vec![
            Unread {
                item: 3,
                command: 5999,
            },
            Unread {
                item: 7,
                command: 16,
            },
        ];
        assert_eq!(
            not_understood(&f, FencePolicy::Strict).as_deref(),
            Some("fence item 3 (command 5999) not understood and 1 more")
        );
        assert_eq!(not_understood(&f, FencePolicy::IgnoreUnknown), None);
    }
}
