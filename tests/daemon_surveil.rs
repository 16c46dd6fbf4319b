//! The daemon in a surveil mission against two fake fixed-wings (plain UDP sockets, each its
//! own address and system id) and a GCS: no target = no setpoints and a STATUSTEXT saying so;
//! DO_SET_ROI_LOCATION accepted, then each vehicle gets finite acceleration setpoints addressed
//! to its own system id at its own address, within the airframe's limits; foreign systems and
//! bad frames are refused.

use std::net::UdpSocket;
use std::time::{Duration, Instant};

use mavlink::MavHeader;
use mavlink::dialects::common::*;
use skylane::config::{MissionKind, RawConfig};
use skylane::daemon::Daemon;
use skylane::daemon::link::{decode, encode};
use skylane::world::World;
use tokio_util::sync::CancellationToken;

fn socket() -> UdpSocket {
    let s = UdpSocket::bind("127.0.0.1:0").unwrap();
    s.set_read_timeout(Some(Duration::from_millis(5))).unwrap();
    s
}

fn port() -> u16 {
    socket().local_addr().unwrap().port()
}

fn send(s: &UdpSocket, to: u16, sysid: u8, component: u8, msg: &MavMessage) {
    let h = MavHeader {
        system_id: u32::from(sysid),
        component_id: component,
        sequence: 0,
    };
    s.send_to(&encode(h, msg), ("127.0.0.1", to)).unwrap();
}

fn drain(s: &UdpSocket, into: &mut Vec<(MavHeader, MavMessage)>) {
    let mut buf = [0u8; 2048];
    while let Ok(n) = s.recv(&mut buf) {
        decode(&buf[..n], into);
    }
}

/// A fake fixed-wing at (x, y), 100 m up, flying north at 22 m/s, level, in Hold.
fn telemetry(s: &UdpSocket, to: u16, sysid: u8, x: f32, y: f32) {
    send(
        s,
        to,
        sysid,
        1,
        &MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
            time_boot_ms: 0,
            x,
            y,
            z: -100.0,
            vx: 22.0,
            vy: 0.0,
            vz: 0.0,
        }),
    );
    send(
        s,
        to,
        sysid,
        1,
        &MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: 0,
            roll: 0.0,
            pitch: 0.0,
            yaw: 0.0,
            rollspeed: 0.0,
            pitchspeed: 0.0,
            yawspeed: 0.0,
        }),
    );
}

fn roi(frame: MavFrame, x: i32, y: i32) -> MavMessage {
    MavMessage::COMMAND_INT(COMMAND_INT_DATA {
        param1: 0.0,
        param2: 0.0,
        param3: 0.0,
        param4: 0.0,
        x,
        y,
        z: 0.0,
        command: MavCmd::MAV_CMD_DO_SET_ROI_LOCATION,
        target_system: 1,
        target_component: 191,
        frame,
        current: 0,
        autocontinue: 0,
    })
}

fn setpoints(msgs: &[(MavHeader, MavMessage)]) -> Vec<SET_POSITION_TARGET_LOCAL_NED_DATA> {
    msgs.iter()
        .filter_map(|(_, m)| match m {
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(d) => Some(d.clone()),
            _ => None,
        })
        .collect()
}

fn texts(msgs: &[(MavHeader, MavMessage)]) -> Vec<String> {
    msgs.iter()
        .filter_map(|(_, m)| match m {
            MavMessage::STATUSTEXT(t) => Some(
                String::from_utf8_lossy(&t.text[..])
                    .trim_end_matches('\0')
                    .to_string(),
            ),
            _ => None,
        })
        .collect()
}

fn acks(msgs: &[(MavHeader, MavMessage)]) -> Vec<MavResult> {
    msgs.iter()
        .filter_map(|(_, m)| match m {
            MavMessage::COMMAND_ACK(a) => Some(a.result),
            _ => None,
        })
        .collect()
}

