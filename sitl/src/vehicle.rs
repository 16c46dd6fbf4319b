//! One simulated vehicle: the double integrator or the fixed-wing ([`crate::fixed_wing`])
//! stepped at the internal rate, flying by the [`Rules`] its stack's personality gives it:
//! an offboard stream that falls back to hold when lost (PX4, the default), or a GUIDED mode
//! (ArduCopter: setpoints do nothing while landed, `MAV_CMD_NAV_TAKEOFF` climbs, a setpoint
//! ends the take-off, a timeout stops it in the mode, an auto-disarm delay), and the stack's
//! LAND ([`Mode::Land`]: down where it is at the stack's land speeds, [`Landing`], setpoints
//! ignored, disarmed once landed). The vehicle owns these mechanisms; the personality owns the
//! choice and the numbers. Also the collision judge
//! against the raw buildings and the ground. Disarmed, a double integrator stays where it is
//! (the model is an autopilot-held point, no gravity); a fixed-wing starts armed and flying,
//! and one disarmed in the air (only a forced disarm can) falls: a ground collision below it.
//!
//! The double integrator flies in [`Air`] (still by default): its controllers (the setpoint
//! laws, hold, land, take-off) act on the estimate ([`SimVehicle::sensed`]), which is also
//! what the telemetry reports; the physics and the collision judge use the true state.
//!
//! May import: `air`, `fixed_wing`, `setpoint`. Never the personalities (`stack`), which build on
//! it, nor the core.

use skylane_model::geometry::{BoxIndex, Vec3};
use skylane_model::vehicle::{Profile, State};

use crate::air::{Air, AirConfig};
use crate::fixed_wing::{FixedWing, FwStart};
pub use crate::setpoint::Setpoint;
pub use landing::Landing;

mod landing;

/// PX4's offboard loss timeout `COM_OF_LOSS_T`, seconds: the offboard rule a new vehicle
/// flies by ([`Rules::default`]) until a personality fits it.
pub const OFFBOARD_LOSS_S: f64 = 1.0;

/// How the vehicle's offboard mode ([`Mode::Offboard`]) behaves: chosen, with its numbers,
/// by the stack's personality.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rules {
    /// PX4's OFFBOARD: follows the setpoint stream; `loss_s` seconds without a setpoint, it
    /// switches to [`Mode::Hold`] ([`Event::OffboardLost`]).
    Offboard {
        /// The loss timeout, seconds.
        loss_s: f64,
    },
    /// ArduPilot's GUIDED.
    Guided(Guided),
}

impl Default for Rules {
    /// PX4's OFFBOARD with [`OFFBOARD_LOSS_S`].
    fn default() -> Self {
        Rules::Offboard {
            loss_s: OFFBOARD_LOSS_S,
        }
    }
}

/// ArduPilot's GUIDED: a copter ignores setpoints while landed, climbs on a take-off command
/// (a setpoint ends the take-off), stops when the setpoints stop and disarms itself when left
/// landed; a plane flies to its guided point and circles it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Guided {
    /// `GUID_TIMEOUT`: GUIDED stops after this long (seconds) without a setpoint.
    pub timeout_s: f64,
    /// `DISARM_DELAY`: landed and armed this long (seconds) without a take-off, it disarms
    /// ([`Event::AutoDisarmed`]), in any mode.
    pub disarm_delay_s: f64,
    /// `WPNAV_SPEED_UP`: the take-off climb rate, m/s.
    pub takeoff_climb_mps: f64,
    /// `WP_LOITER_RAD`: a plane circles its guided point at this radius, metres.
    pub loiter_radius_m: f64,
}

/// Flight mode (the subset of the stack's modes the SITL flies).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// PX4 AUTO.LOITER, ArduCopter LOITER: brake to a stop and hold position (a fixed-wing
    /// circles).
    Hold,
    /// PX4 OFFBOARD, ArduCopter GUIDED: follow the setpoint stream.
    Offboard,
    /// ArduCopter BRAKE (MAVSDK's Hold): as [`Mode::Hold`].
    Brake,
    /// PX4 AUTO.LAND, ArduCopter LAND: hold the place where it began and descend at the
    /// stack's land speeds ([`Landing`]) to the ground, then disarm; setpoints are ignored.
    Land,
}

/// Something the vehicle reports.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// No setpoint for the offboard loss timeout: switched to hold.
    OffboardLost,
    /// ArduCopter: landed and armed for `DISARM_DELAY` without a take-off: disarmed.
    AutoDisarmed,
    /// ArduCopter: the take-off reached its altitude.
    TakeoffDone,
    /// LAND touched down and the vehicle disarmed itself.
    LandDisarmed,
    /// Touched a raw building (index) or the ground (`None`) at a position.
    Collision(Option<usize>, Vec3),
    /// The position estimate stepped (a GPS glitch or an EKF reset) by this much (north,
    /// east, up), metres.
    PositionReset(Vec3),
}

