//! Telemetry logs in the standard tlog format (what MAVProxy, QGroundControl and pymavlink's
//! `mavlogdump.py` read): one record per MAVLink frame, an 8-byte big-endian count of
//! microseconds since the Unix epoch followed by the frame's raw bytes. The format has no
//! record length, so the reader takes each frame's length from its own header and checks its
//! CRC; a record that does not check is skipped, counted, and the reader resynchronises on the
//! next plausible timestamp followed by a frame that checks. The reader never panics.
//!
//! The plan the daemon flies is not a MAVLink message; [`writer`] keeps it in a JSON Lines
//! sidecar next to the log ([`sidecar_path`]), read back by [`report`].
//!
//! May import: the model crate only (it reads and writes bytes and the plan's points).

pub mod report;
pub mod writer;

use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use mavlink::dialects::ardupilotmega::MavMessage;
use mavlink::{MAVLinkMessageRaw, MavHeader, MavlinkReader, MavlinkVersion, Message};
use serde::{Deserialize, Serialize};

pub use writer::{TlogError, TlogStats, TlogWriter};

/// Longest MAVLink frame (MAVLink 2, 255-byte payload, signed).
pub const MAX_FRAME: usize = 280;
/// Timestamps a reader accepts when resynchronising: 2000-01-01 to 2100-01-01 (µs).
const PLAUSIBLE_US: std::ops::Range<u64> = 946_684_800_000_000..4_102_444_800_000_000;

/// Microseconds since the Unix epoch, now (0 if the clock is before 1970).
pub fn now_us() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_micros() as u64)
}

/// Appends one record (`t_us`, then the frame) to `out`.
pub fn encode_record(t_us: u64, frame: &[u8], out: &mut Vec<u8>) {
    out.extend_from_slice(&t_us.to_be_bytes());
    out.extend_from_slice(frame);
}

/// The sidecar of a log: `FILE.tlog` has `FILE.tlog.plan.jsonl`.
pub fn sidecar_path(tlog: &Path) -> PathBuf {
    let mut s = tlog.as_os_str().to_owned();
    s.push(".plan.jsonl");
    PathBuf::from(s)
}

/// The most numbered names [`free_path`] tries beside a taken log.
pub const MAX_LOG_NUMBER: u32 = 9999;

/// Where a new log asked for at `path` goes without touching an earlier one: `path` itself
/// when neither it nor its sidecar exists, else the first free `NAME.N.EXT` beside it
/// (`flight.tlog` → `flight.1.tlog`, `flight.2.tlog`, ...; PX4's logger and ArduPilot's
/// `AP_Logger` likewise take the first free number rather than replace a log). `None` when
/// all [`MAX_LOG_NUMBER`] are taken.
pub fn free_path(path: &Path) -> Option<PathBuf> {
    let free = |p: &Path| !p.exists() && !sidecar_path(p).exists();
    if free(path) {
        return Some(path.to_path_buf());
    }
    let stem = path.file_stem()?.to_string_lossy().to_string();
    let ext = path.extension().map(|e| e.to_string_lossy().to_string());
    (1..=MAX_LOG_NUMBER)
        .map(|n| {
            let name = match &ext {
                Some(ext) => format!("{stem}.{n}.{ext}"),
                None => format!("{stem}.{n}"),
            };
            path.with_file_name(name)
        })
        .find(|p| free(p))
}

/// One line of the sidecar.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum SidecarLine {
    /// The first line: what the daemon was configured to fly.
    Header(SidecarHeader),
    /// A plan the daemon published (waypoints `[x, y, z]`, metres, z up).
    Plan {
        /// When it was published, µs since the Unix epoch (the log's clock).
        t_us: u64,
        /// Waypoints, first = start, last = goal.
        waypoints: Vec<[f64; 3]>,
    },
}

/// The sidecar's header line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SidecarHeader {
    /// Format version (1).
    pub version: u32,
    /// `goto` or `surveil`.
    pub mission: String,
    /// The airframe's limits.
    pub profile: crate::vehicle::Profile,
    /// The world file, if any.
    pub world: Option<PathBuf>,
    /// The configured goal `[x, y, z]` (z up), if any.
    pub goal: Option<[f64; 3]>,
    /// Simulated seconds per wall second.
    pub time_scale: f64,
    /// The autopilot's system and component ids, and our component id.
    pub autopilot_system: u8,
    /// The autopilot's component id.
    pub autopilot_component: u8,
    /// Our component id.
    pub component: u8,
}

