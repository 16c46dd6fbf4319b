//! The autopilot's mission, flown (`mission.source: autopilot`, goto missions): downloads the
//! mission the ground station uploaded to the autopilot (mission protocol, `mission_type`
//! MISSION, the same client as the geofence: [`crate::daemon::fence::download`]) once the
//! autopilot is heard, its points can be placed and its fence is settled (one transfer at a
//! time: PX4 serves one), and again when it changes (PX4: MISSION_CURRENT's `mission_id`;
//! ArduPilot sends none: when MISSION_CURRENT's `total` changes, and every [`REFRESH_S`]);
//! reads it ([`crate::mission::read`]) against the flown world and the fence, says what it
//! holds or why it is refused (journal, STATUSTEXT; the waits reporter says the download, the
//! refusal and a pause on entry and every 10 s: `Shared::mission_wait`), and flies it step by step ([`sequencer`]) by handing each step's point
//! to the goal watch, as a goal from a ground station is: the planner, the fence checks, the
//! replans and the carrots work unchanged. Each item done: MISSION_ITEM_REACHED, a
//! STATUSTEXT, and MISSION_SET_CURRENT to the next item (the ground station highlights it,
//! AUTO resumes after it, a restarted daemon resumes from it). RTL and LAND end with
//! MAV_CMD_NAV_LAND to the autopilot.
//!
//! May import: the daemon's shared state (`daemon/mod.rs`), `anchor`, `fence`, `messages`,
//! `telemetry`, `waits` and the library's cores (`mission`, `control`).

pub mod sequencer;

use std::sync::Arc;
use std::sync::atomic::Ordering;

use mavlink::dialects::ardupilotmega::{MavCmd, MavMissionType, MavSeverity};
use skylane_model::geo::GeoPoint;
use tokio::sync::{mpsc, watch};
use tokio_util::sync::CancellationToken;

use super::fence::Fence;
use super::fence::download::{Ask, Download, MAX_MISSION_ITEMS};
use super::waits::MissionWait;
use super::{Dest, Outgoing, Shared, Telemetry, messages};
use crate::control::dialect::{self, Stack};
use crate::geometry::Vec3;
use crate::mission::{self, Checks, Frames, ItemZero, Mission, MissionError, RawMissionItem};
use crate::world::World;
use sequencer::{Input, Sequencer};

/// Seconds between downloads when nothing says the mission changed (ArduPilot).
pub const REFRESH_S: f64 = 30.0;
/// With a mission id (PX4), seconds between downloads all the same.
pub const BACKSTOP_S: f64 = 300.0;
/// Seconds between looks.
const TICK_S: f64 = 0.1;

/// What the router hears about the autopilot's mission.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MissionNews {
    /// MISSION_COUNT (mission) to us: items and the mission's id (`opaque_id`).
    Count(u16, u32),
    /// MISSION_ITEM_INT (mission) to us.
    Item(RawMissionItem),
    /// A MISSION_ACK (mission) to us that is not ACCEPTED.
    Refused,
    /// MISSION_CURRENT: the current item, the item count, the mission id (0: none).
    Current {
        /// `seq`.
        seq: u16,
        /// `total`.
        total: u16,
        /// `mission_id`.
        id: u32,
    },
}

/// The channels the task uses.
pub struct MissionChannels {
    /// The autopilot's telemetry.
    pub tel: watch::Receiver<Telemetry>,
    /// The world flown (buildings and the fence's boxes).
    pub world: watch::Receiver<Arc<World>>,
    /// The fence, for its own breach test.
    pub fence: watch::Receiver<Arc<Fence>>,
    /// What the router hears.
    pub news: mpsc::Receiver<MissionNews>,
    /// The goal the planner flies.
    pub goal: watch::Sender<Option<Vec3>>,
    /// Outgoing messages.
    pub out: mpsc::Sender<Outgoing>,
}

/// A mission's frames through the vehicle's anchor and home.
struct Placed<'a>(&'a Telemetry);

impl Frames for Placed<'_> {
    fn global(&self, p: &GeoPoint) -> Option<Vec3> {
        self.0.anchor.global_to_world(p)
    }
    fn local(&self, p: &Vec3) -> Option<Vec3> {
        self.0.anchor.to_world(p)
    }
    fn home(&self) -> Option<GeoPoint> {
        self.0.home
    }
}

/// The mission `items` read for `t`'s stack against `world` and `fence`.
pub fn read(
    items: &[RawMissionItem],
    stack: Stack,
    t: &Telemetry,
    world: &World,
    fence: &Fence,
    profile: &crate::vehicle::Profile,
) -> Result<Mission, MissionError> {
    let zero = match stack {
        Stack::ArduPilot => ItemZero::Home,
        Stack::Px4 => ItemZero::Flown,
    };
    let breach = |p: &Vec3| fence.breach(p);
    mission::read(
        items,
        zero,
        &Placed(t),
        &Checks {
            world,
            profile,
            breach: Some(&breach),
        },
    )
}