/// A simulated vehicle.
#[derive(Debug, Clone)]
pub struct SimVehicle {
    /// MAVLink system id.
    pub sysid: u8,
    /// Position and velocity (z up).
    pub state: State,
    /// Acceleration applied in the last step.
    pub acc: Vec3,
    /// Armed.
    pub armed: bool,
    /// Mode.
    pub mode: Mode,
    /// Crashed (stopped for good).
    pub crashed: bool,
    /// Latest accepted setpoint.
    pub setpoint: Option<Setpoint>,
    /// Time of the latest accepted setpoint (sim seconds).
    pub last_setpoint: f64,
    /// Limits of the double integrator (a fixed-wing carries [`Profile::fixed_wing`], which
    /// only names its kind; its limits are [`FixedWing::limits`]).
    pub profile: Profile,
    /// The fixed-wing airframe, `None` for the double integrator. `state` and `acc` mirror it.
    pub fixed_wing: Option<FixedWing>,
    /// LOCAL_POSITION_NED's period in physics steps (`None`: not sent); set by
    /// SET_MESSAGE_INTERVAL.
    pub position_every: Option<u64>,
    /// ATTITUDE's period in physics steps (`None`: not sent).
    pub attitude_every: Option<u64>,
    /// The estimator report's period in physics steps (`None`: not sent).
    pub estimator_every: Option<u64>,
    /// EXTENDED_SYS_STATE's period in physics steps (`None`: not sent).
    pub extended_every: Option<u64>,
    /// The rules its offboard mode flies by.
    pub rules: Rules,
    /// ArduCopter: the altitude a take-off climbs to.
    pub takeoff_to: Option<f64>,
    /// When it was last armed (sim seconds).
    pub armed_at: f64,
    /// ArduPlane: the point GUIDED flies to and circles.
    pub guided_wp: Option<Vec3>,
    /// A PX4 VTOL's `vtol_state` (`None`: not a VTOL).
    pub vtol: Option<mavlink::dialects::common::MavVtolState>,
    /// How its LAND descends (the personality's numbers).
    pub landing: Landing,
    /// The air it flies in and its estimator's error ([`SimVehicle::set_air`]).
    pub air: Air,
    /// The double integrator's thrust acceleration, m/s², z up: what its attitude loop
    /// achieved of the command, before the air's drag (zero on the ground). Its ATTITUDE
    /// leans along it.
    pub thrust: Vec3,
    hold_at: Option<Vec3>,
    /// LAND: where it began (it descends there).
    land_at: Option<Vec3>,
    /// LAND: when it touched down.
    landed_since: Option<f64>,
}

impl SimVehicle {
    /// A disarmed vehicle in hold at `start`, with the default [`Rules`] (PX4's) and
    /// LOCAL_POSITION_NED and ATTITUDE every 5th step and the estimator report every 25th,
    /// until a personality fits it.
    pub fn new(sysid: u8, start: Vec3, profile: Profile) -> Self {
        let every = Some(5);
        SimVehicle {
            sysid,
            state: State {
                pos: start,
                vel: Vec3::zeros(),
            },
            acc: Vec3::zeros(),
            armed: false,
            mode: Mode::Hold,
            crashed: false,
            setpoint: None,
            last_setpoint: f64::NEG_INFINITY,
            profile,
            fixed_wing: None,
            position_every: every,
            attitude_every: every,
            estimator_every: Some(25),
            extended_every: Some(u64::from(crate::clock::PHYSICS_HZ)),
            rules: Rules::default(),
            takeoff_to: None,
            armed_at: f64::NEG_INFINITY,
            guided_wp: None,
            vtol: None,
            landing: Landing::default(),
            air: Air::new(AirConfig::default(), u64::from(sysid)),
            thrust: Vec3::zeros(),
            hold_at: Some(start),
            land_at: None,
            landed_since: None,
        }
    }

    /// A fixed-wing at `start` (its z is the constant altitude), armed and loitering in hold.
    pub fn new_fixed_wing(sysid: u8, start: Vec3, fw: FwStart) -> Self {
        let plane = FixedWing::new(start, fw);
        SimVehicle {
            state: plane.kinematics(),
            armed: true,
            fixed_wing: Some(plane),
            hold_at: None,
            ..SimVehicle::new(sysid, start, Profile::fixed_wing())
        }
    }

