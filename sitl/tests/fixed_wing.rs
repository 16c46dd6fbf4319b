//! The fixed-wing model end to end: setpoints through the vehicle (bank, turn radius, speed,
//! loiter, failsafe, collisions) and through the core (refusals counted, telemetry of several
//! vehicles with ATTITUDE).
// clippy.toml lets #[test] fns unwrap but not their helpers (rust-clippy#11119).
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "test code")]

use std::net::SocketAddr;

use mavlink::MavHeader;
use mavlink::dialects::common::*;
use skylane_model::fixed_wing::G;
use skylane_model::geometry::{Aabb, BoxIndex, Vec3};
use skylane_model::vehicle::Profile;
use skylane_sitl::codec::{decode, encode};
use skylane_sitl::core::Core;
use skylane_sitl::fixed_wing::{FwStart, HOLD_BANK_DEG};
use skylane_sitl::link::Inbound;
use skylane_sitl::stack::px4::{FORCE_DISARM, command, custom_mode};
use skylane_sitl::vehicle::{Event, Mode, Setpoint, SimVehicle};
use skylane_sitl::{SitlConfig, VehicleModel};

const DT: f64 = 1.0 / 250.0;

fn plane(heading_deg: f64) -> SimVehicle {
    let start = FwStart {
        heading: heading_deg.to_radians(),
        speed: 22.0,
    };
    SimVehicle::new_fixed_wing(1, Vec3::new(100.0, -40.0, 50.0), start)
}

fn heading(v: &SimVehicle) -> f64 {
    v.fixed_wing.map_or(f64::NAN, |p| p.state.psi)
}

fn bank(v: &SimVehicle) -> f64 {
    v.fixed_wing.map_or(f64::NAN, |p| p.state.phi)
}

/// Flies `steps` steps from step `k0`; `sp` (given the vehicle) is streamed in offboard when
/// it returns a setpoint. Returns the positions after each step.
fn fly(
    v: &mut SimVehicle,
    k0: usize,
    steps: usize,
    buildings: &[Aabb],
    events: &mut Vec<Event>,
    sp: impl Fn(&SimVehicle) -> Option<Setpoint>,
) -> Vec<Vec3> {
    let mut out = Vec::new();
    let buildings = BoxIndex::new(buildings.to_vec());
    for k in k0..k0 + steps {
        let t = k as f64 * DT;
        if let Some(s) = sp(v) {
            v.set_setpoint(s, t);
            v.set_mode(Mode::Offboard);
        }
        v.step(t, DT, &buildings, events);
        out.push(v.state.pos);
    }
    out
}

/// Radius about the mean of positions sampled uniformly over one full circle: (min, max).
fn radii(path: &[Vec3]) -> (f64, f64) {
    let c = path.iter().fold(Vec3::zeros(), |a, p| a + p) / path.len() as f64;
    let r = path.iter().map(|p| (p - c).xy().norm());
    (
        r.clone().fold(f64::INFINITY, f64::min),
        r.fold(0.0, f64::max),
    )
}

#[test]
fn cross_track_acceleration_gives_a_steady_bank_and_the_textbook_radius() {
    let phi = 20f64.to_radians();
    let a_c = G * phi.tan();
    let cross = move |v: &SimVehicle| {
        let (s, c) = heading(v).sin_cos();
        // The vertical part (3 m/s² up) is ignored: the altitude is constant.
        Some(Setpoint::Accel(Vec3::new(-s * a_c, c * a_c, 3.0)))
    };
    let mut v = plane(0.0);
    let mut ev = Vec::new();
    fly(&mut v, 0, 5 * 250, &[], &mut ev, cross);
    assert!((bank(&v) - phi).abs() < 1e-9, "{}", bank(&v).to_degrees());
    let radius = 22.0 * 22.0 / a_c;
    let period = std::f64::consts::TAU * radius / 22.0;
    let n = (period / DT).round() as usize;
    let path = fly(&mut v, 5 * 250, n, &[], &mut ev, cross);
    let (lo, hi) = radii(&path);
    assert!(
        (lo - radius).abs() < 1e-3 * radius && (hi - radius).abs() < 1e-3 * radius,
        "{lo} {hi} vs {radius}"
    );
    assert!((v.state.vel.norm() - 22.0).abs() < 1e-9 && v.state.vel.z == 0.0);
    assert!(path.iter().all(|p| p.z == 50.0));
    // A right turn: heading grows at g tan(phi) / V.
    let rate = v.fixed_wing.map_or(0.0, |p| p.heading_rate());
    assert!((rate - a_c / 22.0).abs() < 1e-9);
    assert!(ev.is_empty());
}

#[test]
fn along_track_acceleration_adds_one_metre_per_second_each_second_until_27() {
    let along = |v: &SimVehicle| {
        let (s, c) = heading(v).sin_cos();
        Some(Setpoint::Accel(Vec3::new(c, s, 0.0)))
    };
    let mut v = plane(45.0);
    let mut ev = Vec::new();
    for k in 1..=8 {
        fly(&mut v, (k - 1) * 250, 250, &[], &mut ev, along);
        let want = (22.0 + k as f64).min(27.0);
        assert!(
            (v.state.vel.norm() - want).abs() < 1e-9,
            "{k}: {}",
            v.state.vel.norm()
        );
        assert!((v.acc.norm() - if 22.0 + k as f64 <= 27.0 { 1.0 } else { 0.0 }).abs() < 1e-6);
    }
    assert!((heading(&v) - 45f64.to_radians()).abs() < 1e-12 && bank(&v) == 0.0);
}

