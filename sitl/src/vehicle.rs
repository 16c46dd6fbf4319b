//! One simulated vehicle: the double integrator or the fixed-wing ([`crate::fixed_wing`])
//! stepped at the internal rate, flying by the [`Rules`] its stack's personality gives it:
//! an offboard stream that falls back to hold when lost (PX4, the default), or a GUIDED mode
//! (ArduCopter: setpoints do nothing while landed, `MAV_CMD_NAV_TAKEOFF` climbs, a setpoint
//! ends the take-off, a timeout stops it in the mode, an auto-disarm delay). The vehicle owns
//! these mechanisms; the personality owns the choice and the numbers. Also the collision judge
//! against the raw buildings and the ground. Disarmed, a double integrator stays where it is
//! (the model is an autopilot-held point, no gravity); a fixed-wing starts armed and flying,
//! and one disarmed in the air (only a forced disarm can) falls: a ground collision below it.
//!
//! May import: `fixed_wing`, `setpoint`. Never the personalities (`stack`), which build on
//! it, nor the core.

use skylane_model::geometry::{Aabb, Vec3};
use skylane_model::vehicle::{Profile, State};

use crate::fixed_wing::{FixedWing, FwStart};
pub use crate::setpoint::Setpoint;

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
    /// Touched a raw building (index) or the ground (`None`) at a position.
    Collision(Option<usize>, Vec3),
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
    hold_at: Option<Vec3>,
}

impl SimVehicle {
    /// A disarmed vehicle in hold at `start`, with the default [`Rules`] (PX4's) and
    /// LOCAL_POSITION_NED and ATTITUDE every 5th step, until a personality fits it.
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
            rules: Rules::default(),
            takeoff_to: None,
            armed_at: f64::NEG_INFINITY,
            guided_wp: None,
            vtol: None,
            hold_at: Some(start),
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

    /// Switches mode (hold restarts its brake-then-hold).
    pub fn set_mode(&mut self, mode: Mode) {
        if mode != Mode::Offboard && self.mode == Mode::Offboard {
            self.hold_at = None;
        }
        self.mode = mode;
    }

    /// Whether the vehicle is on the ground.
    pub fn landed(&self) -> bool {
        self.state.pos.z <= 0.05 && self.state.vel.norm() < 0.5
    }