    /// Flies in the air of `cfg` from now on, drawn from `seed`.
    pub fn set_air(&mut self, cfg: AirConfig, seed: u64) {
        self.air = Air::new(cfg, seed);
        if let Some(plane) = self.fixed_wing.as_mut() {
            plane.lag_s = cfg.lag_s;
        }
    }

    /// What the estimator reports: the true state with the air's estimator error.
    pub fn sensed(&self) -> State {
        self.air.sensed(&self.state)
    }

    /// Whether a setpoint arrived within the offboard loss timeout.
    pub fn setpoints_fresh(&self, t: f64) -> bool {
        t - self.last_setpoint <= OFFBOARD_LOSS_S
    }

    /// Accepts a (checked, finite) setpoint at time `t` (GUIDED: one in the mode ends a
    /// take-off, as ArduCopter's submode changes).
    pub fn set_setpoint(&mut self, sp: Setpoint, t: f64) {
        self.setpoint = Some(sp);
        self.last_setpoint = t;
        if matches!(self.rules, Rules::Guided(_)) && self.mode == Mode::Offboard {
            self.takeoff_to = None;
        }
    }

    /// Switches mode (hold restarts its brake-then-hold whenever it is entered from another
    /// mode; LAND begins where the vehicle is).
    pub fn set_mode(&mut self, mode: Mode) {
        if mode != self.mode {
            match mode {
                Mode::Hold | Mode::Brake if self.mode != Mode::Hold && self.mode != Mode::Brake => {
                    self.hold_at = None;
                }
                Mode::Land => {
                    self.land_at = Some(self.state.pos);
                    self.landed_since = None;
                }
                _ => {}
            }
        }
        self.mode = mode;
    }

    /// Whether the vehicle is on the ground.
    pub fn landed(&self) -> bool {
        self.state.pos.z <= 0.05 && self.state.vel.norm() < 0.5
    }

    /// One physics step of `dt` at time `t` among the raw `buildings` (indexed once, so that
    /// the judge costs the boxes of one grid cell, not a scan of the whole city each step).
    pub fn step(&mut self, t: f64, dt: f64, buildings: &BoxIndex, events: &mut Vec<Event>) {
        if let Some(jump) = self.air.advance(t, dt) {
            events.push(Event::PositionReset(jump));
        }
        if self.crashed || !self.armed {
            self.acc = Vec3::zeros();
            self.state.vel = Vec3::zeros();
            if !self.crashed && self.fixed_wing.is_some() {
                self.state.pos.z = 0.0;
                self.crash(None, events);
            }
            return;
        }
        if self.mode == Mode::Land {
            if self.land_disarms(t, events) {
                return;
            }
        } else {
            self.landed_since = None;
        }
        match self.rules {
            Rules::Offboard { loss_s }
                if self.mode == Mode::Offboard && t - self.last_setpoint > loss_s =>
            {
                self.set_mode(Mode::Hold);
                events.push(Event::OffboardLost);
            }
            Rules::Guided(g)
                if self.landed()
                    && self.mode != Mode::Land
                    && self.takeoff_to.is_none()
                    && t - self.armed_at >= g.disarm_delay_s =>
            {
                self.armed = false;
                events.push(Event::AutoDisarmed);
                return;
            }
            _ => {}
        }
        if self.fixed_wing.is_some() {
            self.fly_fixed_wing(dt);
        } else {
            self.fly_double_integrator(t, dt, events);
        }
        if self.crashed {
            return;
        }
        if let Some(i) = buildings.box_containing(&self.state.pos) {
            self.crash(Some(i), events);
        }
    }

    fn fly_double_integrator(&mut self, t: f64, dt: f64, events: &mut Vec<Event>) {
        let s = self.sensed();
        let guided = match self.rules {
            Rules::Guided(g) if self.mode == Mode::Offboard => Some(g),
            _ => None,
        };
        // GUIDED stops after GUID_TIMEOUT (and holds where it stopped), does nothing landed.
        if guided.is_some_and(|g| t - self.last_setpoint > g.timeout_s)
            && self.setpoint.take().is_some()
        {
            self.hold_at = None;
        }
        let setpoint = if guided.is_some() && self.landed() {
            None
        } else {
            self.setpoint
        };
        let wanted = match (self.mode, setpoint, guided) {
            (Mode::Land, _, _) => self.land_accel(),
            (_, _, Some(g)) if self.takeoff_to.is_some() => self.takeoff_accel(g, events),
            (Mode::Offboard, Some(Setpoint::Accel(a)), _) => a,
            (Mode::Offboard, Some(Setpoint::Velocity(v, ff)), _) => (v - s.vel) * 2.0 + ff,
            (Mode::Offboard, Some(Setpoint::Position(p, v, ff)), _) => {
                (p - s.pos) * 1.0 + (v - s.vel) * 2.0 + ff
            }
            _ => self.hold_accel(),
        };
        let commanded = clamp(wanted, self.profile.a_max);
        let a = if self.landed() {
            self.thrust = Vec3::zeros();
            commanded
        } else {
            self.thrust = self.air.respond(commanded, dt);
            self.thrust + self.air.drag(&self.state.vel)
        };
        let mut next = self.state.step(&a, dt);
        let speed = next.vel.norm();
        if speed > self.profile.v_max {
            next.vel *= self.profile.v_max / speed;
        }
        self.acc = a;
        self.state = next;
        if next.pos.z < 0.0 {
            if next.vel.z < -1.0 {
                self.crash(None, events);
            } else {
                self.state.pos.z = 0.0;
                self.state.vel.z = self.state.vel.z.max(0.0);
            }
        }
    }

