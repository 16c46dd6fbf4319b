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

pub mod resend;
pub mod sequencer;

use std::sync::Arc;
use std::sync::atomic::Ordering;

use mavlink::dialects::ardupilotmega::{MavCmd, MavMissionType, MavSeverity};
use skylane_model::geo::GeoPoint;
use tokio::sync::{mpsc, watch};
use tokio_util::sync::CancellationToken;

use super::fence::Fence;
use super::fence::download::{Ask, Download, MAX_MISSION_ITEMS, RETRY_AFTER_S};
use super::waits::MissionWait;
use super::{Dest, Outgoing, Shared, Telemetry, messages};
use crate::control::dialect::{self, Stack};
use crate::geometry::Vec3;
use crate::mission::{self, Checks, Frames, ItemZero, Mission, MissionError, RawMissionItem};
use crate::world::World;
use resend::{LAND_PARAMS, Resend};
use sequencer::{Input, Replaced, Sequencer};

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
        MissionError::Unplaceable { seq, why } if why.contains("no global position") => {
            (*seq, "no global position".into())
        }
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

/// A mission's points can be placed: through the anchor, or the local frame flown (no GPS:
/// LOCAL_NED items; global ones are refused).
fn placeable(t: &Telemetry, local_frame: bool) -> bool {
    t.anchor.can_place() || local_frame
}

/// A download asked for a new mission id is over (done or failed) for [`RETRY_AFTER_S`]:
/// the id may be asked for again (not only at the [`BACKSTOP_S`] backstop).
fn ask_again(asked: bool, busy: bool, now: f64, asked_at: f64) -> bool {
    asked && !busy && now >= asked_at + RETRY_AFTER_S
}