#[test]
fn hold_loiters_clockwise_on_a_bounded_circle_at_its_speed() {
    let mut v = plane(90.0);
    assert!(v.armed && v.mode == Mode::Hold && !v.landed());
    let start = v.state.pos;
    let mut ev = Vec::new();
    let path = fly(&mut v, 0, 300 * 250, &[], &mut ev, |_| None);
    let phi = HOLD_BANK_DEG.to_radians();
    let radius = 22.0 * 22.0 / (G * phi.tan());
    assert!((bank(&v) - phi).abs() < 1e-12 && (v.state.vel.norm() - 22.0).abs() < 1e-9);
    assert!(
        path.iter()
            .all(|p| (p - start).norm() <= 2.0 * radius + 1.0)
    );
    // Heading east, the circle's centre is to the right: south of the start.
    let centre = start + Vec3::new(-radius, 0.0, 0.0);
    assert!(
        path.iter()
            .all(|p| ((p - centre).norm() - radius).abs() < 5.0)
    );
    let n = (std::f64::consts::TAU * radius / 22.0 / DT).round() as usize;
    let (lo, hi) = radii(&path[path.len() - n..]);
    assert!(hi - lo < 1e-3 * radius, "{lo} {hi}");
    assert!(v.fixed_wing.is_some_and(|p| p.heading_rate() > 0.0));
    assert!(ev.is_empty());
}

#[test]
fn losing_the_stream_drops_to_a_loiter_not_a_stop() {
    let mut v = plane(0.0);
    let mut ev = Vec::new();
    let slow = |v: &SimVehicle| {
        let (s, c) = heading(v).sin_cos();
        Some(Setpoint::Accel(Vec3::new(-c, -s, 0.0) * 1e3))
    };
    fly(&mut v, 0, 250, &[], &mut ev, slow);
    assert!((v.state.vel.norm() - 20.5).abs() < 1e-9, "{:?}", v.state); // |u_a| clamped to 1.5
    // The last setpoint is flown until the loss timeout, then Hold keeps the speed.
    fly(&mut v, 250, 5 * 250, &[], &mut ev, |_| None);
    assert_eq!(ev, vec![Event::OffboardLost]);
    assert_eq!(v.mode, Mode::Hold);
    let held = v.state.vel.norm();
    assert!((18.9..=19.1).contains(&held), "{held}");
    fly(&mut v, 6 * 250, 30 * 250, &[], &mut ev, |_| None);
    assert!((v.state.vel.norm() - held).abs() < 1e-9);
    assert!((bank(&v) - HOLD_BANK_DEG.to_radians()).abs() < 1e-12);
    assert_eq!(ev.len(), 1);
}

#[test]
fn buildings_above_its_altitude_are_collisions_lower_ones_are_overflown() {
    let low = Aabb::from_row([150.0, -60.0, 0.0, 160.0, 60.0, 49.0]);
    let wall = Aabb::from_row([300.0, -60.0, 0.0, 310.0, 60.0, 80.0]);
    let mut v = plane(0.0);
    let mut ev = Vec::new();
    let straight = |_: &SimVehicle| Some(Setpoint::Accel(Vec3::zeros()));
    fly(&mut v, 0, 20 * 250, &[low, wall], &mut ev, straight);
    assert!(v.crashed && v.state.vel == Vec3::zeros());
    let hit = |p: &Vec3| p.x > 300.0 && p.x < 300.1 && p.z == 50.0;
    assert!(
        matches!(ev.as_slice(), [Event::Collision(Some(1), p)] if hit(p)),
        "{ev:?}"
    );
}

#[test]
fn a_forced_disarm_in_the_air_brings_it_down() {
    let mut v = plane(0.0);
    let mut ev = Vec::new();
    fly(&mut v, 0, 250, &[], &mut ev, |_| None);
    let disarm = |v: &mut SimVehicle, force| {
        command(
            v,
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            [0.0, force, 0.0],
            1.0,
        )
        .result
    };
    assert_eq!(disarm(&mut v, 0.0), MavResult::MAV_RESULT_DENIED);
    fly(&mut v, 250, 10, &[], &mut ev, |_| None);
    assert!(!v.crashed && ev.is_empty());
    assert_eq!(disarm(&mut v, FORCE_DISARM), MavResult::MAV_RESULT_ACCEPTED);
    fly(&mut v, 260, 10, &[], &mut ev, |_| None);
    assert!(v.crashed);
    assert!(
        matches!(ev.as_slice(), [Event::Collision(None, p)] if p.z == 0.0),
        "{ev:?}"
    );
}

