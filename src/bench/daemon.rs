//! Daemon benchmark: the real daemon on loopback UDP against a minimal autopilot in this
//! process (LOCAL_POSITION_NED at 50 Hz, a heartbeat, a point-mass that integrates the
//! setpoints), on a 100-building city. Reports per-tick latency (telemetry read to setpoint
//! queued), the age of the telemetry behind each setpoint as the autopilot sees it (from the
//! newest LOCAL_POSITION_NED sent to the setpoint received; beside the telemetry period),
//! setpoint interval jitter, CPU share and resident memory.

use std::time::{Duration, Instant};

use mavlink::MavHeader;
use mavlink::dialects::ardupilotmega::*;
use tokio_util::sync::CancellationToken;

use super::summarize;
use crate::config::{KeyError, RawConfig};
use crate::daemon::link::{decode, encode};
use crate::daemon::{Daemon, DaemonError};
use crate::geometry::Vec3;
use crate::vehicle::State;
use crate::world::{RandomCity, random_city};

/// Why the daemon benchmark could not run (reported in its figures as `error`).
#[derive(Debug, thiserror::Error)]
pub enum BenchDaemonError {
    /// The autopilot's socket cannot be bound.
    #[error("{0}")]
    Socket(std::io::Error),
    /// The benchmark's config does not validate (a bug).
    #[error(transparent)]
    Config(#[from] KeyError),
    /// The daemon did not start.
    #[error(transparent)]
    Daemon(#[from] DaemonError),
    /// The daemon's link reports no local address to send to.
    #[error("the daemon's link has no local address")]
    NoLocalAddr,
    /// Not one setpoint came back: the figures would measure nothing.
    #[error("the daemon sent no setpoint in {seconds} s: nothing was measured")]
    NoSetpoints {
        /// How long the run was, seconds.
        seconds: f64,
    },
}

/// Runs the daemon at `rate_hz` for `seconds` and returns the figures.
pub fn daemon_figures(rate_hz: f64, seconds: f64) -> serde_json::Value {
    let rt = match crate::daemon::runtime() {
        Ok(rt) => rt,
        Err(e) => return serde_json::json!({"error": e.to_string()}),
    };
    rt.block_on(async move {
        run(rate_hz, seconds)
            .await
            .unwrap_or_else(|e| serde_json::json!({"error": e.to_string()}))
    })
}

async fn run(rate_hz: f64, seconds: f64) -> Result<serde_json::Value, BenchDaemonError> {
    let spec = RandomCity::with_density(100);
    let world = random_city(5, &spec);
    let ap = tokio::net::UdpSocket::bind("127.0.0.1:0")
        .await
        .map_err(BenchDaemonError::Socket)?;
    let mut cfg = RawConfig::default();
    // The daemon binds a port the OS picks; the autopilot sends to the bound address.
    cfg.mavlink.links = vec!["udpin:127.0.0.1:0".to_string()];
    cfg.mission.goal = Some([spec.extent - 30.0, spec.extent - 30.0, 200.0]);
    cfg.control.rate_hz = rate_hz;
    let cfg = cfg.validate()?;
    let cancel = CancellationToken::new();
    let ticks = (rate_hz * seconds * 1.5) as usize + 16;
    let clock = crate::daemon::Clock::start(cfg.control.time_scale);
    let daemon = Daemon::start_with(cfg, world, cancel.clone(), false, ticks, clock).await?;
    let daemon_addr = daemon
        .shared
        .links
        .first()
        .and_then(|l| l.local_addr())
        .ok_or(BenchDaemonError::NoLocalAddr)?;
    let (cpu0, wall0) = (cpu_seconds(), Instant::now());
    let mut state = State {
        pos: Vec3::new(5.0, 5.0, 200.0),
        vel: Vec3::zeros(),
    };
    let mut acc = Vec3::zeros();
    let mut arrivals = Vec::new();
    let (mut last_sent, mut ages): (Option<Instant>, Vec<f64>) = (None, Vec::new());
    let mut buf = vec![0u8; 2048];
    let mut msgs = Vec::new();
    let mut tick = tokio::time::interval(Duration::from_millis(20));
    let end = Instant::now() + Duration::from_secs_f64(seconds);
    let mut k: u32 = 0;
    while Instant::now() < end {
        tokio::select! {
            _ = tick.tick() => {
                state = state.step(&acc, 0.02);
                let h = MavHeader { system_id: 1, component_id: 1, sequence: k as u8 };
                let lpn = MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
                    time_boot_ms: k * 20,
                    x: state.pos.x as f32, y: state.pos.y as f32, z: -state.pos.z as f32,
                    vx: state.vel.x as f32, vy: state.vel.y as f32, vz: -state.vel.z as f32,
                });
                // A PX4 quadrotor's heartbeat at 1 Hz, first before any position: the daemon
                // sends no setpoint to a vehicle it has not heard.
                if k % 50 == 0 {
                    let _ = ap.send_to(&encode(h, &heartbeat()), &daemon_addr).await;
                }
                let _ = ap.send_to(&encode(h, &lpn), &daemon_addr).await;
                last_sent = Some(Instant::now());
                k += 1;
            }
            r = ap.recv_from(&mut buf) => {
                let Ok((n, _)) = r else { continue };
                msgs.clear();
                decode(&buf[..n], &mut msgs);
                for (_, m) in msgs.drain(..) {
                    if let MavMessage::SET_POSITION_TARGET_LOCAL_NED(sp) = m {
                        let now = Instant::now();
                        arrivals.push(now);
                        if let Some(sent) = last_sent {
                            ages.push((now - sent).as_secs_f64() * 1000.0);
                        }
                        acc = Vec3::new(f64::from(sp.afx), f64::from(sp.afy), -f64::from(sp.afz));
                    }
                }
            }
        }
    }
    if arrivals.is_empty() {
        cancel.cancel();
        let _ = tokio::time::timeout(Duration::from_secs(3), daemon.join()).await;
        return Err(BenchDaemonError::NoSetpoints { seconds });
    }
    let cpu = (cpu_seconds() - cpu0) / wall0.elapsed().as_secs_f64();
    let rss_mb = rss_kb() / 1024.0;
    let mut ticks: Vec<f64> = daemon
        .shared
        .tick_us
        .as_ref()
        .and_then(|m| {
            m.lock()
                .ok()
                .map(|v| v.iter().map(|&x| f64::from(x)).collect())
        })
        .unwrap_or_default();
    let counters = daemon.shared.counters.snapshot();
    cancel.cancel();
    let _ = tokio::time::timeout(Duration::from_secs(3), daemon.join()).await;
    // Ticks follow the telemetry (50 Hz) at most at the control rate.
    let period_ms = (1000.0 / rate_hz).max(20.0);
    let mut jitter: Vec<f64> = arrivals
        .windows(2)
        .skip(5)
        .map(|w| ((w[1] - w[0]).as_secs_f64() * 1000.0 - period_ms).abs())
        .collect();
    Ok(serde_json::json!({
        "rate_hz": rate_hz,
        "seconds": seconds,
        "tick_latency_us": summarize(&mut ticks),
        "setpoint_jitter_ms": summarize(&mut jitter),
        "telemetry_age_ms": summarize(&mut ages),
        "telemetry_period_ms": 20.0,
        "setpoints_received": arrivals.len(),
        "cpu_share": cpu,
        "rss_mb": rss_mb,
        "overruns": counters.overruns,
        "solver_fallbacks": counters.solver_fallbacks,
    }))
}

/// The test autopilot's heartbeat: a PX4 quadrotor, standby.
fn heartbeat() -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_QUADROTOR,
        autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
        base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
        system_status: MavState::MAV_STATE_STANDBY,
        mavlink_version: 3,
    })
}

/// User + system CPU seconds of this process (Linux /proc; 0 elsewhere).
fn cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    let after = stat.rsplit_once(')').map(|(_, r)| r).unwrap_or("");
    let f: Vec<&str> = after.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (ticks(11) + ticks(12)) / 100.0
}

/// Resident set size in kB (Linux /proc; 0 elsewhere).
fn rss_kb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|v| v.parse().ok())
        })
        .unwrap_or(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bench's autopilot sent no heartbeat, so once the daemon waited for one the bench
    /// measured nothing (0 setpoints) and still printed figures.
    #[test]
    fn the_daemon_bench_gets_setpoints_or_says_it_measured_nothing() {
        let figures = daemon_figures(20.0, 2.0);
        assert!(figures.get("error").is_none(), "{figures}");
        let received = figures["setpoints_received"].as_u64().unwrap_or(0);
        assert!(received > 0, "{figures}");
    }
}
