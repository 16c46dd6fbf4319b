//! What a flight log says about a flight (pure: bytes in, figures' inputs and a summary out):
//! the vehicle's track from its LOCAL_POSITION_NED, the acceleration setpoints sent to it
//! (SET_POSITION_TARGET_LOCAL_NED), and from the sidecar the plans and the airframe's limits.

use std::iter::once;

use mavlink::dialects::ardupilotmega::MavMessage;
use serde::Serialize;

use super::{ReadStats, SidecarHeader, SidecarLine, read};
use crate::geometry::Vec3;
use crate::vehicle::{Profile, Sample};

/// Setpoints older than this (simulated seconds) are no longer in force (the daemon's
/// default `control.stale_after_s`; the autopilot's offboard timeout is similar).
const IN_FORCE_S: f64 = 0.5;

/// The sidecar as read: its header and plans, and the lines that did not parse.
#[derive(Debug, Clone, Default)]
pub struct Sidecar {
    /// The header line, if it parsed.
    pub header: Option<SidecarHeader>,
    /// Plans `(t_us, waypoints)` in order.
    pub plans: Vec<(u64, Vec<Vec3>)>,
    /// Lines that did not parse (skipped).
    pub bad_lines: u64,
    /// The first line that did not parse: its number (from 1) and the parser's error.
    pub first_bad: Option<(usize, String)>,
}

impl Sidecar {
    /// Parses sidecar text line by line; a bad line is skipped and counted.
    pub fn parse(text: &str) -> Sidecar {
        let mut s = Sidecar::default();
        let lines = text.lines().enumerate();
        for (n, line) in lines.filter(|(_, l)| !l.trim().is_empty()) {
            match serde_json::from_str::<SidecarLine>(line) {
                Ok(SidecarLine::Header(h)) => match h.check() {
                    Ok(()) => s.header = Some(h),
                    Err(e) => {
                        s.bad_lines += 1;
                        s.first_bad.get_or_insert((n + 1, e.to_string()));
                    }
                },
                Ok(SidecarLine::Plan { t_us, waypoints }) => {
                    let w = waypoints.iter().map(|p| Vec3::new(p[0], p[1], p[2]));
                    s.plans.push((t_us, w.collect()));
                }
                Err(e) => {
                    s.bad_lines += 1;
                    s.first_bad.get_or_insert((n + 1, e.to_string()));
                }
            }
        }
        s
    }
}

/// The numbers `skylane report` prints.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// The system id whose flight this is.
    pub system: u8,
    /// Wall-clock seconds from the first record to the last.
    pub duration_s: f64,
    /// Simulated seconds (wall seconds times the sidecar's `time_scale`).
    pub sim_duration_s: f64,
    /// Simulated seconds per wall second.
    pub time_scale: f64,
    /// Frames from others (received) and from us (sent: our system id and component).
    pub frames_in: u64,
    /// Frames we sent.
    pub frames_out: u64,
    /// LOCAL_POSITION_NED of the vehicle.
    pub positions: u64,
    /// SET_POSITION_TARGET_LOCAL_NED to the vehicle.
    pub setpoints: u64,
    /// Plans in the sidecar.
    pub plans: u64,
    /// Largest speed in the vehicle's telemetry, m/s.
    pub max_speed: f64,
    /// Largest acceleration setpoint magnitude, m/s².
    pub max_accel: f64,
    /// The airframe's limits the figure shows.
    pub v_max: f64,
    /// Minimum speed.
    pub v_min: f64,
    /// Acceleration limit.
    pub a_max: f64,
    /// Distance from the last position to the last plan's goal, m (if both exist).
    pub final_distance_to_goal: Option<f64>,
    /// What the reader skipped.
    pub read: ReadStats,
    /// Sidecar lines that did not parse.
    pub sidecar_bad_lines: u64,
}

/// A flight read back from a log.
#[derive(Debug, Clone)]
pub struct Flight {
    /// Telemetry samples (t in simulated seconds from the first record, z up); `acc` is the
    /// setpoint in force then (NaN when none is).
    pub samples: Vec<Sample>,
    /// The setpoints `(t, a)` sent to the vehicle (z up).
    pub setpoints: Vec<(f64, Vec3)>,
    /// The last plan (empty without a sidecar).
    pub plan: Vec<Vec3>,
    /// The limits.
    pub profile: Profile,
    /// The numbers.
    pub summary: Summary,
    /// The systems whose LOCAL_POSITION_NED the log holds (not ours), in order, each once.
    pub systems: Vec<u8>,
}

