//! MAVLink 2 message signing (<https://mavlink.io/en/guide/message_signing.html>) on raw frames.
//!
//! A signed frame has incompat flag 0x01 and a 13-byte block after the CRC: link id (1),
//! timestamp (6, little endian, 10 µs units since 2015-01-01 00:00 UTC) and the signature, the
//! first 6 bytes of SHA-256(key ‖ the frame from STX up to and including the timestamp). The
//! daemon handles frames as bytes (its own per-peer UDP), so it signs and verifies those bytes
//! here rather than through the `mavlink` crate's connection-bound `SigningData`, whose state
//! (timestamps) cannot be persisted.
//!
//! Invariants: every timestamp this process signs with is larger than every one it signed
//! before, in this run or an earlier one (a high-water mark is written to the state directory,
//! atomically, *before* a timestamp beyond it is used); a frame is accepted only with a valid
//! signature and a timestamp newer than the last accepted of its (link id, system, component)
//! stream, and a new stream no more than a minute older than our clock. The streams' newest
//! timestamps are saved in the state directory too, before any command is acted on, so a
//! command seen before a restart is a replay after it.
//!
//! May import: `clock` (the signing calendar) and `state_file`; nothing else of the daemon.

mod error;
mod signer;
mod verifier;

pub use error::{KeyAccessError, KeyContentError, SigningError, StreamsError};
pub use signer::Signer;
pub use verifier::{StreamsFile, Verifier};

use std::os::unix::fs::MetadataExt;
use std::path::Path;

use mavlink::Message;
use mavlink::dialects::ardupilotmega::MavMessage;
use sha2::{Digest, Sha256};

/// Incompat flag: the frame is signed.
pub const IFLAG_SIGNED: u8 = 0x01;
/// Link id, timestamp and signature.
pub const SIGNATURE_BLOCK: usize = 13;
/// STX + the 9-byte MAVLink 2 header.
const HEADER: usize = 10;
/// One minute in signing units (10 µs).
pub const ONE_MINUTE: u64 = 6_000_000;
/// How far beyond the timestamps in use the persisted high-water mark is set (60 s): at most
/// one state-file write a minute, and a restart starts at least this far ahead of any used.
pub const RESERVE: u64 = ONE_MINUTE;
/// The file in the state directory holding our own timestamps' high-water mark.
pub const STATE_FILE: &str = "signing-timestamp";
/// The file in the state directory holding the received streams' newest timestamps.
pub const STREAMS_FILE: &str = "signing-streams";

/// Unix time of 2015-01-01 00:00:00 UTC.
const EPOCH_2015: u64 = 1_420_070_400;

/// Now, in signing units (10 µs since 2015-01-01).
pub fn now() -> u64 {
    let us = crate::daemon::clock::unix_micros();
    (us.saturating_sub(u128::from(EPOCH_2015) * 1_000_000) / 10) as u64
}

/// The largest key file read: 4 KiB (a key is 32 bytes, 64 hex digits or one short line).
pub const MAX_KEY_FILE_BYTES: u64 = 4096;

/// The largest signing state file read (the high-water mark, the saved streams): 1 MiB.
pub const MAX_STATE_FILE_BYTES: u64 = 1 << 20;

/// The longest passphrase a key file may hold, bytes (MAVProxy's `signing setup` takes one
/// typed line).
pub const MAX_PASSPHRASE_BYTES: usize = 256;

/// The 32-byte secret key.
#[derive(Clone, PartialEq, Eq)]
pub struct Key(pub [u8; 32]);

impl std::fmt::Debug for Key {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Key(..)")
    }
}

impl Key {
    /// The key of a key file's contents: exactly 32 bytes are the raw key; 64 hex digits
    /// (surrounding whitespace ignored) the key in hex; anything else, trimmed of trailing
    /// newlines, a passphrase whose SHA-256 is the key (MAVProxy's `signing setup PASSPHRASE`):
    /// one line of at most [`MAX_PASSPHRASE_BYTES`], so a wrong file is not taken as a key.
    pub fn parse(bytes: &[u8]) -> Result<Key, KeyContentError> {
        if bytes.len() == 32 {
            let mut k = [0u8; 32];
            k.copy_from_slice(bytes);
            return Ok(Key(k));
        }
        let text = std::str::from_utf8(bytes).map_err(|_| KeyContentError::NotAKey)?;
        let t = text.trim();
        if t.len() == 64 && t.bytes().all(|b| b.is_ascii_hexdigit()) {
            let mut k = [0u8; 32];
            for (i, b) in k.iter_mut().enumerate() {
                *b = u8::from_str_radix(&t[2 * i..2 * i + 2], 16)
                    .map_err(|_| KeyContentError::BadHex)?;
            }
            return Ok(Key(k));
        }
        let pass = text.trim_end_matches(['\n', '\r']);
        if pass.is_empty() {
            return Err(KeyContentError::Empty);
        }
        if pass.len() > MAX_PASSPHRASE_BYTES {
            return Err(KeyContentError::LongPassphrase {
                len: pass.len(),
                max: MAX_PASSPHRASE_BYTES,
            });
        }
        let lines = pass.lines().count();
        if lines > 1 {
            return Err(KeyContentError::ManyLines { lines });
        }
        Ok(Key(Sha256::digest(pass.as_bytes()).into()))
    }

