//! What the SITL is started with ([`SitlConfig`]) and its one validation step: every rule on
//! the config lives in [`SitlConfig::validate`], which the run loop (`run`) calls first, so the
//! library refuses a bad config with an error naming the field instead of panicking. The
//! binary only turns arguments into a config.
//!
//! May import the modules the config names (`air`, `codec`, `earth`, `faults`, `fence`, `fixed_wing`,
//! `mission`, `params`, `stack`, `telemetry`); never `core` or `run`, which read it.

use mavlink::dialects::common::MavVtolState;
use skylane_model::geo::origin::check_origin;
use std::path::PathBuf;

use skylane_model::fixed_wing::FwLimits;
use skylane_model::geometry::{BoxIndex, Vec3};
use skylane_model::show::{num, point};
use skylane_model::sim_clock::SimClock;
use skylane_model::vehicle::Profile;
use skylane_model::world::World;

use crate::air::AirConfig;
use crate::earth::Earth;
use crate::faults::FaultConfig;
use crate::fence::{Fence, FenceItem};
use crate::fixed_wing::FwStart;
use crate::mission::Plan;
use crate::params::Params;
use crate::stack::Stack;
use crate::telemetry::Home;

/// Largest `faults.latency`, seconds.
pub const MAX_LATENCY_S: f64 = 10.0;
/// Largest start coordinate magnitude, metres.
pub const MAX_START_M: f64 = 1e6;
/// Largest fixed-wing start heading magnitude, degrees (ten turns either way).
pub const MAX_HEADING_DEG: f64 = 3600.0;

/// The vehicle model every vehicle of a run flies.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum VehicleModel {
    /// The double integrator with [`SitlConfig::profile`]'s limits (disarmed at the start).
    #[default]
    DoubleIntegrator,
    /// The fixed-wing at constant altitude ([`crate::fixed_wing`]), armed and loitering at
    /// the start with this heading and speed.
    FixedWing(FwStart),
}

/// Everything the SITL is started with.
#[derive(Debug, Clone)]
pub struct SitlConfig {
    /// Link URLs (`udpin:`, `udpout:`, `tcpin:`, `tcpout:` HOST:PORT; `serial:PATH:BAUD`).
    pub links: Vec<String>,
    /// World (raw buildings judge collisions); `None` = empty sky.
    pub world: Option<World>,
    /// Start position of each vehicle (z up); vehicle i gets system id `first_sysid + i`.
    pub starts: Vec<Vec3>,
    /// System id of the first vehicle (1 by default; `first_sysid + starts.len() - 1` must
    /// fit in a u8).
    pub first_sysid: u8,
    /// Limits of the double integrator.
    pub profile: Profile,
    /// Vehicle model.
    pub model: VehicleModel,
    /// Simulated seconds per wall-clock second.
    pub time_scale: f64,
    /// Lockstep with a companion in this process (`skylane demo`): the SITL publishes its
    /// simulated time on this clock, which the companion reads, and waits (a bounded time)
    /// for the companion's late setpoints instead of flying on without them ([`crate::pace`]).
    pub lockstep: Option<SimClock>,
    /// Link faults.
    pub faults: FaultConfig,
    /// The weather, the airframe's response and the estimator's error (still air, an ideal
    /// airframe and exact telemetry by default; the double integrator only, so far).
    pub air: AirConfig,
    /// Seed of the faults.
    pub seed: u64,
    /// Ground-truth CSV.
    pub record: Option<PathBuf>,
    /// Where the world's origin is on the Earth (`--origin`).
    pub home: Home,
    /// The autopilot's EKF origin (`None`: the world's: the world is its local frame).
    pub ekf_origin: Option<Home>,
    /// Simulated second the EKF origin is set (0: from the start).
    pub ekf_origin_after: f64,
    /// No GPS (`--no-gps`: motion capture, optical flow): local positions only, never a
    /// GPS_GLOBAL_ORIGIN nor HOME_POSITION; GLOBAL_POSITION_INT as the stack sends it
    /// without a fix ([`crate::stack::Personality::without_gps`]).
    pub no_gps: bool,
    /// Stop after this many simulated seconds.
    pub duration: Option<f64>,
    /// The PX4 MAVLink instance mode: which telemetry rates it starts with.
    pub link_mode: LinkMode,
    /// The flight stack the vehicles behave as (ArduPilot: multicopters only).
    pub autopilot: Stack,
    /// The geofence every vehicle holds at the start (`--fence`), in the mission encoding;
    /// empty: none (a GCS may upload one).
    pub fence: Vec<FenceItem>,
    /// The mission every vehicle holds at the start (`--mission`), by MISSION_ITEM_INT's
    /// numbers; empty: none (a GCS may upload one).
    pub mission: Vec<crate::codec::RawMissionItem>,
    /// Parameters set at the start (`--param NAME=VALUE`), over the stack's defaults.
    pub params: Vec<(String, f32)>,
    /// A PX4 VTOL held in this `vtol_state` (`None`: not a VTOL; PX4 and the double
    /// integrator only).
    pub vtol: Option<MavVtolState>,
}