/// Reads the flight of `system` (default: the sidecar's autopilot when the log holds its
/// positions, else the first system that sent LOCAL_POSITION_NED) from log bytes and an
/// optional sidecar; `profile` stands in for the sidecar's limits when there is none.
pub fn analyse(data: &[u8], side: &Sidecar, system: Option<u8>, profile: Profile) -> Flight {
    let (records, stats) = read(data);
    let systems = systems_of(&records, side);
    let system = system.unwrap_or_else(|| default_system(&systems, side));
    flight_of(&records, stats, side, system, profile, systems)
}

/// Reads every vehicle's flight from a log: one [`Flight`] per system whose
/// LOCAL_POSITION_NED it holds (a surveillance fleet: each aircraft, all with the sidecar's
/// airframe limits), the default system (see [`analyse`]) first, the others in the order first
/// heard; `system` reads that one alone. A log without positions gives the default system's
/// (empty) flight.
pub fn analyse_all(
    data: &[u8],
    side: &Sidecar,
    system: Option<u8>,
    profile: Profile,
) -> Vec<Flight> {
    let (records, stats) = read(data);
    let systems = systems_of(&records, side);
    let first = system.unwrap_or_else(|| default_system(&systems, side));
    let others = systems.iter().filter(|&&s| s != first && system.is_none());
    once(first)
        .chain(others.copied())
        .map(|s| flight_of(&records, stats, side, s, profile, systems.clone()))
        .collect()
}

/// Our system and component ids (the sidecar's, else 1 and 191).
fn ours(side: &Sidecar) -> (u8, u8) {
    (side.header.as_ref()).map_or((1, 191), |h| (h.autopilot_system, h.component))
}

/// The systems whose LOCAL_POSITION_NED the log holds (not ours), in order, each once.
fn systems_of(records: &[super::Record], side: &Sidecar) -> Vec<u8> {
    let (our_sys, our_comp) = ours(side);
    let mut systems: Vec<u8> = Vec::new();
    for r in records {
        let theirs = r.header.system_id != u32::from(our_sys) || r.header.component_id != our_comp;
        if let (Some(MavMessage::LOCAL_POSITION_NED(_)), true) = (&r.msg, theirs) {
            if let Ok(id) = u8::try_from(r.header.system_id) {
                if !systems.contains(&id) {
                    systems.push(id);
                }
            }
        }
    }
    systems
}

/// The vehicle a report shows by default: the sidecar's autopilot if the log holds its
/// positions (a goto flight), else the first system heard (a surveillance fleet, whose
/// `autopilot_system` is only ours), else the sidecar's autopilot, else 1.
fn default_system(systems: &[u8], side: &Sidecar) -> u8 {
    let ap = side.header.as_ref().map(|h| h.autopilot_system);
    (ap.filter(|a| systems.contains(a)))
        .or(systems.first().copied())
        .or(ap)
        .unwrap_or(1)
}

