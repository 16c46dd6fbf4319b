//! The SITL's fixed-wing airframe: [`FwState`] of `skylane_model::fixed_wing` flown at a
//! constant altitude (its start height), driven by the offboard setpoints, loitering in Hold.
//!
//! Setpoints (local frame, z up; the vertical part is ignored, the altitude never changes):
//! - acceleration `a`: the along-track part `a·(cos psi, sin psi)` is the longitudinal command
//!   `u_a`, the cross-track part `a_c = a·(-sin psi, cos psi)` (positive toward the right wing)
//!   sets the bank command `phi = atan(a_c / g)`, the bank that turns with that lateral
//!   acceleration;
//! - velocity `v` with feed-forward `a_ff`: `u_a = K_SPEED (|v_h| - V) + a_ff·along`, and the
//!   heading-rate demand `K_HEADING * (heading of v - psi)` (the short way round, right when
//!   exactly behind) flown as the cross-track acceleration `V * rate + a_ff·cross`; a horizontal
//!   velocity under [`MIN_DIRECTION`] keeps the heading;
//! - position `p` with `v_ff`, `a_ff`: the line through `p` along `v_ff` (PX4's path following):
//!   the velocity law toward `v_ff + K_POSITION × cross-track offset`; the along-track offset
//!   is not chased.
//!
//! Both controls are then clamped to [`FwLimits`] and the bank is rate-limited by
//! [`FwState::step`]. Hold is PX4's fixed-wing loiter: a steady clockwise (seen from above,
//! right wing down) circle at [`HOLD_BANK_DEG`], speed held.
//!
//! In wind ([`FixedWing::wind`], the air's velocity) the plane flies airspeed: its speed, its
//! limits and its stall are the air-relative ones, and the ground track is the air velocity
//! plus the wind. The laws know the wind (as PX4's do from its wind estimate) and fly the
//! demanded ground velocity's air-relative part; a bank command reaches the bank through a
//! first-order lag of [`FixedWing::lag_s`] (the turn's response).
//!
//! May import: `setpoint`. Never `vehicle`, which carries it.

use skylane_model::fixed_wing::{FwControl, FwLimits, FwState, G, angle_diff};
use skylane_model::geometry::Vec3;
use skylane_model::vehicle::State;

use crate::setpoint::Setpoint;

/// Bank of the Hold loiter circle, degrees (right wing down: clockwise from above).
pub const HOLD_BANK_DEG: f64 = 15.0;
/// Speed-error gain of the velocity law, 1/s.
pub const K_SPEED: f64 = 0.5;
/// Heading-error gain of the velocity law (heading-rate demand per radian of error), 1/s.
pub const K_HEADING: f64 = 0.5;
/// Position-error gain of the position law (velocity demand per metre), 1/s.
pub const K_POSITION: f64 = 0.2;
/// Horizontal velocity demand below which the velocity law keeps the heading, m/s.
pub const MIN_DIRECTION: f64 = 0.5;
/// How far (m/s) a setpoint's airspeed may be outside the airframe's range before it counts as
/// asking beyond it ([`FixedWing::asks_beyond`]).
pub const AIRSPEED_SLACK: f64 = 0.5;

/// How a fixed-wing starts: heading and airspeed, level.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FwStart {
    /// Heading, radians from north toward east.
    pub heading: f64,
    /// Airspeed, m/s (clamped to the limits).
    pub speed: f64,
}

impl Default for FwStart {
    /// North at 22 m/s.
    fn default() -> Self {
        FwStart {
            heading: 0.0,
            speed: 22.0,
        }
    }
}

/// A fixed-wing at constant altitude.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixedWing {
    /// Horizontal kinematic state (x north, y east, speed, heading, bank).
    pub state: FwState,
    /// Altitude, metres (z up), constant.
    pub alt: f64,
    /// Airframe limits.
    pub limits: FwLimits,
    /// Bank rate over the last step, rad/s.
    pub roll_rate: f64,
    /// The air's velocity (m/s, z up; its horizontal part carries the plane).
    pub wind: Vec3,
    /// First-order lag of the bank command, seconds (0: none).
    pub lag_s: f64,
    /// The bank command after the lag, radians.
    lagged_bank: f64,
}