fn core(vehicles: usize) -> Core {
    let starts = (0..vehicles)
        .map(|i| Vec3::new(0.0, 20.0 * i as f64, 50.0))
        .collect();
    let cfg = SitlConfig {
        model: VehicleModel::FixedWing(FwStart::default()),
        ..SitlConfig::new(Vec::new(), starts, Profile::fixed_wing())
    };
    Core::new(&cfg)
}

fn packet(msg: &MavMessage) -> Inbound {
    let from: SocketAddr = "127.0.0.1:40000".parse().unwrap();
    let header = MavHeader {
        system_id: 245,
        component_id: 191,
        sequence: 0,
    };
    Inbound {
        link: 0,
        from,
        bytes: encode(header, msg),
    }
}

/// A setpoint with acceleration `a` (and velocity x `a[0]`) under `mask`.
fn setpoint(a: [f32; 3], mask: u16) -> MavMessage {
    MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
        afx: a[0],
        afy: a[1],
        afz: a[2],
        vx: a[0],
        target_system: 1,
        target_component: 1,
        type_mask: PositionTargetTypemask::from_bits_retain(mask),
        coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
        ..Default::default()
    })
}

/// Steps `core` `n` times, returning every message sent with its system id.
fn run(core: &mut Core, n: usize) -> Vec<(u32, MavMessage)> {
    let mut sent = Vec::new();
    let mut msgs = Vec::new();
    for _ in 0..n {
        core.step(&mut |_, _| {}, &mut sent);
        for o in sent.drain(..) {
            let mut got = Vec::new();
            decode(&o.bytes, &mut got);
            msgs.extend(got.into_iter().map(|(h, m)| (h.system_id, m)));
        }
    }
    msgs
}

#[test]
fn nan_and_absurd_setpoints_are_refused_counted_and_change_nothing() {
    let mut quiet = core(1);
    let mut noisy = core(1);
    let velocity_mask = 0b1101_1100_0111;
    for bad in [
        setpoint([f32::NAN, 0.0, 0.0], 3135),
        setpoint([0.0, 1e9, 0.0], 3135),
        setpoint([f32::INFINITY, 0.0, 0.0], velocity_mask),
    ] {
        noisy.offer(packet(&bad));
    }
    noisy.offer(packet(&MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        command: MavCmd::MAV_CMD_DO_SET_MODE,
        target_system: 1,
        target_component: 1,
        param1: 1.0,
        param2: 6.0,
        ..Default::default()
    })));
    let texts = run(&mut noisy, 2500);
    run(&mut quiet, 2500);
    let c = noisy.counters();
    assert_eq!((c.setpoints, c.setpoints_refused), (0, 3));
    assert!(
        texts
            .iter()
            .any(|(_, m)| matches!(m, MavMessage::STATUSTEXT(_)))
    );
    let (a, b) = (noisy.vehicles()[0].clone(), quiet.vehicles()[0].clone());
    assert_eq!((a.state, a.fixed_wing), (b.state, b.fixed_wing));
    assert_eq!(a.mode, Mode::Hold); // OFFBOARD was denied: no valid stream
}

#[test]
fn every_vehicle_reports_position_attitude_and_a_fixed_wing_heartbeat() {
    let mut c = core(2);
    let msgs = run(&mut c, 2 * 250 + 1);
    for sysid in [1, 2] {
        let mine = || {
            msgs.iter()
                .filter(move |(s, _)| *s == sysid)
                .map(|(_, m)| m)
        };
        let local: Vec<_> = mine()
            .filter_map(|m| match m {
                MavMessage::LOCAL_POSITION_NED(d) => Some(d.clone()),
                _ => None,
            })
            .collect();
        let att: Vec<_> = mine()
            .filter_map(|m| match m {
                MavMessage::ATTITUDE(d) => Some(d.clone()),
                _ => None,
            })
            .collect();
        assert_eq!((local.len(), att.len()), (101, 101));
        for l in &local {
            let speed = l.vx.hypot(l.vy);
            assert!(
                (speed - 22.0).abs() < 1e-3 && l.z == -50.0 && l.vz == 0.0,
                "{l:?}"
            );
        }
        let last = &att[att.len() - 1];
        assert!((last.roll - HOLD_BANK_DEG.to_radians() as f32).abs() < 1e-6);
        assert_eq!(last.pitch, 0.0);
        let l = &local[local.len() - 1];
        assert!((last.yaw - l.vy.atan2(l.vx)).abs() < 1e-4);
        let rate = (G * HOLD_BANK_DEG.to_radians().tan() / 22.0) as f32;
        assert!((last.yawspeed.hypot(last.pitchspeed) - rate).abs() < 1e-5);
        let hb = mine().find_map(|m| match m {
            MavMessage::HEARTBEAT(d) => Some(d.clone()),
            _ => None,
        });
        let hb = hb.expect("a heartbeat");
        assert_eq!(hb.mavtype, MavType::MAV_TYPE_FIXED_WING);
        assert!(
            hb.base_mode
                .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED)
        );
        assert_eq!(hb.custom_mode, custom_mode(Mode::Hold));
        assert!(mine().any(|m| matches!(m, MavMessage::GLOBAL_POSITION_INT(g) if g.hdg < 36000)));
    }
}
