//! The daemon's background tasks besides the control loop and the planner: the send task
//! (identity, signing, the tlog), the heartbeat and counters log, the plan sidecar, and the
//! persistence of the mission and of the signing streams; the [`Daemon`] handle's `say` and `join`, and
//! the runtime.

use super::*;

/// The longest MAVLink 2 frame (280 bytes with the signature), the send buffer's size.
const MAX_FRAME: usize = 280;
/// Peers the send task expects at most (the buffer grows if there are more).
const MAX_TARGETS: usize = 64;

/// Sends queued messages with our identity, signed when signing is on; setpoints go to the
/// autopilot's address only.
pub(super) async fn send(
    shared: Arc<Shared>,
    mut rx: mpsc::Receiver<Outgoing>,
    mut signer: Option<signing::Signer>,
    cancel: CancellationToken,
) {
    let mut seq: u8 = 0;
    let mut persist_failed = false;
    // Reused for every message: the send path allocates nothing per setpoint over UDP.
    let mut bytes: Vec<u8> = Vec::with_capacity(MAX_FRAME);
    let mut targets: Vec<(usize, SocketAddr)> = Vec::with_capacity(MAX_TARGETS);
    // Whether each link's first send failure was journalled (later ones are only counted).
    let mut failure_said = vec![false; shared.links.len()];
    let id = &shared.config.mavlink;
    loop {
        let o = tokio::select! {
            _ = cancel.cancelled() => break,
            o = rx.recv() => match o { Some(o) => o, None => break },
        };
        let header = MavHeader {
            system_id: u32::from(id.autopilot_system),
            component_id: id.component,
            sequence: seq,
        };
        seq = seq.wrapping_add(1);
        link::encode_into(header, &o.msg, &mut bytes);
        if let Some(s) = signer.as_mut() {
            // The state write (about once a minute) is a small synchronous file write; it must
            // land before a timestamp beyond the old mark goes out, so it is not deferred.
            if let Err(e) = s.sign(&mut bytes, signing::now()) {
                if !persist_failed {
                    tracing::error!("{e}: a restart within a minute may reuse signing timestamps");
                }
                persist_failed = true;
            }
        }
        shared.log_frame(&bytes);
        targets.clear();
        match o.dest {
            Dest::Peer(l, a) => targets.push((l, a)),
            Dest::Autopilot | Dest::Vehicle(_) => {
                let known = match o.dest {
                    Dest::Vehicle(i) => shared
                        .vehicles
                        .lock()
                        .ok()
                        .and_then(|v| v.get(i).copied().flatten()),
                    _ => shared.autopilot.lock().ok().and_then(|a| *a),
                };
                match (known, shared.links.first()) {
                    (Some(a), _) => targets.push(a),
                    (None, Some(l)) => l.each_peer(|p| targets.push((0, p))),
                    (None, None) => {}
                }
            }
            Dest::All => {
                for (i, l) in shared.links.iter().enumerate() {
                    l.each_peer(|p| targets.push((i, p)));
                }
            }
        }
        for &(l, addr) in &targets {
            if let Some(link) = shared.links.get(l) {
                if !link.send_to(&bytes, addr).await {
                    shared.counters.send_errors.fetch_add(1, Ordering::Relaxed);
                    if let Some(said) = failure_said.get_mut(l).filter(|s| !**s) {
                        *said = true;
                        let url = shared.config.links().get(l).map(ToString::to_string);
                        tracing::warn!(
                            "link {}: a frame to {addr} could not be sent (the socket refused \
                             it, or the connection is gone or full); further failures on this \
                             link are only counted in send_errors",
                            url.unwrap_or_default()
                        );
                    }
                }
            }
        }
    }
}