/// The flight of `system` in `records`.
fn flight_of(
    records: &[super::Record],
    stats: ReadStats,
    side: &Sidecar,
    system: u8,
    profile: Profile,
    systems: Vec<u8>,
) -> Flight {
    let h = side.header.as_ref();
    let (our_sys, our_comp) = ours(side);
    let ap_comp = h.map_or(1, |h| h.autopilot_component);
    let is_ours = |r: &super::Record| {
        r.header.system_id == u32::from(our_sys) && r.header.component_id == our_comp
    };
    let scale = h.map_or(1.0, |h| h.time_scale);
    let t0 = records.first().map_or(0, |r| r.t_us);
    let t_of = |t_us: u64| t_us.saturating_sub(t0) as f64 * 1e-6 * scale;
    let (mut frames_in, mut frames_out) = (0, 0);
    let mut track: Vec<(f64, Vec3, Vec3)> = Vec::new();
    let mut setpoints: Vec<(f64, Vec3)> = Vec::new();
    for r in records {
        if is_ours(r) {
            frames_out += 1;
        } else {
            frames_in += 1;
        }
        match &r.msg {
            Some(MavMessage::LOCAL_POSITION_NED(p))
                if r.header.system_id == u32::from(system) && r.header.component_id == ap_comp =>
            {
                let f = |v: f32| f64::from(v);
                let pos = Vec3::new(f(p.x), f(p.y), -f(p.z));
                let vel = Vec3::new(f(p.vx), f(p.vy), -f(p.vz));
                track.push((t_of(r.t_us), pos, vel));
            }
            Some(MavMessage::SET_POSITION_TARGET_LOCAL_NED(s)) if s.target_system == system => {
                let a = Vec3::new(f64::from(s.afx), f64::from(s.afy), -f64::from(s.afz));
                setpoints.push((t_of(r.t_us), a));
            }
            _ => {}
        }
    }
    let mut k = 0;
    let samples: Vec<Sample> = (track.iter())
        .map(|&(t, pos, vel)| {
            while k < setpoints.len() && setpoints[k].0 <= t {
                k += 1;
            }
            let acc = match k.checked_sub(1).map(|j| setpoints[j]) {
                Some((ts, a)) if t - ts <= IN_FORCE_S => a,
                _ => Vec3::new(f64::NAN, f64::NAN, f64::NAN),
            };
            Sample { t, pos, vel, acc }
        })
        .collect();
    let profile = h.map_or(profile, |h| h.profile);
    let plan = side.plans.last().map(|p| p.1.clone()).unwrap_or_default();
    let max = |v: &mut dyn Iterator<Item = f64>| v.filter(|x| x.is_finite()).fold(0.0, f64::max);
    let duration_s = match (records.first(), records.last()) {
        (Some(a), Some(b)) => b.t_us.saturating_sub(a.t_us) as f64 * 1e-6,
        _ => 0.0,
    };
    let summary = Summary {
        system,
        duration_s,
        sim_duration_s: duration_s * scale,
        time_scale: scale,
        frames_in,
        frames_out,
        positions: track.len() as u64,
        setpoints: setpoints.len() as u64,
        plans: side.plans.len() as u64,
        max_speed: max(&mut samples.iter().map(|s| s.vel.norm())),
        max_accel: max(&mut setpoints.iter().map(|s| s.1.norm())),
        v_max: profile.v_max,
        v_min: profile.v_min,
        a_max: profile.a_max,
        final_distance_to_goal: match (samples.last(), plan.last()) {
            (Some(s), Some(g)) => Some((s.pos - *g).norm()),
            _ => None,
        },
        read: stats,
        sidecar_bad_lines: side.bad_lines,
    };
    Flight {
        samples,
        setpoints,
        plan,
        profile,
        summary,
        systems,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::daemon::{link, messages};
    use crate::tlog::encode_record;
    use mavlink::MavHeader;
    use mavlink::dialects::ardupilotmega::LOCAL_POSITION_NED_DATA;

    fn rec(out: &mut Vec<u8>, t_us: u64, sys: u8, comp: u8, msg: &MavMessage) {
        let h = MavHeader {
            system_id: u32::from(sys),
            component_id: comp,
            sequence: 0,
        };
        encode_record(t_us, &link::encode(h, msg), out);
    }

    fn pos(x: f32, vx: f32) -> MavMessage {
        MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
            time_boot_ms: 0,
            x,
            y: 0.0,
            z: -10.0,
            vx,
            vy: 0.0,
            vz: 0.0,
        })
    }

    #[test]
    fn reads_track_setpoints_and_counts() {
        let t0 = 1_700_000_000_000_000;
        let mut d = Vec::new();
        rec(&mut d, t0, 1, 1, &pos(0.0, 1.0));
        let sp = messages::setpoint(&Vec3::new(3.0, 4.0, 0.0), None, 0, (1, 1));
        rec(&mut d, t0 + 50_000, 1, 191, &sp);
        rec(&mut d, t0 + 100_000, 1, 1, &pos(0.1, 2.0));
        rec(&mut d, t0 + 150_000, 2, 1, &pos(99.0, 99.0)); // another system: not this flight
        rec(&mut d, t0 + 900_000, 1, 1, &pos(0.2, 1.5));
        let f = analyse(
            &d[..d.len() - 3],
            &Sidecar::default(),
            None,
            Profile::multicopter(),
        );
        let s = &f.summary;
        assert_eq!((s.system, s.frames_in, s.frames_out), (1, 3, 1));
        assert_eq!(f.systems, [1, 2]);
        assert_eq!((s.positions, s.setpoints, s.read.records), (2, 1, 4));
        assert!(s.read.truncated_bytes > 0);
        assert_eq!((s.max_speed, s.max_accel), (2.0, 5.0));
        assert!(f.samples[0].acc.x.is_nan(), "no setpoint yet");
        assert_eq!(f.samples[1].acc, Vec3::new(3.0, 4.0, 0.0));
        assert_eq!(f.samples[1].pos.z, 10.0, "z up");
        assert!((f.samples[1].t - 0.1).abs() < 1e-9);
    }

    #[test]
    fn a_sidecar_header_of_another_version_or_time_scale_is_not_taken() {
        let header = |version: u32, time_scale: f64| {
            let h = crate::tlog::SidecarHeader {
                version,
                mission: "goto".into(),
                profile: Profile::multicopter(),
                world: None,
                goal: None,
                time_scale,
                autopilot_system: 1,
                autopilot_component: 1,
                component: 191,
            };
            serde_json::to_string(&SidecarLine::Header(h)).unwrap()
        };
        for (line, want) in [
            (
                header(99, 1.0),
                "header version 99 is not 1, the one this skylane reads",
            ),
            (header(1, 0.0), "header time_scale 0 must be in 1..=50"),
            (header(1, -8.0), "header time_scale -8 must be in 1..=50"),
        ] {
            let side = Sidecar::parse(&line);
            assert!(side.header.is_none(), "{want}");
            assert_eq!(side.first_bad, Some((1, want.to_string())));
        }
        assert!(Sidecar::parse(&header(1, 8.0)).header.is_some());
    }

    #[test]
    fn the_sidecar_gives_limits_time_scale_and_plan() {
        let mut h = crate::tlog::SidecarHeader {
            version: 1,
            mission: "goto".into(),
            profile: Profile::fixed_wing(),
            world: None,
            goal: None,
            time_scale: 4.0,
            autopilot_system: 1,
            autopilot_component: 1,
            component: 191,
        };
        let plan = SidecarLine::Plan {
            t_us: 5,
            waypoints: vec![[0.0, 0.0, 10.0], [0.2, 0.0, 10.0]],
        };
        let text = format!(
            "{}\nnot json\n{}\n",
            serde_json::to_string(&SidecarLine::Header(h.clone())).unwrap(),
            serde_json::to_string(&plan).unwrap()
        );
        let side = Sidecar::parse(&text);
        assert_eq!((side.bad_lines, side.plans.len()), (1, 1));
        assert_eq!(
            side.first_bad.as_ref().map(|b| b.0),
            Some(2),
            "line numbers from 1"
        );
        h.time_scale = 4.0;
        assert_eq!(side.header, Some(h));
        let t0 = 1_700_000_000_000_000;
        let mut d = Vec::new();
        rec(&mut d, t0, 1, 1, &pos(0.0, 1.0));
        rec(&mut d, t0 + 1_000_000, 1, 1, &pos(0.2, 1.0));
        let f = analyse(&d, &side, None, Profile::multicopter());
        assert_eq!(f.profile, Profile::fixed_wing());
        assert_eq!((f.summary.duration_s, f.summary.sim_duration_s), (1.0, 4.0));
        assert_eq!(f.plan.len(), 2);
        assert!(f.summary.final_distance_to_goal.unwrap() < 1e-6);
    }

    /// A surveillance log: fleet systems 11 and 12 (ours is 1/191), each sent setpoints.
    fn fleet_log() -> (Vec<u8>, Sidecar) {
        let airframe = crate::surveil::airframe_profile(&Default::default());
        let h = crate::tlog::SidecarHeader {
            version: 1,
            mission: "surveil".into(),
            profile: airframe,
            world: None,
            goal: None,
            time_scale: 1.0,
            autopilot_system: 1,
            autopilot_component: 1,
            component: 191,
        };
        let side = Sidecar {
            header: Some(h),
            ..Sidecar::default()
        };
        let t0 = 1_700_000_000_000_000;
        let mut d = Vec::new();
        for k in 0..3u64 {
            for (i, sys) in [11u8, 12].into_iter().enumerate() {
                let t = t0 + k * 100_000 + i as u64 * 10_000;
                rec(
                    &mut d,
                    t,
                    sys,
                    1,
                    &pos(k as f32, 20.0 + f32::from(sys - 10)),
                );
                let sp = messages::setpoint(&Vec3::new(1.0, 0.0, 0.0), None, 0, (sys, 1));
                rec(&mut d, t + 5_000, 1, 191, &sp);
            }
        }
        (d, side)
    }

    #[test]
    fn a_fleet_log_reports_every_vehicle_with_the_airframe_limits() {
        let (d, side) = fleet_log();
        let airframe = crate::surveil::airframe_profile(&Default::default());
        let all = analyse_all(&d, &side, None, Profile::multicopter());
        let ids: Vec<u8> = all.iter().map(|f| f.summary.system).collect();
        assert_eq!(ids, [11, 12], "every vehicle, not our system id 1");
        for f in &all {
            let s = &f.summary;
            assert_eq!((s.positions, s.setpoints), (3, 3), "vehicle {}", s.system);
            assert_eq!(f.profile, airframe);
            assert_eq!((s.v_min, s.v_max), (airframe.v_min, airframe.v_max));
            assert_eq!(s.max_speed, 20.0 + f64::from(s.system - 10));
        }
        assert_eq!(
            analyse(&d, &side, None, Profile::multicopter())
                .summary
                .system,
            11
        );
        let one = analyse_all(&d, &side, Some(12), Profile::multicopter());
        assert_eq!(one.len(), 1);
        assert_eq!((one[0].summary.system, one[0].summary.positions), (12, 3));
    }
}
