//! The flight-companion daemon: tokio tasks around the pure cores. Link receive and send
//! (bounded queues), the vehicle state and the plan in `watch` channels, the planner on its own
//! thread, the fixed-rate control loop, a 1 Hz heartbeat, and shutdown by CancellationToken.
//!
//! ```text
//! link rx ──► router ──► watch<Telemetry> ──┬──► control (fast) ──► SET_POSITION_TARGET_LOCAL_NED
//!                │                           │
//!                └──► watch<goal> ──► planner thread ──► watch<Arc<FlightPlan>>
//! ```
//!
//! `mission.kind: surveil` runs [`surveil`]'s planner and control loop instead (a fleet,
//! one MPC per vehicle); the link, router, send and heartbeat tasks are shared. With
//! `mavlink.signing` the send task signs every frame and the router verifies ([`signing`]).
//!
//! May import: `config`, `control`, `flight`, `mission`, `mpc`, `planner`, `surveil`, `tlog` and the model
//! crate (the cores it runs); never the CLI or the benchmarks.

pub mod anchor;
pub mod autopilot_mission;
pub mod carrot;
pub mod clock;
pub mod control;
#[cfg(test)]
mod control_tests;
mod counters;
mod error;
pub mod fence;
pub mod goal_index;
pub mod goal_tag;
mod holds_said;
pub mod link;
pub mod loop_waits;
pub mod messages;
pub mod mission_state;
pub mod notify;
pub mod pacer;
pub mod planner_task;
pub mod router;
pub mod signing;
pub mod state_file;
pub mod surveil;
mod tasks;
pub mod telemetry;
pub mod waits;

use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, AtomicU8, AtomicU32, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use mavlink::MavHeader;
use mavlink::dialects::ardupilotmega::{MavMessage, MavSeverity};
use tokio::sync::{mpsc, watch};
use tokio_util::sync::CancellationToken;

use crate::config::{Config, MissionKind, MissionSource};
use crate::geometry::Vec3;
use crate::vehicle::Sample;
use crate::world::World;
pub use clock::Clock;
pub use counters::{CounterSnapshot, Counters};
pub use error::DaemonError;
use link::Link;
pub use tasks::{STATS_EVERY_S, runtime};
use tasks::{heartbeat, keep_signing_streams, log_plans, persist_mission, send, tlog_header};
pub use telemetry::{FleetTelemetry, Telemetry};

/// Where a message goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dest {
    /// The autopilot's address.
    Autopilot,
    /// The address of fleet vehicle `i` (surveil; `surveil.fleet` order).
    Vehicle(usize),
    /// Every peer of every link.
    All,
    /// One sender.
    Peer(usize, SocketAddr),
}

/// A message to send.
#[derive(Debug, Clone)]
pub struct Outgoing {
    /// Destination.
    pub dest: Dest,
    /// The message.
    pub msg: MavMessage,
}

