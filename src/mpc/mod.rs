//! The lower layer: a condensed linear MPC (the paper's section II.B, eq. 7-10) on the double
//! integrator, solved as a conic program by Clarabel, with a safe fallback. Pure: time is the
//! tick count; nothing here allocates per tick except what Clarabel does inside `solve`.
//!
//! May import: the model crate (geometry, vehicle) only; its own solvers live in this folder.

pub mod clarabel;
pub mod condensed;
mod error;
pub mod fillet;
pub mod ipm;
pub mod per_axis;
pub mod program;
pub mod reference;
pub mod safety;

use nalgebra::SMatrix;
use serde::{Deserialize, Serialize};

use crate::geometry::Vec3;
use crate::vehicle::{Profile, State};
use clarabel::{Bounds, ClarabelQp};
use condensed::{Condensed, HU, HZ, Increments, NDU, NZ, Stacked};
pub use error::{MpcConfigError, MpcError};
use ipm::Ipm;
use per_axis::{PerAxis, Terms};
use program::{Limits, Program};

/// Which solver runs first each tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SolverKind {
    /// The specialised fixed-size interior-point solver, Clarabel when it fails.
    Ipm,
    /// Clarabel only.
    Clarabel,
}

pub use reference::{Horizon, PathReference};

/// Controller settings (runtime; the horizons are compile-time constants).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MpcConfig {
    /// Control period and model step, seconds (0.01..=0.5).
    pub dt: f64,
    /// Weight on position error, per m².
    pub q_pos: f64,
    /// Weight on velocity error, per (m/s)².
    pub q_vel: f64,
    /// Weight on control increments, per (m/s²)².
    pub r_du: f64,
    /// Largest increment of one acceleration component per step, m/s² (0 = a_max).
    pub du_max: f64,
    /// Solver iteration limit.
    pub max_iter: u32,
    /// Solver tolerance (gap and feasibility).
    pub tolerance: f64,
    /// Solver time limit per tick, milliseconds (Clarabel).
    pub time_limit_ms: f64,
    /// First solver: `ipm` (specialised, Clarabel as its backup) or `clarabel`.
    pub solver: SolverKind,
    /// Bandwidth of the disturbance estimate (rad/s) whose negative the multicopter's
    /// command carries (`control::disturbance`); 0: none. The default 1.5 measured best: below
    /// an attitude loop's lag of 0.3 s (3.3 rad/s), where 3 rad/s let it through.
    pub disturbance_bandwidth: f64,
    /// Standard deviations of the autopilot's reported position estimate (PX4's ODOMETRY)
    /// that half the planning buffer must hold, or a multicopter holds until they fit again
    /// (`control::uncertain`); 0: not judged.
    pub estimate_sigmas: f64,
}

impl Default for MpcConfig {
    fn default() -> Self {
        MpcConfig {
            dt: 0.1,
            q_pos: 1.0,
            q_vel: 0.5,
            r_du: 0.2,
            du_max: 0.0,
            max_iter: 40,
            tolerance: 1e-6,
            time_limit_ms: 20.0,
            solver: SolverKind::Ipm,
            disturbance_bandwidth: 1.5,
            estimate_sigmas: 3.0,
        }
    }
}

impl MpcConfig {
    /// Checks every key's range; names the first that is wrong.
    pub fn validate(&self) -> Result<(), MpcConfigError> {
        let checks: [(&'static str, f64, f64, f64); 9] = [
            ("mpc.dt", self.dt, 0.01, 0.5),
            ("mpc.q_pos", self.q_pos, 1e-6, 1e6),
            ("mpc.q_vel", self.q_vel, 0.0, 1e6),
            ("mpc.r_du", self.r_du, 1e-6, 1e6),
            ("mpc.du_max", self.du_max, 0.0, 100.0),
            ("mpc.tolerance", self.tolerance, 1e-12, 1e-2),
            ("mpc.time_limit_ms", self.time_limit_ms, 0.05, 1000.0),
            (
                "mpc.disturbance_bandwidth",
                self.disturbance_bandwidth,
                0.0,
                10.0,
            ),
            ("mpc.estimate_sigmas", self.estimate_sigmas, 0.0, 10.0),
        ];
        for (key, v, lo, hi) in checks {
            if !(v.is_finite() && v >= lo && v <= hi) {
                return Err(MpcConfigError::OutOfRange {
                    key,
                    value: v,
                    lo,
                    hi,
                });
            }
        }
        if !(1..=1000).contains(&self.max_iter) {
            return Err(MpcConfigError::MaxIter {
                value: self.max_iter,
            });
        }
        Ok(())
    }
}

/// Where a command came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// The specialised solver's optimum.
    Ipm,
    /// Clarabel's optimum.
    Clarabel,
    /// The unconstrained optimum projected onto the limits (every solver failed).
    Fallback,
}

