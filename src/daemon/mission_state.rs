//! The mission state that must survive a restart (systemd restarts a killed daemon): the goal
//! (goto) or the target (surveil) last accepted, with the config values it started from, in
//! `mission.json` in the state directory, written atomically (temp file, fsync, rename).
//!
//! On start the saved goal or target is resumed only if the config still names the same
//! starting value: an operator who edits the config and restarts gets the config, a daemon
//! that crashed mid-flight gets the mission it was flying.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// The file's name in the state directory.
pub const FILE: &str = "mission.json";

/// What is saved.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MissionState {
    /// Goal `[x, y, z]` (z up) last accepted (goto).
    pub goal: Option<[f64; 3]>,
    /// `mission.goal` of the config this run started from.
    pub config_goal: Option<[f64; 3]>,
    /// Target `[x, y]` last accepted (surveil).
    pub target: Option<[f64; 2]>,
    /// `surveil.target` of the config this run started from.
    pub config_target: Option<[f64; 2]>,
}

impl MissionState {
    /// The goal to fly after a restart with `config_goal` in the config.
    pub fn resumed_goal(&self, config_goal: Option<[f64; 3]>) -> Option<[f64; 3]> {
        if self.config_goal == config_goal {
            self.goal
        } else {
            config_goal
        }
    }

    /// The target to watch after a restart with `config_target` in the config.
    pub fn resumed_target(&self, config_target: Option<[f64; 2]>) -> Option<[f64; 2]> {
        if self.config_target == config_target {
            self.target
        } else {
            config_target
        }
    }

    fn is_valid(&self) -> bool {
        let ok = |v: &[f64]| v.iter().all(|x| x.is_finite() && x.abs() <= 1.0e6);
        self.goal.is_none_or(|g| ok(&g) && g[2] >= 0.0)
            && self.config_goal.is_none_or(|g| ok(&g))
            && self.target.is_none_or(|t| ok(&t))
            && self.config_target.is_none_or(|t| ok(&t))
    }
}

/// Why the saved mission state was not taken back; every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum MissionStateError {
    /// The file exists but cannot be read.
    #[error("cannot read '{}': {cause}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error, not a regular file, or over [`MAX_STATE_BYTES`]; in the message,
        /// not a `source()`, so that a chain prints it once.
        cause: skylane_model::files::ReadError,
    },
    /// Not the state's JSON.
    #[error("'{}' is not a mission state: {cause}", path.display())]
    Syntax {
        /// The file.
        path: PathBuf,
        /// What serde_json said.
        cause: serde_json::Error,
    },
    /// Well-formed, but a coordinate is not finite, beyond 1e6 m or a goal below the ground.
    #[error("'{}' holds out-of-range values", path.display())]
    OutOfRange {
        /// The file.
        path: PathBuf,
    },
}

/// The largest saved mission state read: 64 KiB (it is one goal and a few numbers).
pub const MAX_STATE_BYTES: u64 = 64 * 1024;

/// Reads the saved state: `Ok(None)` when there is none, an error naming the file when it is
/// unreadable, malformed or out of range.
pub fn load(dir: &Path) -> Result<Option<MissionState>, MissionStateError> {
    let path = dir.join(FILE);
    let text = match skylane_model::files::read_text(&path, MAX_STATE_BYTES) {
        Ok(t) => t,
        Err(e) if e.io_kind() == Some(std::io::ErrorKind::NotFound) => return Ok(None),
        Err(cause) => return Err(MissionStateError::Io { path, cause }),
    };
    let state: MissionState = match serde_json::from_str(&text) {
        Ok(s) => s,
        Err(cause) => return Err(MissionStateError::Syntax { path, cause }),
    };
    if !state.is_valid() {
        return Err(MissionStateError::OutOfRange { path });
    }
    Ok(Some(state))
}

/// Writes `state` atomically: a reader (or a restart after a crash at any instant) sees the
/// old file or the new one, never a torn one.
pub fn save(dir: &Path, state: &MissionState) -> std::io::Result<()> {
    let text = serde_json::to_string(state).map_err(std::io::Error::other)?;
    super::state_file::write_atomic(&dir.join(FILE), text.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("skylane-ms-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn round_trips_and_replaces_atomically() {
        let d = dir("rt");
        assert_eq!(load(&d).unwrap(), None);
        let mut s = MissionState {
            goal: Some([100.0, 50.0, 30.0]),
            config_goal: Some([10.0, 0.0, 20.0]),
            ..Default::default()
        };
        save(&d, &s).unwrap();
        assert_eq!(load(&d).unwrap(), Some(s.clone()));
        s.goal = Some([5.0, 5.0, 5.0]);
        save(&d, &s).unwrap();
        assert_eq!(load(&d).unwrap(), Some(s));
        assert!(!d.join(format!("{FILE}.tmp")).exists());
    }

    #[test]
    fn resumes_only_what_the_config_still_starts_from() {
        let s = MissionState {
            goal: Some([100.0, 50.0, 30.0]),
            config_goal: Some([10.0, 0.0, 20.0]),
            target: Some([1.0, 2.0]),
            config_target: None,
        };
        assert_eq!(
            s.resumed_goal(Some([10.0, 0.0, 20.0])),
            Some([100.0, 50.0, 30.0])
        );
        assert_eq!(
            s.resumed_goal(Some([7.0, 0.0, 20.0])),
            Some([7.0, 0.0, 20.0])
        );
        assert_eq!(s.resumed_target(None), Some([1.0, 2.0]));
        assert_eq!(s.resumed_target(Some([0.0, 0.0])), Some([0.0, 0.0]));
    }

    #[test]
    fn rejects_garbage_and_out_of_range_files() {
        let d = dir("bad");
        std::fs::write(d.join(FILE), "{not json").unwrap();
        assert!(matches!(load(&d), Err(MissionStateError::Syntax { .. })));
        std::fs::write(d.join(FILE), r#"{"goal":[1e300,0,0]}"#).unwrap();
        assert!(matches!(
            load(&d),
            Err(MissionStateError::OutOfRange { .. })
        ));
        std::fs::write(d.join(FILE), r#"{"goal":[0,0,-5]}"#).unwrap();
        assert!(load(&d).is_err());
        std::fs::write(d.join(FILE), r#"{"goal":[0,0,5],"extra":1}"#).unwrap();
        assert!(load(&d).is_err());
    }
}
