//! What the router hears from a vehicle ([`Telemetry`]: LOCAL_POSITION_NED, ATTITUDE,
//! HEARTBEAT, EXTENDED_SYS_STATE's `vtol_state` and `landed_state`, GPS_GLOBAL_ORIGIN and
//! HOME_POSITION, with the simulated time each arrived) and
//! the fleet's telemetry, one slot per `surveil.fleet` entry. A goto mission's vehicle is one
//! [`Telemetry`]. Positions are kept in world coordinates ([`Anchor`]): with a world origin,
//! none counts as heard until the EKF origin is known. Fixed-size, so the fast loop copies
//! them out of their `watch` without allocating.

use mavlink::dialects::ardupilotmega::{MavAutopilot, MavLandedState};
use skylane_model::geo::{GeoPoint, Plane};

use crate::config::MAX_FLEET;
use crate::control::dialect::Stack;
use crate::control::vtol::VTOL_STATE_MAX_AGE_S;
use crate::control::{
    ATTITUDE_MAX_AGE_S, Attitude, LANDED_STATE_MAX_AGE_S, SIGMA_MAX_AGE_S, WIND_MAX_AGE_S,
};
use crate::control::{AutopilotChoice, Identity, Observation, RateMeter, VtolState, dialect};
use crate::daemon::anchor::{Anchor, Anchored};
use crate::daemon::router::Report;
use crate::geometry::Vec3;
use crate::vehicle::State;