    /// Reads a key file, refusing one that others may read or that another user owns.
    pub fn load(path: &Path) -> Result<Key, SigningError> {
        let name = || path.display().to_string();
        let io = |cause| SigningError::KeyFileIo {
            path: name(),
            cause,
        };
        let meta =
            std::fs::metadata(path).map_err(|e| io(skylane_model::files::ReadError::Io(e)))?;
        // SAFETY: geteuid has no preconditions, touches no memory of ours and cannot fail.
        #[expect(unsafe_code, reason = "libc FFI; std has no safe geteuid")]
        let euid = unsafe { libc::geteuid() };
        check_private(&meta, euid).map_err(|problem| SigningError::KeyFileAccess {
            path: name(),
            problem,
        })?;
        let bytes = skylane_model::files::read_bytes(path, MAX_KEY_FILE_BYTES).map_err(io)?;
        Key::parse(&bytes).map_err(|problem| SigningError::KeyFileContent {
            path: name(),
            problem,
        })
    }
}

/// A key file must be a regular file of ours with no group or other permission bits.
pub fn check_private(meta: &std::fs::Metadata, euid: u32) -> Result<(), KeyAccessError> {
    if !meta.is_file() {
        return Err(KeyAccessError::NotAFile);
    }
    let mode = meta.mode() & 0o7777;
    if mode & 0o077 != 0 {
        return Err(KeyAccessError::Open { mode });
    }
    if meta.uid() != euid {
        return Err(KeyAccessError::NotOurs {
            owner: meta.uid(),
            euid,
        });
    }
    Ok(())
}

/// The signature of `signed`, a frame with its link id and timestamp in place (the last 6
/// bytes, the signature itself, are not read).
fn signature(key: &Key, signed: &[u8]) -> [u8; 6] {
    let mut h = Sha256::new();
    h.update(key.0);
    h.update(&signed[..signed.len() - 6]);
    let d = h.finalize();
    let mut s = [0u8; 6];
    s.copy_from_slice(&d[..6]);
    s
}

/// Signs an unsigned MAVLink 2 `frame` in place: sets the flag, recomputes the CRC (it covers
/// the flags) and appends link id, timestamp and signature.
pub fn sign_frame(frame: &mut Vec<u8>, key: &Key, link_id: u8, timestamp: u64) {
    debug_assert!(frame.len() >= HEADER + 2 && frame[2] & IFLAG_SIGNED == 0);
    let len = usize::from(frame[1]);
    frame[2] |= IFLAG_SIGNED;
    let msgid = u32::from_le_bytes([frame[7], frame[8], frame[9], 0]);
    let crc = mavlink::calculate_crc(&frame[1..HEADER + len], MavMessage::extra_crc(msgid));
    frame[HEADER + len..HEADER + len + 2].copy_from_slice(&crc.to_le_bytes());
    frame.truncate(HEADER + len + 2);
    frame.push(link_id);
    frame.extend_from_slice(&timestamp.to_le_bytes()[..6]);
    frame.extend_from_slice(&[0u8; 6]);
    let s = signature(key, frame);
    let n = frame.len();
    frame[n - 6..].copy_from_slice(&s);
}

