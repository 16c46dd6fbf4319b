//! The validated config. [`RawConfig::validate`] checks every section once and is the only way
//! to a [`Config`] ([`Config::load`] and [`Config::from_yaml`] parse, then call it), so whoever
//! holds a `Config` (the daemon) never checks again. Besides the file's values it holds what
//! validation worked out: the link addresses, the limits actually flown and the mission.

use std::ops::Deref;
use std::path::Path;

use skylane_model::fixed_wing::FwLimits;

use super::{ConfigError, GuidanceKind, KeyError, LinkAddr, MissionKind, RawConfig, VehicleConfig};
use crate::geometry::Vec3;
use crate::vehicle::Profile;

/// A config that passed [`RawConfig::validate`].
///
/// It dereferences to the [`RawConfig`] it was made from, read-only (deliberately no
/// `DerefMut`): the daemon reads the file's values as before (`cfg.control.rate_hz`,
/// `cfg.mavlink.autopilot_system`, `cfg.surveil.fleet`), and nothing can change a value once it
/// has been checked. To change one, take [`Config::into_raw`], change it and validate again.
#[derive(Debug, Clone, PartialEq)]
pub struct Config {
    raw: RawConfig,
    profile: Profile,
    links: Vec<LinkAddr>,
    // Not `mission`: that name is the file's section, read through `Deref`.
    resolved: Mission,
}

/// What a validated config flies.
#[derive(Debug, Clone, PartialEq)]
pub enum Mission {
    /// One vehicle (`mavlink.autopilot_system`) to a goal through the world's buildings.
    Goto {
        /// The goal (z up, finite, z >= 0); none = wait for a NAV_WAYPOINT from a GCS.
        goal: Option<Vec3>,
    },
    /// A fixed-wing fleet keeping a ground target in its cameras.
    Surveil {
        /// The fleet's system ids: 1..=8 distinct ids, each 1..=255.
        fleet: Vec<u8>,
        /// Target `[north, east]` at the start, metres; none = wait for a DO_SET_ROI_LOCATION.
        target: Option<[f64; 2]>,
        /// Target velocity `[vn, ve]`, m/s.
        target_velocity: [f64; 2],
        /// Height above the target's ground the camera geometry assumes, metres.
        altitude: f64,
        /// Guidance law.
        guidance: GuidanceKind,
        /// Length of the rolled-out reference, seconds.
        horizon_s: f64,
    },
}

impl Mission {
    /// `goto` or `surveil`.
    pub fn kind(&self) -> MissionKind {
        match self {
            Mission::Goto { .. } => MissionKind::Goto,
            Mission::Surveil { .. } => MissionKind::Surveil,
        }
    }
}

impl Deref for Config {
    type Target = RawConfig;

    fn deref(&self) -> &RawConfig {
        &self.raw
    }
}

impl Config {
    /// Reads, parses and validates a config file (relative paths as [`RawConfig::load`]).
    pub fn load(path: &Path) -> Result<Config, ConfigError> {
        let name = path.display().to_string();
        RawConfig::load(path)?
            .validate()
            .map_err(|e| e.in_file(name))
    }

    /// Parses and validates config YAML; `source` names it in errors. An empty document is the
    /// default config.
    pub fn from_yaml(text: &str, source: &str) -> Result<Config, ConfigError> {
        RawConfig::from_yaml(text, source)?
            .validate()
            .map_err(|e| e.in_file(source))
    }

    /// The validated limits actually flown: the `vehicle` section resolved (goto), or the
    /// surveillance airframe's MPC limits (surveil).
    pub fn profile(&self) -> Profile {
        self.profile
    }

    /// The `mavlink.links`, parsed (not resolved); the first is the autopilot's.
    pub fn links(&self) -> &[LinkAddr] {
        &self.links
    }

    /// The mission and its validated values.
    pub fn mission(&self) -> &Mission {
        &self.resolved
    }

    /// The file's values (what `check-config` prints).
    pub fn raw(&self) -> &RawConfig {
        &self.raw
    }

    /// The file's values, to change and validate again.
    pub fn into_raw(self) -> RawConfig {
        self.raw
    }
}

