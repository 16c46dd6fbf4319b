//! What a systemd journal hears from `skylane run` at the default log level, against the real
//! SITL: the links, the autopilot, the telemetry rate, the plan, engaging, the goal, a failsafe
//! entered (the autopilot falls silent) and left (it comes back), the mode change, shutting
//! down; and no ANSI colour codes, since stderr is not a terminal.
// clippy.toml lets #[test] fns unwrap but not their helpers (rust-clippy#11119).
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "test code")]

#[path = "common/relay.rs"]
mod relay;

use std::io::{BufRead, BufReader};
use std::net::UdpSocket;
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use relay::relay;
use skylane::geometry::Vec3;
use skylane::vehicle::Profile;

const SCALE: f64 = 8.0;

/// Waits (at most 60 s) until a journal line contains `what`.
fn wait_for(lines: &Mutex<Vec<String>>, what: &str) {
    let deadline = Instant::now() + Duration::from_secs(60);
    while Instant::now() < deadline {
        if lines.lock().unwrap().iter().any(|l| l.contains(what)) {
            return;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    panic!("no line with {what:?} in {:#?}", lines.lock().unwrap());
}

/// A SITL vehicle at `start` on `link` until `stop`.
fn sitl(
    link: &str,
    start: Vec3,
    stop: &Arc<AtomicBool>,
) -> std::thread::JoinHandle<Result<skylane_sitl::core::Counters, skylane_sitl::RunError>> {
    let cfg = skylane_sitl::SitlConfig {
        time_scale: SCALE,
        ..skylane_sitl::SitlConfig::new(vec![link.to_string()], vec![start], Profile::multicopter())
    };
    let s = stop.clone();
    std::thread::spawn(move || skylane_sitl::run(cfg, s))
}

#[test]
fn the_journal_says_what_the_daemon_does() {
    let daemon_side = UdpSocket::bind("127.0.0.1:0").unwrap();
    let sitl_side = UdpSocket::bind("127.0.0.1:0").unwrap();
    let daemon_link = format!("udpout:{}", daemon_side.local_addr().unwrap());
    let sitl_link = format!("udpout:{}", sitl_side.local_addr().unwrap());
    let relay_stop = Arc::new(AtomicBool::new(false));
    let relays = relay([daemon_side, sitl_side], relay_stop.clone());
    let first_stop = Arc::new(AtomicBool::new(false));
    let first = sitl(&sitl_link, Vec3::new(0.0, 0.0, 20.0), &first_stop);
    let mut child = Command::new(env!("CARGO_BIN_EXE_skylane"))
        .args([
            "run",
            "--world",
            "config/worlds/empty.yaml",
            "--mavlink",
            &daemon_link,
            "--goal",
            "60,0,20",
            "--auto-engage",
            "--time-scale",
            &SCALE.to_string(),
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env_remove("RUST_LOG")
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let lines = Arc::new(Mutex::new(Vec::<String>::new()));
    let reader = {
        let (stderr, lines) = (child.stderr.take().unwrap(), lines.clone());
        std::thread::spawn(move || {
            for l in BufReader::new(stderr).lines().map_while(Result::ok) {
                lines.lock().unwrap().push(l);
            }
        })
    };
    for what in [
        "link up: udpout:",
        "autopilot heard: system 1",
        "plan made:",
        "engaged: armed and in OFFBOARD",
        "goal reached",
        "telemetry: LOCAL_POSITION_NED at",
    ] {
        wait_for(&lines, what);
    }
    // The autopilot falls silent: the failsafe. A new one at the goal: it is left again.
    first_stop.store(true, Ordering::Relaxed);
    first.join().unwrap().unwrap();
    wait_for(&lines, "failsafe: telemetry older than 0.5 s");
    let second_stop = Arc::new(AtomicBool::new(false));
    let second = sitl(&sitl_link, Vec3::new(60.0, 0.0, 20.0), &second_stop);
    wait_for(&lines, "failsafe left: telemetry back");
    wait_for(&lines, "mode OFFBOARD ->");
    Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    let status = child.wait().unwrap();
    reader.join().unwrap();
    second_stop.store(true, Ordering::Relaxed);
    second.join().unwrap().unwrap();
    relay_stop.store(true, Ordering::Relaxed);
    for r in relays {
        r.join().unwrap();
    }
    let lines = lines.lock().unwrap();
    assert!(status.success(), "{status:?}: {lines:#?}");
    assert!(
        lines.iter().any(|l| l.contains("shutting down (SIGTERM)")),
        "{lines:#?}"
    );
    assert!(
        lines.iter().all(|l| !l.contains('\u{1b}')),
        "ANSI codes in the journal: {lines:#?}"
    );
    assert!(lines.iter().all(|l| !l.contains("panicked")), "{lines:#?}");
}