impl FixedWing {
    /// Level flight at `start` (its z is the altitude) with `s`'s heading and speed; non-finite
    /// values become north and the minimum speed.
    pub fn new(start: Vec3, s: FwStart) -> Self {
        let limits = FwLimits::default();
        let speed = if s.speed.is_finite() {
            s.speed.clamp(limits.v_min, limits.v_max)
        } else {
            limits.v_min
        };
        let heading = if s.heading.is_finite() {
            angle_diff(s.heading, 0.0)
        } else {
            0.0
        };
        FixedWing {
            state: FwState {
                x: start.x,
                y: start.y,
                v: speed,
                psi: heading,
                phi: 0.0,
            },
            alt: start.z,
            limits,
            roll_rate: 0.0,
            wind: Vec3::zeros(),
            lag_s: 0.0,
            lagged_bank: 0.0,
        }
    }

    /// Position and ground velocity in the local frame (z up, vertical velocity 0).
    pub fn kinematics(&self) -> State {
        State {
            pos: Vec3::new(self.state.x, self.state.y, self.alt),
            vel: self.air_velocity() + self.horizontal_wind(),
        }
    }

    /// The velocity through the air (airspeed along the heading), m/s.
    pub fn air_velocity(&self) -> Vec3 {
        let (vx, vy) = self.state.velocity();
        Vec3::new(vx, vy, 0.0)
    }

    /// Whether a position or velocity setpoint asks for an airspeed (its velocity's horizontal
    /// part less the wind) outside the airframe's range by more than [`AIRSPEED_SLACK`].
    pub fn asks_beyond(&self, sp: &Setpoint) -> bool {
        let v = match sp {
            Setpoint::Accel(_) => return false,
            Setpoint::Velocity(v, _) | Setpoint::Position(_, v, _) => v,
        };
        let air = (Vec3::new(v.x, v.y, 0.0) - self.horizontal_wind()).norm();
        air < self.limits.v_min - AIRSPEED_SLACK || air > self.limits.v_max + AIRSPEED_SLACK
    }

    fn horizontal_wind(&self) -> Vec3 {
        Vec3::new(self.wind.x, self.wind.y, 0.0)
    }

    /// Heading rate `g tan(phi) / V`, rad/s.
    pub fn heading_rate(&self) -> f64 {
        G * self.state.phi.tan() / self.state.v
    }

    /// Along-track and cross-track (right) unit vectors.
    fn axes(&self) -> (Vec3, Vec3) {
        let (s, c) = self.state.psi.sin_cos();
        (Vec3::new(c, s, 0.0), Vec3::new(-s, c, 0.0))
    }

    /// The control that flies `along` m/s² along track and `cross` m/s² toward the right wing.
    fn track(along: f64, cross: f64) -> FwControl {
        FwControl {
            accel: along,
            bank: (cross / G).atan(),
        }
    }

    /// The (unclamped) control for an offboard setpoint, by the laws of the module doc.
    pub fn control(&self, sp: Setpoint) -> FwControl {
        match sp {
            Setpoint::Accel(a) => {
                let (t, n) = self.axes();
                Self::track(a.dot(&t), a.dot(&n))
            }
            Setpoint::Velocity(v, ff) => self.velocity_control(v, ff),
            Setpoint::Position(p, v, ff) => {
                // PX4's fixed-wing flies the line through the position along the velocity:
                // only the cross-track error steers, the along-track one is not chased.
                let mut off = p - self.kinematics().pos;
                off.z = 0.0;
                let along = Vec3::new(v.x, v.y, 0.0);
                if along.norm() >= MIN_DIRECTION {
                    let dir = along.normalize();
                    off -= dir * off.dot(&dir);
                }
                self.velocity_control(v + off * K_POSITION, ff)
            }
        }
    }