/// What a received frame's signature says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Auth {
    /// No signature.
    Unsigned,
    /// A valid signature with a fresh timestamp.
    Valid,
    /// Signed, but not with our key (or altered).
    BadSignature,
    /// Signed with our key, but the timestamp is not newer than the stream's last, or a new
    /// stream's is more than a minute older than our clock: a replay.
    Replayed,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::daemon::link;
    use mavlink::MavHeader;

    pub(super) fn key() -> Key {
        Key::parse(b"skylane test passphrase\n").unwrap()
    }

    pub(super) fn frame() -> Vec<u8> {
        let h = MavHeader {
            system_id: 1,
            component_id: 191,
            sequence: 7,
        };
        link::encode(h, &crate::daemon::messages::heartbeat(true))
    }

    /// HEARTBEAT from 255/190, seq 0, link id 0, timestamp 1e12, key SHA-256("skylane test
    /// passphrase"), signed by pymavlink 2.4.49 (`mav.setup_signing(key, sign_outgoing=True)`
    /// with `mav.signing.timestamp = 10**12`).
    pub(super) const PYMAVLINK_HEARTBEAT: &str =
        "fd09010000ffbe000000000000000608000003bbd3000010a5d4e8009ee0cbca3d2c";

    pub(super) fn unhex(s: &str) -> Vec<u8> {
        (0..s.len())
            .step_by(2)
            .map(|i| u8::from_str_radix(&s[i..i + 2], 16).unwrap())
            .collect()
    }

    #[test]
    fn signs_the_same_bytes_as_pymavlink() {
        let h = MavHeader {
            system_id: 255,
            component_id: 190,
            sequence: 0,
        };
        let hb = mavlink::dialects::ardupilotmega::MavMessage::HEARTBEAT(
            mavlink::dialects::ardupilotmega::HEARTBEAT_DATA {
                custom_mode: 0,
                mavtype: mavlink::dialects::ardupilotmega::MavType::MAV_TYPE_GCS,
                autopilot: mavlink::dialects::ardupilotmega::MavAutopilot::MAV_AUTOPILOT_INVALID,
                base_mode: mavlink::dialects::ardupilotmega::MavModeFlag::empty(),
                system_status: mavlink::dialects::ardupilotmega::MavState::MAV_STATE_UNINIT,
                mavlink_version: 3,
            },
        );
        let mut f = link::encode(h, &hb);
        sign_frame(&mut f, &key(), 0, 1_000_000_000_000);
        assert_eq!(f, unhex(PYMAVLINK_HEARTBEAT));
    }

    #[test]
    fn key_file_forms() {
        let raw = [9u8; 32];
        assert_eq!(Key::parse(&raw).unwrap(), Key(raw));
        let hex = "09".repeat(32) + "\n";
        assert_eq!(Key::parse(hex.as_bytes()).unwrap(), Key(raw));
        let k = Key::parse(b"secret\n").unwrap();
        assert_eq!(k, Key(Sha256::digest(b"secret").into()));
        assert!(Key::parse(b"\n").is_err());
    }

    #[test]
    fn a_100_mb_key_file_is_refused_not_taken_as_a_passphrase() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("key");
        let f = std::fs::File::create(&p).unwrap();
        f.set_len(100 << 20).unwrap();
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o600)).unwrap();
        let e = Key::load(&p).unwrap_err().to_string();
        assert!(
            e.contains("100.0 MiB is more than the limit of 4.0 KiB"),
            "{e}"
        );
        // Under the file cap, text that is no key is refused saying how it was read.
        let long = "word ".repeat(100);
        let e = Key::parse(long.as_bytes()).unwrap_err().to_string();
        assert!(
            e.contains("is 500 bytes of text, read as a passphrase"),
            "{e}"
        );
        let e = Key::parse(b"line one\nline two\n").unwrap_err().to_string();
        assert!(
            e.contains("holds 2 lines of text, read as a passphrase"),
            "{e}"
        );
        let e = Key::load(Path::new("/dev/zero")).unwrap_err().to_string();
        assert!(e.contains("not a regular file"), "{e}");
    }

    #[test]
    fn refuses_a_key_file_others_may_read() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("key");
        std::fs::write(&p, "09".repeat(32)).unwrap();
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o644)).unwrap();
        let e = Key::load(&p).unwrap_err().to_string();
        assert!(
            e.contains("mode 0644") && e.contains(&p.display().to_string()),
            "{e}"
        );
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o640)).unwrap();
        assert!(matches!(
            Key::load(&p),
            Err(SigningError::KeyFileAccess {
                problem: KeyAccessError::Open { mode: 0o640 },
                ..
            })
        ));
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o600)).unwrap();
        assert_eq!(Key::load(&p).unwrap(), Key([9; 32]));
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o400)).unwrap();
        assert!(Key::load(&p).is_ok());
        let meta = std::fs::metadata(&p).unwrap();
        let e = check_private(&meta, meta.uid() + 1).unwrap_err();
        assert!(matches!(e, KeyAccessError::NotOurs { .. }), "{e}");
        let e = Key::load(&dir.path().join("missing")).unwrap_err();
        assert!(
            matches!(&e, SigningError::KeyFileIo { path, .. } if path.ends_with("missing")),
            "{e}"
        );
    }
}
