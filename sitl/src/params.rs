//! The autopilot parameters the SITL holds: the geofence's altitude and distance limits,
//! served over the parameter protocol (PARAM_REQUEST_READ by name or index,
//! PARAM_REQUEST_LIST, PARAM_SET, each answered with PARAM_VALUE). Each stack's names,
//! defaults and the limits they set are its personality's (`stack`: PX4's `GF_MAX_*`,
//! ArduPilot's `FENCE_*`); this module stores and serves them.
//!
//! May import: `stack` (whose names and defaults these are).

use mavlink::dialects::common::{MavMessage, MavParamType, PARAM_VALUE_DATA};

use crate::stack::{Param, Stack};

/// A parameter value refused by [`Params::set`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// The stack holds no parameter of that name.
    #[error("{name} is not held (known: {})", known.join(", "))]
    Unknown {
        /// The name asked for.
        name: String,
        /// The names the stack holds.
        known: Vec<&'static str>,
    },
    /// Not a finite number, or not an integer for an integer parameter.
    #[error("{name} = {} is not a valid value", skylane_model::show::num(f64::from(*value)))]
    Invalid {
        /// The parameter.
        name: &'static str,
        /// The value refused.
        value: f32,
    },
    /// Outside the range the firmware's parameter metadata gives (the SITL's start only: the
    /// firmware itself takes a PARAM_SET outside it, its ground stations warn).
    #[error(
        "{name} = {} is outside {min}..={max}, the range of {written}",
        skylane_model::show::num(f64::from(*value))
    )]
    OutOfRange {
        /// The parameter.
        name: &'static str,
        /// The value refused.
        value: f32,
        /// The least value.
        min: f32,
        /// The greatest value.
        max: f32,
        /// Where the range is written.
        written: &'static str,
    },
}

/// The range the firmware's parameter metadata gives each parameter the SITL holds: PX4's
/// `@min`/`@max` (`src/modules/navigator/geofence_params.c`), ArduPilot's `@Range` or
/// `@Values`/`@Bitmask` (`libraries/AC_Fence/AC_Fence.cpp`, `AC_Fence::var_info`).
pub fn firmware_range(name: &str) -> Option<(f32, f32, &'static str)> {
    const PX4: &str = "PX4's geofence_params.c";
    const AP: &str = "ArduPilot's AC_Fence::var_info";
    Some(match name {
        "GF_MAX_VER_DIST" | "GF_MAX_HOR_DIST" => (0.0, 10_000.0, PX4),
        // @Values 0:Disabled,1:Enabled.
        "FENCE_ENABLE" => (0.0, 1.0, AP),
        // @Values 0 off, 1 on take-off, 2 disable the floor on landing, 3 only when armed.
        "FENCE_AUTOENABLE" => (0.0, 3.0, AP),
        // @Bitmask 0:Max altitude,1:Circle,2:Polygon,3:Min altitude.
        "FENCE_TYPE" => (0.0, 15.0, AP),
        "FENCE_ALT_MAX" => (10.0, 1000.0, AP),
        "FENCE_RADIUS" => (30.0, 10_000.0, AP),
        // @Values 0 report only .. 8 (Plane's AUTOLAND if possible else RTL).
        "FENCE_ACTION" => (0.0, 8.0, AP),
        // @Bitmask 0:disable mode change, 1:union of inclusion areas, 2:notify on margin.
        "FENCE_OPTIONS" => (0.0, 7.0, AP),
        // The SITL's own, not a firmware parameter: 0 current ArduPlane, 1 older (_INT only).
        crate::stack::ardupilot::REPOSITION_FRAMES => (0.0, 1.0, "the SITL (0 or 1)"),
        _ => return None,
    })
}

/// A `--param` argument that is not `NAME=VALUE` with a number for the value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AssignmentError {
    /// No `=`.
    #[error("{0:?} is not NAME=VALUE")]
    NotAnAssignment(String),
    /// The value is not a number.
    #[error("{input:?}: {value:?} is not a number")]
    NotANumber {
        /// The whole argument.
        input: String,
        /// The part after `=`.
        value: String,
    },
}

/// A vehicle's parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Params {
    stack: Stack,
    table: Vec<Param>,
}