#[test]
fn each_vehicle_gets_its_own_setpoints_once_there_is_a_target() {
    let (daemon_port, gcs_port) = (port(), port());
    let mut cfg = RawConfig::default();
    cfg.mission.kind = MissionKind::Surveil;
    cfg.mavlink.links = vec![
        format!("udpin:127.0.0.1:{daemon_port}"),
        format!("udpin:127.0.0.1:{gcs_port}"),
    ];
    cfg.surveil.fleet = vec![11, 12];
    cfg.control.time_scale = 2.0;
    let cfg = cfg.validate().unwrap();
    let (a, b, gcs, impostor) = (socket(), socket(), socket(), socket());
    let rt = skylane::daemon::runtime().unwrap();
    rt.block_on(async {
        let cancel = CancellationToken::new();
        let daemon = Daemon::start(cfg, World::from_boxes(0.0, []), cancel.clone(), false)
            .await
            .unwrap();
        let (mut at_a, mut at_b, mut at_gcs, mut at_impostor) = (vec![], vec![], vec![], vec![]);
        // Phase 1, no target: telemetry flows, nothing is commanded, the GCS is told why.
        send(
            &gcs,
            gcs_port,
            255,
            190,
            &MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()),
        );
        let fly = |seconds: f64,
                   at_a: &mut Vec<_>,
                   at_b: &mut Vec<_>,
                   at_gcs: &mut Vec<_>,
                   at_impostor: &mut Vec<_>| {
            let until = Instant::now() + Duration::from_secs_f64(seconds);
            while Instant::now() < until {
                telemetry(&a, daemon_port, 11, -800.0, -300.0);
                telemetry(&b, daemon_port, 12, -800.0, 300.0);
                telemetry(&impostor, daemon_port, 13, -800.0, 0.0);
                drain(&a, at_a);
                drain(&b, at_b);
                drain(&gcs, at_gcs);
                drain(&impostor, at_impostor);
            }
        };
        fly(0.6, &mut at_a, &mut at_b, &mut at_gcs, &mut at_impostor);
        assert!(setpoints(&at_a).is_empty() && setpoints(&at_b).is_empty());
        assert!(
            texts(&at_gcs)
                .iter()
                .any(|t| t.contains("no surveil target")),
            "{:?}",
            texts(&at_gcs)
        );
        // A global-frame target is refused, a local one accepted.
        send(
            &gcs,
            gcs_port,
            255,
            190,
            &roi(MavFrame::MAV_FRAME_GLOBAL, 1, 1),
        );
        send(
            &gcs,
            gcs_port,
            255,
            190,
            &roi(MavFrame::MAV_FRAME_LOCAL_NED, 0, 0),
        );
        fly(1.0, &mut at_a, &mut at_b, &mut at_gcs, &mut at_impostor);
        assert_eq!(
            acks(&at_gcs),
            vec![
                MavResult::MAV_RESULT_UNSUPPORTED,
                MavResult::MAV_RESULT_ACCEPTED
            ]
        );
        for (sysid, got) in [(11u8, &at_a), (12, &at_b)] {
            let sp = setpoints(got);
            assert!(sp.len() > 20, "vehicle {sysid}: {} setpoints", sp.len());
            for d in &sp {
                assert_eq!((d.target_system, d.target_component), (sysid, 1));
                assert_eq!(d.type_mask.bits(), 3135);
                let acc = [d.afx, d.afy, d.afz];
                assert!(acc.iter().all(|c| c.is_finite()), "{acc:?}");
                // Heading north: along-track is x (|u_a| <= 1.5), cross-track y (g tan 30°).
                assert!(d.afx.abs() <= 1.5 + 1e-4 && d.afy.abs() <= 5.67 && d.afz == 0.0);
            }
        }
        assert!(setpoints(&at_impostor).is_empty());
        let counters = {
            cancel.cancel();
            daemon.join().await
        };
        assert!(counters.foreign > 0, "{counters:?}");
        assert!(counters.replans > 0 && counters.solver_fallbacks == 0);
    });
}
