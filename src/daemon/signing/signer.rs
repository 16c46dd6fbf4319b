//! Signing of outgoing frames with timestamps that never repeat, across restarts too.

use std::path::{Path, PathBuf};

use super::{Key, RESERVE, STATE_FILE, SigningError, sign_frame};
use crate::daemon::state_file::write_atomic;

/// Signs outgoing frames with strictly increasing timestamps that survive restarts.
#[derive(Debug)]
pub struct Signer {
    key: Key,
    link_id: u8,
    last: u64,
    reserved: u64,
    state: Option<PathBuf>,
}

impl Signer {
    /// A signer whose first timestamp is `max(now, persisted mark + 1)`; the high-water mark
    /// lives in `state_dir/signing-timestamp` (`None`: not persisted, tests only).
    pub fn open(
        key: Key,
        link_id: u8,
        state_dir: Option<&Path>,
        now: u64,
    ) -> Result<Signer, SigningError> {
        let state = state_dir.map(|d| d.join(STATE_FILE));
        let mark = match &state {
            Some(p) => read_mark(p)?,
            None => 0,
        };
        let mut s = Signer {
            key,
            link_id,
            last: now.max(mark.saturating_add(1)).saturating_sub(1),
            reserved: mark,
            state,
        };
        s.reserve(s.last + 1)?;
        Ok(s)
    }

    /// The timestamp the next frame gets (after `now`).
    fn next(&mut self, now: u64) -> u64 {
        self.last = now.max(self.last + 1);
        self.last
    }

    /// Makes sure the persisted mark covers `ts`, moving it `RESERVE` ahead when it does not.
    fn reserve(&mut self, ts: u64) -> Result<(), SigningError> {
        if ts <= self.reserved && self.state.is_some() {
            return Ok(());
        }
        let mark = ts + RESERVE;
        // On a failed write the mark still moves, so a broken disk costs one error a minute,
        // not a write per frame.
        self.reserved = mark;
        match &self.state {
            Some(p) => write_mark(p, mark),
            None => Ok(()),
        }
    }

    /// Signs `frame` at `now`. A failure to persist the mark is returned after signing (the
    /// frame is still good; a restart might then reuse timestamps, so the caller reports it).
    pub fn sign(&mut self, frame: &mut Vec<u8>, now: u64) -> Result<(), SigningError> {
        let ts = self.next(now);
        let persisted = self.reserve(ts);
        sign_frame(frame, &self.key, self.link_id, ts);
        persisted
    }
}

fn read_mark(path: &Path) -> Result<u64, SigningError> {
    match skylane_model::files::read_text(path, super::MAX_STATE_FILE_BYTES) {
        Ok(t) => t.trim().parse::<u64>().map_err(|_| SigningError::BadMark {
            path: path.display().to_string(),
            content: t.trim().chars().take(64).collect(),
        }),
        Err(e) if e.io_kind() == Some(std::io::ErrorKind::NotFound) => Ok(0),
        Err(cause) => Err(SigningError::StateRead {
            path: path.display().to_string(),
            cause,
        }),
    }
}

/// Writes the mark atomically.
fn write_mark(path: &Path, mark: u64) -> Result<(), SigningError> {
    write_atomic(path, format!("{mark}\n").as_bytes()).map_err(|cause| SigningError::StateIo {
        path: path.display().to_string(),
        cause,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::daemon::signing::tests::{frame, key};

    #[test]
    fn timestamps_increase_and_survive_a_restart() {
        let dir = tempfile::tempdir().unwrap();
        let mut s = Signer::open(key(), 0, Some(dir.path()), 1_000).unwrap();
        let ts = |f: &Vec<u8>| {
            let n = f.len();
            let mut b = [0u8; 8];
            b[..6].copy_from_slice(&f[n - 12..n - 6]);
            u64::from_le_bytes(b)
        };
        let mut last = 0;
        for now in [1_000, 1_000, 999, 2_000] {
            let mut f = frame();
            s.sign(&mut f, now).unwrap();
            assert!(ts(&f) > last, "{} after {last}", ts(&f));
            last = ts(&f);
        }
        // Far past the reservation: the mark moves on.
        let mut f = frame();
        s.sign(&mut f, 1_000 + 3 * RESERVE).unwrap();
        last = ts(&f);
        drop(s);
        // A restart with the clock set back (or the same clock) starts beyond every used one.
        let mut s = Signer::open(key(), 0, Some(dir.path()), 0).unwrap();
        let mut f = frame();
        s.sign(&mut f, 0).unwrap();
        assert!(ts(&f) > last, "{} after restart, {last} before", ts(&f));
        assert!(!dir.path().join("signing-timestamp.tmp").exists());
        std::fs::write(dir.path().join(STATE_FILE), "junk").unwrap();
        let e = Signer::open(key(), 0, Some(dir.path()), 0).unwrap_err();
        assert!(
            matches!(&e, SigningError::BadMark { path, content } if path.ends_with("signing-timestamp") && content == "junk"),
            "{e}"
        );
    }
}
