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

/// MAVLink section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MavlinkConfig {
    /// Links; the first is the autopilot's (`udpin:HOST:PORT`, `udpout:HOST:PORT`).
    pub links: Vec<String>,
    /// The autopilot's system id (also ours).
    pub autopilot_system: u8,
    /// The autopilot's component id.
    pub autopilot_component: u8,
    /// Our component id (191 = MAV_COMP_ID_ONBOARD_COMPUTER).
    pub component: u8,
}

impl Default for MavlinkConfig {
    fn default() -> Self {
        MavlinkConfig {
            links: vec!["udpin:0.0.0.0:14540".into()],
            autopilot_system: 1,
            autopilot_component: 1,
            component: 191,
        }
    }
}

/// Mission section.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MissionConfig {
    /// Goal `[x, y, z]` in metres (z up); none = wait for a NAV_WAYPOINT from a GCS.
    pub goal: Option<[f64; 3]>,
    /// Arm and switch to OFFBOARD by ourselves (SITL and tests); off = leave it to the pilot.
    pub auto_engage: bool,
}

/// Daemon timing section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControlConfig {
    /// Control loop rate, Hz (1..=100; the MPC's dt stays `mpc.dt`).
    pub rate_hz: f64,
    /// Telemetry older than this stops the setpoints, seconds (0.1..=5).
    pub stale_after_s: f64,
    /// Shortest time between replans, seconds (0.1..=60).
    pub replan_interval_s: f64,
    /// Distance from the plan that triggers a replan, metres (1..=1000).
    pub stray_m: f64,
    /// Simulated seconds per wall second (SITL runs only; 1 on a real aircraft).
    pub time_scale: f64,
}

impl Default for ControlConfig {
    fn default() -> Self {
        ControlConfig {
            rate_hz: 20.0,
            stale_after_s: 0.5,
            replan_interval_s: 1.0,
            stray_m: 25.0,
            time_scale: 1.0,
        }
    }
}

impl ControlConfig {
    fn validate(&self) -> Result<(), String> {
        let checks = [
            ("control.rate_hz", self.rate_hz, 1.0, 100.0),
            ("control.stale_after_s", self.stale_after_s, 0.1, 5.0),
            (
                "control.replan_interval_s",
                self.replan_interval_s,
                0.1,
                60.0,
            ),
            ("control.stray_m", self.stray_m, 1.0, 1000.0),
            ("control.time_scale", self.time_scale, 0.1, 100.0),
        ];
        for (key, v, lo, hi) in checks {
            if !(v.is_finite() && v >= lo && v <= hi) {
                return Err(format!("{key} is {v}; allowed {lo}..={hi}"));
            }
        }
        Ok(())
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
    /// MAVLink links and identities.
    pub mavlink: MavlinkConfig,
    /// Goal and engagement.
    pub mission: MissionConfig,
    /// Daemon timing.
    pub control: ControlConfig,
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
        self.mpc.validate()?;
        self.control.validate()?;
        if self.mavlink.links.is_empty() {
            return Err("mavlink.links is empty; give at least the autopilot's link".into());
        }
        for l in &self.mavlink.links {
            crate::daemon::link::parse_url(l).map_err(|e| format!("mavlink.links: {e}"))?;
        }
        if let Some(g) = self.mission.goal {
            if !g.iter().all(|c| c.is_finite() && c.abs() <= 1e6) || g[2] < 0.0 {
                return Err(format!("mission.goal {g:?} must be finite with z >= 0"));
            }
        }
        Ok(())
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
