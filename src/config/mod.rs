//! The daemon's configuration file (`config/skylane.yaml` documents every key), in two stages:
//! [`RawConfig`] is the file's shape (serde, `deny_unknown_fields` everywhere, defaults), what
//! the command line applies its overrides to; [`RawConfig::validate`] checks it once into a
//! [`Config`], the only thing the daemon takes. An error names the file, the key path and the
//! allowed range. serde_yaml stays behind this module and world/file.rs.
//!
//! May import: the config structs of `control`, `mpc`, `planner`, `surveil`, and the model crate;
//! never the daemon or the CLI, which read it.

use skylane_model::files::{MIB, read_text};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::mpc::MpcConfig;
use crate::planner::PlannerConfig;
use crate::vehicle::{Profile, ProfileKind};

mod error;
mod link_addr;
mod surveil;
mod validated;
pub use error::{ConfigError, KeyError};
pub use link_addr::{Direction, LinkAddr, LinkAddrError, LinkAddrProblem, SERIAL_BAUDS, Transport};
pub use surveil::{GuidanceKind, MAX_FLEET, MAX_TARGET, MAX_TARGET_SPEED, SurveilConfig};
pub use validated::{Config, Mission};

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
    /// Links; the first is the autopilot's (`udpin:`/`udpout:`/`tcpin:`/`tcpout:HOST:PORT`,
    /// `serial:PATH:BAUD`), parsed into [`LinkAddr`]s by [`RawConfig::validate`] (see
    /// [`Config::links`]).
    pub links: Vec<String>,
    /// The autopilot's system id (also ours).
    pub autopilot_system: u8,
    /// The autopilot's component id.
    pub autopilot_component: u8,
    /// Our component id (191 = MAV_COMP_ID_ONBOARD_COMPUTER).
    pub component: u8,
    /// The system ids whose commands (goals, targets, mode and arm) we take; others are
    /// DENIED. Default `[255]` (QGroundControl, MAVProxy); empty = nobody may command.
    pub gcs_systems: Vec<u8>,
    /// MAVLink 2 message signing; absent = off.
    pub signing: Option<SigningConfig>,
    /// Whose rules to follow: `auto` (from the autopilot's HEARTBEAT), `px4`, `ardupilot`.
    pub autopilot: crate::control::AutopilotChoice,
    /// What to do with an autopilot fence item skylane cannot interpret: `strict` (the
    /// default: the fence is not understood, so the daemon does not engage and, engaged,
    /// holds) or `ignore_unknown` (fly the zones it read, the item journalled).
    pub fence: FencePolicy,
    /// A world without `origin`: how long (simulated seconds, 0 to 3600) to wait for the
    /// autopilot's EKF origin before flying its local frame without its geofence (a vehicle
    /// without GPS never gives one). A world with an origin waits for as long as it takes.
    pub origin_wait_s: f64,
}

/// `mavlink.origin_wait_s`'s default, seconds.
pub const ORIGIN_WAIT_S: f64 = 10.0;

/// `mavlink.fence`: a fence that is not fully understood is never taken as no fence.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FencePolicy {
    /// Hold (never engage) until every item is understood.
    #[default]
    Strict,
    /// Fly the zones understood; the other items are journalled and left out.
    IgnoreUnknown,
}

/// `mavlink.signing`: sign every frame we send, and refuse unsigned or wrongly signed ones.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SigningConfig {
    /// The secret key: 32 raw bytes, 64 hex digits, or a passphrase (key = its SHA-256);
    /// mode 0600 or stricter, owned by the running user. Relative to the config file.
    pub key_file: PathBuf,
    /// Our signature link id, 0..=255.
    #[serde(default)]
    pub link_id: u8,
    /// Take unsigned telemetry (HEARTBEAT, LOCAL_POSITION_NED, ATTITUDE, ...) all the same;
    /// commands and setpoints must always be signed.
    #[serde(default = "yes")]
    pub accept_unsigned_telemetry: bool,
}

fn yes() -> bool {
    true
}