    /// The law toward the ground velocity `v`: its air-relative part in wind.
    fn velocity_control(&self, v: Vec3, ff: Vec3) -> FwControl {
        let (t, n) = self.axes();
        let v = v - self.horizontal_wind();
        let speed = v.x.hypot(v.y);
        let rate = if speed >= MIN_DIRECTION {
            K_HEADING * angle_diff(v.y.atan2(v.x), self.state.psi)
        } else {
            0.0
        };
        Self::track(
            K_SPEED * (speed - self.state.v) + ff.dot(&t),
            self.state.v * rate + ff.dot(&n),
        )
    }

    /// ArduPlane's GUIDED: straight at `wp` (no cross-track), then clockwise round it at
    /// `radius`, at the speed it flies.
    pub fn guided_control(&self, wp: Vec3, radius: f64) -> FwControl {
        let here = self.kinematics().pos;
        let mut out = here - wp;
        out.z = 0.0;
        let d = out.norm();
        let speed = self.state.v;
        if d > radius * 1.05 || d < 1e-6 {
            let to = if d < 1e-6 { Vec3::zeros() } else { -out / d };
            return self.velocity_control(to * speed, Vec3::zeros());
        }
        let r = out / d;
        let tangent = Vec3::new(-r.y, r.x, 0.0);
        let inward = -r * (speed * speed / radius);
        self.velocity_control(tangent * speed - r * ((d - radius) * 0.2), inward)
    }

    /// The Hold loiter: bank [`HOLD_BANK_DEG`] right, speed held.
    pub fn hold_control(&self) -> FwControl {
        FwControl {
            accel: 0.0,
            bank: HOLD_BANK_DEG.to_radians(),
        }
    }

