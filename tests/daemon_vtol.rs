//! Issue 25, item 8, end to end: the daemon and the SITL's PX4 VTOL over real UDP on
//! 127.0.0.1. In forward flight (`vtol_state` FW) the VTOL's fixed-wing controller would ignore
//! a multicopter's acceleration setpoints: the daemon hears the vehicle, says why it withholds
//! them, sends none and engages nothing; in MC it streams and engages as for any PX4
//! multicopter. Each run waits for evidence (journal lines, counters) with a generous deadline,
//! never for a fixed time judged by counts.
// clippy.toml lets #[test] fns unwrap but not their helpers (rust-clippy#11119).
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "test code")]

use std::io::Write;
use std::sync::atomic::AtomicBool;
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex, OnceLock};
use std::time::{Duration, Instant};

use mavlink::dialects::common::MavVtolState;
use skylane::config::RawConfig;
use skylane::control::VtolState;
use skylane::daemon::Daemon;
use skylane::geometry::Vec3;
use skylane::world::World;
use tokio_util::sync::CancellationToken;

/// Wall seconds a run waits for its evidence before it gives up (a busy machine is slow).
const DEADLINE_S: u64 = 60;

/// The daemon's journal (its `tracing` lines), captured for the whole test binary.
fn journal() -> &'static Arc<Mutex<Vec<u8>>> {
    static JOURNAL: OnceLock<Arc<Mutex<Vec<u8>>>> = OnceLock::new();
    JOURNAL.get_or_init(|| {
        let buf = Arc::new(Mutex::new(Vec::new()));
        let b = buf.clone();
        let _ = tracing_subscriber::fmt()
            .with_ansi(false)
            .with_writer(move || Capture(b.clone()))
            .try_init();
        buf
    })
}

/// One writer onto the captured journal.
struct Capture(Arc<Mutex<Vec<u8>>>);

impl Write for Capture {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        if let Ok(mut j) = self.0.lock() {
            j.extend_from_slice(b);
        }
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// The journal so far, as text.
fn journal_text() -> String {
    String::from_utf8_lossy(&journal().lock().unwrap()).into_owned()
}

/// What one run saw.
#[derive(Debug)]
struct Flown {
    /// Setpoints the daemon sent.
    sent: u64,
    /// Setpoints the SITL took.
    taken: u64,
    /// Setpoints the SITL refused.
    refused: u64,
    /// Whether the daemon heard the SITL's heartbeat.
    heard: bool,
    /// The `vtol_state` the daemon last heard.
    vtol_state: Option<VtolState>,
    /// Whether the daemon engaged (its journal's "engaged:" line).
    engaged: bool,
    /// The daemon's journal of this run.
    journal: String,
    /// Whether `done` came true before the deadline.
    done: bool,
}

/// Flies (at 8x) with the SITL's VTOL held in `state` until `done` says the run has shown
/// what it should (or [`DEADLINE_S`] wall seconds pass): what the daemon and the SITL saw, and
/// whether the daemon engaged. `done` gets the daemon's setpoints sent and its journal so far.
fn fly(state: MavVtolState, done: impl Fn(u64, &str) -> bool) -> Flown {
    let start = journal_text().len();
    let world = World::from_yaml("buffer: 5\n", "vtol").unwrap();
    let mut cfg = RawConfig::default();
    cfg.mavlink.links = vec!["udpin:127.0.0.1:0".to_string()];
    cfg.mission.goal = Some([200.0, 0.0, 30.0]);
    cfg.mission.auto_engage = true;
    cfg.control.time_scale = 8.0;
    let cfg = cfg.validate().unwrap();
    let profile = cfg.profile();
    let rt = skylane::daemon::runtime().unwrap();
    rt.block_on(async move {
        let cancel = CancellationToken::new();
        let daemon = Daemon::start(cfg, world.clone(), cancel.clone(), false)
            .await
            .unwrap();
        let port = daemon.shared.links[0].local_addr().unwrap().port();
        let sitl = skylane_sitl::SitlConfig {
            world: Some(world),
            time_scale: 8.0,
            vtol: Some(state),
            ..skylane_sitl::SitlConfig::new(
                vec![format!("udpout:127.0.0.1:{port}")],
                vec![Vec3::new(0.0, 0.0, 30.0)],
                profile,
            )
        };
        let sitl = skylane_sitl::Sitl::open(sitl).unwrap();
        let stop = Arc::new(AtomicBool::new(false));
        let s = stop.clone();
        let handle = std::thread::spawn(move || sitl.run(s));
        let deadline = Instant::now() + Duration::from_secs(DEADLINE_S);
        let mut finished = false;
        while !finished && Instant::now() < deadline {
            tokio::time::sleep(Duration::from_millis(50)).await;
            let sent = daemon.shared.counters.snapshot().setpoints;
            finished = done(sent, &journal_text()[start..]);
        }
        let t = *daemon.telemetry.borrow();
        stop.store(true, Ordering::Relaxed);
        let sitl = handle.join().unwrap().unwrap();
        cancel.cancel();
        let counters = daemon.join().await;
        let journal = journal_text()[start..].to_string();
        Flown {
            sent: counters.setpoints,
            taken: sitl.setpoints,
            refused: sitl.setpoints_refused,
            heard: t.heartbeat_at.is_some(),
            vtol_state: t.vtol_state,
            engaged: journal.contains("engaged: armed and in OFFBOARD"),
            journal,
            done: finished,
        }
    })
}

/// The daemon's journal line when it withholds a VTOL's setpoints in FW under a multicopter
/// profile (`Withheld::State(FixedWing, false)`).
const WITHHELD_FW: &str = "setpoints stopped: the PX4 VTOL is in vtol_state FW";

#[test]
fn a_px4_vtol_in_forward_flight_is_sent_no_setpoint_and_in_mc_is_flown() {
    // FW: the withheld line is the evidence (it needs a heartbeat and a fresh position), then
    // a little longer (16 s simulated) in which nothing may be sent either.
    let seen = Mutex::new(None::<Instant>);
    let fw = fly(MavVtolState::MAV_VTOL_STATE_FW, |_, j| {
        let mut seen = seen.lock().unwrap();
        if j.contains(WITHHELD_FW) {
            let at = *seen.get_or_insert_with(Instant::now);
            return at.elapsed() >= Duration::from_secs(2);
        }
        false
    });
    assert!(fw.done, "FW: never withheld: {}", fw.journal);
    assert!(fw.heard, "FW: no heartbeat heard");
    assert_eq!(fw.vtol_state, Some(VtolState::FixedWing));
    assert!(fw.journal.contains(WITHHELD_FW), "{}", fw.journal);
    assert_eq!(
        (fw.sent, fw.taken, fw.refused),
        (0, 0, 0),
        "FW: nothing streamed"
    );
    assert!(!fw.engaged, "FW: engaged: {}", fw.journal);
    // MC: engaged and 200 setpoints sent, however long that takes the machine.
    let mc = fly(MavVtolState::MAV_VTOL_STATE_MC, |sent, j| {
        sent >= 200 && j.contains("engaged: armed and in OFFBOARD")
    });
    assert!(mc.done && mc.engaged, "MC: not engaged: {}", mc.journal);
    assert!(mc.heard && mc.vtol_state == Some(VtolState::Multicopter));
    assert!(
        mc.sent >= 200 && mc.taken > 100 && mc.refused == 0,
        "MC: {} {} {}",
        mc.sent,
        mc.taken,
        mc.refused
    );
    assert!(!mc.journal.contains(WITHHELD_FW), "{}", mc.journal);
}