/// The mode of PX4's MAVLink instance (`MAV_n_MODE`), which sets its default stream rates
/// (`Mavlink::configure_streams_to_default`): Onboard sends LOCAL_POSITION_NED at a companion's
/// rate (50 Hz here), Normal at 1 Hz until a SET_MESSAGE_INTERVAL asks for more.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum LinkMode {
    /// Companion-computer rates.
    #[default]
    Onboard,
    /// A ground station's: LOCAL_POSITION_NED at 1 Hz.
    Normal,
}

impl SitlConfig {
    /// A quiet SITL on `links` with one double integrator per start: empty sky, real time, no
    /// faults, seed 1, no record, home at PX4 SITL's default (Zurich), no time limit.
    pub fn new(links: Vec<String>, starts: Vec<Vec3>, profile: Profile) -> Self {
        SitlConfig {
            links,
            world: None,
            starts,
            first_sysid: 1,
            profile,
            model: VehicleModel::DoubleIntegrator,
            time_scale: 1.0,
            lockstep: None,
            faults: FaultConfig::default(),
            air: AirConfig::default(),
            seed: 1,
            record: None,
            home: Home {
                lat: 47.397742,
                lon: 8.545594,
                alt: 488.0,
            },
            ekf_origin: None,
            ekf_origin_after: 0.0,
            no_gps: false,
            duration: None,
            link_mode: LinkMode::Onboard,
            autopilot: Stack::Px4,
            fence: Vec::new(),
            mission: Vec::new(),
            params: Vec::new(),
            vtol: None,
        }
    }
}

/// A config rule that does not hold: the field (`time_scale`, `starts[1]`, `faults.loss`) and
/// what is wrong with it; shown as one lowercase line, `time_scale 0 must be in 1..=50`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field} {problem}")]
pub struct SitlConfigError {
    /// The field, as a path into [`SitlConfig`].
    pub field: String,
    /// What is wrong with it, starting with its value.
    pub problem: String,
}

/// A place on the Earth a local frame can be drawn around: the model's one origin rule
/// ([`check_origin`]: |latitude| at most 85 degrees, |longitude| at most 180, altitude within
/// 10 km of sea level), the same as the world file's and `import-geojson`'s.
fn check_place(field: &str, h: Home) -> Result<(), SitlConfigError> {
    check_origin(h.lat, h.lon, h.alt)
        .or_else(|p| refuse(format!("{field}.{}", p.key()), p.to_string()))
}

fn refuse(field: impl Into<String>, problem: String) -> Result<(), SitlConfigError> {
    Err(SitlConfigError {
        field: field.into(),
        problem,
    })
}

