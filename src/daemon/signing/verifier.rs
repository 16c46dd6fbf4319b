//! Verification of received frames: a valid signature and a timestamp newer than the last
//! accepted on its stream, with the streams kept in the state directory across restarts.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use super::{
    Auth, HEADER, IFLAG_SIGNED, Key, ONE_MINUTE, SIGNATURE_BLOCK, STREAMS_FILE, SigningError,
    StreamsError, signature,
};
use crate::daemon::state_file::{write_atomic, write_atomic_lazy};

/// At most this many (link id, system, component) streams are remembered; a new one beyond
/// them is refused (only holders of the key can open streams at all).
pub const MAX_STREAMS: usize = 4096;

/// Verifies received frames and remembers each stream's newest accepted timestamp.
#[derive(Debug)]
pub struct Verifier {
    key: Key,
    streams: HashMap<(u8, u8, u8), u64>,
    newest: u64,
    changed: bool,
}

impl Verifier {
    /// A verifier for `key` that has seen no stream yet.
    pub fn new(key: Key) -> Verifier {
        Verifier {
            key,
            streams: HashMap::new(),
            newest: 0,
            changed: false,
        }
    }

    /// Checks one whole MAVLink 2 frame at time `now` (signing units).
    pub fn verify(&mut self, frame: &[u8], now: u64) -> Auth {
        if frame.len() < HEADER + 2 || frame[2] & IFLAG_SIGNED == 0 {
            return Auth::Unsigned;
        }
        let n = frame.len();
        if n < HEADER + 2 + SIGNATURE_BLOCK {
            return Auth::BadSignature;
        }
        let expected = signature(&self.key, frame);
        // Compare without an early exit (no timing hint about how many bytes matched).
        let diff = expected
            .iter()
            .zip(&frame[n - 6..])
            .fold(0u8, |d, (a, b)| d | (a ^ b));
        if diff != 0 {
            return Auth::BadSignature;
        }
        let mut ts = [0u8; 8];
        ts[..6].copy_from_slice(&frame[n - 12..n - 6]);
        let ts = u64::from_le_bytes(ts);
        let stream = (frame[n - 13], frame[5], frame[6]);
        let clock = self.newest.max(now);
        match self.streams.get(&stream) {
            Some(&last) if ts <= last => return Auth::Replayed,
            None if ts.saturating_add(ONE_MINUTE) < clock => return Auth::Replayed,
            None if self.streams.len() >= MAX_STREAMS => return Auth::Replayed,
            _ => {}
        }
        self.streams.insert(stream, ts);
        self.newest = self.newest.max(ts);
        self.changed = true;
        Auth::Valid
    }

    /// The streams as `link system component timestamp` lines, if any changed since the last
    /// call.
    fn take_changes(&mut self) -> Option<String> {
        if !std::mem::take(&mut self.changed) {
            return None;
        }
        let mut rows: Vec<_> = self.streams.iter().collect();
        rows.sort();
        Some(
            rows.into_iter()
                .map(|((l, s, c), t)| format!("{l} {s} {c} {t}\n"))
                .collect(),
        )
    }

    /// Takes back the streams of [`Verifier::take_changes`]'s text.
    fn restore(&mut self, text: &str) -> Result<(), StreamsError> {
        for (i, row) in text.lines().enumerate() {
            let line = i + 1;
            let f: Vec<u64> = row
                .split_whitespace()
                .map(|w| w.parse::<u64>())
                .collect::<Result<_, _>>()
                .map_err(|_| StreamsError::NotNumbers { line })?;
            let id = |value: u64| {
                u8::try_from(value).map_err(|_| StreamsError::IdTooLarge { line, value })
            };
            let [l, s, c, t] = f[..] else {
                return Err(StreamsError::WrongShape { line });
            };
            if self.streams.len() >= MAX_STREAMS {
                return Err(StreamsError::TooMany);
            }
            self.streams.insert((id(l)?, id(s)?, id(c)?), t);
            self.newest = self.newest.max(t);
        }
        Ok(())
    }
}

