//! What the router hears from a vehicle ([`Telemetry`]: LOCAL_POSITION_NED, ATTITUDE and
//! HEARTBEAT, with the simulated time each arrived) and the fleet's telemetry, one slot per
//! `surveil.fleet` entry. A goto mission's vehicle is one [`Telemetry`]. Fixed-size, so the
//! fast loop copies them out of their `watch` without allocating.

use crate::config::MAX_FLEET;
use crate::control::{AutopilotChoice, Identity, Observation, RateMeter, dialect};
use crate::daemon::router::Report;
use crate::geometry::Vec3;
use crate::vehicle::State;

/// The newest telemetry of one vehicle.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Telemetry {
    /// Its system id.
    pub sysid: u8,
    /// Position and velocity, z up (from LOCAL_POSITION_NED, checked).
    pub state: State,
    /// When the position arrived, simulated seconds on the daemon's clock (`None`: never).
    pub at: Option<f64>,
    /// LOCAL_POSITION_NED's rate.
    pub position_rate: RateMeter,
    /// Bank (ATTITUDE roll), radians, right wing down positive.
    pub roll: f64,
    /// Heading (ATTITUDE yaw), radians from north toward east.
    pub yaw: f64,
    /// When the attitude arrived, simulated seconds (`None`: never).
    pub attitude_at: Option<f64>,
    /// Armed, from the heartbeat.
    pub armed: bool,
    /// The autopilot's custom mode, from the heartbeat (its meaning is the stack's).
    pub custom_mode: u32,
    /// Who the autopilot is, from the heartbeat (`None`: none heard yet).
    pub identity: Option<Identity>,
    /// When the last heartbeat arrived, simulated seconds (`None`: never).
    pub heartbeat_at: Option<f64>,
    /// The newest GLOBAL_POSITION_INT with the local position of that moment (`None`: none,
    /// or no local position yet).
    pub global: Option<GlobalAnchor>,
}

/// Where the vehicle was on the Earth and in the local frame at one moment: turns a nearby
/// local point into latitude, longitude and altitude (flat Earth: under a centimetre at a
/// kilometre).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct GlobalAnchor {
    /// Latitude, degrees.
    pub lat: f64,
    /// Longitude, degrees.
    pub lon: f64,
    /// Altitude AMSL, metres.
    pub alt: f64,
    /// The local position (z up) at the same moment.
    pub local: Vec3,
}

/// The mean Earth radius, metres.
const EARTH_RADIUS_M: f64 = 6_371_000.0;

impl GlobalAnchor {
    /// Latitude and longitude (degrees, longitude in [-180, 180)) and altitude AMSL (metres)
    /// of local point `p`; `None` unless finite and on the Earth.
    pub fn to_global(&self, p: &Vec3) -> Option<(f64, f64, f64)> {
        let d = p - self.local;
        let lat = self.lat + (d.x / EARTH_RADIUS_M).to_degrees();
        let lon = self.lon + (d.y / (EARTH_RADIUS_M * self.lat.to_radians().cos())).to_degrees();
        let lon = (lon + 180.0).rem_euclid(360.0) - 180.0;
        let alt = self.alt + d.z;
        let ok = lat.is_finite() && lon.is_finite() && alt.is_finite() && lat.abs() <= 90.0;
        ok.then_some((lat, lon, alt))
    }
}

impl Telemetry {
    /// What the vehicle-control core needs of it at simulated time `now`.
    pub fn observation(&self, now: f64) -> Observation {
        Observation {
            position_rate_hz: self.position_rate.rate(now),
            state: self.state,
            at: self.at,
            heading: self.yaw,
            armed: self.armed,
            custom_mode: self.custom_mode,
            identity: self.identity,
        }
    }

    /// Stores a checked report received at simulated time `now`.
    pub fn apply(&mut self, report: &Report, now: f64) {
        match *report {
            Report::Position(state) => {
                self.state = state;
                self.at = Some(now);
                self.position_rate.sample(now);
            }
            Report::Global { lat, lon, alt } => {
                if self.at.is_some() {
                    self.global = Some(GlobalAnchor {
                        lat,
                        lon,
                        alt,
                        local: self.state.pos,
                    });
                }
            }
            Report::Attitude { roll, yaw } => {
                self.roll = roll;
                self.yaw = yaw;
                self.attitude_at = Some(now);
            }
            Report::Heartbeat {
                armed,
                custom_mode,
                mav_type,
                autopilot,
            } => {
                self.armed = armed;
                self.custom_mode = custom_mode;
                self.identity = Some(Identity {
                    autopilot,
                    mav_type,
                });
                self.heartbeat_at = Some(now);
            }
        }
    }