impl SitlConfig {
    /// Checks every rule the run relies on; the first that does not hold is the error.
    ///
    /// - `time_scale` in [`skylane_model::TIME_SCALES`]; `duration`, when given, finite and above 0;
    /// - `starts` not empty, each finite, within [`MAX_START_M`] and at or above the ground
    ///   (above it for a fixed-wing, which flies at its start height), and outside every
    ///   building of `world`;
    /// - `first_sysid` not 0 (broadcast) and `first_sysid + starts.len() - 1` at most 255;
    /// - `profile` valid ([`Profile::validate`]);
    /// - a fixed-wing start: heading finite within [`MAX_HEADING_DEG`], speed within
    ///   [`FwLimits`];
    /// - `faults`: probabilities in [0, 1], latency in [0, [`MAX_LATENCY_S`]] s;
    /// - `air` in its ranges ([`AirConfig::check`]), and no drag for a fixed-wing (it holds
    ///   its airspeed: refused, not ignored);
    /// - `home` and `ekf_origin` a latitude in [-85, 85], a longitude in [-180, 180] and a
    ///   finite altitude; `ekf_origin_after` finite, 0 or more;
    /// - `fence` a fence [`Fence::new`] accepts on the world around `home`;
    /// - `vtol` only on PX4's double integrator;
    /// - `params` held by the stack, each within its firmware range
    ///   ([`crate::params::firmware_range`]).
    pub fn validate(&self) -> Result<(), SitlConfigError> {
        if let Err(e) = skylane_model::check_time_scale(self.time_scale) {
            refuse("time_scale", e.to_string())?;
        }
        if let Some(d) = self.duration {
            if !(d.is_finite() && d > 0.0) {
                refuse(
                    "duration",
                    format!("{} must be a finite number of seconds above 0", num(d)),
                )?;
            }
        }
        self.validate_starts()?;
        let n = self.starts.len();
        if self.first_sysid == 0 {
            refuse(
                "first_sysid",
                "0 is the broadcast id; it must be in 1..=255".into(),
            )?;
        }
        if usize::from(self.first_sysid) + n - 1 > usize::from(u8::MAX) {
            refuse(
                "first_sysid",
                format!(
                    "{} with {n} vehicles would need system ids above 255",
                    self.first_sysid
                ),
            )?;
        }
        if let Err(e) = self.profile.validate() {
            refuse("profile", format!("is invalid: {e}"))?;
        }
        if let VehicleModel::FixedWing(fw) = self.model {
            let deg = fw.heading.to_degrees();
            if !(deg.is_finite() && deg.abs() <= MAX_HEADING_DEG) {
                refuse(
                    "model.heading",
                    format!(
                        "{} deg must be a finite number of degrees within ±{MAX_HEADING_DEG}",
                        num(deg)
                    ),
                )?;
            }
            let lim = FwLimits::default();
            if !(lim.v_min..=lim.v_max).contains(&fw.speed) {
                refuse(
                    "model.speed",
                    format!(
                        "{} must be in {}..={} m/s for the fixed-wing",
                        num(fw.speed),
                        lim.v_min,
                        lim.v_max
                    ),
                )?;
            }
        }
        let vtol_ok = self.autopilot == Stack::Px4 && self.model == VehicleModel::DoubleIntegrator;
        if self
            .vtol
            .is_some_and(|s| s == MavVtolState::MAV_VTOL_STATE_UNDEFINED || !vtol_ok)
        {
            refuse(
                "vtol",
                "is a PX4 VTOL's state (mc, fw, to-fw, to-mc) on the double integrator".into(),
            )?;
        }
        self.validate_faults()?;
        self.validate_air()?;
        check_place("home", self.home)?;
        if let Some(o) = self.ekf_origin {
            check_place("ekf_origin", o)?;
        }
        let after = self.ekf_origin_after;
        if !(after.is_finite() && after >= 0.0) {
            refuse(
                "ekf_origin_after",
                format!(
                    "{} must be a finite number of seconds, 0 or more",
                    num(after)
                ),
            )?;
        }
        let plane = self.autopilot.personality().plane();
        let earth = Earth::new(self.home, self.ekf_origin, plane, after);
        if let Err(e) = Fence::new(self.fence.clone(), &earth) {
            refuse("fence", format!("item {}: {}", e.seq, e.why))?;
        }
        if let Some(why) = crate::fence::refused_by(&self.fence, self.autopilot) {
            refuse("fence", why)?;
        }
        if let Err((seq, result)) = Plan::with_items(self.autopilot, self.mission.clone()) {
            let why = format!("item {seq}: {result:?}, as the autopilot refuses it at upload");
            refuse("mission", why)?;
        }
        self.start_params().map(|_| ())
    }

