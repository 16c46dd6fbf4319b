//! Same inputs at the same steps and the same seed give a bit-identical trajectory, faults
//! and all, for both vehicle models; another seed gives another one.
// clippy.toml lets #[test] fns unwrap but not their helpers (rust-clippy#11119).
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "test code")]

use std::net::SocketAddr;

use mavlink::MavHeader;
use mavlink::dialects::common::*;
use skylane_model::geometry::Vec3;
use skylane_model::vehicle::Profile;
use skylane_sitl::air::AirConfig;
use skylane_sitl::codec::encode;
use skylane_sitl::core::Core;
use skylane_sitl::faults::FaultConfig;
use skylane_sitl::fixed_wing::FwStart;
use skylane_sitl::link::Inbound;
use skylane_sitl::telemetry::Home;
use skylane_sitl::{SitlConfig, VehicleModel};

fn config(seed: u64, model: VehicleModel) -> SitlConfig {
    SitlConfig {
        links: Vec::new(),
        world: None,
        starts: vec![Vec3::new(0.0, 0.0, 30.0), Vec3::new(0.0, 50.0, 30.0)],
        first_sysid: 1,
        profile: Profile::multicopter(),
        model,
        time_scale: 1.0,
        lockstep: None,
        faults: FaultConfig {
            loss: 0.2,
            latency: 0.05,
            duplicate: 0.05,
            reorder: 0.05,
        },
        // Weather on the double integrator (the fixed-wing flies still air): the gusts and
        // the estimator's noise are seeded too.
        air: match model {
            VehicleModel::DoubleIntegrator => AirConfig {
                wind: Vec3::new(3.0, -2.0, 0.0),
                gust_rms: 2.0,
                gust_tau_s: 3.0,
                drag: 0.2,
                lag_s: 0.2,
                position_noise_m: 0.5,
                glitch: None,
                // The dead reckoning's drift is drawn from the seed too.
                gps_loss: Some(skylane_sitl::gps_loss::GpsLoss {
                    at_s: 1.0,
                    for_s: 2.0,
                }),
            },
            VehicleModel::FixedWing(_) => AirConfig::default(),
        },
        seed,
        record: None,
        home: Home {
            lat: 47.0,
            lon: 8.0,
            alt: 400.0,
        },
        ekf_origin: None,
        ekf_origin_after: 0.0,
        no_gps: false,
        duration: None,
        link_mode: skylane_sitl::config::LinkMode::Onboard,
        autopilot: skylane_sitl::stack::Stack::Px4,
        fence: Vec::new(),
        mission: Vec::new(),
        params: Vec::new(),
        vtol: None,
    }
}

fn packet(msg: &MavMessage) -> Inbound {
    let from: SocketAddr = "127.0.0.1:40000".parse().unwrap();
    Inbound {
        link: 0,
        from,
        bytes: encode(
            MavHeader {
                system_id: 245,
                component_id: 191,
                sequence: 0,
            },
            msg,
        ),
    }
}

fn cmd(command: MavCmd, target: u8, p: [f32; 3]) -> MavMessage {
    MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        param1: p[0],
        param2: p[1],
        param3: p[2],
        command,
        target_system: target,
        target_component: 1,
        ..Default::default()
    })
}

/// Flies a scripted session (arm, stream, offboard, a manoeuvre, stream loss) and returns
/// every vehicle state (and a fixed-wing's bank) at every step.
fn fly(seed: u64, model: VehicleModel) -> Vec<[f64; 7]> {
    let mut core = Core::new(&config(seed, model));
    let mut out = Vec::new();
    let mut states = Vec::new();
    for step in 0..3000u32 {
        if step % 50 == 10 && step < 1500 {
            core.offer(packet(&cmd(
                MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                0,
                [1.0, 0.0, 0.0],
            )));
        }
        if (20..1500).contains(&step) && step % 5 == 0 {
            let t = f64::from(step) / 250.0;
            let mut sp = SET_POSITION_TARGET_LOCAL_NED_DATA {
                afx: (t.sin() * 2.0) as f32,
                afy: (t * 0.7).cos() as f32,
                afz: -0.2,
                target_system: 0,
                target_component: 1,
                type_mask: PositionTargetTypemask::from_bits_retain(3135),
                coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
                ..Default::default()
            };
            if let VehicleModel::FixedWing(_) = model {
                // PX4's fixed-wing flies a position with its velocity: a weaving line.
                let turn = 1.5 * (2.0 * t).sin();
                (sp.vx, sp.vy) = ((20.0 * turn.cos()) as f32, (20.0 * turn.sin()) as f32);
                sp.type_mask = PositionTargetTypemask::from_bits_retain(3072);
            }
            core.offer(packet(&MavMessage::SET_POSITION_TARGET_LOCAL_NED(sp)));
        }
        if step % 100 == 60 && step < 1500 {
            core.offer(packet(&cmd(
                MavCmd::MAV_CMD_DO_SET_MODE,
                0,
                [1.0, 6.0, 0.0],
            )));
        }
        core.step(&mut |_, _| {}, &mut out);
        out.clear();
        for v in core.vehicles() {
            let s = v.state;
            let bank = v.fixed_wing.map_or(0.0, |p| p.state.phi);
            states.push([s.pos.x, s.pos.y, s.pos.z, s.vel.x, s.vel.y, s.vel.z, bank]);
        }
    }
    states
}

#[test]
fn same_inputs_and_seed_give_the_same_trajectory() {
    let di = VehicleModel::DoubleIntegrator;
    let a = fly(7, di);
    let b = fly(7, di);
    assert_eq!(a.len(), b.len());
    assert!(a.iter().zip(&b).all(|(x, y)| x == y), "trajectories differ");
    // The vehicles did move (armed, offboard, manoeuvred) ...
    assert!(a.iter().any(|s| s[3].abs() > 1.0));
    // ... and the seed matters: other losses, another flight.
    assert_ne!(a, fly(8, di));
}

#[test]
fn two_fixed_wing_runs_with_the_same_seed_are_identical() {
    let fw = VehicleModel::FixedWing(FwStart {
        heading: 1.0,
        speed: 20.0,
    });
    let a = fly(7, fw);
    let b = fly(7, fw);
    assert_eq!(a.len(), b.len());
    assert!(a.iter().zip(&b).all(|(x, y)| x == y), "trajectories differ");
    // They flew at constant altitude, banked both ways under the setpoints ...
    assert!(a.iter().all(|s| s[2] == 30.0 && s[5] == 0.0));
    assert!(a.iter().any(|s| s[6] < -0.1) && a.iter().any(|s| s[6] > 0.1));
    // ... and the seed matters.
    assert_ne!(a, fly(8, fw));
}