/// The sidecar header of the flight log: what this config flies (the limits actually flown:
/// the surveillance airframe's in a surveil mission, not the unused `vehicle` section).
pub(super) fn tlog_header(config: &Config) -> crate::tlog::SidecarHeader {
    let world = config
        .world
        .as_ref()
        .map(|w| std::fs::canonicalize(w).unwrap_or_else(|_| w.clone()));
    crate::tlog::SidecarHeader {
        version: crate::tlog::SIDECAR_VERSION,
        mission: match config.mission.kind {
            MissionKind::Goto => "goto".into(),
            MissionKind::Surveil => "surveil".into(),
        },
        profile: config.profile(),
        world,
        goal: config.mission.goal,
        time_scale: config.control.time_scale,
        autopilot_system: config.mavlink.autopilot_system,
        autopilot_component: config.mavlink.autopilot_component,
        component: config.mavlink.component,
    }
}

/// Writes each new plan's waypoints to the flight log's sidecar.
pub(super) async fn log_plans(
    shared: Arc<Shared>,
    mut plan: watch::Receiver<Option<Arc<crate::flight::FlightPlan>>>,
    cancel: CancellationToken,
) {
    loop {
        tokio::select! {
            _ = cancel.cancelled() => break,
            r = plan.changed() => if r.is_err() { break },
        }
        let p = plan.borrow_and_update().clone();
        if let (Some(p), Some(t)) = (p, &shared.tlog) {
            t.plan(&p.plan.path);
        }
    }
}

/// Saves the mission whenever the goal or the target changes, so a restart resumes it.
pub(super) async fn persist_mission(
    shared: Arc<Shared>,
    dir: std::path::PathBuf,
    mut goal: watch::Receiver<Option<Vec3>>,
    mut target: watch::Receiver<Option<surveil::TargetFix>>,
    cancel: CancellationToken,
) {
    loop {
        let state = mission_state::MissionState {
            goal: goal.borrow_and_update().map(|g| [g.x, g.y, g.z]),
            config_goal: shared.config.mission.goal,
            target: target.borrow_and_update().map(|t| t.pos),
            config_target: shared.config.surveil.target,
        };
        let d = dir.clone();
        if let Ok(Err(e)) =
            tokio::task::spawn_blocking(move || mission_state::save(&d, &state)).await
        {
            tracing::warn!("cannot save the mission in '{}': {e}", dir.display());
        }
        tokio::select! {
            _ = cancel.cancelled() => break,
            r = goal.changed() => if r.is_err() { break },
            r = target.changed() => if r.is_err() { break },
        }
    }
}

/// Saves the signing streams' newest timestamps if they changed (off the runtime's workers);
/// `durable`: synced to the disk too.
pub(super) async fn save_signing_streams(shared: &Arc<Shared>, durable: bool) {
    if shared.verifier.is_none() {
        return;
    }
    let s = shared.clone();
    let saved =
        tokio::task::spawn_blocking(move || s.verifier.as_ref().map(|v| v.save(durable))).await;
    if let Ok(Some(Err(e))) = saved {
        tracing::warn!("{e}: after a restart, frames from the last minute could be replayed");
    }
}

/// Saves the signing streams every second (to the page cache: a killed process loses
/// nothing, and the flash sees the kernel's write-back, not a write a second) and durably at
/// shutdown, so that a restart refuses a replay of telemetry too (commands are saved the same
/// way before they are acted on).
pub(super) async fn keep_signing_streams(shared: Arc<Shared>, cancel: CancellationToken) {
    let mut every = tokio::time::interval(Duration::from_secs(1));
    loop {
        tokio::select! {
            _ = cancel.cancelled() => break,
            _ = every.tick() => save_signing_streams(&shared, false).await,
        }
    }
    save_signing_streams(&shared, true).await;
}

/// Wall seconds between the counters' log lines (info level: `RUST_LOG=skylane=info`).
pub const STATS_EVERY_S: u64 = 60;

