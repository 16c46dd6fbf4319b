//! The SITL's I/O shell: opens the links (UDP, TCP, serial), paces the deterministic [`Core`]
//! against the wall clock (`time_scale` simulated seconds per second), sends its datagrams to
//! the links' peers, and records the ground truth.
//!
//! May import every library module: it is the top of the library (the binary is above it).

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Receiver;

use crate::clock::PHYSICS_HZ;
use crate::config::{SitlConfig, SitlConfigError, VehicleModel};
use crate::core::{Core, Counters, Target};
use crate::link::{Inbound, Link, LinkError, LinkStats, channel};
use crate::pace::Pace;
use crate::record::Recorder;

/// Why a SITL could not start or stopped early.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The config breaks a rule of [`SitlConfig::validate`].
    #[error(transparent)]
    Config(#[from] SitlConfigError),
    /// A link could not be opened (the link's own message, naming the URL).
    #[error(transparent)]
    Link(#[from] LinkError),
    /// The `--record` file could not be created.
    #[error("--record {}: {cause}", path.display())]
    RecordCreate {
        /// The file.
        path: PathBuf,
        /// The OS error.
        cause: std::io::Error,
    },
    /// A row of the `--record` file could not be written.
    #[error("--record: {0}")]
    RecordWrite(std::io::Error),
}

/// Runs until `stop` is set or `duration` has passed; returns the counters. A config that
/// [`SitlConfig::validate`] refuses is an error before any socket is opened.
pub fn run(cfg: SitlConfig, stop: Arc<AtomicBool>) -> Result<Counters, RunError> {
    Sitl::open(cfg)?.run(stop)
}

/// A SITL whose links are open (bound, listening, connecting) but whose clock has not
/// started: a caller can learn the ports the system chose ([`Sitl::local_addrs`]) before
/// telling a peer.
#[derive(Debug)]
pub struct Sitl {
    cfg: SitlConfig,
    links: Vec<Link>,
    rx: Receiver<Inbound>,
}

impl Sitl {
    /// Validates `cfg` and opens its links.
    pub fn open(cfg: SitlConfig) -> Result<Sitl, RunError> {
        cfg.validate()?;
        let (tx, rx) = channel();
        let stats = Arc::new(LinkStats::default());
        let mut links: Vec<Link> = Vec::new();
        for (i, url) in cfg.links.iter().enumerate() {
            let link = Link::open(i, url, tx.clone(), stats.clone());
            links.push(link?);
        }
        Ok(Sitl { cfg, links, rx })
    }

    /// The local address of each link (`None` for `tcpout` and `serial`).
    pub fn local_addrs(&self) -> Vec<Option<std::net::SocketAddr>> {
        self.links.iter().map(Link::local_addr).collect()
    }

    /// Runs until `stop` is set or `duration` has passed; returns the counters.
    pub fn run(self, stop: Arc<AtomicBool>) -> Result<Counters, RunError> {
        let Sitl { cfg, mut links, rx } = self;
        fly(&cfg, &mut links, &rx, &stop)
    }
}

/// The paced loop.
fn fly(
    cfg: &SitlConfig,
    links: &mut [Link],
    rx: &Receiver<Inbound>,
    stop: &AtomicBool,
) -> Result<Counters, RunError> {
    let mut recorder = match &cfg.record {
        Some(p) => Some(
            Recorder::create(p, matches!(cfg.model, VehicleModel::FixedWing(_))).map_err(
                |cause| RunError::RecordCreate {
                    path: p.clone(),
                    cause,
                },
            )?,
        ),
        None => None,
    };
    let mut core = Core::new(cfg);
    let mut pace = Pace::new(cfg.time_scale, cfg.lockstep.is_some());
    let mut sent = Vec::new();
    while !stop.load(Ordering::Relaxed) {
        let t = core.time();
        if cfg.duration.is_some_and(|d| t > d) {
            break;
        }
        if let Some(clock) = &cfg.lockstep {
            clock.set(t);
        }
        if let Some(left) = pace.awaits(t, core.vehicles()) {
            pace.wait_for_companion(t, left, rx, &mut |pkt| core.offer(pkt));
        }
        pace.wait_until(t);
        while let Ok(pkt) = rx.try_recv() {
            core.offer(pkt);
        }
        let step = core.steps();
        core.step(
            &mut |link, from| {
                if let Some(l) = links.get_mut(link) {
                    l.heard(from);
                }
            },
            &mut sent,
        );
        for o in sent.drain(..) {
            match o.target {
                Target::All => {
                    for link in links.iter() {
                        link.broadcast(&o.bytes);
                    }
                }
                Target::Peer(li, addr) => {
                    if let Some(link) = links.get(li) {
                        link.send_to(&o.bytes, addr);
                    }
                }
            }
        }
        if let Some(r) = recorder.as_mut() {
            if step % 5 == 0 {
                for v in core.vehicles() {
                    r.row(t, v).map_err(RunError::RecordWrite)?;
                }
            }
            if step % u64::from(PHYSICS_HZ) == 0 {
                r.flush().map_err(RunError::RecordWrite)?;
            }
        }
    }
    if let Some(r) = recorder.as_mut() {
        r.flush().map_err(RunError::RecordWrite)?;
    }
    Ok(Counters {
        pace: pace.stats(),
        ..core.counters()
    })
}

/// The exit summary line (stderr), every counter a test judges a run by: collisions, fence
/// breaches and the physics-rate slips (steps the SITL could not keep at `time_scale` and
/// slipped; 0 means it kept its physics rate).
pub fn summary(c: &Counters) -> String {
    format!(
        "skylane-sitl: {} messages, {} setpoints ({} refused), {} commands, {} MAVLink 1 frames and {} undecodable refused, {} for other systems, {} dropped by fault injection, {} collisions, {} fence breaches, {} physics-rate slips, closest approach {}",
        c.decode.decoded,
        c.setpoints,
        c.setpoints_refused,
        c.commands,
        c.decode.mavlink1,
        c.decode.undecodable,
        c.other_targets,
        c.fault_drops,
        c.collisions,
        c.fence_breaches,
        c.pace.slips,
        c.closest_approach_m().map_or_else(
            || "beyond 50 m of every raw building".to_string(),
            |d| format!("{d:.2} m to a raw building")
        ),
    ) + &format!(
        ", {} setpoints asking a fixed-wing for an airspeed beyond its airframe",
        c.airspeed_beyond
    )
}

#[cfg(test)]
mod tests {
    use skylane_model::geometry::Vec3;
    use skylane_model::vehicle::Profile;

    use super::*;

    fn quiet() -> SitlConfig {
        SitlConfig {
            time_scale: 50.0,
            duration: Some(0.05),
            ..SitlConfig::new(Vec::new(), vec![Vec3::zeros()], Profile::multicopter())
        }
    }

    #[test]
    fn time_scale_zero_is_an_error_not_a_panic() {
        let cfg = SitlConfig {
            time_scale: 0.0,
            ..quiet()
        };
        let err = run(cfg, Arc::new(AtomicBool::new(false))).unwrap_err();
        assert_eq!(err.to_string(), "time_scale 0 must be in 1..=50");
    }

    #[test]
    fn a_valid_run_stops_after_its_duration() {
        let c = run(quiet(), Arc::new(AtomicBool::new(false))).unwrap();
        assert_eq!(c.collisions, 0);
    }

    /// Issue 27: the pace's slip counter was kept but never printed, so nothing could tell
    /// whether the SITL kept its physics rate with a big world.
    #[test]
    fn the_exit_summary_reports_the_physics_rate_slips() {
        let mut c = Counters::default();
        c.pace.slips = 3;
        c.collisions = 1;
        let s = summary(&c);
        assert!(
            s.ends_with(
                ", 1 collisions, 0 fence breaches, 3 physics-rate slips, closest approach \
                 beyond 50 m of every raw building, 0 setpoints asking a fixed-wing for an \
                 airspeed beyond its airframe"
            ),
            "{s}"
        );
    }
}