/// The verifier every link shares, and the file in the state directory its streams are
/// saved in.
#[derive(Debug)]
pub struct StreamsFile {
    verifier: Mutex<Verifier>,
    path: Option<PathBuf>,
    saving: Mutex<()>,
}

impl StreamsFile {
    /// A verifier with the streams saved in `state_dir` (`None`: not persisted, tests only).
    /// A file that does not parse (a power cut before the write-back of a periodic save) is
    /// logged and ignored: new streams then get the one-minute rule, as on a first start.
    pub fn open(key: Key, state_dir: Option<&Path>) -> Result<StreamsFile, SigningError> {
        let path = state_dir.map(|d| d.join(STREAMS_FILE));
        let mut verifier = Verifier::new(key.clone());
        if let Some(p) = &path {
            let restored = match skylane_model::files::read_bytes(p, super::MAX_STATE_FILE_BYTES) {
                Ok(bytes) => std::str::from_utf8(&bytes)
                    .map_err(|_| StreamsError::NotText)
                    .and_then(|t| verifier.restore(t)),
                Err(e) if e.io_kind() == Some(std::io::ErrorKind::NotFound) => Ok(()),
                Err(cause) => {
                    return Err(SigningError::StateRead {
                        path: p.display().to_string(),
                        cause,
                    });
                }
            };
            if let Err(e) = restored {
                tracing::warn!(
                    "signing state '{}': {e}; ignored, so a frame from the last minute could \
                     be replayed once",
                    p.display()
                );
                verifier = Verifier::new(key);
            }
        }
        Ok(StreamsFile {
            verifier: Mutex::new(verifier),
            path,
            saving: Mutex::new(()),
        })
    }

    /// Checks one frame at `now` (see [`Verifier::verify`]); refuses if the lock is poisoned.
    pub fn verify(&self, frame: &[u8], now: u64) -> Auth {
        self.verifier
            .lock()
            .map(|mut v| v.verify(frame, now))
            .unwrap_or(Auth::BadSignature)
    }

