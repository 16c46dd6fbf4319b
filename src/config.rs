//! The daemon's configuration file (`config/skylane.yaml` documents every key). Parsed with
//! `deny_unknown_fields` everywhere, then validated into checked values; an error names the
//! file, the key path and the allowed range. serde_yaml stays behind this file and world/file.rs.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::mpc::MpcConfig;
use crate::planner::PlannerConfig;
use crate::vehicle::{Profile, ProfileKind};

/// Vehicle section: a profile plus optional overrides of its limits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VehicleConfig {
    /// `multicopter` or `fixed-wing`.
    pub profile: ProfileKind,
    /// Override of the minimum speed, m/s.
    pub v_min: Option<f64>,
    /// Override of the maximum speed, m/s.
    pub v_max: Option<f64>,
    /// Override of the acceleration limit, m/s².
    pub a_max: Option<f64>,
    /// Override of the cruise speed, m/s.
    pub cruise: Option<f64>,
}

impl Default for VehicleConfig {
    fn default() -> Self {
        VehicleConfig {
            profile: ProfileKind::Multicopter,
            v_min: None,
            v_max: None,
            a_max: None,
            cruise: None,
        }
    }
}

impl VehicleConfig {
    /// The profile with the overrides applied (not yet validated).
    pub fn resolve(&self) -> Profile {
        let mut p = Profile::of(self.profile);
        p.v_min = self.v_min.unwrap_or(p.v_min);
        p.v_max = self.v_max.unwrap_or(p.v_max);
        p.a_max = self.a_max.unwrap_or(p.a_max);
        p.cruise = self.cruise.unwrap_or(p.cruise);
        p
    }
}

/// The whole file.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// World file (relative paths are relative to the config file).
    pub world: Option<PathBuf>,
    /// Vehicle profile and limits.
    pub vehicle: VehicleConfig,
    /// Upper layer.
    pub planner: PlannerConfig,
    /// Lower layer.
    pub mpc: MpcConfig,
}

/// A config problem, naming the file.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// Unreadable.
    #[error("cannot read config file '{path}': {source}")]
    Io {
        /// The file.
        path: String,
        /// OS error.
        source: std::io::Error,
    },
    /// Not YAML or not the config's shape (serde_yaml names the key path, line and column).
    #[error("config file '{path}': {message}")]
    Syntax {
        /// The file.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// A value out of range.
    #[error("config file '{path}': {message}")]
    Invalid {
        /// The file.
        path: String,
        /// Key path and allowed range.
        message: String,
    },
}

impl Config {
    /// Reads, parses and validates a config file; a relative `world` is resolved against the
    /// file's directory.
    pub fn load(path: &Path) -> Result<Config, ConfigError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
            path: name.clone(),
            source,
        })?;
        let mut cfg = Config::from_yaml(&text, &name)?;
        if let (Some(w), Some(dir)) = (&cfg.world, path.parent()) {
            if w.is_relative() {
                cfg.world = Some(dir.join(w));
            }
        }
        Ok(cfg)
    }

    /// Parses and validates config YAML; `source` names it in errors. An empty document is
    /// the default config.
    pub fn from_yaml(text: &str, source: &str) -> Result<Config, ConfigError> {
        let cfg: Config = if text.trim().is_empty() {
            Config::default()
        } else {
            serde_yaml::from_str(text).map_err(|e| ConfigError::Syntax {
                path: source.into(),
                message: e.to_string(),
            })?
        };
        cfg.validate().map_err(|message| ConfigError::Invalid {
            path: source.into(),
            message,
        })?;
        Ok(cfg)
    }

    /// Checks every section.
    pub fn validate(&self) -> Result<(), String> {
        self.vehicle.resolve().validate()?;
        self.planner
            .validate()
            .map_err(|e| format!("planner.{e}"))?;
        self.mpc.validate()
    }

    /// The resolved config as YAML (what `check-config` prints).
    pub fn to_yaml(&self) -> String {
        serde_yaml::to_string(self).unwrap_or_else(|e| format!("# cannot print config: {e}\n"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_file_is_the_default() {
        assert_eq!(Config::from_yaml("", "c.yaml").unwrap(), Config::default());
    }

    #[test]
    fn errors_name_the_file_and_key() {
        let e = Config::from_yaml("mpc:\n  dt: 5\n", "c.yaml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("c.yaml") && e.contains("mpc.dt") && e.contains("0.01..=0.5"),
            "{e}"
        );
        let e = Config::from_yaml("mpc:\n  dtt: 0.1\n", "c.yaml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("unknown field `dtt`"), "{e}");
        let e = Config::from_yaml("vehicle:\n  profile: fixed-wing\n  cruise: 50\n", "c.yaml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("vehicle.cruise"), "{e}");
        let e = Config::from_yaml("planner:\n  network:\n    mu: -1\n", "c.yaml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("network.mu"), "{e}");
    }

    #[test]
    fn round_trips_through_yaml() {
        let mut c = Config::default();
        c.vehicle.profile = ProfileKind::FixedWing;
        c.mpc.dt = 0.05;
        assert_eq!(Config::from_yaml(&c.to_yaml(), "again").unwrap(), c);
    }
}