    /// Flies the setpoint in offboard, the loiter otherwise; `acc` is the velocity change.
    fn fly_fixed_wing(&mut self, dt: f64) {
        let (mode, setpoint, rules) = (self.mode, self.setpoint, self.rules);
        let wp = self.guided_wp.unwrap_or(self.state.pos);
        let wind = self.air.wind();
        let Some(plane) = self.fixed_wing.as_mut() else {
            return;
        };
        plane.wind = wind;
        let control = match (mode, setpoint, rules) {
            (Mode::Offboard, _, Rules::Guided(g)) => plane.guided_control(wp, g.loiter_radius_m),
            (Mode::Offboard, Some(sp), _) => plane.control(sp),
            _ => plane.hold_control(),
        };
        plane.step(control, dt);
        let next = plane.kinematics();
        if dt > 0.0 {
            self.acc = (next.vel - self.state.vel) / dt;
        }
        self.state = next;
    }

    /// ArduCopter's GUIDED take-off: straight up at [`Guided::takeoff_climb_mps`], then hold
    /// there.
    fn takeoff_accel(&mut self, g: Guided, events: &mut Vec<Event>) -> Vec3 {
        let Some(to) = self.takeoff_to else {
            return self.hold_accel();
        };
        let s = self.sensed();
        let left = to - s.pos.z;
        if left < 0.05 && s.vel.z.abs() < 0.3 {
            self.takeoff_to = None;
            self.hold_at = Some(Vec3::new(s.pos.x, s.pos.y, to));
            events.push(Event::TakeoffDone);
            return self.hold_accel();
        }
        let climb = g.takeoff_climb_mps.min(0.8 * left);
        let mut a = -s.vel * 2.0;
        a.z = (climb - s.vel.z) * 2.0;
        a
    }

    /// LAND: hold the place it began, descend at the stack's speed for the height.
    fn land_accel(&mut self) -> Vec3 {
        let s = self.sensed();
        let at = *self.land_at.get_or_insert(s.pos);
        let down = self.landing.descent(s.pos.z.max(0.0));
        let mut a = (at - s.pos) * 1.0 - s.vel * 2.0;
        a.z = (-down - s.vel.z) * 2.0;
        a
    }

    /// LAND on the ground: disarmed after [`Landing::disarm_after_s`] (whether it did).
    fn land_disarms(&mut self, t: f64, events: &mut Vec<Event>) -> bool {
        if !self.landed() {
            self.landed_since = None;
            return false;
        }
        let since = *self.landed_since.get_or_insert(t);
        if t - since < self.landing.disarm_after_s {
            return false;
        }
        self.armed = false;
        self.landed_since = None;
        self.acc = Vec3::zeros();
        self.state.vel = Vec3::zeros();
        events.push(Event::LandDisarmed);
        true
    }

    fn hold_accel(&mut self) -> Vec3 {
        let s = self.sensed();
        if self.hold_at.is_none() && s.vel.norm() < 0.3 {
            self.hold_at = Some(s.pos);
        }
        match self.hold_at {
            Some(p) => (p - s.pos) * 1.0 - s.vel * 2.0,
            None => -s.vel * 2.0,
        }
    }

    fn crash(&mut self, building: Option<usize>, events: &mut Vec<Event>) {
        self.crashed = true;
        self.state.vel = Vec3::zeros();
        self.acc = Vec3::zeros();
        events.push(Event::Collision(building, self.state.pos));
    }
}

fn clamp(a: Vec3, max: f64) -> Vec3 {
    let n = a.norm();
    if n > max { a * (max / n) } else { a }
}

#[cfg(test)]
mod air_tests;
#[cfg(test)]
mod tests;
