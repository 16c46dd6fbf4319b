//! The daemon's log writer: a thread of its own behind a bounded channel, so the tasks that
//! receive and send frames only ever `try_send` a fixed-size record (no allocation, no I/O,
//! never a wait). A full channel drops the record and counts it; a write error is logged once
//! and counted, and the daemon flies on. The log is flushed every second and when the writer
//! is closed (the daemon's shutdown) or dropped.

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TrySendError, sync_channel};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use super::{
    MAX_FRAME, MAX_LOG_NUMBER, SidecarHeader, SidecarLine, free_path, now_us, sidecar_path,
};
use crate::geometry::Vec3;

/// Records the channel holds before it drops (about 20 s of the daemon's traffic).
const CAPACITY: usize = 4096;
/// Longest time a written record waits in the buffer.
const FLUSH: Duration = Duration::from_secs(1);

/// The writer's counters (part of the daemon's counters).
#[derive(Debug, Default)]
pub struct TlogStats {
    /// Records written.
    pub written: AtomicU64,
    /// Records dropped because the channel was full.
    pub dropped: AtomicU64,
    /// Write or flush errors.
    pub errors: AtomicU64,
}

// Frames travel inline (no allocation per frame on the tasks that log them); plans are rare.
#[allow(clippy::large_enum_variant)]
enum Msg {
    Frame {
        t_us: u64,
        len: u16,
        bytes: [u8; MAX_FRAME],
    },
    Plan {
        t_us: u64,
        waypoints: Vec<[f64; 3]>,
    },
    Stop,
}

/// Why a log could not be opened; every variant but the thread's names the file.
#[derive(Debug, thiserror::Error)]
pub enum TlogError {
    /// The log file cannot be created.
    #[error("cannot create tlog '{}': {cause}", path.display())]
    CreateLog {
        /// The log.
        path: PathBuf,
        /// The OS error; in the message, not a `source()`, so that a chain prints it once.
        cause: std::io::Error,
    },
    /// The sidecar cannot be created.
    #[error("cannot create tlog sidecar '{}': {cause}", path.display())]
    CreateSidecar {
        /// The sidecar.
        path: PathBuf,
        /// The OS error.
        cause: std::io::Error,
    },
    /// The header does not serialise (the cause in the message, not a `source()`).
    #[error("tlog sidecar header: {0}")]
    Header(serde_json::Error),
    /// The header cannot be written to the sidecar.
    #[error("cannot write tlog sidecar '{}': {cause}", path.display())]
    WriteSidecar {
        /// The sidecar.
        path: PathBuf,
        /// The OS error.
        cause: std::io::Error,
    },
    /// Every numbered name beside the log is taken.
    #[error(
        "tlog '{}' and its {MAX_LOG_NUMBER} numbered names beside it are all taken; move the old \
         logs away",
        path.display()
    )]
    AllTaken {
        /// The log asked for.
        path: PathBuf,
    },
    /// The writer thread cannot be spawned (the OS error in the message).
    #[error("cannot start the tlog writer: {0}")]
    Thread(std::io::Error),
}

/// An open log (the writer thread runs until [`TlogWriter::close`] or drop).
pub struct TlogWriter {
    tx: SyncSender<Msg>,
    stats: Arc<TlogStats>,
    thread: Mutex<Option<std::thread::JoinHandle<()>>>,
    path: PathBuf,
}

impl std::fmt::Debug for TlogWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "TlogWriter({})", self.path.display())
    }
}

impl TlogWriter {
    /// Creates a new log for `path` and its sidecar with `header`, and starts the writer
    /// thread. An existing log is never truncated: the new one goes to [`free_path`]'s name
    /// beside it ([`TlogWriter::path`] tells which), created only if it does not exist yet.
    /// Errors name the file.
    pub fn create(
        asked: &Path,
        header: &SidecarHeader,
        stats: Arc<TlogStats>,
    ) -> Result<TlogWriter, TlogError> {
        let taken = || TlogError::AllTaken {
            path: asked.to_path_buf(),
        };
        let path = free_path(asked).ok_or_else(taken)?;
        let new = |p: &Path| OpenOptions::new().write(true).create_new(true).open(p);
        let log = new(&path).map_err(|cause| TlogError::CreateLog {
            path: path.clone(),
            cause,
        })?;
        let side_path = sidecar_path(&path);
        let mut side = new(&side_path).map_err(|cause| TlogError::CreateSidecar {
            path: side_path.clone(),
            cause,
        })?;
        let line = serde_json::to_string(&SidecarLine::Header(header.clone()))
            .map_err(TlogError::Header)?;
        writeln!(side, "{line}").map_err(|cause| TlogError::WriteSidecar {
            path: side_path.clone(),
            cause,
        })?;
        Self::start(log, side, &path, stats)
    }