impl RawConfig {
    /// Checks every section, once, into a [`Config`]; the error names the first key that is
    /// wrong and what is allowed. Nothing is resolved (no DNS, no file is read), so the verdict
    /// is the same on any machine.
    pub fn validate(self) -> Result<Config, KeyError> {
        let surveil = self.mission.kind == MissionKind::Surveil;
        let profile = if surveil {
            refuse_vehicle(&self.vehicle)?;
            crate::surveil::airframe_profile(&FwLimits::default())
        } else {
            let p = self.vehicle.resolve();
            p.validate()
                .map_err(|e| KeyError::from_message("", &e.to_string()))?;
            p
        };
        self.planner
            .validate()
            .map_err(|e| KeyError::from_message("planner.", &e.to_string()))?;
        self.mpc
            .validate()
            .map_err(|e| KeyError::from_message("", &e.to_string()))?;
        self.control.validate()?;
        let links = self.parse_links()?;
        self.check_ids()?;
        if let Some(i) = self.mavlink.gcs_systems.iter().position(|&s| s == 0) {
            return Err(KeyError::new(
                format!("mavlink.gcs_systems[{i}]"),
                "is 0, the broadcast id; a system id is 1..=255",
            ));
        }
        let wait = self.mavlink.origin_wait_s;
        if !(wait.is_finite() && (0.0..=3600.0).contains(&wait)) {
            return Err(KeyError::new(
                "mavlink.origin_wait_s",
                format!("is {wait}; give seconds from 0 to 3600"),
            ));
        }
        if let Some(s) = &self.mavlink.signing {
            if s.key_file.as_os_str().is_empty() {
                return Err(KeyError::new(
                    "mavlink.signing.key_file",
                    "is empty; give the key file's path",
                ));
            }
        }
        if let Some(g) = self.mission.goal {
            if !g.iter().all(|c| c.is_finite() && c.abs() <= 1e6) || g[2] < 0.0 {
                return Err(KeyError::new(
                    "mission.goal",
                    format!(
                        "{} must be finite, within ±1e6 m, with z >= 0",
                        skylane_model::show::nums(&g)
                    ),
                ));
            }
        }
        if self.mission.source == super::MissionSource::Autopilot
            && (surveil || self.mission.goal.is_some())
        {
            return Err(KeyError::new(
                "mission.source",
                "is autopilot: the goals are the autopilot's mission items, so it needs \
                 mission.kind goto and no mission.goal (--goal)",
            ));
        }
        if surveil && self.mission.goal.is_some() {
            return Err(KeyError::new(
                "mission.goal",
                "is for mission.kind goto; a surveil mission flies around surveil.target",
            ));
        }
        self.surveil.validate(surveil)?;
        let mission = if surveil {
            let s = &self.surveil;
            Mission::Surveil {
                fleet: s.fleet.clone(),
                target: s.target,
                target_velocity: s.target_velocity,
                altitude: s.altitude,
                guidance: s.guidance,
                horizon_s: s.horizon_s,
            }
        } else {
            Mission::Goto {
                goal: self.mission.goal.map(|g| Vec3::new(g[0], g[1], g[2])),
            }
        };
        Ok(Config {
            raw: self,
            profile,
            links,
            resolved: mission,
        })
    }

    /// `mavlink.links` parsed, each error naming its index.
    fn parse_links(&self) -> Result<Vec<LinkAddr>, KeyError> {
        if self.mavlink.links.is_empty() {
            return Err(KeyError::new(
                "mavlink.links",
                "is empty; give at least the autopilot's link",
            ));
        }
        let parse = |(i, url): (usize, &String)| {
            url.parse::<LinkAddr>().map_err(|e| {
                KeyError::new(
                    format!("mavlink.links[{i}]"),
                    format!("is '{}': {}", e.url, e.problem),
                )
            })
        };
        let links: Vec<LinkAddr> = self
            .mavlink
            .links
            .iter()
            .enumerate()
            .map(parse)
            .collect::<Result<_, _>>()?;
        // Port 0 binds a free port each time, so two such links are two links.
        let any_port = |l: &LinkAddr| l.host_port().is_some_and(|(_, port)| port == 0);
        for (i, l) in links.iter().enumerate() {
            let earlier = links[..i].iter().position(|e| e == l && !any_port(l));
            if let Some(j) = earlier {
                return Err(KeyError::new(
                    format!("mavlink.links[{i}]"),
                    format!(
                        "is '{}', the same link as mavlink.links[{j}]; give each link once",
                        self.mavlink.links[i]
                    ),
                ));
            }
        }
        Ok(links)
    }

    /// The MAVLink ids: none may be 0 (the broadcast id), and ours may not be the
    /// autopilot's component (1, MAV_COMP_ID_AUTOPILOT1) nor the autopilot's configured one.
    fn check_ids(&self) -> Result<(), KeyError> {
        let m = &self.mavlink;
        let broadcast = |key: &str| {
            KeyError::new(
                format!("mavlink.{key}"),
                "is 0, the broadcast id; give the id itself (1..=255)",
            )
        };
        if m.autopilot_system == 0 {
            return Err(broadcast("autopilot_system"));
        }
        if m.autopilot_component == 0 {
            return Err(broadcast("autopilot_component"));
        }
        if m.component == 0 {
            return Err(broadcast("component"));
        }
        if m.component == 1 || m.component == m.autopilot_component {
            return Err(KeyError::new(
                "mavlink.component",
                format!(
                    "is {}, an autopilot's component id; skylane's must be its own (191, \
                     MAV_COMP_ID_ONBOARD_COMPUTER, by default)",
                    m.component
                ),
            ));
        }
        Ok(())
    }
}

/// A surveil mission flies the surveillance airframe, whatever the `vehicle` section says:
/// refuse any key set there rather than ignore it.
fn refuse_vehicle(v: &VehicleConfig) -> Result<(), KeyError> {
    let d = VehicleConfig::default();
    let set = [
        ("profile", v.profile != d.profile),
        ("v_min", v.v_min != d.v_min),
        ("v_max", v.v_max != d.v_max),
        ("a_max", v.a_max != d.a_max),
        ("cruise", v.cruise != d.cruise),
    ];
    match set.iter().find(|(_, differs)| *differs) {
        None => Ok(()),
        Some((key, _)) => {
            let lim = FwLimits::default();
            Err(KeyError::new(
                format!("vehicle.{key}"),
                format!(
                    "is set, but a surveil mission flies the surveillance airframe \
                     ({}-{} m/s, bank <= {}°, |u_a| <= {} m/s²); remove the vehicle section",
                    lim.v_min,
                    lim.v_max,
                    lim.bank_max.to_degrees().round(),
                    lim.accel_max
                ),
            ))
        }
    }
}

#[cfg(test)]
mod tests;