impl Default for MavlinkConfig {
    fn default() -> Self {
        MavlinkConfig {
            links: vec!["udpin:0.0.0.0:14540".into()],
            autopilot_system: 1,
            autopilot_component: 1,
            component: 191,
            gcs_systems: vec![255],
            signing: None,
            autopilot: crate::control::AutopilotChoice::Auto,
            fence: FencePolicy::Strict,
            origin_wait_s: ORIGIN_WAIT_S,
        }
    }
}

/// What the daemon flies.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MissionKind {
    /// One vehicle (`mavlink.autopilot_system`) to a goal through the world's buildings.
    #[default]
    Goto,
    /// A fixed-wing fleet (`surveil.fleet`) keeping a ground target in its cameras.
    Surveil,
}

/// Mission section.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MissionConfig {
    /// `goto` (default) or `surveil`.
    pub kind: MissionKind,
    /// Goal `[x, y, z]` in metres (z up); none = wait for a NAV_WAYPOINT from a GCS.
    pub goal: Option<[f64; 3]>,
    /// Arm and switch to OFFBOARD by ourselves (SITL and tests); off = leave it to the pilot.
    pub auto_engage: bool,
    /// Where the goals come from: `goal` (default: `mission.goal`, `--goal` and ground
    /// stations' goals) or `autopilot` (fly the autopilot's own mission, downloaded from it).
    pub source: MissionSource,
}

/// Where a goto mission's goals come from.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MissionSource {
    /// `mission.goal` and goals from a ground station.
    #[default]
    Goal,
    /// The mission the autopilot holds (uploaded by a ground station), item by item; a goal
    /// from a ground station pauses it.
    Autopilot,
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
    /// Simulated seconds per wall second (SITL runs only; 1 on a real aircraft), 1..=50.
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
    /// Checks the section; the error names the key (`control.rate_hz is 0; ...`).
    fn validate(&self) -> Result<(), KeyError> {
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
            (
                "control.time_scale",
                self.time_scale,
                *skylane_model::TIME_SCALES.start(),
                *skylane_model::TIME_SCALES.end(),
            ),
        ];
        for (key, v, lo, hi) in checks {
            if !(v.is_finite() && v >= lo && v <= hi) {
                return Err(KeyError::new(
                    key,
                    format!("is {}; allowed {lo}..={hi}", skylane_model::show::num(v)),
                ));
            }
        }
        Ok(())
    }
}

/// The whole file, as written (not yet validated): every field public and mutable, so the
/// command line can apply its overrides before [`RawConfig::validate`] turns it into a
/// [`Config`].
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawConfig {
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
    /// Mission kind, goal and engagement.
    pub mission: MissionConfig,
    /// Fleet surveillance (`mission.kind: surveil`).
    pub surveil: SurveilConfig,
    /// Daemon timing.
    pub control: ControlConfig,
    /// Flight logs.
    pub log: LogConfig,
    /// Directory for state that outlives the process (the mission, to resume after a crash);
    /// none = systemd's `$STATE_DIRECTORY` if set, else nothing is kept.
    pub state_dir: Option<PathBuf>,
}

impl RawConfig {
    /// The state directory: `state_dir`, else the first of systemd's `$STATE_DIRECTORY`.
    pub fn state_directory(&self) -> Option<PathBuf> {
        self.state_dir.clone().or_else(|| {
            let v = std::env::var_os("STATE_DIRECTORY")?;
            let first = v.to_str()?.split(':').next()?.to_owned();
            (!first.is_empty()).then(|| PathBuf::from(first))
        })
    }
}

/// Flight-log section.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LogConfig {
    /// tlog file of every frame received and sent (relative paths are relative to the config
    /// file); none = no log.
    pub tlog: Option<PathBuf>,
}

/// The largest config file read: 1 MiB (the documented `config/skylane.yaml` is 10 KiB).
pub const MAX_CONFIG_BYTES: u64 = MIB;