    /// Starts the writer thread on open files.
    fn start(
        log: File,
        side: File,
        path: &Path,
        stats: Arc<TlogStats>,
    ) -> Result<TlogWriter, TlogError> {
        let (tx, rx) = sync_channel(CAPACITY);
        let st = stats.clone();
        let name = path.display().to_string();
        let thread = std::thread::Builder::new()
            .name("tlog".into())
            .spawn(move || write_loop(rx, BufWriter::new(log), side, &st, &name))
            .map_err(TlogError::Thread)?;
        Ok(TlogWriter {
            tx,
            stats,
            thread: Mutex::new(Some(thread)),
            path: path.to_path_buf(),
        })
    }

    /// The log's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Queues one frame, stamped now; never waits (a full queue drops it and counts).
    pub fn frame(&self, frame: &[u8]) {
        let t_us = now_us();
        let mut bytes = [0u8; MAX_FRAME];
        let Some(dst) = bytes.get_mut(..frame.len()) else {
            self.stats.errors.fetch_add(1, Ordering::Relaxed);
            return;
        };
        dst.copy_from_slice(frame);
        let len = frame.len() as u16;
        self.send(Msg::Frame { t_us, len, bytes });
    }

    /// Queues a plan for the sidecar, stamped now; never waits.
    pub fn plan(&self, waypoints: &[Vec3]) {
        let waypoints = waypoints.iter().map(|p| [p.x, p.y, p.z]).collect();
        self.send(Msg::Plan {
            t_us: now_us(),
            waypoints,
        });
    }

    fn send(&self, m: Msg) {
        match self.tx.try_send(m) {
            Ok(()) => {}
            Err(TrySendError::Full(_)) => {
                self.stats.dropped.fetch_add(1, Ordering::Relaxed);
            }
            Err(TrySendError::Disconnected(_)) => {
                self.stats.errors.fetch_add(1, Ordering::Relaxed);
            }
        }
    }

    /// Writes what is queued, flushes and stops the writer (blocking; call off the fast loop).
    /// Frames queued afterwards are counted as errors.
    pub fn close(&self) {
        let thread = self.thread.lock().ok().and_then(|mut t| t.take());
        if let Some(t) = thread {
            let _ = self.tx.send(Msg::Stop); // waits only while the writer drains the queue
            let _ = t.join();
        }
    }
}