/// The sidecar format this skylane writes and reads.
pub const SIDECAR_VERSION: u32 = 1;

/// Why a sidecar header is not taken.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HeaderProblem {
    /// Another format version.
    #[error("header version {0} is not {SIDECAR_VERSION}, the one this skylane reads")]
    Version(u32),
    /// A time scale outside the one range.
    #[error("header time_scale {}", skylane_model::check_time_scale(*.0).err().map_or_else(String::new, |e| e.to_string()))]
    TimeScale(f64),
}

impl SidecarHeader {
    /// `Ok` for a header `report` can use: this version, a time scale in
    /// [`skylane_model::TIME_SCALES`].
    pub fn check(&self) -> Result<(), HeaderProblem> {
        if self.version != SIDECAR_VERSION {
            return Err(HeaderProblem::Version(self.version));
        }
        if skylane_model::check_time_scale(self.time_scale).is_err() {
            return Err(HeaderProblem::TimeScale(self.time_scale));
        }
        Ok(())
    }
}

/// One record of a log.
#[derive(Debug, Clone)]
pub struct Record<'a> {
    /// Microseconds since the Unix epoch.
    pub t_us: u64,
    /// The raw frame.
    pub frame: &'a [u8],
    /// Its header.
    pub header: MavHeader,
    /// The message (`None` if the common dialect cannot decode the payload).
    pub msg: Option<MavMessage>,
}

/// What a read skipped.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct ReadStats {
    /// Records read.
    pub records: u64,
    /// Stretches of bytes skipped because they held no record that checks.
    pub corrupt: u64,
    /// Bytes skipped in them.
    pub skipped_bytes: u64,
    /// Bytes of an incomplete last record (the log was cut mid-write).
    pub truncated_bytes: u64,
}

/// Reads every record of `data` that checks, skipping (and counting) the rest.
pub fn read(data: &[u8]) -> (Vec<Record<'_>>, ReadStats) {
    let mut stats = ReadStats::default();
    let mut out = Vec::new();
    let mut i = 0;
    // Where the bytes that hold no record began, and whether they began as a record cut
    // short: if no record follows, that was the log's unfinished end (truncated, not corrupt).
    let mut bad_from: Option<(usize, bool)> = None;
    while i < data.len() {
        match record_at(data, i) {
            At::Record(r) => {
                if let Some((b, _)) = bad_from.take() {
                    stats.corrupt += 1;
                    stats.skipped_bytes += (i - b) as u64;
                }
                i += 8 + r.frame.len();
                stats.records += 1;
                out.push(r);
            }
            At::Short => {
                bad_from.get_or_insert((i, true));
                i += 1;
            }
            At::Bad => {
                bad_from.get_or_insert((i, false));
                i += 1;
            }
        }
    }
    match bad_from {
        Some((b, true)) => stats.truncated_bytes = (data.len() - b) as u64,
        Some((b, false)) => {
            stats.corrupt += 1;
            stats.skipped_bytes += (data.len() - b) as u64;
        }
        None => {}
    }
    (out, stats)
}

// Short-lived (one per position tried), so a large `Record` variant costs nothing.
#[allow(clippy::large_enum_variant)]
enum At<'a> {
    Record(Record<'a>),
    /// The record would run past the end of the data.
    Short,
    Bad,
}

/// The record starting at `i`, if one that checks does.
fn record_at(data: &[u8], i: usize) -> At<'_> {
    let rest = &data[i..];
    let Some(ts) = rest.get(..8) else {
        return At::Short;
    };
    let mut b = [0u8; 8];
    b.copy_from_slice(ts);
    let t_us = u64::from_be_bytes(b);
    if !PLAUSIBLE_US.contains(&t_us) {
        return At::Bad;
    }
    let f = &rest[8..];
    let len = match (f.first(), f.get(1), f.get(2)) {
        (Some(0xFD), Some(&n), Some(&flags)) => {
            12 + n as usize + if flags & 1 != 0 { 13 } else { 0 }
        }
        (Some(0xFE), Some(&n), _) => 8 + n as usize,
        (Some(0xFD | 0xFE), _, _) | (None, _, _) => return At::Short,
        _ => return At::Bad,
    };
    let Some(frame) = f.get(..len) else {
        return At::Short;
    };
    let mut reader = MavlinkReader::new(frame);
    let (header, msg) = match reader.read_any_raw_message::<MavMessage>() {
        Ok(MAVLinkMessageRaw::V2(raw)) if raw.raw_bytes().len() == len => (
            header(raw.system_id(), raw.component_id(), raw.sequence()),
            MavMessage::parse(MavlinkVersion::V2, raw.message_id(), raw.payload()).ok(),
        ),
        Ok(MAVLinkMessageRaw::V1(raw)) if raw.raw_bytes().len() == len => (
            header(
                u32::from(raw.system_id()),
                raw.component_id(),
                raw.sequence(),
            ),
            MavMessage::parse(
                MavlinkVersion::V1,
                u32::from(raw.message_id()),
                raw.payload(),
            )
            .ok(),
        ),
        _ => return At::Bad,
    };
    At::Record(Record {
        t_us,
        frame,
        header,
        msg,
    })
}