const INT8: MavParamType = MavParamType::MAV_PARAM_TYPE_INT8;

impl Params {
    /// `stack`'s defaults (`plane`: ArduPlane's fence type).
    pub fn new(stack: Stack, plane: bool) -> Self {
        let table = stack.personality().params(plane);
        Params { stack, table }
    }

    /// Sets `name` to `value`; an unknown name or a value that is not a finite number (or not
    /// an integer for an integer parameter) is refused with the reason.
    pub fn set(&mut self, name: &str, value: f32) -> Result<(), ParamError> {
        let known: Vec<&'static str> = self.table.iter().map(|p| p.name).collect();
        let p = self
            .table
            .iter_mut()
            .find(|p| p.name == name)
            .ok_or_else(|| ParamError::Unknown {
                name: name.to_string(),
                known,
            })?;
        if !value.is_finite() || (p.kind == INT8 && (value.fract() != 0.0 || value.abs() > 127.0)) {
            return Err(ParamError::Invalid {
                name: p.name,
                value,
            });
        }
        p.value = value;
        Ok(())
    }

    /// [`Params::set`] at the start (`--param`), also refusing a value outside the range of the
    /// firmware's metadata ([`firmware_range`]).
    pub fn set_checked(&mut self, name: &str, value: f32) -> Result<(), ParamError> {
        self.set(name, value)?;
        match (
            self.table.iter().find(|p| p.name == name),
            firmware_range(name),
        ) {
            (Some(p), Some((min, max, written))) if !(min..=max).contains(&value) => {
                Err(ParamError::OutOfRange {
                    name: p.name,
                    value,
                    min,
                    max,
                    written,
                })
            }
            _ => Ok(()),
        }
    }

    /// The answer to a parameter message: PARAM_VALUEs, and whether they go to every peer (a
    /// change) or only to the asker. `None` for other messages or unknown names (both stacks
    /// say nothing then).
    pub fn handle(&mut self, msg: &MavMessage) -> Option<(Vec<MavMessage>, bool)> {
        match msg {
            MavMessage::PARAM_REQUEST_READ(r) => {
                let i = match usize::try_from(r.param_index) {
                    Ok(i) => i,
                    Err(_) => self.index_of(r.param_id.to_str().ok()?)?,
                };
                Some((vec![self.value(i)?], false))
            }
            MavMessage::PARAM_REQUEST_LIST(_) => Some((
                (0..self.table.len())
                    .filter_map(|i| self.value(i))
                    .collect(),
                false,
            )),
            MavMessage::PARAM_SET(s) => {
                let i = self.index_of(s.param_id.to_str().ok()?)?;
                let name = self.table[i].name;
                self.set(name, s.param_value).ok()?;
                Some((vec![self.value(i)?], true))
            }
            _ => None,
        }
    }

    /// The altitude limit above home and the distance limit from home in force, metres.
    pub fn limits(&self) -> (Option<f64>, Option<f64>) {
        self.stack
            .personality()
            .fence_limits(&|name| self.get(name))
    }

    /// The value of `name`, 0 for a name not held.
    pub fn get(&self, name: &str) -> f64 {
        self.table
            .iter()
            .find(|p| p.name == name)
            .map_or(0.0, |p| f64::from(p.value))
    }

    fn index_of(&self, name: &str) -> Option<usize> {
        let name = name.trim_end_matches('\0');
        self.table.iter().position(|p| p.name == name)
    }

    fn value(&self, i: usize) -> Option<MavMessage> {
        let p = self.table.get(i)?;
        Some(MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
            param_value: p.value,
            param_count: self.table.len() as u16,
            param_index: i as u16,
            param_id: p.name.into(),
            param_type: p.kind,
        }))
    }
}