/// State shared by the tasks.
pub struct Shared {
    /// The validated config.
    pub config: Config,
    /// The open links (the first is the autopilot's).
    pub links: Vec<Link>,
    /// Where the autopilot was last heard.
    pub autopilot: Mutex<Option<(usize, SocketAddr)>>,
    /// Where each fleet vehicle was last heard (surveil; `surveil.fleet` order).
    pub vehicles: Mutex<Vec<Option<(usize, SocketAddr)>>>,
    /// Counters.
    pub counters: Counters,
    /// Healthy (heartbeat ACTIVE) or not (CRITICAL).
    pub healthy: AtomicBool,
    /// The goal reached (said once per goal; the mission reads [`Shared::goal_tag`]).
    pub goal_reached: AtomicBool,
    /// The goto vehicle holds instead of flying its path (no headway, a position step).
    pub holding: AtomicBool,
    /// Which goal was reached: each goal's generation ([`goal_tag::GoalTag`]).
    pub goal_tag: goal_tag::GoalTag,
    /// The autopilot's geofence is known (downloaded, its limits read) or went unanswered: a
    /// goto mission may engage.
    pub fence_settled: AtomicBool,
    /// The autopilot's fence is not understood (an item skylane cannot read under
    /// `mavlink.fence: strict`, or a fence that does not place): the goto mission does not
    /// engage and, engaged, holds. Never taken as "no fence".
    pub fence_blocked: AtomicBool,
    /// What the fence task is at while the fence is not settled ([`waits::FenceStage`]), for
    /// the control loop's wait reporter.
    pub fence_stage: AtomicU8,
    /// The world has no origin and the autopilot gave no EKF origin within
    /// `mavlink.origin_wait_s` (no GPS): the local frame is flown without the autopilot's
    /// geofence (set by the fence task; an EKF origin heard later places it all the same).
    pub local_frame: AtomicBool,
    /// Requests to engage from the ground: goals and targets accepted (the control loops
    /// engage once per request, clearing an override).
    pub engage_requests: AtomicU64,
    /// The autopilot's newest refusal of a carrot (`DO_REPOSITION`'s COMMAND_ACK), set by the
    /// router, taken by the goto control loop (which says it once and holds): the
    /// MAV_RESULT's number plus one, 0 for none (an atomic: the fast loop takes no lock).
    pub carrot_refused: AtomicU32,
    /// What the autopilot's mission waits for ([`waits::MissionWait::to_u32`]; 0: nothing),
    /// set by the mission task, said by the goto loop's waits.
    pub mission_wait: AtomicU32,
    /// The cruise speed a mission's DO_CHANGE_SPEED set, m/s as `f64` bits (0: the
    /// profile's), read by the planner.
    pub cruise: AtomicU64,
    /// The fleet slots whose autopilot refused a carrot (bit i for slot i), set by the
    /// router, taken by the surveil control loop (which holds that slot's carrots).
    pub fleet_carrots_refused: AtomicU32,
    /// The flight as the daemon saw it (demo only: telemetry and commanded acceleration).
    pub flight: Option<Mutex<Vec<Sample>>>,
    /// Benchmarks only: per-tick time from reading the telemetry to the setpoint queued, µs
    /// (capacity reserved up front, so recording does not allocate).
    pub tick_us: Option<Mutex<Vec<f32>>>,
    /// The daemon's one clock.
    pub clock: Clock,
    /// systemd notifications.
    pub notify: notify::Notifier,
    /// The flight log (`--tlog`, `log.tlog`), if one is written.
    pub tlog: Option<crate::tlog::TlogWriter>,
    /// Signing on: the verifier of received frames (one for every link, so a frame replayed
    /// onto another link is still a replay).
    pub verifier: Option<signing::StreamsFile>,
}

impl Shared {
    /// The state at start for `config` on `clock`: no link, vehicle, log or verifier yet,
    /// healthy, no goal reached, the fence not settled, nothing recorded.
    pub fn new(config: Config, clock: Clock, notify: notify::Notifier) -> Self {
        Shared {
            config,
            links: Vec::new(),
            autopilot: Mutex::new(None),
            vehicles: Mutex::new(Vec::new()),
            counters: Counters::default(),
            healthy: AtomicBool::new(true),
            goal_reached: AtomicBool::new(false),
            holding: AtomicBool::new(false),
            goal_tag: goal_tag::GoalTag::default(),
            fence_settled: AtomicBool::new(false),
            fence_blocked: AtomicBool::new(false),
            fence_stage: AtomicU8::new(0),
            local_frame: AtomicBool::new(false),
            carrot_refused: AtomicU32::new(0),
            fleet_carrots_refused: AtomicU32::new(0),
            engage_requests: AtomicU64::new(0),
            cruise: AtomicU64::new(0),
            mission_wait: AtomicU32::new(0),
            flight: None,
            tick_us: None,
            clock,
            notify,
            tlog: None,
            verifier: None,
        }
    }