/// A short STATUSTEXT (at most 50 characters) for a refusal.
pub fn refusal_text(e: &MissionError) -> String {
    let (seq, what) = match e {
        MissionError::NotFlown { seq, name } => (*seq, name.clone()),
        MissionError::Terrain { seq, .. } => (*seq, "terrain frame".into()),
        MissionError::Frame { seq, frame } => (*seq, format!("frame {frame}")),
        MissionError::Unplaceable { seq, .. } => (*seq, "not placed".into()),
        MissionError::Blocked { seq, why } if why.contains("buffer zone") => {
            (*seq, "in a building".into())
        }
        MissionError::Blocked { seq, why } if why.contains("below the ground") => {
            (*seq, "below ground".into())
        }
        MissionError::Blocked { seq, .. } => (*seq, "no-fly".into()),
        MissionError::BadNumber { seq, .. } => (*seq, "bad number".into()),
        MissionError::TooMany(n) => return format!("skylane: mission refused, {n} items"),
    };
    format!("skylane: mission refused: item {seq} {what}")
}

/// Stores what the mission waits for, for the goto loop's waits reporter to say (on entry,
/// every 10 s, at the end).
fn wait(shared: &Shared, w: Option<MissionWait>) {
    shared
        .mission_wait
        .store(MissionWait::to_u32(w), Ordering::Relaxed);
}

/// Runs until cancelled.
pub async fn run(shared: Arc<Shared>, mut ch: MissionChannels, cancel: CancellationToken) {
    let cfg = &shared.config;
    let target = (
        cfg.mavlink.autopilot_system,
        cfg.mavlink.autopilot_component,
    );
    let ty = MavMissionType::MAV_MISSION_TYPE_MISSION;
    let profile = cfg.profile();
    let mut dl: Download<RawMissionItem> = Download::with_limit(MAX_MISSION_ITEMS);
    let mut items: Option<(Vec<RawMissionItem>, u32)> = None;
    let (mut asked_for, mut seen_id, mut total) = (None, false, None);
    let mut current: Option<u16> = None;
    let mut next_refresh = 0.0;
    let mut read_key = None;
    let mut refused: Option<MissionError> = None;
    let mut flying: Option<Sequencer> = None;
    let mut handed: Option<Vec3> = None;
    wait(&shared, Some(MissionWait::Download));
    let mut tick = tokio::time::interval(shared.wall(TICK_S));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    loop {
        let now = shared.now();
        let t = *ch.tel.borrow();
        let stack = t
            .identity
            .and_then(|i| dialect::stack_of(cfg.mavlink.autopilot, i.autopilot));
        let ready = t.heartbeat_at.is_some()
            && t.anchor.can_place()
            && shared.fence_settled.load(Ordering::Relaxed);
        let step = tokio::select! {
            _ = cancel.cancelled() => break,
            n = ch.news.recv() => match n {
                Some(MissionNews::Count(count, id)) => dl.on_count(count, id, now),
                Some(MissionNews::Item(it)) => dl.on_item(it.seq, it, now),
                Some(MissionNews::Refused) => dl.on_refusal(now),
                Some(MissionNews::Current { seq, total: n, id }) => {
                    current = Some(seq);
                    seen_id |= id != 0;
                    let known = items.as_ref().map(|(_, k)| *k);
                    // PX4 names its mission; ArduPilot's count is the sign it changed.
                    let changed = if id != 0 {
                        known != Some(id) && asked_for != Some(id)
                    } else {
                        total.is_some_and(|t| t != n)
                    };
                    total = Some(n);
                    if changed && ready {
                        asked_for = Some(id);
                        dl.start(now)
                    } else {
                        Default::default()
                    }
                }
                None => break,
            },
            _ = tick.tick() => {
                if ready && now >= next_refresh && !dl.busy() {
                    next_refresh = now + if seen_id { BACKSTOP_S } else { REFRESH_S };
                    dl.start(now)
                } else {
                    dl.tick(now)
                }
            }
        };
        if let Some(ask) = step.ask {
            let msg = match ask {
                Ask::List => messages::request_list(ty, target),
                Ask::Item(seq) => messages::request_item(ty, seq, target),
                Ask::Ack => messages::download_ack(ty, target),
            };
            shared.queue(&ch.out, Dest::Autopilot, msg);
        }
        if let Some(done) = step.done {
            if items.as_ref() != Some(&done) {
                tracing::info!("mission downloaded: {} items (id {})", done.0.len(), done.1);
                items = Some(done);
                read_key = None;
            }
        }
        let (Some(list), Some(stack)) = (items.as_ref(), stack) else {
            continue;
        };
        // Read again when the mission, the anchor, home or the flown world changes.
        let world = ch.world.borrow().clone();
        let key = (
            list.1,
            list.0.len(),
            t.anchor.epoch(),
            t.home,
            Arc::as_ptr(&world) as usize,
        );
        if read_key != Some(key) {
            read_key = Some(key);
            let fence = ch.fence.borrow().clone();
            match read(&list.0, stack, &t, &world, &fence, &profile) {
                Ok(m) => {
                    let same = flying.as_ref().is_some_and(|f| *f.mission() == m);
                    if !same {
                        let line = m.summary();
                        tracing::info!("{line}");
                        let text = format!(
                            "skylane: mission {} items, {} steps",
                            m.items,
                            m.steps.len()
                        );
                        shared.say(&ch.out, MavSeverity::MAV_SEVERITY_INFO, &text);
                        flying = Some(Sequencer::new(m));
                    }
                    refused = None;
                }
                Err(e) => {
                    // Never half flown: the old mission stops too, the vehicle holds.
                    if flying.take().is_some() || handed.is_some() {
                        ch.goal.send_replace(None);
                        handed = None;
                    }
                    tracing::warn!("{e}");
                    shared.say(
                        &ch.out,
                        MavSeverity::MAV_SEVERITY_WARNING,
                        &refusal_text(&e),
                    );
                    refused = Some(e);
                }
            }
        }
        if let Some(e) = &refused {
            wait(&shared, Some(MissionWait::Refused(e.item().unwrap_or(0))));
            continue;
        }
        let Some(seq) = flying.as_mut() else { continue };
        // A goal the sequencer did not hand out: a ground station's.
        let goal_now = *ch.goal.borrow();
        if goal_now.is_some() && goal_now != handed {
            handed = goal_now;
            if let Some(line) = seq.ground_goal() {
                tracing::warn!("{line}");
                let text = "skylane: mission paused, GCS goal";
                shared.say(&ch.out, MavSeverity::MAV_SEVERITY_WARNING, text);
            }
        }
        let in_control = t.armed
            && t.identity
                .and_then(|id| dialect::detect(cfg.mavlink.autopilot, id).ok())
                .is_some_and(|d| d.in_control(t.custom_mode));
        let o = seq.tick(&Input {
            now,
            pos: t.state.pos,
            reached: shared.goal_reached.load(Ordering::Relaxed),
            in_control,
            current,
        });
        act(&shared, &ch, target, &o, &mut handed);
        let paused = seq
            .paused()
            .map(|_| MissionWait::Paused(seq.item().unwrap_or(0)));
        wait(&shared, paused);
    }
}

