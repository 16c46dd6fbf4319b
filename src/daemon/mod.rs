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

pub mod clock;
pub mod control;
#[cfg(test)]
mod control_tests;
pub mod link;
pub mod messages;
pub mod mission_state;
pub mod notify;
pub mod planner_task;
pub mod router;
pub mod signing;
pub mod state_file;
pub mod surveil;
mod tasks;
pub mod telemetry;

use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use mavlink::MavHeader;
use mavlink::dialects::common::{MavMessage, MavSeverity};
use serde::Serialize;
use tokio::sync::{mpsc, watch};
use tokio_util::sync::CancellationToken;

use crate::config::{Config, MissionKind};
use crate::geometry::Vec3;
use crate::vehicle::Sample;
use crate::world::World;
pub use clock::Clock;
use link::Link;
pub use tasks::STATS_EVERY_S;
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

/// Counters of a run (reported in logs, the demo summary and benchmarks).
#[derive(Debug, Default)]
pub struct Counters {
    /// Telemetry from systems other than the configured autopilot, dropped.
    pub foreign: AtomicU64,
    /// Frames that failed to decode or MAVLink 1 frames.
    pub bad_frames: AtomicU64,
    /// Position messages refused (NaN, absurd).
    pub bad_telemetry: AtomicU64,
    /// Outgoing messages dropped because the send queue was full.
    pub queue_full: AtomicU64,
    /// Datagrams the socket refused to send.
    pub send_errors: AtomicU64,
    /// Setpoints queued for sending.
    pub setpoints: AtomicU64,
    /// Positions (LOCAL_POSITION_NED) taken from the autopilot or the fleet.
    pub positions: AtomicU64,
    /// Commands that failed the last check (not finite or beyond `a_max`) and were not sent.
    pub refused_commands: AtomicU64,
    /// Control ticks that took longer than the period.
    pub overruns: AtomicU64,
    /// Times telemetry went stale.
    pub stale: AtomicU64,
    /// Plans made.
    pub replans: AtomicU64,
    /// Plans that failed.
    pub plan_failures: AtomicU64,
    /// MPC solver fallbacks.
    pub solver_fallbacks: AtomicU64,
    /// Goals accepted / denied from the GCS.
    pub goals_accepted: AtomicU64,
    /// Goals denied.
    pub goals_denied: AtomicU64,
    /// The tlog writer's records written, dropped (queue full) and errors.
    pub tlog: Arc<crate::tlog::TlogStats>,
    /// Commands from a system not in `mavlink.gcs_systems`, DENIED.
    pub commands_refused: AtomicU64,
    /// Signing on: unsigned frames refused (commands always, telemetry by policy).
    pub unsigned_refused: AtomicU64,
    /// Signing on: frames with a wrong signature (not our key, or altered).
    pub bad_signatures: AtomicU64,
    /// Signing on: frames signed with our key but an old or repeated timestamp (replays).
    pub replayed: AtomicU64,
}

/// A copy of the counters.
#[derive(Debug, Clone, Copy, Default, Serialize)]
#[expect(missing_docs, reason = "mirrors `Counters`, documented there")]
pub struct CounterSnapshot {
    pub foreign: u64,
    pub bad_frames: u64,
    pub bad_telemetry: u64,
    pub queue_full: u64,
    pub send_errors: u64,
    pub setpoints: u64,
    pub positions: u64,
    pub refused_commands: u64,
    pub overruns: u64,
    pub stale: u64,
    pub replans: u64,
    pub plan_failures: u64,
    pub solver_fallbacks: u64,
    pub goals_accepted: u64,
    pub goals_denied: u64,
    pub tlog_written: u64,
    pub tlog_dropped: u64,
    pub tlog_errors: u64,
    pub commands_refused: u64,
    pub unsigned_refused: u64,
    pub bad_signatures: u64,
    pub replayed: u64,
}