/// In the local frame (no GPS) an item that does not place is a global one: says why.
fn no_gps(e: MissionError, local: bool) -> MissionError {
    match e {
        MissionError::Unplaceable { seq, why } if local => MissionError::Unplaceable {
            seq,
            why: format!("no global position (no GPS: only LOCAL_NED items are flown; {why})"),
        },
        e => e,
    }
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
    // The generation of the goal handed out (`Shared::goal_tag`): only its reach counts.
    let mut handed_gen = 0u64;
    let mut landing: Option<Resend<()>> = None;
    let mut setting: Option<Resend<u16>> = None;
    let mut asked_at = f64::NEG_INFINITY;
    // Where a mission changed mid-flight paused (the waits reporter says it).
    let mut changed_at: Option<u16> = None;
    wait(&shared, Some(MissionWait::Download));
    let mut tick = tokio::time::interval(shared.wall(TICK_S));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    loop {
        let now = shared.now();
        let t = *ch.tel.borrow();
        let stack = t
            .identity
            .and_then(|i| dialect::stack_of(cfg.mavlink.autopilot, i.autopilot));
        // No GPS (the local frame flown): LOCAL_NED items are flown, global ones refused.
        let ready = t.heartbeat_at.is_some()
            && placeable(&t, shared.local_frame.load(Ordering::Relaxed))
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
                    if changed && ready && !dl.busy() {
                        asked_for = Some(id);
                        asked_at = now;
                        dl.start(now)
                    } else {
                        Default::default()
                    }
                }
                None => break,
            },
            _ = tick.tick() => {
                // A download for a new mission id that failed: asked again after a while,
                // not only at the backstop.
                if ask_again(asked_for.is_some(), dl.busy(), now, asked_at) {
                    asked_for = None;
                }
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
            let local = shared.local_frame.load(Ordering::Relaxed);
            match read(&list.0, stack, &t, &world, &fence, &profile).map_err(|e| no_gps(e, local)) {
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
                        let at = flying.as_ref().and_then(|f| f.item());
                        let kept = match flying.as_mut() {
                            Some(f) => f.replace(m, t.state.pos, cfg.mission.auto_engage),
                            None => {
                                flying = Some(Sequencer::new(m));
                                Replaced::New
                            }
                        };
                        match kept {
                            Replaced::Kept(Some(g)) => {
                                handed_gen = hand(&shared, &ch, &mut handed, Some(g));
                            }
                            Replaced::Kept(None) => {}
                            Replaced::Changed(news) => {
                                tracing::warn!("{news}");
                                let n = at.unwrap_or(0);
                                let paused = flying.as_ref().is_some_and(|f| f.paused().is_some());
                                let text = if paused {
                                    changed_at = at;
                                    format!("skylane: mission changed, paused at item {n}")
                                } else {
                                    format!("skylane: mission changed at item {n}, flying new")
                                };
                                shared.say(&ch.out, MavSeverity::MAV_SEVERITY_WARNING, &text);
                                shared.cruise.store(0, Ordering::Relaxed);
                                // Holds (a ground station's goal stays flown).
                                let gcs = flying.as_ref().and_then(|f| f.paused())
                                    == Some(sequencer::Pause::GroundGoal);
                                if !gcs {
                                    handed_gen = hand(&shared, &ch, &mut handed, None);
                                }
                                landing = None;
                                setting = None;
                            }
                            Replaced::New => {
                                // A new mission flies at the profile's cruise.
                                shared.cruise.store(0, Ordering::Relaxed);
                            }
                        }
                    }
                    refused = None;
                }
                Err(e) => {
                    // Never half flown: the old mission stops too, the vehicle holds.
                    if flying.take().is_some() || handed.is_some() {
                        handed_gen = hand(&shared, &ch, &mut handed, None);
                    }
                    shared.cruise.store(0, Ordering::Relaxed);
                    landing = None;
                    setting = None;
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
            handed_gen = 0;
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
            reached: shared.goal_tag.is_reached(handed_gen),
            in_control,
            current,
        });
        if let Some(g) = o.goal {
            handed_gen = hand(&shared, &ch, &mut handed, Some(g));
        }
        if let Some(next) = o.set_current {
            setting = Some(Resend::new(next, now));
        }
        if o.land {
            landing = Some(Resend::new((), now));
        }
        act(&shared, &ch, target, &o);
        // LAND again until the autopilot left the control mode (its LAND) or disarmed.
        if let Some(l) = landing.as_mut() {
            match l.due(now, !in_control) {
                Ok(Some(())) => land(&shared, &ch, target),
                Ok(None) => {}
                Err(()) => {
                    landing = None;
                    let line = "mission: the autopilot did not take LAND (still in the \
                                control mode after the retries): land it from the ground station";
                    tracing::warn!("{line}");
                    let text = "skylane: LAND not taken, land manually";
                    shared.say(&ch.out, MavSeverity::MAV_SEVERITY_CRITICAL, text);
                }
            }
        }
        // The current item the autopilot echoes must be the one set (PX4 ignores a
        // set-current during a transfer): set again, bounded, only with control.
        if let Some(s) = setting.as_mut() {
            let taken = current == Some(s.what);
            match s.due(now, taken || !in_control) {
                Ok(Some(next)) => {
                    let msg = messages::set_current(next, target);
                    shared.queue(&ch.out, Dest::Autopilot, msg);
                }
                Ok(None) if taken => setting = None,
                Ok(None) => {}
                Err(next) => {
                    setting = None;
                    tracing::warn!(
                        "mission: the autopilot's current item stays {current:?}, not {next}"
                    );
                }
            }
        }
        if seq.paused().is_none() {
            changed_at = None;
        }
        let paused = seq
            .paused()
            .map(|_| MissionWait::Paused(seq.item().or(changed_at).unwrap_or(0)));
        wait(&shared, paused);
    }
}

/// Hands goal `g` to the goal watch (`None`: hold): its generation.
fn hand(shared: &Shared, ch: &MissionChannels, handed: &mut Option<Vec3>, g: Option<Vec3>) -> u64 {
    shared.goal_reached.store(false, Ordering::Relaxed);
    *handed = g;
    ch.goal.send_replace(g);
    shared.goal_tag.handed()
}

/// Commands the autopilot's LAND.
fn land(shared: &Shared, ch: &MissionChannels, target: (u8, u8)) {
    tracing::info!("mission: commanding the autopilot's LAND (MAV_CMD_NAV_LAND)");
    let msg = messages::command(MavCmd::MAV_CMD_NAV_LAND, LAND_PARAMS, target);
    shared.queue(&ch.out, Dest::Autopilot, msg);
}

/// Carries out one tick's output (the goal is handed out by the caller).
fn act(shared: &Shared, ch: &MissionChannels, target: (u8, u8), o: &sequencer::Output) {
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
        let text = if n.starts_with("mission changed") {
            "skylane: mission changed on the autopilot"
        } else if n.starts_with("mission paused") {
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
    if let Some(next) = o.set_current {
        shared.queue(
            &ch.out,
            Dest::Autopilot,
            messages::set_current(next, target),
        );
    }
    if o.land {
        land(shared, ch, target);
    }
}

#[cfg(test)]
#[path = "mod_tests.rs"]
mod tests;
