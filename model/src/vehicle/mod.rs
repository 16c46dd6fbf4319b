//! Vehicle models shared by the controller, the closed-loop simulator and the SITL: the
//! double integrator of the paper (eq. 4) with its exact zero-order-hold discretisation, and
//! the vehicle profiles (speed and acceleration limits).
//!
//! May import: `geometry`, `show`.

use serde::{Deserialize, Serialize};

use crate::geometry::Vec3;

/// Position and velocity in the local frame (x north, y east, z up).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct State {
    /// Position, metres.
    pub pos: Vec3,
    /// Velocity, m/s.
    pub vel: Vec3,
}

impl State {
    /// The state after holding acceleration `acc` for `dt` seconds (exact for a double
    /// integrator: `p + v dt + a dt²/2`, `v + a dt`).
    pub fn step(&self, acc: &Vec3, dt: f64) -> State {
        State {
            pos: self.pos + self.vel * dt + acc * (0.5 * dt * dt),
            vel: self.vel + acc * dt,
        }
    }

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.pos
            .iter()
            .chain(self.vel.iter())
            .all(|c| c.is_finite())
    }
}

/// One recorded instant of a flight: the state at `t` and the acceleration applied from `t`
/// to the next sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time since the start, seconds.
    pub t: f64,
    /// Position, metres.
    pub pos: Vec3,
    /// Velocity, m/s.
    pub vel: Vec3,
    /// Applied acceleration, m/s².
    pub acc: Vec3,
}

/// Which kind of airframe: decides the behaviour at the goal and the minimum speed.
/// The spelling in config files and on the command line is [`ProfileKind::name`]; the
/// command-line adapters live in the CLI crates, so this crate does not depend on clap.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ProfileKind {
    /// Hovers: may stop, holds at the goal.
    Multicopter,
    /// Must keep flying: minimum speed, loiters at the goal.
    FixedWing,
}

impl ProfileKind {
    /// Every kind, in the order the CLI lists them.
    pub const ALL: [ProfileKind; 2] = [ProfileKind::Multicopter, ProfileKind::FixedWing];

    /// The kebab-case name used in config files and on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            ProfileKind::Multicopter => "multicopter",
            ProfileKind::FixedWing => "fixed-wing",
        }
    }
}

/// Speed and acceleration limits of an airframe (SI units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Profile {
    /// Airframe kind.
    pub kind: ProfileKind,
    /// Minimum speed, m/s (0 for a multicopter).
    pub v_min: f64,
    /// Maximum speed, m/s.
    pub v_max: f64,
    /// Maximum acceleration magnitude, m/s².
    pub a_max: f64,
    /// Cruise speed along the path, m/s.
    pub cruise: f64,
}

/// Why [`Profile::validate`] refused a profile; the message names the `vehicle.` key.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum ProfileError {
    /// A limit that is NaN or infinite.
    #[error("vehicle.{key} is {}; it must be a finite number", crate::show::num(*.value))]
    NotFinite {
        /// The key: `v_min`, `v_max`, `a_max` or `cruise`.
        key: &'static str,
        /// The value.
        value: f64,
    },
    /// `v_min` outside 0..=100 m/s.
    #[error("vehicle.v_min is {value}; allowed 0..=100 m/s")]
    VMin {
        /// The value.
        value: f64,
    },
    /// `v_max` outside (0, 150] m/s.
    #[error("vehicle.v_max is {value}; allowed (0, 150] m/s")]
    VMax {
        /// The value.
        value: f64,
    },
    /// `a_max` outside (0, 50] m/s².
    #[error("vehicle.a_max is {value}; allowed (0, 50] m/s²")]
    AMax {
        /// The value.
        value: f64,
    },
    /// `cruise` not in (v_min, v_max].
    #[error(
        "vehicle.cruise is {cruise}; it must be above v_min ({v_min}) and at most v_max ({v_max})"
    )]
    Cruise {
        /// The cruise speed.
        cruise: f64,
        /// The minimum speed.
        v_min: f64,
        /// The maximum speed.
        v_max: f64,
    },
    /// A multicopter whose `v_min` is not 0.
    #[error("vehicle.v_min must be 0 for a multicopter")]
    MulticopterVMin,
    /// A fixed-wing whose `v_min` is not above 0.
    #[error("vehicle.v_min must be > 0 for a fixed-wing")]
    FixedWingVMin,
}