/// `NAME=VALUE` (the `--param` flag) split and parsed.
pub fn parse_assignment(s: &str) -> Result<(String, f32), AssignmentError> {
    let (name, value) = s
        .split_once('=')
        .ok_or_else(|| AssignmentError::NotAnAssignment(s.to_string()))?;
    let value: f32 = value
        .trim()
        .parse()
        .map_err(|_| AssignmentError::NotANumber {
            input: s.to_string(),
            value: value.to_string(),
        })?;
    Ok((name.trim().to_string(), value))
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::{PARAM_REQUEST_READ_DATA, PARAM_SET_DATA};

    const REAL: MavParamType = MavParamType::MAV_PARAM_TYPE_REAL32;

    fn read(name: &str) -> MavMessage {
        MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
            param_index: -1,
            param_id: name.into(),
            ..Default::default()
        })
    }

    #[test]
    fn px4_serves_its_distances_and_they_are_off_at_zero() {
        let mut p = Params::new(Stack::Px4, false);
        assert_eq!(p.limits(), (None, None));
        let (out, all) = p.handle(&read("GF_MAX_VER_DIST")).unwrap();
        assert!(!all);
        let MavMessage::PARAM_VALUE(v) = &out[0] else {
            panic!()
        };
        assert_eq!((v.param_value, v.param_count), (0.0, 2));
        assert!(p.handle(&read("FENCE_ALT_MAX")).is_none(), "not PX4's");
        let set = MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: 30.0,
            param_id: "GF_MAX_VER_DIST".into(),
            param_type: REAL,
            ..Default::default()
        });
        let (_, all) = p.handle(&set).unwrap();
        assert!(all, "a change goes to every peer");
        assert_eq!(p.limits(), (Some(30.0), None));
    }

    #[test]
    fn ardupilot_limits_need_the_fence_on_and_the_type_bit() {
        let mut p = Params::new(Stack::ArduPilot, false);
        assert_eq!(p.limits(), (None, None), "FENCE_ENABLE 0");
        p.set("FENCE_ENABLE", 1.0).unwrap();
        assert_eq!(p.limits(), (Some(100.0), Some(300.0)));
        let plane = Params::new(Stack::ArduPilot, true);
        assert_eq!(plane.limits(), (None, None));
        assert!(p.set("FENCE_TYPE", 2.5).is_err());
        assert!(
            p.set("NOPE", 1.0)
                .unwrap_err()
                .to_string()
                .contains("known")
        );
        assert!(p.set("FENCE_ALT_MAX", f32::NAN).is_err());
    }

    /// Issue 25, item 9: `--param` took values no firmware takes (a negative fence radius, an
    /// `FENCE_ENABLE` of 7, a 1e30 m ceiling).
    #[test]
    fn a_start_param_outside_the_firmware_range_is_refused() {
        let mut px4 = Params::new(Stack::Px4, false);
        for bad in [-5.0, 1e30, 10_000.5] {
            let e = px4
                .set_checked("GF_MAX_VER_DIST", bad)
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("outside 0..=10000") && e.contains("geofence_params.c"),
                "{e}"
            );
        }
        assert!(px4.set_checked("GF_MAX_HOR_DIST", 500.0).is_ok());
        let mut ap = Params::new(Stack::ArduPilot, false);
        for (name, bad) in [
            ("FENCE_RADIUS", -1.0),
            ("FENCE_ENABLE", 7.0),
            ("FENCE_AUTOENABLE", 9.0),
            ("FENCE_TYPE", 16.0),
            ("FENCE_ALT_MAX", 5000.0),
        ] {
            let e = ap.set_checked(name, bad).unwrap_err().to_string();
            assert!(e.starts_with(name) && e.contains("AC_Fence"), "{e}");
        }
        for (name, ok) in [
            ("FENCE_ENABLE", 1.0),
            ("FENCE_ALT_MAX", 10.0),
            ("FENCE_TYPE", 15.0),
        ] {
            assert!(ap.set_checked(name, ok).is_ok(), "{name}");
        }
        let e = ap
            .set_checked("FENCE_ALT_MAX", 1e30)
            .unwrap_err()
            .to_string();
        assert!(!e.contains("000000000"), "a bounded number: {e}");
    }

    #[test]
    fn assignments_are_parsed_or_refused() {
        assert_eq!(
            parse_assignment("GF_MAX_VER_DIST=30").unwrap(),
            ("GF_MAX_VER_DIST".to_string(), 30.0)
        );
        assert!(parse_assignment("GF_MAX_VER_DIST").is_err());
        assert!(parse_assignment("X=abc").is_err());
    }
}
