//! The whole MAVLink ingress of a running daemon: each input is one UDP datagram sent to the
//! daemon's link on 127.0.0.1 (frame parser, signature check, message handling, telemetry,
//! goals and commands, and so the planner and the control loop behind them). A probe
//! HEARTBEAT from a foreign system follows each input; when the daemon has counted it, the
//! input has been handled. Any panic aborts (libFuzzer's hook), and after each input the
//! daemon's telemetry must be finite and its link alive.
#![no_main]

use std::net::{SocketAddr, UdpSocket};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use libfuzzer_sys::fuzz_target;
use mavlink::MavHeader;
use skylane::config::RawConfig;
use skylane::daemon::{Daemon, link, messages};
use skylane::world::World;

struct Harness {
    daemon: Daemon,
    sock: UdpSocket,
    to: SocketAddr,
    probe: Vec<u8>,
    _rt: tokio::runtime::Runtime,
}

fn harness() -> &'static Harness {
    static H: OnceLock<Harness> = OnceLock::new();
    H.get_or_init(|| {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()
            .expect("runtime");
        let mut cfg = RawConfig::default();
        cfg.mavlink.links = vec!["udpin:127.0.0.1:0".into()];
        let cfg = cfg.validate().expect("the harness config is valid");
        let world = World::from_yaml(include_str!("../../config/worlds/city.yaml"), "city.yaml")
            .expect("the shipped city loads");
        let cancel = tokio_util::sync::CancellationToken::new();
        let daemon = rt
            .block_on(Daemon::start(cfg, world, cancel, false))
            .expect("daemon starts");
        let to = daemon.shared.links[0].local_addr().expect("bound link");
        let sock = UdpSocket::bind("127.0.0.1:0").expect("sender socket");
        let header = MavHeader {
            system_id: 200,
            component_id: 1,
            sequence: 0,
        };
        let probe = link::encode(header, &messages::heartbeat(true));
        Harness {
            daemon,
            sock,
            to,
            probe,
            _rt: rt,
        }
    })
}

fuzz_target!(|data: &[u8]| {
    if data.len() > 65_507 {
        return;
    }
    let h = harness();
    let before = h.daemon.shared.counters.snapshot().foreign;
    let _ = h.sock.send_to(data, h.to);
    let _ = h.sock.send_to(&h.probe, h.to);
    let deadline = Instant::now() + Duration::from_secs(2);
    while h.daemon.shared.counters.snapshot().foreign == before {
        assert!(
            Instant::now() < deadline,
            "the daemon stopped handling its link"
        );
        std::thread::yield_now();
    }
    let t = h.daemon.telemetry.borrow().state;
    assert!(t.is_finite(), "non-finite telemetry accepted: {t:?}");
});