    /// What a journal should hear about `report` arriving on top of this telemetry: the
    /// first heartbeat (who the autopilot is, as `choice` reads it, and whether skylane will
    /// fly it), an arm or disarm, a mode change in the stack's own names (leaving its control
    /// mode is an override). `None` for everything else.
    pub fn news(&self, report: &Report, choice: AutopilotChoice) -> Option<String> {
        let Report::Heartbeat {
            armed,
            custom_mode,
            mav_type,
            autopilot,
        } = *report
        else {
            return None;
        };
        let id = self.sysid;
        let flyable = dialect::detect(
            choice,
            Identity {
                autopilot,
                mav_type,
            },
        );
        let d = dialect::detect(
            choice,
            Identity {
                autopilot,
                mav_type,
            },
        )
        .ok();
        let name = |mode: u32| d.map_or("-", |d| d.mode_name(mode));
        if self.heartbeat_at.is_none() {
            let who = match (&flyable, d) {
                (Ok(d), _) => d.name().to_string(),
                (Err(why), Some(d)) => {
                    format!("{}, which skylane will not engage: {why}", d.name())
                }
                (Err(why), None) => format!("which skylane will not engage: {why}"),
            };
            return Some(format!(
                "autopilot heard: system {id}, {mav_type:?}, {autopilot:?}: {who}; mode {}{}",
                name(custom_mode),
                if armed { ", armed" } else { "" }
            ));
        }
        if custom_mode != self.custom_mode {
            let left_control = d.is_some_and(|d| d.in_control(self.custom_mode));
            let why = if left_control {
                " (an override: the pilot, a failsafe or a ground station)"
            } else {
                ""
            };
            return Some(format!(
                "system {id}: mode {} -> {}{why}",
                name(self.custom_mode),
                name(custom_mode)
            ));
        }
        if armed != self.armed {
            return Some(format!(
                "system {id} {}",
                if armed { "armed" } else { "disarmed" }
            ));
        }
        None
    }

    /// Telemetry no older than `max_age` simulated seconds at `now`.
    pub fn fresh(&self, now: f64, max_age: f64) -> bool {
        self.at.is_some_and(|at| now - at <= max_age)
    }
}

/// Every vehicle of the fleet, in `surveil.fleet` order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FleetTelemetry {
    len: usize,
    slots: [Telemetry; MAX_FLEET],
}

impl FleetTelemetry {
    /// Empty slots for the system ids of `fleet` (at most [`MAX_FLEET`]; more are ignored).
    pub fn new(fleet: &[u8]) -> Self {
        let mut slots = [Telemetry::default(); MAX_FLEET];
        let len = fleet.len().min(MAX_FLEET);
        for (s, &id) in slots.iter_mut().zip(&fleet[..len]) {
            s.sysid = id;
        }
        FleetTelemetry { len, slots }
    }

    /// The vehicles, in fleet order.
    pub fn vehicles(&self) -> &[Telemetry] {
        &self.slots[..self.len]
    }

    /// The fleet index of system id `sysid`.
    pub fn index_of(&self, sysid: u8) -> Option<usize> {
        self.vehicles().iter().position(|v| v.sysid == sysid)
    }

