//! The SITL's main loop: fixed-rate physics, inbound datagrams through the fault line to the
//! PX4 logic, telemetry at PX4's rates out to every peer, the recorder. Time is simulated:
//! step k is at k/250 s; `time_scale` only paces it against the wall clock.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use mavlink::MavHeader;
use mavlink::dialects::common::{COMMAND_INT_DATA, COMMAND_LONG_DATA, MavMessage, MavSeverity};
use skylane::geometry::{Aabb, Vec3};
use skylane::vehicle::Profile;
use skylane::world::World;

use crate::codec::{DecodeStats, decode, encode};
use crate::faults::{FaultConfig, Faults};
use crate::link::{Inbound, Link, LinkStats, channel};
use crate::px4::{Reply, SetpointRefusal, command, setpoint};
use crate::record::Recorder;
use crate::telemetry::{self, Home};
use crate::vehicle::{Event, SimVehicle};

/// Physics rate, Hz.
pub const PHYSICS_HZ: u32 = 250;

/// Everything the SITL is started with.
#[derive(Debug, Clone)]
pub struct SitlConfig {
    /// Link URLs (`udpin:` / `udpout:`).
    pub links: Vec<String>,
    /// World (raw buildings judge collisions); `None` = empty sky.
    pub world: Option<World>,
    /// Start position of each vehicle (z up); vehicle i gets system id i + 1.
    pub starts: Vec<Vec3>,
    /// Limits of the double integrator.
    pub profile: Profile,
    /// Simulated seconds per wall-clock second.
    pub time_scale: f64,
    /// Link faults.
    pub faults: FaultConfig,
    /// Seed of the faults.
    pub seed: u64,
    /// Ground-truth CSV.
    pub record: Option<PathBuf>,
    /// Geographic home of the local origin.
    pub home: Home,
    /// Stop after this many simulated seconds.
    pub duration: Option<f64>,
}

/// Counters printed at exit.
#[derive(Debug, Default, Clone, Copy)]
pub struct Counters {
    /// Frame-level decode results.
    pub decode: DecodeStats,
    /// Setpoints taken.
    pub setpoints: u64,
    /// Setpoints refused (frame, NaN, absurd, empty mask).
    pub setpoints_refused: u64,
    /// Messages for other system ids.
    pub other_targets: u64,
    /// Commands answered.
    pub commands: u64,
    /// Datagrams dropped by fault injection.
    pub fault_drops: u64,
}

enum Dest {
    All,
    Peer(usize, SocketAddr),
}

struct Out {
    dest: Dest,
    sysid: u8,
    msg: MavMessage,
}