impl Counters {
    /// A snapshot.
    pub fn snapshot(&self) -> CounterSnapshot {
        let g = |a: &AtomicU64| a.load(Ordering::Relaxed);
        CounterSnapshot {
            foreign: g(&self.foreign),
            bad_frames: g(&self.bad_frames),
            bad_telemetry: g(&self.bad_telemetry),
            queue_full: g(&self.queue_full),
            send_errors: g(&self.send_errors),
            setpoints: g(&self.setpoints),
            positions: g(&self.positions),
            refused_commands: g(&self.refused_commands),
            overruns: g(&self.overruns),
            stale: g(&self.stale),
            replans: g(&self.replans),
            plan_failures: g(&self.plan_failures),
            solver_fallbacks: g(&self.solver_fallbacks),
            goals_accepted: g(&self.goals_accepted),
            goals_denied: g(&self.goals_denied),
            tlog_written: g(&self.tlog.written),
            tlog_dropped: g(&self.tlog.dropped),
            tlog_errors: g(&self.tlog.errors),
            commands_refused: g(&self.commands_refused),
            unsigned_refused: g(&self.unsigned_refused),
            bad_signatures: g(&self.bad_signatures),
            replayed: g(&self.replayed),
        }
    }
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
    /// The goal reached.
    pub goal_reached: AtomicBool,
    /// Requests to engage from the ground: goals and targets accepted (the control loops
    /// engage once per request, clearing an override).
    pub engage_requests: AtomicU64,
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
    ) -> Result<Daemon, String> {
        Daemon::start_with(config, world, cancel, record, 0).await
    }

    /// As [`Daemon::start`], also timing up to `ticks` control ticks (benchmarks).
    pub async fn start_with(
        config: Config,
        world: World,
        cancel: CancellationToken,
        record: bool,
        ticks: usize,
    ) -> Result<Daemon, String> {
        let (verifier, signer) = match &config.mavlink.signing {
            Some(sc) => {
                let key = signing::Key::load(&sc.key_file)?;
                let dir = config.state_directory().ok_or(
                    "signing needs a state directory to keep its timestamp in: set state_dir \
                     (or run under systemd with StateDirectory=)",
                )?;
                let signer =
                    signing::Signer::open(key.clone(), sc.link_id, Some(&dir), signing::now())?;
                let verifier = signing::StreamsFile::open(key, Some(&dir))?;
                (Some(verifier), Some(signer))
            }
            None => (None, None),
        };
        let mut links = Vec::new();
        for addr in config.links() {
            let link = Link::open(addr).await?;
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
        let goal0 = goal_start.map(|g| Vec3::new(g[0], g[1], g[2]));
        let fleet0 = FleetTelemetry::new(&config.surveil.fleet);
        let target0 = target_start.map(|pos| surveil::TargetFix {
            pos,
            vel: config.surveil.target_velocity,
            at: 0.0,
        });
        let counters = Counters::default();
        let tlog = match &config.log.tlog {
            Some(path) => Some(crate::tlog::TlogWriter::create(
                path,
                &tlog_header(&config),
                counters.tlog.clone(),
            )?),
            None => None,
        };
        let clock = Clock::start(config.control.time_scale);
        let shared = Arc::new(Shared {
            vehicles: Mutex::new(vec![None; fleet0.vehicles().len()]),
            config,
            links,
            autopilot: Mutex::new(None),
            counters,
            healthy: AtomicBool::new(true),
            goal_reached: AtomicBool::new(false),
            engage_requests: AtomicU64::new(0),
            flight: record.then(|| Mutex::new(Vec::new())),
            tick_us: None,
            clock,
            notify: notify::Notifier::from_env(),
            tlog,
            verifier,
        });
        let shared = if ticks > 0 {
            let mut s =
                Arc::try_unwrap(shared).map_err(|_| "daemon state shared too early".to_string())?;
            s.tick_us = Some(Mutex::new(Vec::with_capacity(ticks)));
            Arc::new(s)
        } else {
            shared
        };
        let (out_tx, out_rx) = mpsc::channel::<Outgoing>(256);
        let (tel_tx, tel_rx) = watch::channel(Telemetry {
            sysid: shared.config.mavlink.autopilot_system,
            ..Telemetry::default()
        });
        let (goal_tx, goal_rx) = watch::channel(goal0);
        let (world_tx, world_rx) = watch::channel(Arc::new(world));
        let (plan_tx, plan_rx) = watch::channel(None);
        let (fleet_tx, fleet_rx) = watch::channel(fleet0);
        let (target_tx, target_rx) = watch::channel(target0);
        let (fleet_plan_tx, fleet_plan_rx) = watch::channel(None);
        let mut tasks = tokio::task::JoinSet::new();
        for i in 0..shared.links.len() {
            let ch = router::Channels {
                tel: tel_tx.clone(),
                goal: goal_tx.clone(),
                world: world_rx.clone(),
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
                if shared.tlog.is_some() {
                    tasks.spawn(log_plans(shared.clone(), plan_rx.clone(), cancel.clone()));
                }
                tasks.spawn(control::run(
                    shared.clone(),
                    tel_rx.clone(),
                    plan_rx.clone(),
                    goal_rx.clone(),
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

    /// Sends a STATUSTEXT to every peer.
    pub async fn say(&self, severity: MavSeverity, text: &str) {
        let _ = self
            .out
            .send(Outgoing {
                dest: Dest::All,
                msg: messages::statustext(severity, text),
            })
            .await;
    }

    /// Waits for every task to finish (after the token is cancelled).
    pub async fn join(mut self) -> CounterSnapshot {
        while let Some(r) = self.tasks.join_next().await {
            if let Err(e) = r {
                tracing::error!("a daemon task failed: {e}");
            }
        }
        if let Some(p) = self.planner.take() {
            match tokio::task::spawn_blocking(move || p.join()).await {
                Ok(Ok(())) => {}
                Ok(Err(_)) => tracing::error!("the planner thread panicked"),
                Err(e) => tracing::error!("joining the planner thread failed: {e}"),
            }
        }
        let shared = self.shared.clone();
        let _ = tokio::task::spawn_blocking(move || {
            if let Some(t) = &shared.tlog {
                t.close();
            }
        })
        .await;
        self.shared.counters.snapshot()
    }
}

/// The runtime the daemon runs on: two workers (the companion computers it targets have few
/// cores; the planner has a thread of its own).
pub fn runtime() -> std::io::Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
}
