//! `skylane run`: the daemon. Signals: SIGTERM/SIGINT stop the setpoints, say so and exit 0;
//! SIGHUP reloads the world file and replans.

use std::sync::Arc;
use std::time::Duration;

use anyhow::{Context, anyhow};
use mavlink::dialects::ardupilotmega::MavSeverity;
use tokio::signal::unix::{SignalKind, signal};
use tokio_util::sync::CancellationToken;

use super::RunArgs;
use crate::config::{Config, MissionKind, RawConfig};
use crate::daemon::Daemon;
use crate::world::World;

/// The config file with the command line applied on top, then validated (once).
pub fn resolve(args: &RunArgs) -> anyhow::Result<Config> {
    let mut cfg = match &args.config {
        Some(p) => RawConfig::load(p)?,
        None => RawConfig::default(),
    };
    // The keys the flags set, so that an error in one names the flag rather than the file.
    let mut flags = Vec::new();
    if !args.links.is_empty() {
        cfg.mavlink.links = args.links.clone();
        flags.push(("mavlink.links", "--mavlink"));
    }
    if let Some(w) = &args.world {
        cfg.world = Some(w.clone());
    }
    if let Some(g) = args.goal {
        cfg.mission.goal = Some([g.x, g.y, g.z]);
        flags.push(("mission.goal", "--goal"));
    }
    if let Some(p) = args.profile {
        cfg.vehicle.profile = p;
        flags.push(("vehicle.", "--profile"));
    }
    if args.auto_engage {
        cfg.mission.auto_engage = true;
    }
    if let Some(m) = args.mission {
        cfg.mission.source = m.into();
        flags.push(("mission.source", "--mission"));
    }
    if let Some(a) = args.autopilot {
        cfg.mavlink.autopilot = a.into();
    }
    if let Some(d) = &args.state_dir {
        cfg.state_dir = Some(d.clone());
    }
    if let Some(t) = &args.tlog {
        cfg.log.tlog = Some(t.clone());
    }
    if let Some(k) = args.time_scale {
        cfg.control.time_scale = k;
        flags.push(("control.time_scale", "--time-scale"));
    }
    super::validate(cfg, args.config.as_deref(), &flags)
}

pub fn run(args: &RunArgs) -> anyhow::Result<()> {
    let cfg = resolve(args)?;
    // A surveil mission may fly without a world (no no-fly zones); goto needs its buildings.
    let world_path = match (&cfg.world, cfg.mission.kind) {
        (Some(p), _) => Some(p.clone()),
        (None, MissionKind::Surveil) => None,
        (None, MissionKind::Goto) => {
            return Err(anyhow!(
                "no world: give --world FILE or set `world` in the config"
            ));
        }
    };
    let world = match &world_path {
        Some(p) => World::load(p)?,
        None => World::from_boxes(0.0, []),
    };
    // What can never fly is refused here, before a link is opened or an engine armed.
    let goal_from = match (&args.goal, &args.config) {
        (Some(_), _) => "--goal".to_string(),
        (None, Some(f)) => format!("config file '{}': mission.goal", f.display()),
        (None, None) => "mission.goal".to_string(),
    };
    super::preflight::check(&cfg, Some(&world), &goal_from)?;
    if let Some(p) = &world_path {
        match world.origin {
            None => tracing::warn!(
                "world file '{}' has no `origin`: its x, y, z are taken to be the autopilot's \
                 local frame (metres from its EKF origin, wherever that is), as they are; give \
                 it an `origin` to have it placed on the Earth",
                p.display()
            ),
            Some(o) => tracing::info!(
                "world file '{}' is anchored at {}, {}, {} m AMSL: it is placed on the \
                 autopilot's EKF origin once that is known (nothing is flown before)",
                p.display(),
                o.lat,
                o.lon,
                o.alt
            ),
        }
    }
    let log_path = cfg.log.tlog.clone();
    let rt = crate::daemon::runtime().context("tokio runtime")?;
    rt.block_on(async move {
        let cancel = CancellationToken::new();
        let daemon = Daemon::start(cfg, world, cancel.clone(), false).await?;
        tracing::info!("skylane running");
        daemon.say(MavSeverity::MAV_SEVERITY_INFO, "skylane: started").await;
        let mut term = signal(SignalKind::terminate()).context("SIGTERM handler")?;
        let mut int = signal(SignalKind::interrupt()).context("SIGINT handler")?;
        let mut hup = signal(SignalKind::hangup()).context("SIGHUP handler")?;
        let why = loop {
            tokio::select! {
                _ = term.recv() => break "SIGTERM",
                _ = int.recv() => break "SIGINT",
                _ = cancel.cancelled() => break "a fatal error",
                _ = hup.recv() => match world_path.as_ref().map(|p| World::load(p)).transpose() {
                    Ok(None) => {}
                    Ok(Some(w)) => {
                        daemon.world.send_replace(Arc::new(w));
                        daemon.say(MavSeverity::MAV_SEVERITY_INFO, "skylane: world reloaded").await;
                    }
                    Err(e) => {
                        tracing::warn!("SIGHUP: {e}");
                        daemon.say(MavSeverity::MAV_SEVERITY_WARNING, "skylane: world reload failed, keeping the old one").await;
                    }
                },
            }
        };
        tracing::info!("shutting down ({why}): setpoints end, the autopilot's failsafe takes over");
        daemon.shared.notify.stopping();
        daemon.say(MavSeverity::MAV_SEVERITY_WARNING, "skylane: stopping, setpoints end").await;
        tokio::time::sleep(Duration::from_millis(50)).await;
        cancel.cancel();
        let shared = daemon.shared.clone();
        match tokio::time::timeout(Duration::from_millis(1500), daemon.join()).await {
            Ok(c) => {
                tracing::info!(?c, "skylane stopped");
                if let Some(p) = &log_path {
                    tracing::info!(
                        "tlog '{}': {} records written, {} dropped (queue full), {} errors",
                        p.display(),
                        c.tlog_written,
                        c.tlog_dropped,
                        c.tlog_errors
                    );
                }
            }
            Err(_) => {
                let c = shared.counters.snapshot();
                tracing::warn!(?c, "skylane stopped (some tasks were still finishing)");
            }
        }
        Ok(())
    })
}