    /// The parameters the vehicles start with: the stack's defaults and `params`.
    pub fn start_params(&self) -> Result<Params, SitlConfigError> {
        let plane = matches!(self.model, VehicleModel::FixedWing(_));
        let mut p = Params::new(self.autopilot, plane);
        for (name, value) in &self.params {
            if let Err(why) = p.set_checked(name, *value) {
                refuse("params", why.to_string())?;
            }
        }
        Ok(p)
    }

    /// The fence the vehicles start with (empty if [`SitlConfig::validate`] would refuse it).
    pub fn start_fence(&self) -> Fence {
        Fence::new(self.fence.clone(), &self.earth()).unwrap_or_default()
    }

    /// Where the world and the autopilot's frame are on the Earth (without GPS: no global
    /// origin at all).
    pub fn earth(&self) -> Earth {
        let plane = self.autopilot.personality().plane();
        let e = Earth::new(self.home, self.ekf_origin, plane, self.ekf_origin_after);
        if self.no_gps { e.without_gps() } else { e }
    }

    /// The mission the vehicles start with (empty if [`SitlConfig::validate`] would refuse it).
    pub fn start_plan(&self) -> Plan {
        Plan::with_items(self.autopilot, self.mission.clone())
            .unwrap_or_else(|_| Plan::new(self.autopilot))
    }

    /// The world's raw buildings (none without a world) in a spatial index: what the collision
    /// judge and the start check look up, one grid cell a point, never a scan of every box.
    pub fn building_index(&self) -> BoxIndex {
        BoxIndex::new(
            self.world
                .as_ref()
                .map(|w| w.obstacles.iter().map(|o| o.bounds).collect())
                .unwrap_or_default(),
        )
    }

    fn validate_starts(&self) -> Result<(), SitlConfigError> {
        if self.starts.is_empty() {
            refuse(
                "starts",
                "is empty; it needs one position per vehicle".into(),
            )?;
        }
        let fixed_wing = matches!(self.model, VehicleModel::FixedWing(_));
        // Indexed once: up to 255 starts in a 32,000-building city, one grid cell each.
        let buildings = self.building_index();
        for (i, s) in self.starts.iter().enumerate() {
            let xyz = point(s);
            if !s.iter().all(|c| c.is_finite() && c.abs() <= MAX_START_M) || s.z < 0.0 {
                refuse(
                    format!("starts[{i}]"),
                    format!(
                        "{xyz} must be finite, within {MAX_START_M} m and at or above the \
                         ground (z >= 0)"
                    ),
                )?;
            }
            if fixed_wing && s.z <= 0.0 {
                refuse(
                    format!("starts[{i}]"),
                    format!(
                        "{xyz}: a fixed-wing flies at its start height, which must be above \
                         the ground (z > 0)"
                    ),
                )?;
            }
            let inside = self.world.as_ref().and_then(|w| {
                let i = buildings.box_containing(s)?;
                Some(w.label(i))
            });
            if let Some(building) = inside {
                refuse(
                    format!("starts[{i}]"),
                    format!(
                        "{} is inside {building} of the world; start outside it",
                        point(s)
                    ),
                )?;
            }
        }
        Ok(())
    }

    fn validate_faults(&self) -> Result<(), SitlConfigError> {
        let f = self.faults;
        for (name, p) in [
            ("loss", f.loss),
            ("duplicate", f.duplicate),
            ("reorder", f.reorder),
        ] {
            if !(0.0..=1.0).contains(&p) {
                refuse(
                    format!("faults.{name}"),
                    format!("{} must be a probability in [0, 1]", num(p)),
                )?;
            }
        }
        if !(f.latency.is_finite() && (0.0..=MAX_LATENCY_S).contains(&f.latency)) {
            refuse(
                "faults.latency",
                format!("{} s must be in [0, {MAX_LATENCY_S}] s", num(f.latency)),
            )?;
        }
        Ok(())
    }

    fn validate_air(&self) -> Result<(), SitlConfigError> {
        if let Err(e) = self.air.check() {
            refuse(format!("air.{}", e.field), e.problem)?;
        }
        if self.air.drag > 0.0 && matches!(self.model, VehicleModel::FixedWing(_)) {
            refuse(
                "air.drag",
                "is for the double integrator: a fixed-wing holds its airspeed".into(),
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;
