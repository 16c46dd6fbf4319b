//! The surveillance airframe: fixed-wing kinematics at constant altitude (the second paper's
//! eq. 12) and its fixed camera. x north, y east, heading `psi` from north toward east, bank
//! `phi` positive with the right wing down:
//! `x' = V cos psi`, `y' = V sin psi`, `V' = u_a`, `psi' = g tan(phi) / V`; the bank follows
//! its command at a limited rate. Controls and states are clamped to the limits here, so
//! nothing outside them can come out of `step`.
//!
//! May import: nothing else of the crate (nalgebra only).

mod camera;

pub use camera::{Camera, view_angle};

use serde::{Deserialize, Serialize};

/// Standard gravity, m/s².
pub const G: f64 = 9.81;

/// Limits of the airframe (the contract).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FwLimits {
    /// Stall-safe minimum airspeed, m/s.
    pub v_min: f64,
    /// Maximum airspeed, m/s.
    pub v_max: f64,
    /// Largest bank angle either way, radians.
    pub bank_max: f64,
    /// Largest longitudinal acceleration either way, m/s².
    pub accel_max: f64,
    /// Largest bank rate, rad/s.
    pub bank_rate_max: f64,
}

impl Default for FwLimits {
    fn default() -> Self {
        FwLimits {
            v_min: 18.0,
            v_max: 27.0,
            bank_max: 30f64.to_radians(),
            accel_max: 1.5,
            bank_rate_max: 45f64.to_radians(),
        }
    }
}

impl FwLimits {
    /// The control clamped to the limits (non-finite parts become zero).
    pub fn clamp(&self, c: FwControl) -> FwControl {
        let fin = |v: f64| if v.is_finite() { v } else { 0.0 };
        FwControl {
            accel: fin(c.accel).clamp(-self.accel_max, self.accel_max),
            bank: fin(c.bank).clamp(-self.bank_max, self.bank_max),
        }
    }
}

/// Controls held over a step: longitudinal acceleration and bank-angle command.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct FwControl {
    /// Longitudinal acceleration command `u_a`, m/s².
    pub accel: f64,
    /// Bank-angle command `phi_u`, radians.
    pub bank: f64,
}

/// State of one fixed-wing UAV at constant altitude.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct FwState {
    /// North, metres.
    pub x: f64,
    /// East, metres.
    pub y: f64,
    /// True airspeed (= ground speed, no wind), m/s.
    pub v: f64,
    /// Heading from north toward east, radians.
    pub psi: f64,
    /// Bank angle, radians, right wing down positive.
    pub phi: f64,
}

/// Integration step of the exact model, seconds.
pub const EXACT_DT: f64 = 0.01;

impl FwState {
    /// Velocity (north, east), m/s.
    pub fn velocity(&self) -> (f64, f64) {
        (self.v * self.psi.cos(), self.v * self.psi.sin())
    }

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        [self.x, self.y, self.v, self.psi, self.phi]
            .iter()
            .all(|c| c.is_finite())
    }

    /// The state after holding control `c` (clamped to `lim`) for `dt` seconds, integrated in
    /// sub-steps of at most [`EXACT_DT`]: bank and speed move linearly within a sub-step (rate
    /// limit, speed clamp), heading and position by the midpoint rule.
    pub fn step(&self, c: FwControl, lim: &FwLimits, dt: f64) -> FwState {
        let c = lim.clamp(c);
        let n = (dt / EXACT_DT).ceil().max(1.0) as usize;
        let h = dt / n as f64;
        let mut s = *self;
        for _ in 0..n {
            s = s.substep(c, lim, h);
        }
        s
    }

    fn substep(&self, c: FwControl, lim: &FwLimits, h: f64) -> FwState {
        let max_dphi = lim.bank_rate_max * h;
        let phi1 = self.phi + (c.bank - self.phi).clamp(-max_dphi, max_dphi);
        let v1 = (self.v + c.accel * h).clamp(lim.v_min, lim.v_max);
        let phi_m = 0.5 * (self.phi + phi1);
        let v_m = 0.5 * (self.v + v1);
        let psi_rate = |phi: f64, v: f64| G * phi.tan() / v;
        let psi_m = self.psi + 0.5 * h * psi_rate(self.phi, self.v);
        let psi1 = self.psi + h * psi_rate(phi_m, v_m);
        FwState {
            x: self.x + h * v_m * psi_m.cos(),
            y: self.y + h * v_m * psi_m.sin(),
            v: v1,
            psi: psi1,
            phi: phi1,
        }
    }
}

/// Smallest signed difference `a - b` of two angles, in `(-pi, pi]`.
pub fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    if d > std::f64::consts::PI {
        d - std::f64::consts::TAU
    } else {
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cruise() -> FwState {
        FwState {
            v: 22.0,
            ..FwState::default()
        }
    }

    #[test]
    fn straight_flight_goes_north_at_its_speed() {
        let s = cruise().step(FwControl::default(), &FwLimits::default(), 10.0);
        assert!((s.x - 220.0).abs() < 1e-9 && s.y.abs() < 1e-9);
    }

    #[test]
    fn steady_bank_flies_the_textbook_turn_radius() {
        let lim = FwLimits::default();
        let bank = 20f64.to_radians();
        let s0 = FwState {
            phi: bank,
            ..cruise()
        };
        let radius = 22.0 * 22.0 / (G * bank.tan());
        let period = std::f64::consts::TAU * radius / 22.0;
        let c = FwControl { accel: 0.0, bank };
        let half = s0.step(c, &lim, period / 2.0);
        // A right turn from north: the far side of the circle is 2R east.
        assert!((half.y - 2.0 * radius).abs() < 0.05, "{half:?} r={radius}");
        assert!(half.x.abs() < 0.05);
        let full = s0.step(c, &lim, period);
        assert!(full.x.abs() < 0.1 && full.y.abs() < 0.1);
    }

    #[test]
    fn limits_hold_whatever_the_command() {
        let lim = FwLimits::default();
        let wild = FwControl {
            accel: 1e9,
            bank: f64::NAN,
        };
        let s = cruise().step(wild, &lim, 30.0);
        assert_eq!(s.v, lim.v_max);
        assert_eq!(s.phi, 0.0);
        let hard = FwControl {
            accel: -5.0,
            bank: 3.0,
        };
        let s = cruise().step(hard, &lim, 0.5);
        assert!((s.phi - lim.bank_rate_max * 0.5).abs() < 1e-12);
        let s = s.step(hard, &lim, 30.0);
        assert_eq!(s.v, lim.v_min);
        assert!((s.phi - lim.bank_max).abs() < 1e-12);
    }

    #[test]
    fn angle_diff_wraps() {
        assert!((angle_diff(0.1, -0.1) - 0.2).abs() < 1e-12);
        assert!((angle_diff(3.1, -3.1) + (std::f64::consts::TAU - 6.2)).abs() < 1e-12);
    }
}