    /// Saves the streams if any changed since the last save; `durable` also syncs them to the
    /// disk (at shutdown), otherwise they survive a killed process but not a power cut before
    /// the kernel's write-back (no flash write of its own, no fsync stall). Blocks on file I/O. Saves are
    /// taken one at a time, so the file never goes back to older timestamps.
    pub fn save(&self, durable: bool) -> Result<(), SigningError> {
        let Some(path) = &self.path else {
            return Ok(());
        };
        let _one_at_a_time = self.saving.lock().map_err(|_| SigningError::Poisoned)?;
        let text = match self.verifier.lock() {
            Ok(mut v) => v.take_changes(),
            Err(_) => return Err(SigningError::Poisoned),
        };
        match text {
            Some(t) => if durable {
                write_atomic(path, t.as_bytes())
            } else {
                write_atomic_lazy(path, t.as_bytes())
            }
            .map_err(|cause| SigningError::StateIo {
                path: path.display().to_string(),
                cause,
            }),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::daemon::link;
    use crate::daemon::signing::sign_frame;
    use crate::daemon::signing::tests::{PYMAVLINK_HEARTBEAT, frame, key, unhex};

    #[test]
    fn accepts_a_frame_signed_by_pymavlink() {
        let f = unhex(PYMAVLINK_HEARTBEAT);
        let mut v = Verifier::new(key());
        assert_eq!(v.verify(&f, 1_000_000_000_000), Auth::Valid);
        assert_eq!(v.verify(&f, 1_000_000_000_000), Auth::Replayed);
        let mut wrong = Verifier::new(Key([7; 32]));
        assert_eq!(wrong.verify(&f, 1_000_000_000_000), Auth::BadSignature);
    }

    #[test]
    fn own_frames_verify_and_decode_and_tampering_is_caught() {
        let mut f = frame();
        sign_frame(&mut f, &key(), 3, 5_000);
        let mut v = Verifier::new(key());
        assert_eq!(v.verify(&f, 5_000), Auth::Valid);
        let mut msgs = Vec::new();
        let d = link::decode(&f, &mut msgs);
        assert_eq!((d.bad, msgs.len()), (0, 1), "signed frame still decodes");
        let mut g = frame();
        sign_frame(&mut g, &key(), 3, 5_001);
        let n = g.len();
        g[n - 14] ^= 1; // the CRC's last byte
        assert_eq!(Verifier::new(key()).verify(&g, 5_001), Auth::BadSignature);
        assert_eq!(v.verify(&frame(), 5_002), Auth::Unsigned);
    }

    #[test]
    fn refuses_old_and_repeated_timestamps() {
        let mut v = Verifier::new(key());
        let at = |ts| {
            let mut f = frame();
            sign_frame(&mut f, &key(), 0, ts);
            f
        };
        let now = 100 * ONE_MINUTE;
        assert_eq!(v.verify(&at(now - 2 * ONE_MINUTE), now), Auth::Replayed);
        assert_eq!(v.verify(&at(now - 10), now), Auth::Valid);
        assert_eq!(v.verify(&at(now - 10), now), Auth::Replayed);
        assert_eq!(v.verify(&at(now - 11), now), Auth::Replayed);
        assert_eq!(v.verify(&at(now - 9), now), Auth::Valid);
        // Another link id is another stream.
        let mut f = frame();
        sign_frame(&mut f, &key(), 1, now - 20);
        assert_eq!(v.verify(&f, now), Auth::Valid);
    }

    #[test]
    fn streams_survive_a_restart_so_a_replay_stays_refused() {
        let dir = tempfile::tempdir().unwrap();
        let now = 100 * ONE_MINUTE;
        let mut f = frame();
        sign_frame(&mut f, &key(), 2, now - 5);
        let v = StreamsFile::open(key(), Some(dir.path())).unwrap();
        assert_eq!(v.verify(&f, now), Auth::Valid);
        v.save(true).unwrap();
        drop(v);
        let v = StreamsFile::open(key(), Some(dir.path())).unwrap();
        assert_eq!(
            v.verify(&f, now),
            Auth::Replayed,
            "replayed after the restart"
        );
        let mut g = frame();
        sign_frame(&mut g, &key(), 2, now - 4);
        assert_eq!(v.verify(&g, now), Auth::Valid, "the stream goes on");
        let text = std::fs::read_to_string(dir.path().join(STREAMS_FILE)).unwrap();
        assert_eq!(text, format!("2 1 191 {}\n", now - 5));
        // A torn file is ignored: the stream starts afresh under the one-minute rule.
        for junk in ["2 1 191\n", "2 1 300 5\n", "a b c d\n", "\0\0\0\0"] {
            std::fs::write(dir.path().join(STREAMS_FILE), junk).unwrap();
            let v = StreamsFile::open(key(), Some(dir.path())).unwrap();
            assert_eq!(v.verify(&f, now), Auth::Valid, "{junk:?}");
            assert!(v.verifier.lock().unwrap().streams.len() == 1);
        }
        let mut bad = Verifier::new(key());
        for junk in ["2 1 191", "2 1 300 5", "a b c d"] {
            let e = bad.restore(junk).unwrap_err();
            assert!(e.to_string().starts_with("line 1"), "{e}");
        }
    }

    #[test]
    fn a_full_table_refuses_new_streams_but_keeps_the_old() {
        let mut v = Verifier::new(key());
        let text: String = (0..MAX_STREAMS)
            .map(|i| format!("{} {} 0 5\n", i / 256, i % 256))
            .collect();
        v.restore(&text).unwrap();
        let now = 100 * ONE_MINUTE;
        let mut f = frame(); // system 1, component 191: a new stream
        sign_frame(&mut f, &key(), 200, now);
        assert_eq!(v.verify(&f, now), Auth::Replayed);
        assert_eq!(v.restore("0 0 1 5\n"), Err(StreamsError::TooMany));
    }
}