/// Runs until `stop` is set or `duration` has passed; returns the counters.
pub fn run(cfg: SitlConfig, stop: Arc<AtomicBool>) -> Result<Counters, String> {
    let (tx, rx) = channel();
    let stats = Arc::new(LinkStats::default());
    let mut links: Vec<Link> = Vec::new();
    for (i, url) in cfg.links.iter().enumerate() {
        links.push(Link::open(i, url, tx.clone(), stats.clone())?);
    }
    drop(tx);
    let buildings: Vec<Aabb> = cfg
        .world
        .as_ref()
        .map(|w| w.obstacles.iter().map(|o| o.bounds).collect())
        .unwrap_or_default();
    let mut vehicles: Vec<SimVehicle> = cfg
        .starts
        .iter()
        .enumerate()
        .map(|(i, s)| SimVehicle::new((i + 1) as u8, *s, cfg.profile))
        .collect();
    let mut seqs = vec![0u8; vehicles.len()];
    let mut recorder = match &cfg.record {
        Some(p) => Some(Recorder::create(p).map_err(|e| format!("--record {}: {e}", p.display()))?),
        None => None,
    };
    let mut inbound: Faults<Inbound> = Faults::new(cfg.faults, cfg.seed);
    let mut outbound: Faults<(usize, SocketAddr, Vec<u8>)> =
        Faults::new(cfg.faults, cfg.seed ^ 0x9e37_79b9);
    let mut counters = Counters::default();
    let dt = 1.0 / f64::from(PHYSICS_HZ);
    let started = Instant::now();
    let mut due_in = Vec::new();
    let mut due_out = Vec::new();
    let mut decoded = Vec::new();
    let mut events = Vec::new();
    let mut out: Vec<Out> = Vec::new();
    let mut step: u64 = 0;
    while !stop.load(Ordering::Relaxed) {
        let t = step as f64 * dt;
        if cfg.duration.is_some_and(|d| t > d) {
            break;
        }
        let wall = Duration::from_secs_f64(t / cfg.time_scale);
        if let Some(wait) = wall.checked_sub(started.elapsed()) {
            std::thread::sleep(wait);
        }
        while let Ok(pkt) = rx.try_recv() {
            inbound.push(t, pkt);
        }
        inbound.drain_due(t, &mut due_in);
        for pkt in due_in.drain(..) {
            if let Some(link) = links.get_mut(pkt.link) {
                link.heard(pkt.from);
            }
            decoded.clear();
            let s = decode(&pkt.bytes, &mut decoded);
            counters.decode.decoded += s.decoded;
            counters.decode.mavlink1 += s.mavlink1;
            counters.decode.undecodable += s.undecodable;
            for (header, msg) in decoded.drain(..) {
                handle(
                    &mut vehicles,
                    &header,
                    msg,
                    t,
                    (pkt.link, pkt.from),
                    &cfg.home,
                    &mut out,
                    &mut counters,
                );
            }
        }
        for v in vehicles.iter_mut() {
            v.step(t, dt, &buildings, &mut events);
            for e in events.drain(..) {
                let (sev, text) = match e {
                    Event::OffboardLost => (
                        MavSeverity::MAV_SEVERITY_WARNING,
                        "Failsafe: offboard lost, switching to Hold".to_string(),
                    ),
                    Event::Collision(Some(i), p) => (
                        MavSeverity::MAV_SEVERITY_CRITICAL,
                        format!(
                            "collision: building {i} at {:.1},{:.1},{:.1}",
                            p.x, p.y, p.z
                        ),
                    ),
                    Event::Collision(None, p) => (
                        MavSeverity::MAV_SEVERITY_CRITICAL,
                        format!("collision: ground at {:.1},{:.1}", p.x, p.y),
                    ),
                };
                out.push(Out {
                    dest: Dest::All,
                    sysid: v.sysid,
                    msg: telemetry::statustext(sev, &text),
                });
            }
        }
        let ms = (t * 1000.0).round() as u32;
        for v in &vehicles {
            if step % 5 == 0 {
                out.push(Out {
                    dest: Dest::All,
                    sysid: v.sysid,
                    msg: telemetry::local_position(v, ms),
                });
            }
            if step % 25 == 0 {
                out.push(Out {
                    dest: Dest::All,
                    sysid: v.sysid,
                    msg: telemetry::global_position(v, ms, &cfg.home),
                });
            }
            if step % u64::from(PHYSICS_HZ) == 0 {
                out.push(Out {
                    dest: Dest::All,
                    sysid: v.sysid,
                    msg: telemetry::heartbeat(v),
                });
                out.push(Out {
                    dest: Dest::All,
                    sysid: v.sysid,
                    msg: telemetry::sys_status(),
                });
                out.push(Out {
                    dest: Dest::All,
                    sysid: v.sysid,
                    msg: telemetry::extended_sys_state(v),
                });
            }
        }
        for o in out.drain(..) {
            let Some(i) = vehicles.iter().position(|v| v.sysid == o.sysid) else {
                continue;
            };
            let header = MavHeader {
                system_id: u32::from(o.sysid),
                component_id: 1,
                sequence: seqs[i],
            };
            seqs[i] = seqs[i].wrapping_add(1);
            let bytes = encode(header, &o.msg);
            match o.dest {
                Dest::All => {
                    for (li, link) in links.iter().enumerate() {
                        for peer in &link.peers {
                            outbound.push(t, (li, *peer, bytes.clone()));
                        }
                    }
                }
                Dest::Peer(li, addr) => outbound.push(t, (li, addr, bytes)),
            }
        }
        outbound.drain_due(t, &mut due_out);
        for (li, addr, bytes) in due_out.drain(..) {
            if let Some(link) = links.get(li) {
                link.send_to(&bytes, addr);
            }
        }
        if step % 5 == 0 {
            if let Some(r) = recorder.as_mut() {
                for v in &vehicles {
                    r.row(t, v).map_err(|e| format!("--record: {e}"))?;
                }
                if step % u64::from(PHYSICS_HZ) == 0 {
                    r.flush().map_err(|e| format!("--record: {e}"))?;
                }
            }
        }
        step += 1;
    }
    if let Some(r) = recorder.as_mut() {
        r.flush().map_err(|e| format!("--record: {e}"))?;
    }
    counters.fault_drops = inbound.dropped + outbound.dropped;
    Ok(counters)
}