    /// Vehicle `i` to update (`None` outside the fleet).
    pub fn get_mut(&mut self, i: usize) -> Option<&mut Telemetry> {
        self.slots[..self.len].get_mut(i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::ardupilotmega::{MavAutopilot, MavType};
    use skylane_model::px4;

    const AUTO: AutopilotChoice = AutopilotChoice::Auto;

    #[test]
    fn the_journal_hears_the_first_heartbeat_mode_changes_and_arming() {
        let hb = |armed, custom_mode| Report::Heartbeat {
            armed,
            custom_mode,
            mav_type: MavType::MAV_TYPE_QUADROTOR,
            autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
        };
        let mut t = Telemetry {
            sysid: 1,
            ..Telemetry::default()
        };
        let first = t.news(&hb(false, px4::HOLD), AUTO).unwrap();
        assert!(
            first.contains("autopilot heard: system 1") && first.contains("PX4"),
            "{first}"
        );
        t.apply(&hb(false, px4::HOLD), 1.0);
        assert_eq!(t.news(&hb(false, px4::HOLD), AUTO), None, "nothing new");
        assert_eq!(
            t.news(&hb(true, px4::HOLD), AUTO).unwrap(),
            "system 1 armed"
        );
        t.apply(&hb(true, px4::OFFBOARD), 2.0);
        let left = t.news(&hb(true, px4::HOLD), AUTO).unwrap();
        assert!(
            left.contains("OFFBOARD -> HOLD") && left.contains("override"),
            "{left}"
        );
    }

    #[test]
    fn ardupilot_modes_are_named_from_its_own_table() {
        let hb = |custom_mode, autopilot| Report::Heartbeat {
            armed: false,
            custom_mode,
            mav_type: MavType::MAV_TYPE_QUADROTOR,
            autopilot,
        };
        let ap = MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA;
        let mut t = Telemetry::default();
        let first = t.news(&hb(5, ap), AUTO).unwrap();
        assert!(first.contains("ArduCopter; mode LOITER"), "{first}");
        t.apply(&hb(4, ap), 1.0);
        let rtl = t.news(&hb(6, ap), AUTO).unwrap();
        assert!(
            rtl.contains("GUIDED -> RTL") && rtl.contains("override"),
            "{rtl}"
        );
        let generic = MavAutopilot::MAV_AUTOPILOT_GENERIC;
        let unknown = Telemetry::default().news(&hb(0, generic), AUTO).unwrap();
        assert!(
            unknown.contains("will not engage: autopilot 0"),
            "{unknown}"
        );
        let forced = Telemetry::default().news(&hb(4, generic), AutopilotChoice::Ardupilot);
        assert!(forced.unwrap().contains("ArduCopter; mode GUIDED"));
    }

    #[test]
    fn fleet_slots_follow_the_fleet_order() {
        let mut f = FleetTelemetry::new(&[7, 3]);
        assert_eq!(f.vehicles().len(), 2);
        assert_eq!(
            (f.index_of(3), f.index_of(7), f.index_of(1)),
            (Some(1), Some(0), None)
        );
        f.get_mut(1).unwrap().armed = true;
        assert!(f.vehicles()[1].armed && !f.vehicles()[0].armed);
        assert!(f.get_mut(2).is_none());
    }

    #[test]
    fn a_global_fix_anchors_the_local_frame_on_the_earth() {
        let mut t = Telemetry::default();
        let global = Report::Global {
            lat: 47.0,
            lon: 8.0,
            alt: 500.0,
        };
        t.apply(&global, 0.0);
        assert!(t.global.is_none(), "no local position to pair it with yet");
        let here = State {
            pos: Vec3::new(10.0, 20.0, 30.0),
            vel: Vec3::zeros(),
        };
        t.apply(&Report::Position(here), 0.1);
        t.apply(&global, 0.1);
        let a = t.global.unwrap();
        let (lat, lon, alt) = a
            .to_global(&Vec3::new(10.0 + 1000.0, 20.0 + 1000.0, 40.0))
            .unwrap();
        // 1 km north is 1/111.19 of a degree; east, divided by cos 47°.
        assert!((lat - 47.0 - 1000.0 / 111_194.9).abs() < 1e-6, "{lat}");
        let east = 1000.0 / (111_194.9 * 47.0_f64.to_radians().cos());
        assert!((lon - 8.0 - east).abs() < 1e-6, "{lon}");
        assert!((alt - 510.0).abs() < 1e-9);
        assert_eq!(a.to_global(&Vec3::new(f64::NAN, 0.0, 0.0)), None);
        let east_edge = GlobalAnchor { lon: 179.9999, ..a };
        let (_, lon, _) = east_edge.to_global(&Vec3::new(10.0, 1000.0, 0.0)).unwrap();
        assert!(lon < -179.98, "wraps: {lon}");
    }
}