/// The newest telemetry of one vehicle.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Telemetry {
    /// Its system id.
    pub sysid: u8,
    /// Position and velocity in world coordinates, z up (from LOCAL_POSITION_NED, checked,
    /// through the anchor).
    pub state: State,
    /// When that position arrived, simulated seconds on the daemon's clock (`None`: never, or
    /// not anchored yet).
    pub at: Option<f64>,
    /// The newest LOCAL_POSITION_NED as sent, z up (the autopilot's local frame).
    pub local: State,
    /// When it arrived (`None`: never).
    pub local_at: Option<f64>,
    /// The world on the autopilot's local frame.
    pub anchor: Anchor,
    /// HOME_POSITION's position on the Earth (`None`: not heard).
    pub home: Option<GeoPoint>,
    /// LOCAL_POSITION_NED's rate.
    pub position_rate: RateMeter,
    /// The newest ATTITUDE (level, heading north, until one comes); its yaw is the heading.
    pub attitude: Attitude,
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
    /// The newest EXTENDED_SYS_STATE `vtol_state` (`None`: UNDEFINED, or never heard).
    pub vtol_state: Option<VtolState>,
    /// When it arrived, simulated seconds (`None`: never).
    pub vtol_at: Option<f64>,
    /// The newest EXTENDED_SYS_STATE `landed_state` as on the ground (true) or not, and when
    /// it arrived (`None`: UNDEFINED, or never heard).
    pub on_ground: Option<(bool, f64)>,
    /// The stack `mavlink.autopilot` forces (with its projection), or `Auto`.
    pub choice: AutopilotChoice,
    /// The autopilot's newest wind estimate (the air's velocity, m/s, z up) and when it
    /// arrived, simulated seconds (`None`: never).
    pub wind: Option<(Vec3, f64)>,
    /// ODOMETRY's newest `reset_counter` (`None`: never heard; PX4 sends it).
    pub resets: Option<u8>,
    /// ODOMETRY's newest horizontal standard deviation of the position, metres, and when it
    /// arrived (`None`: never, or not given).
    pub position_sigma: Option<(f64, f64)>,
    /// ArduPilot's newest EKF_STATUS_REPORT: whether its EKF has a horizontal position, and
    /// when it arrived (`None`: never).
    pub ekf_position: Option<(bool, f64)>,
    /// When the newest estimator report (ODOMETRY or EKF_STATUS_REPORT, whatever it said)
    /// arrived, simulated seconds (`None`: never).
    pub estimator_at: Option<f64>,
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
    /// No telemetry yet for system `sysid`, in a world drawn around `origin`.
    pub fn new(sysid: u8, origin: Option<GeoPoint>) -> Self {
        Telemetry {
            sysid,
            anchor: Anchor::new(origin),
            ..Telemetry::default()
        }
    }

    /// The same, with the stack `choice` forces (`mavlink.autopilot`): its projection too, from
    /// the start.
    pub fn forced(self, choice: AutopilotChoice) -> Self {
        Telemetry { choice, ..self }
    }

    /// The plane projection of this vehicle's stack: the forced stack's, else the heartbeat's
    /// (PX4's until a heartbeat says ArduPilot).
    pub fn plane(&self) -> Plane {
        let heard = self
            .identity
            .map_or(MavAutopilot::MAV_AUTOPILOT_PX4, |id| id.autopilot);
        match dialect::stack_of(self.choice, heard) {
            Some(Stack::ArduPilot) => Plane::ArduPilot,
            Some(Stack::Px4) | None => Plane::Px4,
        }
    }

    /// The local point (for the autopilot) of world point `p`; `None` while not anchored.
    pub fn to_local(&self, p: &Vec3) -> Option<Vec3> {
        self.anchor.to_local(p)
    }

    /// The world state of the newest local position, if anchored.
    fn derive_state(&mut self) {
        if let (Some(at), Some(pos)) = (self.local_at, self.anchor.to_world(&self.local.pos)) {
            self.state = State {
                pos,
                vel: self.local.vel,
            };
            self.at = Some(at);
        }
    }

    /// What the vehicle-control core needs of it at simulated time `now`.
    pub fn observation(&self, now: f64) -> Observation {
        Observation {
            position_rate_hz: self.position_rate.rate(now),
            state: self.state,
            at: self.at,
            heading: self.attitude.yaw,
            armed: self.armed,
            custom_mode: self.custom_mode,
            identity: self.identity,
            home_z: self
                .home
                .and_then(|h| self.anchor.global_to_world(&h))
                .map(|p| p.z),
            vtol_state: self.vtol_state.filter(|_| {
                self.vtol_at
                    .is_some_and(|at| now - at <= VTOL_STATE_MAX_AGE_S)
            }),
            wind: fresh(self.wind, now, WIND_MAX_AGE_S),
            resets: self.resets,
            position_sigma: fresh(self.position_sigma, now, SIGMA_MAX_AGE_S),
            position_lost: fresh(self.ekf_position, now, SIGMA_MAX_AGE_S).map(|has| !has),
            estimator_report: self
                .estimator_at
                .is_some_and(|at| now - at <= SIGMA_MAX_AGE_S),
            on_ground: fresh(self.on_ground, now, LANDED_STATE_MAX_AGE_S),
            attitude: self
                .attitude_at
                .filter(|at| now - at <= ATTITUDE_MAX_AGE_S)
                .map(|_| self.attitude),
        }
    }

    /// Stores a checked report received at simulated time `now`.
    pub fn apply(&mut self, report: &Report, now: f64) {
        match *report {
            Report::Position(local) => {
                self.local = local;
                self.local_at = Some(now);
                self.position_rate.sample(now);
                self.derive_state();
            }
            Report::Origin(origin) => {
                let plane = self.plane();
                if self
                    .anchor
                    .set_origin(origin, plane)
                    .is_some_and(|a| a != Anchored::Same)
                {
                    self.derive_state();
                }
            }
            Report::Home(home) => self.home = Some(home),
            Report::Extended { vtol, landed } => {
                self.vtol_state = VtolState::from_mav(vtol);
                self.vtol_at = Some(now);
                self.on_ground = on_ground(landed).map(|g| (g, now));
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
            Report::Wind(w) => self.wind = Some((w, now)),
            Report::EkfStatus {
                horizontal_position,
            } => {
                self.ekf_position = Some((horizontal_position, now));
                self.estimator_at = Some(now);
            }
            Report::Odometry {
                resets,
                horizontal_sigma,
            } => {
                self.resets = Some(resets);
                self.estimator_at = Some(now);
                self.position_sigma = horizontal_sigma.map(|s| (s, now));
            }
            Report::Attitude(a) => {
                self.attitude = a;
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
                let plane = self.plane();
                self.identity = Some(Identity {
                    autopilot,
                    mav_type,
                });
                self.heartbeat_at = Some(now);
                // An origin heard before the first heartbeat was projected as PX4's.
                if let Some(o) = self.anchor.ekf_origin().filter(|_| plane != self.plane()) {
                    let _ = self.anchor.set_origin(o, self.plane());
                    self.derive_state();
                }
            }
        }
    }

    /// What a journal should hear about `report` arriving on top of this telemetry: the
    /// first heartbeat (who the autopilot is, as `choice` reads it, and whether skylane will
    /// fly it), an arm or disarm, a mode change in the stack's own names (leaving its control
    /// mode is an override). `None` for everything else.
    pub fn news(&self, report: &Report, choice: AutopilotChoice) -> Option<String> {
        if let Report::Origin(o) = *report {
            return self.origin_news(o);
        }
        if let Report::Extended { vtol: s, .. } = *report {
            let (was, now) = (self.vtol_state, VtolState::from_mav(s));
            let name = |s: Option<VtolState>| s.map_or("UNDEFINED", VtolState::name);
            let id = self.sysid;
            return match (self.vtol_at, now) {
                // A vehicle that is not a VTOL says UNDEFINED: nothing to tell.
                (None, None) => None,
                (None, Some(s)) => Some(format!("system {id}: VTOL state {}", s.name())),
                _ if was == now => None,
                _ => Some(format!(
                    "system {id}: VTOL state {} -> {}",
                    name(was),
                    name(now)
                )),
            };
        }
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
        let name = |mode: u32| d.map_or_else(|| format!("{mode}"), |d| d.mode_label(mode));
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

    /// The journal's line on an EKF origin: the first (with where the world origin is in the
    /// local frame, the offset to check against the map), or a reset.
    fn origin_news(&self, o: GeoPoint) -> Option<String> {
        let mut a = self.anchor;
        let id = self.sysid;
        let at = format!("{:.7}, {:.7}, {:.1} m AMSL", o.lat, o.lon, o.alt);
        match a.set_origin(o, self.plane())? {
            Anchored::Same => None,
            Anchored::First(Some(w)) => Some(format!(
                "system {id}: EKF origin {at}; the world origin is {:.1} m north, {:.1} m east, \
                 {:.1} m up of it ({:.1} m away): world anchored",
                w.x,
                w.y,
                w.z,
                w.norm()
            )),
            Anchored::First(None) => Some(format!(
                "system {id}: EKF origin {at}; the world has no origin: flown as the local frame"
            )),
            Anchored::Moved(d) => Some(format!(
                "system {id}: EKF origin reset to {at}: the world moved {d:.1} m in the local \
                 frame; re-anchored, planning again"
            )),
        }
    }

    /// Telemetry no older than `max_age` simulated seconds at `now`.
    pub fn fresh(&self, now: f64, max_age: f64) -> bool {
        self.at.is_some_and(|at| now - at <= max_age)
    }
}

/// A value stamped with the simulated time it arrived, if no older than `max_age` at `now`.
fn fresh<T>(stamped: Option<(T, f64)>, now: f64, max_age: f64) -> Option<T> {
    stamped
        .filter(|(_, at)| now - at <= max_age)
        .map(|(v, _)| v)
}

/// `landed_state` as on the ground or not (`None`: UNDEFINED). TAKEOFF and LANDING are in the
/// air, as QGroundControl reads them (`Vehicle::_handleExtendedSysState`).
fn on_ground(landed: MavLandedState) -> Option<bool> {
    match landed {
        MavLandedState::MAV_LANDED_STATE_ON_GROUND => Some(true),
        MavLandedState::MAV_LANDED_STATE_IN_AIR
        | MavLandedState::MAV_LANDED_STATE_TAKEOFF
        | MavLandedState::MAV_LANDED_STATE_LANDING => Some(false),
        _ => None,
    }
}

/// Every vehicle of the fleet, in `surveil.fleet` order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FleetTelemetry {
    len: usize,
    slots: [Telemetry; MAX_FLEET],
}

impl FleetTelemetry {
    /// The same, every vehicle with the stack `choice` forces ([`Telemetry::forced`]).
    pub fn forced(mut self, choice: AutopilotChoice) -> Self {
        for s in &mut self.slots {
            s.choice = choice;
        }
        self
    }

    /// Empty slots for the system ids of `fleet` (at most [`MAX_FLEET`]; more are ignored), in
    /// a world drawn around `origin`.
    pub fn new(fleet: &[u8], origin: Option<GeoPoint>) -> Self {
        let mut slots = [Telemetry::default(); MAX_FLEET];
        let len = fleet.len().min(MAX_FLEET);
        for (s, &id) in slots.iter_mut().zip(&fleet[..len]) {
            *s = Telemetry::new(id, origin);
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
#[path = "telemetry_tests.rs"]
mod tests;
