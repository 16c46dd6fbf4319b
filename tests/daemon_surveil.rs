//! The daemon in a surveil mission against two fake fixed-wings (plain UDP sockets, each its
//! own address and system id) and a GCS: no target = no setpoints and a STATUSTEXT saying so;
//! DO_SET_ROI_LOCATION accepted, then each vehicle gets finite acceleration setpoints addressed
//! to its own system id at its own address, within the airframe's limits; foreign systems and
//! bad frames are refused.
// clippy.toml lets #[test] fns unwrap but not their helpers (rust-clippy#11119).
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "test code")]

use std::net::UdpSocket;
use std::time::{Duration, Instant};

use mavlink::MavHeader;
use mavlink::dialects::ardupilotmega::*;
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
    // Who it is: the daemon sends no setpoint to a vehicle it has not heard a heartbeat from.
    send(
        s,
        to,
        sysid,
        1,
        &MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            mavtype: MavType::MAV_TYPE_FIXED_WING,
            autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
            ..HEARTBEAT_DATA::default()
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

/// What each socket has heard so far.
#[derive(Default)]
struct Heard {
    a: Vec<(MavHeader, MavMessage)>,
    b: Vec<(MavHeader, MavMessage)>,
    gcs: Vec<(MavHeader, MavMessage)>,
    impostor: Vec<(MavHeader, MavMessage)>,
}

/// The two vehicles, the impostor and the GCS, each on its own socket, and the daemon's ports.
struct Sky {
    a: UdpSocket,
    b: UdpSocket,
    impostor: UdpSocket,
    gcs: UdpSocket,
    vehicle_port: u16,
    gcs_port: u16,
}

/// How long a test waits for an event before it gives up; far above what it takes on a loaded
/// machine, and only ever reached when the test fails.
const CAP: Duration = Duration::from_secs(20);

impl Sky {
    /// Sends telemetry from every vehicle and collects what each socket hears, until `done`
    /// holds or [`CAP`] has passed. It returns either way: the assertions after it say what is
    /// missing, and a note on stderr says that the wait ran out.
    fn fly_until(&self, heard: &mut Heard, what: &str, done: impl Fn(&Heard) -> bool) {
        let until = Instant::now() + CAP;
        while !done(heard) {
            if Instant::now() >= until {
                eprintln!("gave up waiting for {what} after {} s", CAP.as_secs());
                return;
            }
            telemetry(&self.a, self.vehicle_port, 11, -800.0, -300.0);
            telemetry(&self.b, self.vehicle_port, 12, -800.0, 300.0);
            telemetry(&self.impostor, self.vehicle_port, 13, -800.0, 0.0);
            drain(&self.a, &mut heard.a);
            drain(&self.b, &mut heard.b);
            drain(&self.gcs, &mut heard.gcs);
            drain(&self.impostor, &mut heard.impostor);
        }
    }
}

#[test]
fn each_vehicle_gets_its_own_setpoints_once_there_is_a_target() {
    let mut cfg = RawConfig::default();
    cfg.mission.kind = MissionKind::Surveil;
    // Both links bind ports the OS picks; the fake peers are told the real ones after the
    // daemon has bound them, so no other process can take a port in between.
    cfg.mavlink.links = vec![
        "udpin:127.0.0.1:0".to_string(),
        "udpin:127.0.0.1:0".to_string(),
    ];
    cfg.surveil.fleet = vec![11, 12];
    cfg.control.time_scale = 2.0;
    let cfg = cfg.validate().unwrap();
    let rt = skylane::daemon::runtime().unwrap();
    rt.block_on(async {
        let cancel = CancellationToken::new();
        let daemon = Daemon::start(cfg, World::from_boxes(0.0, []), cancel.clone(), false)
            .await
            .unwrap();
        let port_of = |i: usize| daemon.shared.links[i].local_addr().unwrap().port();
        let sky = Sky {
            a: socket(),
            b: socket(),
            impostor: socket(),
            gcs: socket(),
            vehicle_port: port_of(0),
            gcs_port: port_of(1),
        };
        let mut heard = Heard::default();
        // Phase 1, no target: telemetry flows, nothing is commanded, the GCS is told why.
        send(
            &sky.gcs,
            sky.gcs_port,
            255,
            190,
            &MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()),
        );
        let told = |h: &Heard| {
            texts(&h.gcs)
                .iter()
                .any(|t| t.contains("no surveil target"))
        };
        sky.fly_until(&mut heard, "the \"no surveil target\" text", told);
        assert!(setpoints(&heard.a).is_empty() && setpoints(&heard.b).is_empty());
        assert!(told(&heard), "{:?}", texts(&heard.gcs));
        // A global-frame target cannot be placed (no world or EKF origin): DENIED; a local one
        // is accepted.
        send(
            &sky.gcs,
            sky.gcs_port,
            255,
            190,
            &roi(MavFrame::MAV_FRAME_GLOBAL, 1, 1),
        );
        send(
            &sky.gcs,
            sky.gcs_port,
            255,
            190,
            &roi(MavFrame::MAV_FRAME_LOCAL_NED, 0, 0),
        );
        sky.fly_until(
            &mut heard,
            "both ACKs and more than 20 setpoints for each vehicle",
            |h| acks(&h.gcs).len() >= 2 && setpoints(&h.a).len() > 20 && setpoints(&h.b).len() > 20,
        );
        assert_eq!(
            acks(&heard.gcs),
            vec![MavResult::MAV_RESULT_DENIED, MavResult::MAV_RESULT_ACCEPTED]
        );
        for (sysid, got) in [(11u8, &heard.a), (12, &heard.b)] {
            let sp = setpoints(got);
            assert!(sp.len() > 20, "vehicle {sysid}: {} setpoints", sp.len());
            for d in &sp {
                assert_eq!((d.target_system, d.target_component), (sysid, 1));
                // A fixed-wing flies a position on the trajectory with its velocity, the
                // acceleration as feed-forward (PX4 FixedwingPositionControl).
                assert_eq!(d.type_mask.bits(), 3072);
                let all = [d.x, d.y, d.z, d.vx, d.vy, d.vz, d.afx, d.afy, d.afz];
                assert!(all.iter().all(|c| c.is_finite()), "{all:?}");
                assert!(d.vx.hypot(d.vy) > 10.0, "flying speed: {all:?}");
                // Heading north: along-track is x (|u_a| <= 1.5), cross-track y (g tan 30°).
                assert!(d.afx.abs() <= 1.5 + 1e-4 && d.afy.abs() <= 5.67 && d.afz == 0.0);
            }
        }
        assert!(setpoints(&heard.impostor).is_empty());
        let counters = {
            cancel.cancel();
            daemon.join().await
        };
        assert!(counters.foreign > 0, "{counters:?}");
        assert!(counters.replans > 0 && counters.solver_fallbacks == 0);
    });
}