/// One tick's output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// Acceleration to send until the next tick: the model's less the air's push (finite,
    /// `|a| <= a_max`).
    pub acc: Vec3,
    /// Solver or fallback.
    pub source: Source,
}

/// Counters (read by logs and benchmarks).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct MpcStats {
    /// Ticks run.
    pub ticks: u64,
    /// Ticks that used the fallback.
    pub fallbacks: u64,
    /// Ticks where the specialised solver failed (Clarabel took over).
    pub ipm_failures: u64,
    /// Solver iterations, summed.
    pub iterations: u64,
    /// Largest iteration count of one tick.
    pub max_iterations: u32,
    /// Ticks whose unconstrained optimum met every limit (solved without an iteration).
    pub unconstrained: u64,
    /// Ticks settled on the last tick's active set (no interior-point iteration).
    pub active_set: u64,
}

/// The controller: prediction matrices, cost, the conic program and the fallback gain.
pub struct Mpc {
    profile: Profile,
    config: MpcConfig,
    /// ΘᵀQ (the tracking error to the negative linear cost) and H⁻¹ΘᵀQ (the unconstrained
    /// optimum's gain), with Ψ and Γ, one axis at a time.
    axis: PerAxis,
    h: Box<SMatrix<f64, NDU, NDU>>,
    program: Program,
    ipm: Ipm,
    clarabel: ClarabelQp,
    last: Vec3,
    stats: MpcStats,
    du: Increments,
    /// The air's velocity the speed limits are relative to (zero: ground speeds).
    wind: Vec3,
    /// The acceleration the air adds to what is sent ([`Mpc::set_push`]).
    push: Vec3,
}

impl Mpc {
    /// Builds the controller (validated profile and config).
    pub fn new(profile: Profile, config: MpcConfig) -> Result<Self, MpcError> {
        profile.validate()?;
        config.validate()?;
        let cond = Condensed::new(config.dt);
        let mut qdiag = Stacked::zeros();
        for i in 0..HZ {
            for a in 0..3 {
                qdiag[6 * i + a] = config.q_pos;
                qdiag[6 * i + 3 + a] = config.q_vel;
            }
        }
        let theta = &*cond.theta;
        let g: Box<SMatrix<f64, NDU, NZ>> =
            Box::new(theta.transpose() * SMatrix::<f64, NZ, NZ>::from_diagonal(&qdiag));
        let mut h: SMatrix<f64, NDU, NDU> = *g * theta;
        for i in 0..NDU {
            h[(i, i)] += config.r_du;
        }
        let chol = h.cholesky().ok_or(MpcError::NotPositiveDefinite)?;
        let k = Box::new(chol.solve(&*g));
        let du_max = if config.du_max > 0.0 {
            config.du_max
        } else {
            profile.a_max
        };
        let limits = Limits {
            a_max: profile.a_max,
            v_max: profile.v_max,
            v_min: profile.v_min,
            du_max,
        };
        let program = Program::new(&cond, limits);
        let bounds = Bounds {
            max_iter: config.max_iter,
            tolerance: config.tolerance,
            time_limit: config.time_limit_ms * 1e-3,
        };
        let clarabel = ClarabelQp::new(&program, &h, profile.v_min > 0.0, bounds)?;
        let ipm = Ipm::new(&h, config.max_iter, config.tolerance);
        Ok(Mpc {
            profile,
            config,
            axis: PerAxis::new(&cond, &g, &k),
            h: Box::new(h),
            program,
            ipm,
            clarabel,
            last: Vec3::zeros(),
            stats: MpcStats::default(),
            du: Increments::zeros(),
            wind: Vec3::zeros(),
            push: Vec3::zeros(),
        })
    }

    /// The profile it enforces.
    pub fn profile(&self) -> &Profile {
        &self.profile
    }

    /// The control period, seconds.
    pub fn dt(&self) -> f64 {
        self.config.dt
    }

    /// Counters so far.
    pub fn stats(&self) -> MpcStats {
        self.stats
    }

    /// The air's velocity (m/s, z up) the speed limits hold in from now: a fixed-wing's are
    /// airspeed limits, `v - wind`. Zero (the default, and for anything not finite): they
    /// bound the ground speed.
    pub fn set_wind(&mut self, wind: Vec3) {
        self.wind = if wind.iter().all(|c| c.is_finite()) {
            wind
        } else {
            Vec3::zeros()
        };
    }

    /// The air's velocity the speed limits are relative to ([`Mpc::set_wind`]).
    pub fn wind(&self) -> Vec3 {
        self.wind
    }

