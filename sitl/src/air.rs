//! The air a vehicle flies in and how its airframe answers, for the double integrator: a
//! mean wind with seeded Ornstein-Uhlenbeck gusts, linear drag against the air, a first-order
//! lag between the acceleration asked for and the one achieved, and the estimator's error on
//! what the telemetry reports (a slow wander of the position, white noise on the velocity, and
//! one position step at a set time, as after a GPS glitch or an EKF reset; a spell without GPS,
//! [`crate::gps_loss`], and the horizontal deviation the estimator reports). The default,
//! [`AirConfig::default`], is still air and an ideal airframe: the double integrator exactly as
//! before. Times are simulated seconds; every draw comes from the vehicle's own seeded stream.
//!
//! The vehicle's true state (what collisions are judged on) moves by the physics here; the
//! autopilot's controllers and the telemetry see [`Air::sensed`].
//!
//! Imports only `gps_loss` of the crate.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use skylane_model::geometry::Vec3;
use skylane_model::vehicle::State;

use crate::gps_loss::{DeadReckoning, GpsLoss};

/// The gusts' correlation time when `--gust` gives none, seconds.
pub const GUST_TAU_S: f64 = 3.0;
/// The position wander's correlation time, seconds (an EKF's slow drift).
pub const WANDER_TAU_S: f64 = 20.0;
/// Vertical gusts and wander are this fraction of the horizontal ones.
pub const VERTICAL_SHARE: f64 = 0.3;
/// The white velocity noise's standard deviation per metre of position noise, (m/s) / m.
pub const VELOCITY_NOISE_PER_M: f64 = 0.1;

/// A position step in the telemetry at a simulated time (`--glitch T,N,E`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Glitch {
    /// When, simulated seconds.
    pub at_s: f64,
    /// The step north, metres.
    pub north: f64,
    /// The step east, metres.
    pub east: f64,
}

/// A setting out of range: which (`wind`, `drag`, ...) and what is wrong with it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field} {problem}")]
pub struct AirConfigError {
    /// The setting.
    pub field: &'static str,
    /// What is wrong with it.
    pub problem: String,
}

/// The weather and the airframe's response (all zero: still air, an ideal airframe).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AirConfig {
    /// Mean wind, m/s, in the local frame (x north, y east, z up): the air's velocity.
    pub wind: Vec3,
    /// Gusts' rms per horizontal axis, m/s.
    pub gust_rms: f64,
    /// Gusts' correlation time, seconds (0: [`GUST_TAU_S`]).
    pub gust_tau_s: f64,
    /// Linear drag against the air, 1/s: the acceleration `-drag (v - wind)`.
    pub drag: f64,
    /// First-order time constant of the achieved acceleration, seconds (0: none).
    pub lag_s: f64,
    /// The reported position's wander, rms metres per horizontal axis (0: exact telemetry).
    pub position_noise_m: f64,
    /// One position step in the telemetry.
    pub glitch: Option<Glitch>,
    /// One spell without GPS.
    pub gps_loss: Option<GpsLoss>,
}

impl AirConfig {
    /// Whether this is still air with an ideal airframe and exact telemetry.
    pub fn is_still(&self) -> bool {
        *self == AirConfig::default()
    }

    /// The first setting out of range, with what is wrong with it.
    pub fn check(&self) -> Result<(), AirConfigError> {
        let finite = |v: &Vec3| v.iter().all(|c| c.is_finite());
        let bad = |field, why: &str| {
            Err(AirConfigError {
                field,
                problem: why.to_string(),
            })
        };
        if !finite(&self.wind) || self.wind.norm() > 100.0 {
            return bad("wind", "must be finite and at most 100 m/s");
        }
        for (name, v, max) in [
            ("gust", self.gust_rms, 50.0),
            ("gust_tau", self.gust_tau_s, 600.0),
            ("drag", self.drag, 10.0),
            ("lag", self.lag_s, 10.0),
            ("position_noise", self.position_noise_m, 100.0),
        ] {
            if !(0.0..=max).contains(&v) {
                return bad(name, &format!("must be in 0..={max}"));
            }
        }
        if let Some(g) = self.glitch {
            let ok = g.at_s.is_finite() && g.at_s >= 0.0;
            if !ok || !g.north.is_finite() || !g.east.is_finite() || g.north.hypot(g.east) > 1e4 {
                return bad("glitch", "needs a time >= 0 s and a step of at most 10 km");
            }
        }
        if self.gps_loss.is_some_and(|l| !l.is_valid()) {
            return bad(
                "gps_loss",
                &format!(
                    "needs a time >= 0 s and a length in (0, {}] s",
                    crate::gps_loss::MAX_LOSS_S
                ),
            );
        }
        Ok(())
    }
}