/// HEARTBEAT at 1 Hz: ACTIVE while healthy, CRITICAL otherwise. The first one goes out at once
/// so that a router or `udpin` peer learns our address.
pub(super) async fn heartbeat(
    shared: Arc<Shared>,
    out: mpsc::Sender<Outgoing>,
    cancel: CancellationToken,
) {
    let mut tick = tokio::time::interval(shared.wall(1.0));
    let mut stats = tokio::time::interval(Duration::from_secs(STATS_EVERY_S));
    stats.tick().await;
    let mut rate = TelemetryRate::default();
    loop {
        tokio::select! {
            _ = cancel.cancelled() => break,
            _ = stats.tick() => {
                let c = shared.counters.snapshot();
                tracing::info!(?c, "skylane counters");
                continue;
            }
            _ = tick.tick() => {}
        }
        let healthy = shared.healthy.load(Ordering::Relaxed);
        shared.queue(&out, Dest::All, messages::heartbeat(healthy));
        rate.look(
            shared.now(),
            shared.counters.positions.load(Ordering::Relaxed),
        );
    }
}

/// Seconds (simulated) of telemetry over which its rate is measured and logged, once.
const RATE_WINDOW_S: f64 = 5.0;

/// Logs the position telemetry's rate once, `RATE_WINDOW_S` after the first position: the
/// journal's "telemetry rate" line (a warning below the 10 Hz the control loop needs to stay
/// fresh with margin).
#[derive(Debug, Default)]
struct TelemetryRate {
    first: Option<(f64, u64)>,
    logged: bool,
}

impl TelemetryRate {
    /// The line for `positions` received by simulated time `now`, once the window is full.
    fn line(&mut self, now: f64, positions: u64) -> Option<(bool, String)> {
        if self.logged || positions == 0 {
            return None;
        }
        let (t0, n0) = *self.first.get_or_insert((now, positions));
        if now - t0 < RATE_WINDOW_S {
            return None;
        }
        self.logged = true;
        let hz = (positions - n0) as f64 / (now - t0);
        let low = hz < 10.0;
        let hint = if low {
            ": too slow for the control loop; raise the autopilot's stream rate"
        } else {
            ""
        };
        Some((
            low,
            format!("telemetry: LOCAL_POSITION_NED at {hz:.0} Hz{hint}"),
        ))
    }

    fn look(&mut self, now: f64, positions: u64) {
        match self.line(now, positions) {
            Some((true, l)) => tracing::warn!("{l}"),
            Some((false, l)) => tracing::info!("{l}"),
            None => {}
        }
    }
}

impl Daemon {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::RawConfig;
    use crate::vehicle::{Profile, ProfileKind};

    #[test]
    fn the_telemetry_rate_is_logged_once_after_its_window() {
        let mut r = TelemetryRate::default();
        assert_eq!(r.line(1.0, 0), None, "nothing heard yet");
        assert_eq!(r.line(2.0, 10), None, "the window starts");
        assert_eq!(r.line(6.9, 250), None);
        let (low, line) = r.line(7.0, 260).unwrap();
        assert!(!low && line.ends_with("at 50 Hz"), "{line}");
        assert_eq!(r.line(20.0, 900), None, "once");
        let mut r = TelemetryRate::default();
        r.line(0.0, 1);
        let (low, line) = r.line(5.0, 6).unwrap();
        assert!(
            low && line.contains("1 Hz") && line.contains("stream rate"),
            "{line}"
        );
    }

    #[test]
    fn the_tlog_header_records_the_limits_actually_flown() {
        let mut raw = RawConfig::default();
        raw.vehicle.profile = ProfileKind::FixedWing;
        let goto = tlog_header(&raw.validate().unwrap());
        assert_eq!(
            (goto.mission.as_str(), goto.profile),
            ("goto", Profile::fixed_wing())
        );
        let mut raw = RawConfig::default();
        raw.mission.kind = MissionKind::Surveil;
        raw.surveil.fleet = vec![1, 2];
        let cfg = raw.validate().unwrap();
        let h = tlog_header(&cfg);
        assert_eq!(h.mission, "surveil");
        assert_eq!(h.profile, cfg.profile());
        assert_eq!(
            h.profile,
            crate::surveil::airframe_profile(&skylane_model::fixed_wing::FwLimits::default()),
            "the surveillance airframe, not the default vehicle section"
        );
        assert_ne!(h.profile, cfg.vehicle.resolve());
    }
}