impl Profile {
    /// Multicopter: 0-15 m/s, |a| <= 5 m/s², cruise 8 m/s.
    pub fn multicopter() -> Self {
        Profile {
            kind: ProfileKind::Multicopter,
            v_min: 0.0,
            v_max: 15.0,
            a_max: 5.0,
            cruise: 8.0,
        }
    }

    /// The paper's fixed-wing airframe: 17.8-35.7 m/s, |a| <= 4.9 m/s², cruise 30 m/s.
    pub fn fixed_wing() -> Self {
        Profile {
            kind: ProfileKind::FixedWing,
            v_min: 17.8,
            v_max: 35.7,
            a_max: 4.9,
            cruise: 30.0,
        }
    }

    /// The default profile of a kind.
    pub fn of(kind: ProfileKind) -> Self {
        match kind {
            ProfileKind::Multicopter => Profile::multicopter(),
            ProfileKind::FixedWing => Profile::fixed_wing(),
        }
    }

    /// Checks `0 <= v_min < cruise <= v_max`, `a_max > 0`, all finite and plausible; names the
    /// first key that is wrong.
    pub fn validate(&self) -> Result<(), ProfileError> {
        let finite = [
            ("v_min", self.v_min),
            ("v_max", self.v_max),
            ("a_max", self.a_max),
            ("cruise", self.cruise),
        ];
        for (key, value) in finite {
            if !value.is_finite() {
                return Err(ProfileError::NotFinite { key, value });
            }
        }
        if !(0.0..=100.0).contains(&self.v_min) {
            return Err(ProfileError::VMin { value: self.v_min });
        }
        if !(self.v_max > 0.0 && self.v_max <= 150.0) {
            return Err(ProfileError::VMax { value: self.v_max });
        }
        if !(self.a_max > 0.0 && self.a_max <= 50.0) {
            return Err(ProfileError::AMax { value: self.a_max });
        }
        if !(self.cruise > self.v_min && self.cruise <= self.v_max) {
            return Err(ProfileError::Cruise {
                cruise: self.cruise,
                v_min: self.v_min,
                v_max: self.v_max,
            });
        }
        if self.kind == ProfileKind::Multicopter && self.v_min != 0.0 {
            return Err(ProfileError::MulticopterVMin);
        }
        if self.kind == ProfileKind::FixedWing && self.v_min <= 0.0 {
            return Err(ProfileError::FixedWingVMin);
        }
        Ok(())
    }

    /// Smallest turn radius at speed `v` using `share` of the acceleration limit sideways.
    pub fn turn_radius(&self, v: f64, share: f64) -> f64 {
        v * v / (self.a_max * share)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_is_the_exact_double_integrator() {
        let s = State {
            pos: Vec3::new(1.0, 2.0, 3.0),
            vel: Vec3::new(1.0, 0.0, -1.0),
        };
        let a = Vec3::new(2.0, 0.0, 0.0);
        // Ten small steps equal one big one (exact integration, no discretisation error).
        let mut small = s;
        for _ in 0..10 {
            small = small.step(&a, 0.1);
        }
        let big = s.step(&a, 1.0);
        assert!((small.pos - big.pos).norm() < 1e-12 && (small.vel - big.vel).norm() < 1e-12);
        assert_eq!(big.pos, Vec3::new(3.0, 2.0, 2.0));
    }

    #[test]
    fn default_profiles_are_valid_and_bad_ones_are_named() {
        assert!(Profile::multicopter().validate().is_ok());
        assert!(Profile::fixed_wing().validate().is_ok());
        let mut p = Profile::fixed_wing();
        p.cruise = 40.0;
        assert!(matches!(
            p.validate(),
            Err(ProfileError::Cruise { cruise: 40.0, .. })
        ));
        p = Profile::multicopter();
        p.a_max = f64::NAN;
        assert!(matches!(
            p.validate(),
            Err(ProfileError::NotFinite { key: "a_max", .. })
        ));
    }

    #[test]
    fn profile_kind_names_are_the_config_spelling() {
        for kind in ProfileKind::ALL {
            let yaml = serde_yaml::to_string(&kind).unwrap();
            assert_eq!(yaml.trim(), kind.name());
            let back: ProfileKind = serde_yaml::from_str(kind.name()).unwrap();
            assert_eq!(back, kind);
        }
    }
}