    /// One physics step of `dt` at time `t` among the raw `buildings`.
    pub fn step(&mut self, t: f64, dt: f64, buildings: &[Aabb], events: &mut Vec<Event>) {
        if self.crashed || !self.armed {
            self.acc = Vec3::zeros();
            self.state.vel = Vec3::zeros();
            if !self.crashed && self.fixed_wing.is_some() {
                self.state.pos.z = 0.0;
                self.crash(None, events);
            }
            return;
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
        if let Some(i) = buildings
            .iter()
            .position(|b| b.contains_interior(&self.state.pos))
        {
            self.crash(Some(i), events);
        }
    }

    fn fly_double_integrator(&mut self, t: f64, dt: f64, events: &mut Vec<Event>) {
        let s = self.state;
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
            (_, _, Some(g)) if self.takeoff_to.is_some() => self.takeoff_accel(g, events),
            (Mode::Offboard, Some(Setpoint::Accel(a)), _) => a,
            (Mode::Offboard, Some(Setpoint::Velocity(v, ff)), _) => (v - s.vel) * 2.0 + ff,
            (Mode::Offboard, Some(Setpoint::Position(p, v, ff)), _) => {
                (p - s.pos) * 1.0 + (v - s.vel) * 2.0 + ff
            }
            _ => self.hold_accel(),
        };
        let a = clamp(wanted, self.profile.a_max);
        let mut next = s.step(&a, dt);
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
        let Some(plane) = self.fixed_wing.as_mut() else {
            return;
        };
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
        let s = self.state;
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

    fn hold_accel(&mut self) -> Vec3 {
        let s = self.state;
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
mod tests {
    use super::*;
    use crate::stack::Stack;
    use crate::stack::ardupilot::TAKEOFF_CLIMB_MPS;

    fn armed() -> SimVehicle {
        let mut v = SimVehicle::new(1, Vec3::new(0.0, 0.0, 20.0), Profile::multicopter());
        v.armed = true;
        v
    }

    #[test]
    fn one_metre_per_second_squared_for_two_seconds_adds_two_metres_per_second() {
        let mut v = armed();
        let mut ev = Vec::new();
        for k in 0..500 {
            let t = k as f64 / 250.0;
            v.set_setpoint(Setpoint::Accel(Vec3::new(1.0, 0.0, 0.0)), t);
            v.set_mode(Mode::Offboard);
            v.step(t, 1.0 / 250.0, &[], &mut ev);
        }
        assert!((v.state.vel.x - 2.0).abs() < 1e-9, "{}", v.state.vel.x);
        assert!(ev.is_empty());
    }

    #[test]
    fn setpoint_loss_drops_to_hold_and_stops() {
        let mut v = armed();
        v.state.vel = Vec3::new(5.0, 0.0, 0.0);
        v.set_setpoint(Setpoint::Accel(Vec3::zeros()), 0.0);
        v.set_mode(Mode::Offboard);
        let mut ev = Vec::new();
        for k in 0..2500 {
            v.step(k as f64 / 250.0, 1.0 / 250.0, &[], &mut ev);
        }
        assert_eq!(ev, vec![Event::OffboardLost]);
        assert_eq!(v.mode, Mode::Hold);
        assert!(v.state.vel.norm() < 0.05);
    }

    #[test]
    fn flying_into_a_building_is_a_collision() {
        let mut v = armed();
        let wall = Aabb::from_row([10.0, -50.0, 0.0, 12.0, 50.0, 100.0]);
        let mut ev = Vec::new();
        for k in 0..2500 {
            let t = k as f64 / 250.0;
            v.set_setpoint(
                Setpoint::Velocity(Vec3::new(5.0, 0.0, 0.0), Vec3::zeros()),
                t,
            );
            v.set_mode(Mode::Offboard);
            v.step(t, 1.0 / 250.0, &[wall], &mut ev);
        }
        assert!(v.crashed);
        assert!(
            matches!(ev.as_slice(), [Event::Collision(Some(0), p)] if p.x > 10.0 && p.x < 10.1)
        );
    }

    #[test]
    fn acceleration_is_saturated_and_speed_limited() {
        let mut v = armed();
        let mut ev = Vec::new();
        for k in 0..5000 {
            let t = k as f64 / 250.0;
            v.set_setpoint(Setpoint::Accel(Vec3::new(0.0, 1e6, 0.0)), t);
            v.set_mode(Mode::Offboard);
            v.step(t, 1.0 / 250.0, &[], &mut ev);
            assert!(v.acc.norm() <= 5.0 + 1e-9);
        }
        assert!((v.state.vel.norm() - 15.0).abs() < 1e-9);
    }

    fn arducopter_on_the_ground() -> SimVehicle {
        let mut v = SimVehicle::new(1, Vec3::zeros(), Profile::multicopter());
        Stack::ArduPilot.personality().fit(&mut v, false);
        v.set_mode(Mode::Offboard);
        v.armed = true;
        v.armed_at = 0.0;
        v
    }

    #[test]
    fn arducopter_ignores_setpoints_landed_and_takes_off_by_command() {
        let mut v = arducopter_on_the_ground();
        let mut ev = Vec::new();
        let dt = 1.0 / 250.0;
        for k in 0..500 {
            let t = f64::from(k) * dt;
            v.set_setpoint(Setpoint::Accel(Vec3::new(1.0, 0.0, 3.0)), t);
            v.step(t, dt, &[], &mut ev);
        }
        assert_eq!(
            v.state.pos,
            Vec3::zeros(),
            "GUIDED does nothing on the ground"
        );
        v.takeoff_to = Some(10.0);
        let mut top = 0.0f64;
        let mut t = 2.0;
        while v.takeoff_to.is_some() && t < 30.0 {
            v.step(t, dt, &[], &mut ev);
            top = top.max(v.state.vel.z);
            t += dt;
        }
        assert!((v.state.pos.z - 10.0).abs() < 0.1, "{}", v.state.pos.z);
        assert!(top <= TAKEOFF_CLIMB_MPS + 1e-9 && top > 2.0, "{top}");
        assert_eq!(ev, vec![Event::TakeoffDone]);
        // Airborne, a setpoint flies; after GUID_TIMEOUT without one it stops, still GUIDED.
        for _ in 0..250 {
            v.set_setpoint(Setpoint::Accel(Vec3::new(2.0, 0.0, 0.0)), t);
            v.step(t, dt, &[], &mut ev);
            t += dt;
        }
        assert!(v.state.vel.x > 1.9);
        for _ in 0..(250 * 8) {
            v.step(t, dt, &[], &mut ev);
            t += dt;
        }
        assert!(v.state.vel.norm() < 0.05 && v.mode == Mode::Offboard);
        assert_eq!(ev.len(), 1, "no failsafe, no mode change: {ev:?}");
    }

    #[test]
    fn arducopter_disarms_itself_when_no_takeoff_follows() {
        let mut v = arducopter_on_the_ground();
        let mut ev = Vec::new();
        let dt = 1.0 / 250.0;
        for k in 0..(250 * 11) {
            v.step(f64::from(k) * dt, dt, &[], &mut ev);
        }
        assert!(!v.armed);
        assert_eq!(ev, vec![Event::AutoDisarmed]);
    }
}