    /// Simulated seconds since start (wall seconds times `time_scale`).
    pub fn now(&self) -> f64 {
        self.clock.now()
    }

    /// Logs a frame received (that parsed) or sent; never waits.
    pub fn log_frame(&self, frame: &[u8]) {
        if let Some(t) = &self.tlog {
            t.frame(frame);
        }
    }

    /// A wall-clock duration for `sim_seconds` of simulated time.
    pub fn wall(&self, sim_seconds: f64) -> Duration {
        self.clock.wall(sim_seconds)
    }

    /// Queues `msg` for `dest` without waiting; a full queue drops it and counts it.
    pub fn queue(&self, out: &mpsc::Sender<Outgoing>, dest: Dest, msg: MavMessage) -> bool {
        match out.try_send(Outgoing { dest, msg }) {
            Ok(()) => true,
            Err(mpsc::error::TrySendError::Full(_)) => {
                self.counters.queue_full.fetch_add(1, Ordering::Relaxed);
                false
            }
            Err(mpsc::error::TrySendError::Closed(_)) => false,
        }
    }

    /// Queues a STATUSTEXT to every peer (see [`Shared::queue`]).
    pub fn say(&self, out: &mpsc::Sender<Outgoing>, severity: MavSeverity, text: &str) {
        self.queue(out, Dest::All, messages::statustext(severity, text));
    }
}

/// Handles for the outside (tests, the demo): channels and the shared state.
pub struct Daemon {
    /// Shared state.
    pub shared: Arc<Shared>,
    /// The goal (set it to fly elsewhere).
    pub goal: watch::Sender<Option<Vec3>>,
    /// The world (send a new one to replan).
    pub world: watch::Sender<Arc<World>>,
    /// The newest plan.
    pub plan: watch::Receiver<Option<Arc<crate::flight::FlightPlan>>>,
    /// The newest telemetry.
    pub telemetry: watch::Receiver<Telemetry>,
    /// The newest telemetry of the fleet (surveil).
    pub fleet: watch::Receiver<FleetTelemetry>,
    /// The surveillance target (set it to move the target; `None` = the fleet loiters).
    pub target: watch::Sender<Option<surveil::TargetFix>>,
    /// The newest fleet references (surveil).
    pub fleet_plan: watch::Receiver<surveil::SharedPlan>,
    tasks: tokio::task::JoinSet<()>,
    planner: Option<std::thread::JoinHandle<()>>,
    out: mpsc::Sender<Outgoing>,
}

impl Daemon {
    /// Opens the links and starts every task; `record` keeps the flight for the demo's plots.
    /// The config was validated when it was made ([`crate::config::RawConfig::validate`]); what
    /// can still fail here is what needs the machine: a link's host that does not resolve or a
    /// port taken, the signing key file, the state directory, the tlog.
    pub async fn start(
        config: Config,
        world: World,
        cancel: CancellationToken,
        record: bool,
    ) -> Result<Daemon, DaemonError> {
        let clock = Clock::start(config.control.time_scale);
        Daemon::start_with(config, world, cancel, record, 0, clock).await
    }