    /// Holds `c` (clamped and rate-limited by the model, the bank through the lag) for `dt`
    /// seconds, carried by the wind.
    pub fn step(&mut self, c: FwControl, dt: f64) {
        let c = if self.lag_s > 0.0 && c.bank.is_finite() {
            let k = 1.0 - (-dt / self.lag_s).exp();
            self.lagged_bank += (c.bank - self.lagged_bank) * k;
            FwControl {
                bank: self.lagged_bank,
                ..c
            }
        } else {
            if c.bank.is_finite() {
                self.lagged_bank = c.bank;
            }
            c
        };
        let mut next = self.state.step(c, &self.limits, dt);
        next.x += self.wind.x * dt;
        next.y += self.wind.y * dt;
        self.roll_rate = if dt > 0.0 {
            (next.phi - self.state.phi) / dt
        } else {
            0.0
        };
        self.state = next;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plane(heading_deg: f64) -> FixedWing {
        FixedWing::new(
            Vec3::new(0.0, 0.0, 50.0),
            FwStart {
                heading: heading_deg.to_radians(),
                speed: 22.0,
            },
        )
    }

    #[test]
    fn starts_level_at_its_altitude_and_clamps_wild_starts() {
        let p = plane(90.0);
        let k = p.kinematics();
        assert_eq!(k.pos, Vec3::new(0.0, 0.0, 50.0));
        assert!(k.vel.x.abs() < 1e-12 && (k.vel.y - 22.0).abs() < 1e-12 && k.vel.z == 0.0);
        let wild = FixedWing::new(
            Vec3::zeros(),
            FwStart {
                heading: f64::NAN,
                speed: 1e9,
            },
        );
        assert_eq!((wild.state.psi, wild.state.v), (0.0, 27.0));
        let nan = FixedWing::new(
            Vec3::zeros(),
            FwStart {
                heading: 7.0,
                speed: f64::NAN,
            },
        );
        assert_eq!(nan.state.v, 18.0);
        assert!((nan.state.psi - (7.0 - std::f64::consts::TAU)).abs() < 1e-12);
    }

    #[test]
    fn acceleration_splits_into_along_and_cross_track() {
        // Heading east: north is to the left, east is ahead.
        let p = plane(90.0);
        let c = p.control(Setpoint::Accel(Vec3::new(-G, 1.0, 5.0)));
        assert!((c.accel - 1.0).abs() < 1e-12);
        assert!((c.bank - 45f64.to_radians()).abs() < 1e-12);
    }

    #[test]
    fn velocity_law_turns_the_short_way_and_right_when_behind() {
        let p = plane(0.0);
        let east = p.control(Setpoint::Velocity(Vec3::new(0.0, 22.0, 0.0), Vec3::zeros()));
        assert!(east.bank > 0.0 && east.accel.abs() < 1e-12);
        let west = p.control(Setpoint::Velocity(
            Vec3::new(0.0, -25.0, 0.0),
            Vec3::zeros(),
        ));
        assert!(west.bank < 0.0 && west.accel > 0.0);
        let behind = p.control(Setpoint::Velocity(
            Vec3::new(-22.0, 0.0, 0.0),
            Vec3::zeros(),
        ));
        assert!(behind.bank > 0.0);
        let none = p.control(Setpoint::Velocity(Vec3::zeros(), Vec3::zeros()));
        assert_eq!(none.bank, 0.0);
    }

    #[test]
    fn in_wind_it_flies_airspeed_and_the_ground_track_is_airspeed_plus_wind() {
        let dt = 1.0 / 250.0;
        let mut p = plane(0.0);
        p.wind = Vec3::new(0.0, 10.0, 0.0);
        // No command: 22 m/s north through the air, carried 10 m/s east.
        for _ in 0..250 {
            p.step(p.control(Setpoint::Accel(Vec3::zeros())), dt);
        }
        let k = p.kinematics();
        assert!(
            (k.vel - Vec3::new(22.0, 10.0, 0.0)).norm() < 1e-9,
            "{:?}",
            k.vel
        );
        assert!(
            (k.pos - Vec3::new(22.0, 10.0, 50.0)).norm() < 1e-6,
            "{:?}",
            k.pos
        );
        assert!((p.state.v - 22.0).abs() < 1e-12);
        // Asked for 20 m/s over the ground due north in that crosswind: it crabs into the wind
        // (heading west of north) at an airspeed above 20 m/s, and tracks north.
        let north = Setpoint::Velocity(Vec3::new(20.0, 0.0, 0.0), Vec3::zeros());
        for _ in 0..(60 * 250) {
            p.step(p.control(north), dt);
        }
        let v = p.kinematics().vel;
        assert!((v.x - 20.0).abs() < 0.1 && v.y.abs() < 0.1, "{v:?}");
        assert!(p.state.psi < -0.3 && p.state.v > 22.0, "{:?}", p.state);
    }

    #[test]
    fn a_lagged_bank_command_is_reached_later() {
        let dt = 1.0 / 250.0;
        let (mut quick, mut slow) = (plane(0.0), plane(0.0));
        slow.lag_s = 0.5;
        let turn = Setpoint::Accel(Vec3::new(0.0, 3.0, 0.0));
        for _ in 0..125 {
            quick.step(quick.control(turn), dt);
            slow.step(slow.control(turn), dt);
        }
        assert!(
            slow.state.phi > 0.0 && slow.state.phi < quick.state.phi,
            "{} {}",
            slow.state.phi,
            quick.state.phi
        );
    }

    #[test]
    fn velocity_and_position_laws_converge() {
        let mut p = plane(0.0);
        let dt = 1.0 / 250.0;
        let want = Setpoint::Velocity(Vec3::new(-15.0, -15.0, 0.0), Vec3::zeros());
        for _ in 0..(60 * 250) {
            p.step(p.control(want), dt);
        }
        let v = p.kinematics().vel;
        assert!(
            (v.x + 15.0).abs() < 0.05 && (v.y + 15.0).abs() < 0.05,
            "{v:?}"
        );
        let goal = Vec3::new(2000.0, 0.0, 0.0);
        let to = Setpoint::Position(goal, Vec3::zeros(), Vec3::zeros());
        let mut closest = f64::INFINITY;
        for _ in 0..(250 * 250) {
            p.step(p.control(to), dt);
            let d = p.kinematics().pos - Vec3::new(2000.0, 0.0, 50.0);
            closest = closest.min(d.norm());
        }
        assert!(closest < 5.0, "{closest}");
    }
}
