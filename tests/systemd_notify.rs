//! The notify protocol for real: a Unix datagram socket as NOTIFY_SOCKET, WATCHDOG_USEC set,
//! `skylane run` against the real SITL; READY=1, WATCHDOG=1 and, after SIGTERM, STOPPING=1 and
//! exit code 0.
// clippy.toml lets #[test] fns unwrap but not their helpers (rust-clippy#11119).
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "test code")]

use std::net::UdpSocket;
use std::os::unix::net::UnixDatagram;
use std::process::Command;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

#[path = "common/relay.rs"]
mod relay;

use relay::relay;
use skylane::geometry::Vec3;
use skylane::vehicle::Profile;

#[test]
fn ready_watchdog_and_stopping_arrive() {
    let dir = std::env::temp_dir().join(format!("skylane-notify-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let sock_path = dir.join("notify.sock");
    let sock = UnixDatagram::bind(&sock_path).unwrap();
    sock.set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    // The daemon is a child process, so the test cannot read the port it bound, and the SITL
    // does not report the port it bound either. So neither listens: both are `udpout` to a
    // socket of a relay that the test binds and keeps open, and the relay passes datagrams
    // between them (it learns each side's address from its first datagram; the daemon sends a
    // heartbeat at once, the SITL its telemetry). No port is chosen, dropped and then reused.
    let daemon_side = UdpSocket::bind("127.0.0.1:0").unwrap();
    let sitl_side = UdpSocket::bind("127.0.0.1:0").unwrap();
    let daemon_link = format!("udpout:{}", daemon_side.local_addr().unwrap());
    let sitl_link = format!("udpout:{}", sitl_side.local_addr().unwrap());
    let stop = Arc::new(AtomicBool::new(false));
    let relays = relay([daemon_side, sitl_side], stop.clone());
    let sitl = skylane_sitl::SitlConfig::new(
        vec![sitl_link],
        vec![Vec3::new(0.0, 0.0, 20.0)],
        Profile::multicopter(),
    );
    let s = stop.clone();
    let sim = std::thread::spawn(move || skylane_sitl::run(sitl, s));
    let mut child = Command::new(env!("CARGO_BIN_EXE_skylane"))
        .args([
            "run",
            "--world",
            "config/worlds/empty.yaml",
            "--mavlink",
            &daemon_link,
            "--goal",
            "100,0,20",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("NOTIFY_SOCKET", &sock_path)
        .env("WATCHDOG_USEC", "1000000")
        .spawn()
        .unwrap();
    let mut seen = Vec::new();
    let mut buf = [0u8; 512];
    let deadline = Instant::now() + Duration::from_secs(20);
    let mut terminated = false;
    while Instant::now() < deadline {
        if let Ok(n) = sock.recv(&mut buf) {
            seen.push(String::from_utf8_lossy(&buf[..n]).to_string());
        }
        let ready = seen.iter().any(|m| m.contains("READY=1"));
        let kicks = seen.iter().filter(|m| m.contains("WATCHDOG=1")).count();
        if ready && kicks >= 2 && !terminated {
            Command::new("kill")
                .args(["-TERM", &child.id().to_string()])
                .status()
                .unwrap();
            terminated = true;
        }
        if seen.iter().any(|m| m.contains("STOPPING=1")) {
            break;
        }
    }
    if !terminated {
        child.kill().ok();
    }
    let status = child.wait().unwrap();
    stop.store(true, Ordering::Relaxed);
    sim.join().unwrap().unwrap();
    for r in relays {
        r.join().unwrap();
    }
    std::fs::remove_dir_all(&dir).ok();
    assert!(seen.iter().any(|m| m.contains("READY=1")), "{seen:?}");
    assert!(
        seen.iter().filter(|m| m.contains("WATCHDOG=1")).count() >= 2,
        "{seen:?}"
    );
    assert!(seen.iter().any(|m| m.contains("STOPPING=1")), "{seen:?}");
    assert!(status.success(), "{status:?}");
}