impl RawConfig {
    /// Reads and parses a config file (no validation: [`Config::load`] does both); relative
    /// `world`, `mavlink.signing.key_file`, `log.tlog` and `state_dir` are resolved against the
    /// file's directory.
    pub fn load(path: &Path) -> Result<RawConfig, ConfigError> {
        let name = path.display().to_string();
        let text = read_text(path, MAX_CONFIG_BYTES).map_err(|cause| ConfigError::Io {
            path: name.clone(),
            cause,
        })?;
        let mut cfg = RawConfig::from_yaml(&text, &name)?;
        if let Some(dir) = path.parent() {
            let resolve = |p: &mut PathBuf| {
                if p.is_relative() {
                    *p = dir.join(&*p);
                }
            };
            if let Some(w) = cfg.world.as_mut() {
                resolve(w);
            }
            if let Some(s) = cfg.mavlink.signing.as_mut() {
                resolve(&mut s.key_file);
            }
        }
        if let (Some(t), Some(dir)) = (&cfg.log.tlog, path.parent()) {
            if t.is_relative() {
                cfg.log.tlog = Some(dir.join(t));
            }
        }
        if let (Some(t), Some(dir)) = (&cfg.state_dir, path.parent()) {
            if t.is_relative() {
                cfg.state_dir = Some(dir.join(t));
            }
        }
        Ok(cfg)
    }

    /// Parses config YAML (no validation: [`Config::from_yaml`] does both); `source` names it
    /// in errors. An empty document is the default config.
    pub fn from_yaml(text: &str, source: &str) -> Result<RawConfig, ConfigError> {
        if text.trim().is_empty() {
            return Ok(RawConfig::default());
        }
        serde_yaml::from_str(text).map_err(|e| ConfigError::Syntax {
            path: source.into(),
            message: skylane_model::show::serde_message(&e.to_string()),
        })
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
        assert_eq!(
            RawConfig::from_yaml("", "c.yaml").unwrap(),
            RawConfig::default()
        );
        assert_eq!(
            Config::from_yaml("", "c.yaml").unwrap().into_raw(),
            RawConfig::default()
        );
    }

    #[test]
    fn parsing_alone_does_not_validate() {
        let raw = RawConfig::from_yaml("mpc:\n  dt: 5\n", "c.yaml").unwrap();
        assert_eq!(raw.mpc.dt, 5.0);
        let e = RawConfig::from_yaml("mpc:\n  dtt: 0.1\n", "c.yaml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("c.yaml") && e.contains("unknown field `dtt`"),
            "{e}"
        );
    }

    #[test]
    fn a_relative_tlog_is_relative_to_the_config_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.yaml");
        std::fs::write(&path, "log:\n  tlog: logs/f.tlog\n").unwrap();
        let c = Config::load(&path).unwrap();
        assert_eq!(c.log.tlog, Some(dir.path().join("logs/f.tlog")));
        assert_eq!(RawConfig::load(&path).unwrap(), c.into_raw());
        assert_eq!(RawConfig::default().log.tlog, None);
    }

    #[test]
    fn round_trips_through_yaml() {
        let mut c = RawConfig::default();
        c.vehicle.profile = ProfileKind::FixedWing;
        c.mpc.dt = 0.05;
        let c = c.validate().unwrap();
        assert_eq!(Config::from_yaml(&c.to_yaml(), "again").unwrap(), c);
    }

    #[test]
    fn reads_signing_and_gcs_systems_with_defaults() {
        let c = RawConfig::default();
        assert_eq!(c.mavlink.gcs_systems, vec![255]);
        assert!(c.mavlink.signing.is_none());
        let c = Config::from_yaml(
            "mavlink:\n  gcs_systems: [255, 245]\n  signing:\n    key_file: /k\n",
            "c.yaml",
        )
        .unwrap()
        .into_raw();
        assert_eq!(c.mavlink.gcs_systems, vec![255, 245]);
        let s = c.mavlink.signing.unwrap();
        assert_eq!((s.link_id, s.accept_unsigned_telemetry), (0, true));
        assert_eq!(s.key_file, PathBuf::from("/k"));
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.yaml");
        std::fs::write(&path, "mavlink:\n  signing: {key_file: k}\nstate_dir: st\n").unwrap();
        let c = Config::load(&path).unwrap();
        assert_eq!(c.state_directory(), Some(dir.path().join("st")));
        let s = c.into_raw().mavlink.signing.unwrap();
        assert_eq!(
            s.key_file,
            dir.path().join("k"),
            "relative to the config file"
        );
    }
}