fn header(system: u32, component: u8, sequence: u8) -> MavHeader {
    MavHeader {
        system_id: system,
        component_id: component,
        sequence,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::daemon::{link, messages};
    use crate::geometry::Vec3;

    fn frame(seq: u8) -> Vec<u8> {
        let h = MavHeader {
            system_id: 1,
            component_id: 191,
            sequence: seq,
        };
        link::encode(
            h,
            &messages::setpoint(&Vec3::new(1.0, 2.0, 3.0), None, 7, (1, 1)),
        )
    }

    fn log(n: u8) -> (Vec<u8>, Vec<usize>) {
        let (mut out, mut starts) = (Vec::new(), Vec::new());
        for k in 0..n {
            starts.push(out.len());
            encode_record(
                1_700_000_000_000_000 + u64::from(k) * 1000,
                &frame(k),
                &mut out,
            );
        }
        (out, starts)
    }

    #[test]
    fn round_trips_records() {
        let (data, _) = log(5);
        let (recs, stats) = read(&data);
        assert_eq!(
            stats,
            ReadStats {
                records: 5,
                ..ReadStats::default()
            }
        );
        for (k, r) in recs.iter().enumerate() {
            assert_eq!(r.t_us, 1_700_000_000_000_000 + k as u64 * 1000);
            assert_eq!(r.frame, &frame(k as u8)[..]);
            assert_eq!((r.header.system_id, r.header.component_id), (1, 191));
            let Some(MavMessage::SET_POSITION_TARGET_LOCAL_NED(s)) = &r.msg else {
                panic!("{:?}", r.msg);
            };
            assert_eq!((s.afx, s.afy, s.afz), (1.0, 2.0, -3.0));
        }
    }

    #[test]
    fn a_truncated_last_record_is_counted_not_read() {
        let (data, starts) = log(4);
        for cut in [starts[3] + 3, starts[3] + 8, starts[3] + 20, data.len() - 1] {
            let (recs, stats) = read(&data[..cut]);
            assert_eq!(recs.len(), 3, "cut at {cut}");
            assert_eq!(
                stats.truncated_bytes,
                (cut - starts[3]) as u64,
                "cut at {cut}"
            );
            assert_eq!(stats.corrupt, 0);
        }
        assert_eq!(read(&[]).0.len(), 0);
    }

    #[test]
    fn a_corrupt_record_is_skipped_and_the_reader_resyncs() {
        let (mut data, starts) = log(6);
        data[starts[2] + 8 + 14] ^= 0xff; // a payload byte: the CRC fails
        data.splice(starts[4]..starts[4], [0xAA; 37]); // garbage between records
        let (recs, stats) = read(&data);
        let seqs: Vec<u8> = recs.iter().map(|r| r.header.sequence).collect();
        assert_eq!(seqs, vec![0, 1, 3, 4, 5]);
        assert_eq!(stats.corrupt, 2);
        assert_eq!(stats.skipped_bytes, (frame(2).len() + 8 + 37) as u64);
    }

    #[test]
    fn never_panics_on_garbage() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let (data, _) = log(8);
        for _ in 0..300 {
            let mut d = data.clone();
            for _ in 0..rng.gen_range(1..10) {
                let k = rng.gen_range(0..d.len());
                d[k] = rng.r#gen();
            }
            let cut = rng.gen_range(0..=d.len());
            let (recs, stats) = read(&d[..cut]);
            assert!(recs.len() as u64 == stats.records && recs.len() <= 8);
        }
        let noise: Vec<u8> = (0..5000).map(|_| rng.r#gen()).collect();
        let _ = read(&noise);
    }
}