    /// The acceleration (m/s²) the air adds to whatever is sent, as estimated from now on:
    /// the model's acceleration is the command plus it, so the acceleration limit bounds
    /// the command, `a - push`, and [`Mpc::control`] answers the command. Zero (the default,
    /// and for anything not finite): no push, the command is the model's acceleration. Held
    /// within `a_max`.
    pub fn set_push(&mut self, push: Vec3) {
        self.push = if push.iter().all(|c| c.is_finite()) {
            safety::clamp_norm(push, self.profile.a_max)
        } else {
            Vec3::zeros()
        };
    }

    /// Forgets the previous command (after a pause in control).
    pub fn reset(&mut self, last: Vec3) {
        self.ipm.forget();
        self.last = if last.iter().all(|c| c.is_finite()) {
            safety::clamp_norm(last, self.profile.a_max)
        } else {
            Vec3::zeros()
        };
    }

    /// The unconstrained optimum's first acceleration, not limited.
    pub fn unconstrained(&self, state: &State, horizon: &Horizon) -> Vec3 {
        let t = self.axis.terms(state, &self.last, horizon);
        self.last + t.unconstrained.fixed_rows::<3>(0)
    }

    /// This tick's cost terms with the program written for them, and the velocity through
    /// the air the limits bound.
    fn prepare(&mut self, state: &State, horizon: &Horizon) -> (Terms, Vec3) {
        let terms = self.axis.terms(state, &self.last, horizon);
        let air_vel = state.vel - self.wind;
        let dir = direction(&air_vel, horizon);
        self.program.update(
            &terms.free,
            &self.last,
            &dir,
            dir.dot(&air_vel),
            &self.wind,
            &self.push,
        );
        (terms, air_vel)
    }

    /// One control tick: the acceleration to apply now.
    pub fn control(&mut self, state: &State, horizon: &Horizon) -> Command {
        self.stats.ticks += 1;
        let (
            Terms {
                lin, unconstrained, ..
            },
            air_vel,
        ) = self.prepare(state, horizon);
        let mut source = Source::Fallback;
        let mut iters = 0;
        if self.config.solver == SolverKind::Ipm {
            match self
                .ipm
                .solve(&self.h, &self.program, &lin, &unconstrained, &mut self.du)
            {
                Ok(()) => source = Source::Ipm,
                Err(_) => self.stats.ipm_failures += 1,
            }
            iters += self.ipm.last_iterations;
            self.stats.unconstrained += u64::from(self.ipm.last_unconstrained);
            self.stats.active_set += u64::from(self.ipm.last_active_set);
        }
        if source == Source::Fallback
            && self
                .clarabel
                .solve(&self.program, &lin, &mut self.du)
                .is_ok()
        {
            source = Source::Clarabel;
        }
        if source != Source::Ipm {
            iters += self.clarabel.last_iterations;
        }
        self.stats.iterations += u64::from(iters);
        self.stats.max_iterations = self.stats.max_iterations.max(iters);
        let raw = if source == Source::Fallback {
            self.stats.fallbacks += 1;
            self.last + unconstrained.fixed_rows::<3>(0)
        } else {
            self.last + self.du.fixed_rows::<3>(0)
        };
        let acc = safety::limit_pushed(&raw, &self.push, &air_vel, &self.profile, self.config.dt);
        // The model's acceleration: what is sent and what the air adds.
        self.last = acc + self.push;
        Command { acc, source }
    }

    /// Solves this tick's program with both solvers (for validation): the specialised
    /// solver's and Clarabel's first acceleration, before limiting.
    pub fn compare_solvers(
        &mut self,
        state: &State,
        horizon: &Horizon,
    ) -> (Option<Vec3>, Option<Vec3>) {
        let (
            Terms {
                lin, unconstrained, ..
            },
            _,
        ) = self.prepare(state, horizon);
        let (mut a, mut b) = (Increments::zeros(), Increments::zeros());
        let ipm = self
            .ipm
            .solve(&self.h, &self.program, &lin, &unconstrained, &mut a);
        let cla = self.clarabel.solve(&self.program, &lin, &mut b);
        (
            ipm.ok().map(|_| self.last + a.fixed_rows::<3>(0)),
            cla.ok().map(|_| self.last + b.fixed_rows::<3>(0)),
        )
    }

    /// Horizon length (steps) and control horizon, for reports.
    pub fn horizons() -> (usize, usize) {
        (HZ, HU)
    }
}

/// Unit direction for the minimum-speed halfspace: the current velocity (through the air),
/// or the reference's first velocity when the vehicle is (nearly) still.
fn direction(vel: &Vec3, horizon: &Horizon) -> Vec3 {
    if vel.norm() > 0.5 {
        return vel.normalize();
    }
    let r = horizon.vel[0];
    if r.norm() > 1e-6 {
        r.normalize()
    } else {
        Vec3::x()
    }
}

#[cfg(test)]
mod push_tests;
#[cfg(test)]
mod wind_tests;