/// One vehicle's air and estimator error as they evolve.
#[derive(Debug, Clone)]
pub struct Air {
    cfg: AirConfig,
    rng: ChaCha8Rng,
    gust: Vec3,
    wander: Vec3,
    velocity_noise: Vec3,
    achieved: Vec3,
    glitched: bool,
    resets: u8,
    reckoning: DeadReckoning,
}

/// An Ornstein-Uhlenbeck step of `x` (stationary rms `rms`, correlation time `tau`) over `dt`,
/// exact for any step, with a standard normal draw per axis.
fn ou_step(x: &mut Vec3, rms: Vec3, tau: f64, dt: f64, rng: &mut ChaCha8Rng) {
    let keep = (-dt / tau).exp();
    let spread = (1.0 - keep * keep).max(0.0).sqrt();
    for i in 0..3 {
        let n: f64 = StandardNormal.sample(rng);
        x[i] = x[i] * keep + rms[i] * spread * n;
    }
}

impl Air {
    /// The air of `cfg`, drawn from `seed`.
    pub fn new(cfg: AirConfig, seed: u64) -> Self {
        Air {
            cfg,
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0xa1e5_0000_0000_0001),
            gust: Vec3::zeros(),
            wander: Vec3::zeros(),
            velocity_noise: Vec3::zeros(),
            achieved: Vec3::zeros(),
            glitched: false,
            resets: 0,
            // Its own stream, so the other draws are the same with or without a spell.
            reckoning: DeadReckoning::new(
                ChaCha8Rng::seed_from_u64(seed ^ 0x6e55_0000_0000_0002)
                    .gen_range(0.0..std::f64::consts::TAU),
            ),
        }
    }

    /// The settings.
    pub fn config(&self) -> &AirConfig {
        &self.cfg
    }

    /// The air's velocity now (mean wind and gust), m/s, z up.
    pub fn wind(&self) -> Vec3 {
        self.cfg.wind + self.gust
    }

    /// How many position steps (glitches, resets) the estimate has made so far.
    pub fn resets(&self) -> u8 {
        self.resets
    }

    /// Advances the gusts and the estimator's error to time `t` after a step of `dt`; the
    /// reported position's step (north, east, up) once, at the step the glitch happens.
    pub fn advance(&mut self, t: f64, dt: f64) -> Option<Vec3> {
        if self.cfg.is_still() || dt <= 0.0 {
            return None;
        }
        let share = |h: f64| Vec3::new(h, h, h * VERTICAL_SHARE);
        if self.cfg.gust_rms > 0.0 {
            let tau = if self.cfg.gust_tau_s > 0.0 {
                self.cfg.gust_tau_s
            } else {
                GUST_TAU_S
            };
            ou_step(
                &mut self.gust,
                share(self.cfg.gust_rms),
                tau,
                dt,
                &mut self.rng,
            );
        }
        let noise = self.cfg.position_noise_m;
        if noise > 0.0 {
            ou_step(
                &mut self.wander,
                share(noise),
                WANDER_TAU_S,
                dt,
                &mut self.rng,
            );
            let sigma = noise * VELOCITY_NOISE_PER_M;
            for i in 0..3 {
                let n: f64 = StandardNormal.sample(&mut self.rng);
                self.velocity_noise[i] = sigma * n;
            }
        }
        let mut step = match self.cfg.glitch {
            Some(g) if !self.glitched && t >= g.at_s => {
                self.glitched = true;
                self.resets = self.resets.wrapping_add(1);
                Some(Vec3::new(g.north, g.east, 0.0))
            }
            _ => None,
        };
        if let Some(back) = self
            .cfg
            .gps_loss
            .and_then(|l| self.reckoning.advance(&l, t, dt))
        {
            self.resets = self.resets.wrapping_add(1);
            step = Some(step.unwrap_or_else(Vec3::zeros) + back);
        }
        step
    }

    /// How long the estimator has been without GPS now, seconds (0 with GPS).
    pub fn gps_lost_s(&self) -> f64 {
        self.reckoning.lost_s()
    }

    /// The horizontal standard deviation the estimator reports for its position now, metres:
    /// the wander's rms, grown while GPS is lost.
    pub fn position_sigma(&self) -> f64 {
        self.cfg.position_noise_m.hypot(self.reckoning.growth())
    }

    /// The acceleration the airframe achieves over a step of `dt` when `commanded` is asked
    /// for: the first-order lag's output (the command itself without a lag).
    pub fn respond(&mut self, commanded: Vec3, dt: f64) -> Vec3 {
        if self.cfg.lag_s <= 0.0 {
            self.achieved = commanded;
        } else {
            let k = 1.0 - (-dt / self.cfg.lag_s).exp();
            self.achieved += (commanded - self.achieved) * k;
        }
        self.achieved
    }

    /// The drag's acceleration on a vehicle moving at `vel` through this air.
    pub fn drag(&self, vel: &Vec3) -> Vec3 {
        (self.wind() - vel) * self.cfg.drag
    }

    /// What the estimator reports for the true state `s`.
    pub fn sensed(&self, s: &State) -> State {
        let mut pos = s.pos + self.wander + self.reckoning.drift();
        if let Some(g) = self.cfg.glitch.filter(|_| self.glitched) {
            pos += Vec3::new(g.north, g.east, 0.0);
        }
        State {
            pos,
            vel: s.vel + self.velocity_noise,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at_rest() -> State {
        State {
            pos: Vec3::new(1.0, 2.0, 3.0),
            vel: Vec3::zeros(),
        }
    }

    #[test]
    fn still_air_changes_nothing() {
        let mut air = Air::new(AirConfig::default(), 1);
        for k in 0..100 {
            assert_eq!(air.advance(k as f64 * 0.004, 0.004), None);
        }
        let a = Vec3::new(1.0, -2.0, 0.5);
        assert_eq!(air.respond(a, 0.004), a);
        assert_eq!(air.drag(&Vec3::new(5.0, 0.0, 0.0)), Vec3::zeros());
        assert_eq!(air.sensed(&at_rest()), at_rest());
    }

    #[test]
    fn gusts_have_their_rms_and_are_seeded() {
        let cfg = AirConfig {
            wind: Vec3::new(8.0, 0.0, 0.0),
            gust_rms: 3.0,
            ..AirConfig::default()
        };
        let run = |seed| {
            let mut air = Air::new(cfg, seed);
            let dt = 0.01;
            let (mut sum, mut sq, mut n) = (Vec3::zeros(), 0.0, 0.0);
            for k in 0..200_000 {
                air.advance(k as f64 * dt, dt);
                let g = air.wind() - cfg.wind;
                sum += g;
                sq += g.x * g.x;
                n += 1.0;
            }
            (sum / n, (sq / n).sqrt())
        };
        let (mean, rms) = run(4);
        assert!(mean.norm() < 0.5, "{mean:?}");
        assert!((rms - 3.0).abs() < 0.4, "{rms}");
        assert_eq!(run(4), (mean, rms));
        assert_ne!(run(5).1, rms);
    }

    #[test]
    fn the_lag_reaches_63_percent_in_one_time_constant() {
        let mut air = Air::new(
            AirConfig {
                lag_s: 0.3,
                ..AirConfig::default()
            },
            1,
        );
        let cmd = Vec3::new(4.0, 0.0, 0.0);
        let dt = 0.001;
        let mut a = Vec3::zeros();
        for _ in 0..300 {
            a = air.respond(cmd, dt);
        }
        assert!((a.x / 4.0 - (1.0 - (-1.0f64).exp())).abs() < 1e-3, "{a:?}");
    }

    #[test]
    fn drag_pulls_toward_the_winds_velocity() {
        let air = Air::new(
            AirConfig {
                wind: Vec3::new(0.0, 10.0, 0.0),
                drag: 0.2,
                ..AirConfig::default()
            },
            1,
        );
        assert_eq!(air.drag(&Vec3::zeros()), Vec3::new(0.0, 2.0, 0.0));
        assert_eq!(air.drag(&Vec3::new(0.0, 10.0, 0.0)), Vec3::zeros());
    }

    #[test]
    fn the_glitch_steps_the_reported_position_once_and_counts_a_reset() {
        let cfg = AirConfig {
            glitch: Some(Glitch {
                at_s: 1.0,
                north: 3.0,
                east: -4.0,
            }),
            ..AirConfig::default()
        };
        let mut air = Air::new(cfg, 1);
        assert_eq!(air.advance(0.5, 0.5), None);
        assert_eq!(air.sensed(&at_rest()).pos, at_rest().pos);
        assert_eq!(air.advance(1.0, 0.5), Some(Vec3::new(3.0, -4.0, 0.0)));
        assert_eq!(air.advance(1.5, 0.5), None);
        assert_eq!(air.resets(), 1);
        let moved = air.sensed(&at_rest()).pos - at_rest().pos;
        assert!((moved - Vec3::new(3.0, -4.0, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn position_noise_wanders_by_about_its_rms() {
        let cfg = AirConfig {
            position_noise_m: 0.5,
            ..AirConfig::default()
        };
        let mut air = Air::new(cfg, 2);
        let dt = 0.02;
        let (mut sq, mut n) = (0.0, 0.0);
        for k in 0..200_000 {
            air.advance(k as f64 * dt, dt);
            let e = air.sensed(&at_rest()).pos - at_rest().pos;
            sq += e.x * e.x;
            n += 1.0;
        }
        let rms = (sq / n).sqrt();
        assert!(rms > 0.3 && rms < 0.7, "{rms}");
    }

    #[test]
    fn out_of_range_settings_are_named() {
        let bad = |c: AirConfig| c.check().err().map(|e| e.field);
        let base = AirConfig::default();
        assert_eq!(bad(base), None);
        let wind = Vec3::new(f64::NAN, 0.0, 0.0);
        assert_eq!(bad(AirConfig { wind, ..base }), Some("wind"));
        assert_eq!(bad(AirConfig { drag: -0.1, ..base }), Some("drag"));
        assert_eq!(
            bad(AirConfig {
                lag_s: 11.0,
                ..base
            }),
            Some("lag")
        );
        let glitch = Some(Glitch {
            at_s: -1.0,
            north: 0.0,
            east: 0.0,
        });
        assert_eq!(bad(AirConfig { glitch, ..base }), Some("glitch"));
        let gps_loss = Some(GpsLoss {
            at_s: 1.0,
            for_s: -2.0,
        });
        assert_eq!(bad(AirConfig { gps_loss, ..base }), Some("gps_loss"));
    }

    #[test]
    fn without_gps_the_estimate_drifts_its_deviation_grows_and_it_resets_once() {
        let cfg = AirConfig {
            position_noise_m: 0.5,
            gps_loss: Some(GpsLoss {
                at_s: 2.0,
                for_s: 10.0,
            }),
            ..AirConfig::default()
        };
        let mut air = Air::new(cfg, 3);
        let dt = 0.05;
        let mut steps = 0;
        let mut widest: f64 = 0.0;
        for k in 0..400 {
            let t = k as f64 * dt;
            steps += usize::from(air.advance(t, dt).is_some());
            widest = widest.max(air.position_sigma());
        }
        assert_eq!((steps, air.resets()), (1, 1));
        // 0.5 m usually, sqrt(0.5^2 + (0.5 * 10)^2) at the spell's end.
        assert!((widest - 0.5f64.hypot(5.0)).abs() < 0.05, "{widest}");
        assert!((air.position_sigma() - 0.5).abs() < 1e-12);
    }
}
