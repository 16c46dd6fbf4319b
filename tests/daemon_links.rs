//! The daemon flies the real SITL to a goal over each byte-stream link: TCP both ways (the
//! SITL listening and the daemon connecting, then the other way round), and a serial line made
//! of two real pseudo-terminals whose master sides the test joins, so that every byte goes
//! through a tty's line discipline in raw mode, exactly as over a UART.
// clippy.toml lets #[test] fns unwrap but not their helpers (rust-clippy#11119).
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "test code")]

#[path = "common/flight.rs"]
mod flight;

use std::fs::File;
use std::io::{Read, Write};
use std::path::PathBuf;

use skylane::config::RawConfig;
use skylane::daemon::{CounterSnapshot, Daemon};
use skylane::geometry::Vec3;
use skylane::world::World;
use skylane_sitl::{Sitl, SitlConfig};
use tokio_util::sync::CancellationToken;

/// The goal of every flight here, from a start at (0, 0, 30).
const GOAL: [f64; 3] = [120.0, 0.0, 30.0];

/// Starts the daemon on `link`, then the SITL on the links `sitl_links` returns (given the
/// daemon's local address), and flies to [`GOAL`]. Returns whether it was reached, the
/// daemon's counters and the SITL's collisions.
fn fly(
    link: String,
    sitl: impl FnOnce(&Daemon) -> Sitl + Send + 'static,
) -> (bool, CounterSnapshot, u64) {
    let mut cfg = RawConfig::default();
    cfg.mavlink.links = vec![link];
    cfg.mission.goal = Some(GOAL);
    cfg.mission.auto_engage = true;
    cfg.control.time_scale = 8.0;
    let cfg = cfg.validate().unwrap();
    let rt = skylane::daemon::runtime().unwrap();
    rt.block_on(async move {
        let cancel = CancellationToken::new();
        let daemon = Daemon::start(cfg, World::from_boxes(0.0, []), cancel.clone(), false)
            .await
            .unwrap();
        let s = sitl(&daemon);
        let (reached, sitl_counters) = flight::fly_until_goal(&daemon, s).await;
        cancel.cancel();
        let counters = daemon.join().await;
        (reached, counters, sitl_counters.collisions)
    })
}

/// A SITL config with one multicopter at (0, 0, 30) on `links`.
fn sitl_on(links: Vec<String>) -> SitlConfig {
    SitlConfig {
        time_scale: 8.0,
        ..SitlConfig::new(
            links,
            vec![Vec3::new(0.0, 0.0, 30.0)],
            RawConfig::default().validate().unwrap().profile(),
        )
    }
}

fn assert_flown((reached, counters, collisions): (bool, CounterSnapshot, u64)) {
    assert!(reached, "goal not reached: {counters:?}");
    assert!(counters.setpoints > 100, "{counters:?}");
    assert_eq!(
        counters.bad_frames, 0,
        "a clean stream frames exactly: {counters:?}"
    );
    assert_eq!(collisions, 0);
}

#[test]
fn the_daemon_connects_over_tcpout_to_a_sitl_listening_on_tcpin() {
    // The SITL binds a port the OS picks before the daemon is told it.
    let sitl = Sitl::open(sitl_on(vec!["tcpin:127.0.0.1:0".into()])).unwrap();
    let at = sitl.local_addrs()[0].unwrap();
    assert_flown(fly(format!("tcpout:{at}"), move |_| sitl));
}

#[test]
fn a_sitl_on_tcpout_connects_to_the_daemon_listening_on_tcpin() {
    assert_flown(fly("tcpin:127.0.0.1:0".into(), |daemon| {
        let at = daemon.shared.links[0].local_addr().unwrap();
        Sitl::open(sitl_on(vec![format!("tcpout:{at}")])).unwrap()
    }));
}

/// A pseudo-terminal pair: the master (kept by the test) and the slave's path.
struct Pty {
    master: File,
    /// The slave end, held open so that the master never reads end-of-file while the daemon
    /// or the SITL has not opened (or has just reopened) it; dropped at the end.
    slave: File,
    path: PathBuf,
}

#[expect(unsafe_code, reason = "openpty and adopting its descriptors: libc FFI")]
fn pty() -> Pty {
    use std::os::fd::FromRawFd;
    let (mut master, mut slave) = (-1, -1);
    // SAFETY: `raw` is a plain C struct that cfmakeraw fills; openpty writes two descriptors
    // into the two ints and reads `raw`; the null pointers ask for no name buffer and the
    // default window size.
    let r = unsafe {
        // Raw from the start: in the default (cooked) mode the slave would echo the daemon's
        // bytes back before the SITL has opened it and set raw mode itself.
        let mut raw: libc::termios = std::mem::zeroed();
        libc::cfmakeraw(&mut raw);
        libc::openpty(
            &mut master,
            &mut slave,
            std::ptr::null_mut(),
            &raw,
            std::ptr::null(),
        )
    };
    assert_eq!(r, 0, "openpty: {}", std::io::Error::last_os_error());
    let path = std::fs::read_link(format!("/proc/self/fd/{slave}")).unwrap();
    // SAFETY: both descriptors were just opened by openpty and are owned by nothing else.
    let (master, slave) = unsafe { (File::from_raw_fd(master), File::from_raw_fd(slave)) };
    Pty {
        master,
        slave,
        path,
    }
}

/// Copies every byte read from `from` to `to` until either end fails (the master of a pty
/// reads an error once no slave descriptor is open).
fn pipe(mut from: File, mut to: File) -> std::thread::JoinHandle<u64> {
    std::thread::spawn(move || {
        let mut buf = [0u8; 4096];
        let mut total = 0;
        while let Ok(n) = from.read(&mut buf) {
            if n == 0 || to.write_all(&buf[..n]).is_err() {
                break;
            }
            total += n as u64;
        }
        total
    })
}

#[test]
fn the_daemon_flies_the_sitl_over_a_serial_line_of_two_ptys() {
    let (a, b) = (pty(), pty());
    let daemon_link = format!("serial:{}:921600", a.path.display());
    let sitl_link = format!("serial:{}:921600", b.path.display());
    let pipes = [
        pipe(a.master.try_clone().unwrap(), b.master.try_clone().unwrap()),
        pipe(b.master.try_clone().unwrap(), a.master.try_clone().unwrap()),
    ];
    let flown = fly(daemon_link, move |_| {
        Sitl::open(sitl_on(vec![sitl_link])).unwrap()
    });
    // The daemon and the SITL have closed their ends; closing ours ends both pipes.
    drop((a.slave, b.slave, a.master, b.master));
    let bytes: Vec<u64> = pipes.into_iter().map(|p| p.join().unwrap()).collect();
    assert!(bytes.iter().all(|&n| n > 10_000), "{bytes:?}");
    assert_flown(flown);
}