    /// As [`Daemon::start`], also timing up to `ticks` control ticks (benchmarks), on `clock`
    /// (a lockstep clock for a SITL in this process, [`Clock::lockstep`]).
    pub async fn start_with(
        config: Config,
        world: World,
        cancel: CancellationToken,
        record: bool,
        ticks: usize,
        clock: Clock,
    ) -> Result<Daemon, DaemonError> {
        let (verifier, signer) = match &config.mavlink.signing {
            Some(sc) => {
                let key = signing::Key::load(&sc.key_file)?;
                let dir = config.state_directory().ok_or(DaemonError::NoStateDir)?;
                let signer =
                    signing::Signer::open(key.clone(), sc.link_id, Some(&dir), signing::now())?;
                let verifier = signing::StreamsFile::open(key, Some(&dir))?;
                (Some(verifier), Some(signer))
            }
            None => (None, None),
        };
        // The tasks serving stream links (TCP, serial) join the daemon's set from the start.
        let mut tasks = tokio::task::JoinSet::new();
        let mut links = Vec::new();
        for addr in config.links() {
            let link = Link::open(addr, &mut tasks, &cancel)
                .await
                .map_err(DaemonError::Link)?;
            match link.local_addr() {
                Some(local) => tracing::info!("link up: {addr} (local {local})"),
                None => tracing::info!("link up: {addr}"),
            }
            links.push(link);
        }
        let state_dir = config.state_directory();
        let saved = match &state_dir {
            Some(dir) => mission_state::load(dir).unwrap_or_else(|e| {
                tracing::warn!("{e}; starting from the config's mission");
                None
            }),
            None => None,
        };
        let resumed = saved.as_ref().map(|s| {
            (
                s.resumed_goal(config.mission.goal),
                s.resumed_target(config.surveil.target),
            )
        });
        let (goal_start, target_start) =
            resumed.unwrap_or((config.mission.goal, config.surveil.target));
        if saved.is_some()
            && (goal_start, target_start) != (config.mission.goal, config.surveil.target)
        {
            tracing::warn!(?goal_start, ?target_start, "resuming the saved mission");
        }
        // The autopilot's mission is downloaded again: a saved goal is not flown.
        let goal0 = goal_start
            .filter(|_| config.mission.source == MissionSource::Goal)
            .map(|g| Vec3::new(g[0], g[1], g[2]));
        let fleet0 = FleetTelemetry::new(&config.surveil.fleet, world.origin)
            .forced(config.mavlink.autopilot);
        let target0 = target_start.map(|pos| surveil::TargetFix {
            pos,
            vel: config.surveil.target_velocity,
            at: 0.0,
        });
        let counters = Counters::default();
        let tlog = match &config.log.tlog {
            Some(path) => {
                let w = crate::tlog::TlogWriter::create(
                    path,
                    &tlog_header(&config),
                    counters.tlog.clone(),
                )?;
                if w.path() != path.as_path() {
                    tracing::warn!(
                        "tlog '{}' exists and is kept: this run logs to '{}'",
                        path.display(),
                        w.path().display()
                    );
                }
                Some(w)
            }
            None => None,
        };
        let vehicles = vec![None; fleet0.vehicles().len()];
        let mut state = Shared::new(config, clock, notify::Notifier::from_env());
        state.vehicles = Mutex::new(vehicles);
        state.links = links;
        state.counters = counters;
        state.flight = record.then(|| Mutex::new(Vec::new()));
        state.tick_us = (ticks > 0).then(|| Mutex::new(Vec::with_capacity(ticks)));
        state.tlog = tlog;
        state.verifier = verifier;
        let shared = Arc::new(state);
        let (out_tx, out_rx) = mpsc::channel::<Outgoing>(256);
        let (tel_tx, tel_rx) = watch::channel(
            Telemetry::new(shared.config.mavlink.autopilot_system, world.origin)
                .forced(shared.config.mavlink.autopilot),
        );
        let (goal_tx, goal_rx) = watch::channel(goal0);
        let (world_tx, base_rx) = watch::channel(Arc::new(world));
        // A goto mission flies the world file with the autopilot's geofence (the fence task
        // publishes it); a surveil mission the world file.
        let (flown_tx, flown_rx) = watch::channel(base_rx.borrow().clone());
        let world_rx = match shared.config.mission.kind {
            MissionKind::Goto => flown_rx,
            MissionKind::Surveil => base_rx.clone(),
        };
        let (fence_tx, fence_rx) = watch::channel(Arc::new(fence::Fence::default()));
        let (news_tx, news_rx) = mpsc::channel(64);
        let (mission_tx, mission_rx) = mpsc::channel(64);
        let (plan_tx, plan_rx) = watch::channel(None);
        let (fleet_tx, fleet_rx) = watch::channel(fleet0);
        let (target_tx, target_rx) = watch::channel(target0);
        let (fleet_plan_tx, fleet_plan_rx) = watch::channel(None);
        let goals = Arc::new(goal_index::GoalIndex::default());
        for i in 0..shared.links.len() {
            let ch = router::Channels {
                tel: tel_tx.clone(),
                goal: goal_tx.clone(),
                world: world_rx.clone(),
                goals: goals.clone(),
                fence: fence_rx.clone(),
                fence_news: news_tx.clone(),
                mission_news: mission_tx.clone(),
                fleet: fleet_tx.clone(),
                target: target_tx.clone(),
                out: out_tx.clone(),
            };
            tasks.spawn(router::receive(shared.clone(), i, ch, cancel.clone()));
        }
        tasks.spawn(send(shared.clone(), out_rx, signer, cancel.clone()));
        tasks.spawn(heartbeat(shared.clone(), out_tx.clone(), cancel.clone()));
        if shared.verifier.is_some() {
            tasks.spawn(keep_signing_streams(shared.clone(), cancel.clone()));
        }
        if let Some(dir) = state_dir {
            tasks.spawn(persist_mission(
                shared.clone(),
                dir,
                goal_rx.clone(),
                target_rx.clone(),
                cancel.clone(),
            ));
        }
        let planner = match shared.config.mission.kind {
            MissionKind::Goto => {
                let ch = fence::FenceChannels {
                    tel: tel_rx.clone(),
                    base: base_rx,
                    flown: flown_tx,
                    fence: fence_tx,
                    news: news_rx,
                    out: out_tx.clone(),
                };
                tasks.spawn(fence::run(shared.clone(), ch, cancel.clone()));
                if shared.config.mission.source == MissionSource::Autopilot {
                    let ch = autopilot_mission::MissionChannels {
                        tel: tel_rx.clone(),
                        world: world_rx.clone(),
                        fence: fence_rx.clone(),
                        news: mission_rx,
                        goal: goal_tx.clone(),
                        out: out_tx.clone(),
                    };
                    tasks.spawn(autopilot_mission::run(shared.clone(), ch, cancel.clone()));
                }
                if shared.tlog.is_some() {
                    tasks.spawn(log_plans(shared.clone(), plan_rx.clone(), cancel.clone()));
                }
                tasks.spawn(goal_index::keep(
                    goals.clone(),
                    world_rx.clone(),
                    cancel.clone(),
                ));
                tasks.spawn(control::run(
                    shared.clone(),
                    tel_rx.clone(),
                    plan_rx.clone(),
                    goal_rx.clone(),
                    fence_rx.clone(),
                    out_tx.clone(),
                    cancel.clone(),
                ));
                planner_task::spawn(
                    shared.clone(),
                    tel_rx.clone(),
                    goal_rx,
                    world_rx,
                    plan_tx,
                    out_tx.clone(),
                    cancel.clone(),
                )
            }
            MissionKind::Surveil => {
                tasks.spawn(surveil::control::run(
                    shared.clone(),
                    fleet_rx.clone(),
                    fleet_plan_rx.clone(),
                    out_tx.clone(),
                    cancel.clone(),
                ));
                surveil::planner::spawn(
                    shared.clone(),
                    fleet_rx.clone(),
                    target_rx,
                    world_rx,
                    fleet_plan_tx,
                    out_tx.clone(),
                    cancel.clone(),
                )
            }
        };
        Ok(Daemon {
            shared,
            goal: goal_tx,
            world: world_tx,
            plan: plan_rx,
            telemetry: tel_rx,
            fleet: fleet_rx,
            target: target_tx,
            fleet_plan: fleet_plan_rx,
            tasks,
            planner: Some(planner),
            out: out_tx,
        })
    }
}