fn write_loop(
    rx: Receiver<Msg>,
    mut log: BufWriter<File>,
    mut side: File,
    stats: &TlogStats,
    name: &str,
) {
    let mut reported = false;
    let mut fail = |what: &str, e: std::io::Error| {
        stats.errors.fetch_add(1, Ordering::Relaxed);
        if !reported {
            reported = true;
            tracing::error!(
                "tlog '{name}': {what} failed: {e} (logging goes on; errors are counted)"
            );
        }
    };
    let mut flushed = Instant::now();
    // Frames are stamped by their senders (the receive and the send tasks) before they are
    // queued, so two can arrive out of stamp order; the clock can step back too. A tlog's
    // stamps run forward (pymavlink's readers expect it): each is at least the last.
    let mut last_us = 0u64;
    loop {
        match rx.recv_timeout(FLUSH) {
            Ok(Msg::Frame { t_us, len, bytes }) => {
                let t_us = t_us.max(last_us);
                last_us = t_us;
                let frame = &bytes[..usize::from(len)];
                match log
                    .write_all(&t_us.to_be_bytes())
                    .and_then(|()| log.write_all(frame))
                {
                    Ok(()) => {
                        stats.written.fetch_add(1, Ordering::Relaxed);
                    }
                    Err(e) => fail("write", e),
                }
            }
            Ok(Msg::Plan { t_us, waypoints }) => {
                let line = serde_json::to_string(&SidecarLine::Plan { t_us, waypoints });
                if let Ok(line) = line {
                    if let Err(e) = writeln!(side, "{line}") {
                        fail("sidecar write", e);
                    }
                }
            }
            Ok(Msg::Stop) | Err(RecvTimeoutError::Disconnected) => break,
            Err(RecvTimeoutError::Timeout) => {}
        }
        if flushed.elapsed() >= FLUSH {
            flushed = Instant::now();
            if let Err(e) = log.flush() {
                fail("flush", e);
            }
        }
    }
    if let Err(e) = log.flush() {
        fail("flush", e);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::daemon::{link, messages};
    use mavlink::MavHeader;
    use mavlink::dialects::ardupilotmega::MavMessage;

    fn header() -> SidecarHeader {
        SidecarHeader {
            version: 1,
            mission: "goto".into(),
            profile: crate::vehicle::Profile::multicopter(),
            world: None,
            goal: Some([1.0, 2.0, 3.0]),
            time_scale: 1.0,
            autopilot_system: 1,
            autopilot_component: 1,
            component: 191,
        }
    }

    #[test]
    fn an_existing_tlog_is_never_truncated_the_new_log_goes_beside_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("flight.tlog");
        std::fs::write(&path, vec![7u8; 100_000]).unwrap();
        let first = TlogWriter::create(&path, &header(), Arc::default()).unwrap();
        assert_eq!(first.path(), dir.path().join("flight.1.tlog"));
        first.close();
        // A second restart: the first two logs stay, the third is numbered 2.
        let second = TlogWriter::create(&path, &header(), Arc::default()).unwrap();
        assert_eq!(second.path(), dir.path().join("flight.2.tlog"));
        second.close();
        assert_eq!(std::fs::read(&path).unwrap(), vec![7u8; 100_000]);
        assert!(sidecar_path(&dir.path().join("flight.1.tlog")).exists());
        // A sidecar left without its log also keeps the name taken.
        let lone = dir.path().join("lone.tlog");
        std::fs::write(sidecar_path(&lone), b"{}").unwrap();
        assert_eq!(free_path(&lone), Some(dir.path().join("lone.1.tlog")));
        let bare = dir.path().join("bare");
        std::fs::write(&bare, b"x").unwrap();
        assert_eq!(free_path(&bare), Some(dir.path().join("bare.1")));
    }

    #[test]
    fn frames_from_several_threads_are_stamped_in_the_order_written() {
        // Without the writer's clamp this failed about one run in five.
        let dir = std::env::temp_dir().join(format!("skylane-tlog-mt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.tlog");
        let w = Arc::new(TlogWriter::create(&path, &header(), Arc::default()).unwrap());
        let senders: Vec<_> = (0..4u8)
            .map(|id| {
                let w = w.clone();
                std::thread::spawn(move || {
                    for seq in 0..200u8 {
                        let h = MavHeader {
                            system_id: u32::from(id) + 1,
                            component_id: 191,
                            sequence: seq,
                        };
                        w.frame(&link::encode(h, &messages::heartbeat(true)));
                    }
                })
            })
            .collect();
        for s in senders {
            s.join().unwrap();
        }
        w.close();
        let data = std::fs::read(&path).unwrap();
        let (recs, _) = super::super::read(&data);
        assert!(recs.len() > 100, "{}", recs.len());
        assert!(recs.windows(2).all(|p| p[0].t_us <= p[1].t_us));
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn writes_frames_and_plans_that_read_back() {
        let dir = std::env::temp_dir().join(format!("skylane-tlog-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.tlog");
        let stats = Arc::new(TlogStats::default());
        let w = TlogWriter::create(&path, &header(), stats.clone()).unwrap();
        let before = now_us();
        for seq in 0..50u8 {
            let h = MavHeader {
                system_id: 1,
                component_id: 191,
                sequence: seq,
            };
            w.frame(&link::encode(h, &messages::heartbeat(true)));
        }
        w.plan(&[Vec3::new(0.0, 0.0, 10.0), Vec3::new(5.0, 0.0, 10.0)]);
        w.close();
        w.frame(&[0xFD]); // after close: counted, not written
        let data = std::fs::read(&path).unwrap();
        let (recs, rs) = super::super::read(&data);
        assert_eq!((recs.len(), rs.corrupt, rs.truncated_bytes), (50, 0, 0));
        assert!(recs.windows(2).all(|p| p[0].t_us <= p[1].t_us));
        assert!(recs[0].t_us >= before && recs[49].t_us <= now_us());
        assert!(
            recs.iter()
                .all(|r| matches!(r.msg, Some(MavMessage::HEARTBEAT(_))))
        );
        let s = (
            stats.written.load(Ordering::Relaxed),
            stats.dropped.load(Ordering::Relaxed),
        );
        assert_eq!(s, (50, 0));
        assert_eq!(stats.errors.load(Ordering::Relaxed), 1);
        let side = std::fs::read_to_string(sidecar_path(&path)).unwrap();
        let lines: Vec<SidecarLine> = side
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(lines[0], SidecarLine::Header(header()));
        assert!(matches!(&lines[1], SidecarLine::Plan { waypoints, .. } if waypoints.len() == 2));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_full_disk_is_counted_not_fatal() {
        let Ok(full) = std::fs::OpenOptions::new().write(true).open("/dev/full") else {
            return; // not Linux
        };
        let side = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/null")
            .unwrap();
        let stats = Arc::new(TlogStats::default());
        let w = TlogWriter::start(full, side, Path::new("/dev/full"), stats.clone()).unwrap();
        let f = link::encode(MavHeader::default(), &messages::heartbeat(true));
        for _ in 0..2000 {
            w.frame(&f); // 2000 x 29 bytes: more than BufWriter's 8 KiB, so writes fail
        }
        w.close();
        assert!(stats.errors.load(Ordering::Relaxed) > 0);
        assert!(stats.written.load(Ordering::Relaxed) < 2000);
    }

    #[test]
    fn cannot_create_names_the_file() {
        let p = Path::new("/nonexistent-dir/x.tlog");
        let e = TlogWriter::create(p, &header(), Arc::default()).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("cannot create tlog '/nonexistent-dir/x.tlog': "),
            "{e}"
        );
        assert!(matches!(e, TlogError::CreateLog { .. }));
    }
}
