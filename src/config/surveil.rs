//! The `surveil:` section: the fleet, its target and its guidance law.

use serde::{Deserialize, Serialize};

use super::KeyError;

/// The guidance law that flies a surveillance fleet.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GuidanceKind {
    /// The receding-horizon optimiser through the shipped networks (`surveil::FleetPlanner`).
    #[default]
    Optimizer,
    /// Each UAV on its own clockwise circle around the target (`surveil::OrbitBaseline`).
    Orbit,
}

/// Largest fleet the daemon flies.
pub const MAX_FLEET: usize = 8;

/// Surveillance section (used when `mission.kind` is `surveil`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SurveilConfig {
    /// System ids of the fleet's autopilots (1..=8 distinct ids, each 1..=255).
    pub fleet: Vec<u8>,
    /// Target `[x, y]` (north, east) in metres on the ground at the start; none = wait for a
    /// DO_SET_ROI_LOCATION from a GCS.
    pub target: Option<[f64; 2]>,
    /// Target velocity `[vn, ve]`, m/s (also applied to a target set at run time).
    pub target_velocity: [f64; 2],
    /// Height above the target's ground the camera geometry assumes, metres.
    pub altitude: f64,
    /// Guidance law.
    pub guidance: GuidanceKind,
    /// Length of the reference rolled out with the guidance and the airframe model, seconds.
    pub horizon_s: f64,
}

impl Default for SurveilConfig {
    fn default() -> Self {
        SurveilConfig {
            fleet: Vec::new(),
            target: None,
            target_velocity: [0.0, 0.0],
            altitude: crate::surveil::DEFAULT_ALTITUDE,
            guidance: GuidanceKind::Optimizer,
            horizon_s: 12.0,
        }
    }
}

/// Largest target coordinate magnitude, metres.
pub const MAX_TARGET: f64 = 1.0e6;
/// Largest target speed, m/s (the fleet flies 18-27 m/s; a faster target cannot be followed).
pub const MAX_TARGET_SPEED: f64 = 15.0;

impl SurveilConfig {
    /// Checks the section (`used`: the mission kind is `surveil`, so the fleet must be given).
    pub fn validate(&self, used: bool) -> Result<(), KeyError> {
        if used && self.fleet.is_empty() {
            return Err(KeyError::new(
                "surveil.fleet",
                "is empty; give the system ids of 1..=8 fixed-wings, e.g. [1, 2]",
            ));
        }
        if self.fleet.len() > MAX_FLEET {
            return Err(KeyError::new(
                "surveil.fleet",
                format!("has {} vehicles; allowed 1..={MAX_FLEET}", self.fleet.len()),
            ));
        }
        for (i, &id) in self.fleet.iter().enumerate() {
            if id == 0 {
                return Err(KeyError::new(
                    format!("surveil.fleet[{i}]"),
                    "is 0; system ids are 1..=255 (0 is broadcast)",
                ));
            }
            if self.fleet[..i].contains(&id) {
                return Err(KeyError::new(
                    format!("surveil.fleet[{i}]"),
                    format!("repeats system id {id}; ids must be distinct"),
                ));
            }
        }
        if let Some(t) = self.target {
            if !t.iter().all(|c| c.is_finite() && c.abs() <= MAX_TARGET) {
                return Err(KeyError::new(
                    "surveil.target",
                    format!(
                        "{} must be finite and within ±{MAX_TARGET} m",
                        skylane_model::show::nums(&t)
                    ),
                ));
            }
        }
        let [vn, ve] = self.target_velocity;
        if !(vn.is_finite() && ve.is_finite() && vn.hypot(ve) <= MAX_TARGET_SPEED) {
            return Err(KeyError::new(
                "surveil.target_velocity",
                format!(
                    "{} must be finite with a speed of at most {MAX_TARGET_SPEED} m/s",
                    skylane_model::show::nums(&self.target_velocity)
                ),
            ));
        }
        if self.guidance == GuidanceKind::Optimizer
            && (self.altitude - crate::surveil::DEFAULT_ALTITUDE).abs() > 1e-9
        {
            return Err(KeyError::new(
                "surveil.altitude",
                format!(
                    "is {}; the optimizer's view network is trained for {} m \
                     (retrain with `skylane train`, or use guidance: orbit)",
                    skylane_model::show::num(self.altitude),
                    crate::surveil::DEFAULT_ALTITUDE
                ),
            ));
        }
        let checks = [
            ("surveil.altitude", self.altitude, 20.0, 1000.0),
            ("surveil.horizon_s", self.horizon_s, 4.0, 60.0),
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