/// Carries out one tick's output.
fn act(
    shared: &Shared,
    ch: &MissionChannels,
    target: (u8, u8),
    o: &sequencer::Output,
    handed: &mut Option<Vec3>,
) {
    for (seq, text) in &o.reached {
        tracing::info!("mission item {seq}: {text}");
        shared.queue(&ch.out, Dest::All, messages::item_reached(*seq));
        shared.say(
            &ch.out,
            MavSeverity::MAV_SEVERITY_INFO,
            &format!("skylane: {text}"),
        );
    }
    if let Some(n) = &o.news {
        tracing::info!("{n}");
        let text = if n.starts_with("mission paused") {
            "skylane: mission paused (override)"
        } else if n.starts_with("mission resumed") {
            "skylane: mission resumed"
        } else {
            "skylane: mission complete"
        };
        shared.say(&ch.out, MavSeverity::MAV_SEVERITY_INFO, text);
    }
    if let Some(v) = o.speed {
        shared.cruise.store(v.to_bits(), Ordering::Relaxed);
        tracing::info!("mission: cruise speed {v:.1} m/s");
    }
    if let Some(g) = o.goal {
        shared.goal_reached.store(false, Ordering::Relaxed);
        *handed = Some(g);
        ch.goal.send_replace(Some(g));
    }
    if let Some(next) = o.set_current {
        shared.queue(
            &ch.out,
            Dest::Autopilot,
            messages::set_current(next, target),
        );
    }
    if o.land {
        tracing::info!("mission: commanding the autopilot's LAND (MAV_CMD_NAV_LAND)");
        let msg = messages::command(MavCmd::MAV_CMD_NAV_LAND, [0.0; 7], target);
        shared.queue(&ch.out, Dest::Autopilot, msg);
    }
}