/// Which vehicles a message for `target` (0 = broadcast) concerns.
fn targets(vehicles: &[SimVehicle], target: u8) -> impl Iterator<Item = usize> + '_ {
    vehicles
        .iter()
        .enumerate()
        .filter(move |(_, v)| target == 0 || v.sysid == target)
        .map(|(i, _)| i)
}

#[allow(clippy::too_many_arguments)]
fn handle(
    vehicles: &mut [SimVehicle],
    _header: &MavHeader,
    msg: MavMessage,
    t: f64,
    from: (usize, SocketAddr),
    home: &Home,
    out: &mut Vec<Out>,
    counters: &mut Counters,
) {
    match msg {
        MavMessage::SET_POSITION_TARGET_LOCAL_NED(d) => {
            let hit: Vec<usize> = targets(vehicles, d.target_system).collect();
            if hit.is_empty() {
                counters.other_targets += 1;
                return;
            }
            match setpoint(&d) {
                Ok(sp) => {
                    counters.setpoints += 1;
                    for i in hit {
                        vehicles[i].set_setpoint(sp, t);
                    }
                }
                Err(why) => {
                    counters.setpoints_refused += 1;
                    // Say why, at most once per second of refusals.
                    if counters.setpoints_refused % 50 == 1 {
                        let text = match why {
                            SetpointRefusal::Frame(f) => {
                                format!("Offboard: frame {} ignored, use LOCAL_NED", f as u32)
                            }
                            SetpointRefusal::Invalid => {
                                "Offboard: invalid setpoint (NaN or absurd) ignored".into()
                            }
                            SetpointRefusal::Empty => {
                                "Offboard: setpoint ignores every field".into()
                            }
                        };
                        for i in hit {
                            let sysid = vehicles[i].sysid;
                            out.push(Out {
                                dest: Dest::All,
                                sysid,
                                msg: telemetry::statustext(
                                    MavSeverity::MAV_SEVERITY_WARNING,
                                    &text,
                                ),
                            });
                        }
                    }
                }
            }
        }
        MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            command: cmd,
            target_system,
            target_component,
            param1,
            param2,
            param3,
            ..
        })
        | MavMessage::COMMAND_INT(COMMAND_INT_DATA {
            command: cmd,
            target_system,
            target_component,
            param1,
            param2,
            param3,
            ..
        }) => {
            if target_component != 0 && target_component != 1 {
                counters.other_targets += 1;
                return;
            }
            let hit: Vec<usize> = targets(vehicles, target_system).collect();
            if hit.is_empty() {
                counters.other_targets += 1;
            }
            for i in hit {
                counters.commands += 1;
                let v = &mut vehicles[i];
                let o = command(v, cmd, [param1, param2, param3], t);
                let sysid = v.sysid;
                out.push(Out {
                    dest: Dest::Peer(from.0, from.1),
                    sysid,
                    msg: telemetry::command_ack(cmd, o.result),
                });
                if let Some(text) = o.text {
                    let sev =
                        if o.result == mavlink::dialects::common::MavResult::MAV_RESULT_ACCEPTED {
                            MavSeverity::MAV_SEVERITY_INFO
                        } else {
                            MavSeverity::MAV_SEVERITY_WARNING
                        };
                    out.push(Out {
                        dest: Dest::All,
                        sysid,
                        msg: telemetry::statustext(sev, &text),
                    });
                }
                match o.reply {
                    Some(Reply::Home) => out.push(Out {
                        dest: Dest::Peer(from.0, from.1),
                        sysid,
                        msg: telemetry::home_position(home),
                    }),
                    Some(Reply::Version) => out.push(Out {
                        dest: Dest::Peer(from.0, from.1),
                        sysid,
                        msg: telemetry::autopilot_version(sysid),
                    }),
                    None => {}
                }
            }
        }
        _ => {}
    }
}
