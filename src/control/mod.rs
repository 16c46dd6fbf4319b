//! The vehicle-control core: one vehicle's fast-loop decisions, pure (no clock, no I/O, no
//! allocation per tick). Each [`VehicleControl::tick`] takes the time, the vehicle's newest
//! telemetry and its guide (a path, a rollout, or nothing) and returns at most one setpoint,
//! at most one engage command and what happened ([`Events`]):
//!
//! - **stale**: telemetry older than `stale_after_s` stops the setpoints (the autopilot's own
//!   offboard failsafe takes over); the first fresh sample resumes them with the MPC reset;
//! - **hold** without a guide: a multicopter brakes, a fixed-wing goto coasts (zero
//!   acceleration), a surveillance vehicle gets nothing ([`Hold`]);
//! - **track**: the reference's horizon through the MPC, then (surveillance) the fixed-wing
//!   airframe split;
//! - **last check**: a command that is not finite or exceeds `a_max` never leaves;
//! - **arrival** ([`crate::flight::arrived`]) once the path is finished;
//! - **engage** ([`Engage`]) after a second of streaming, when `auto_engage` is on.
//!
//! The goto loop (a fleet of one), the surveillance loop (one core per vehicle) and the
//! offline closed loop (`sim::simulate`) all run this one tick.

mod engage;

pub use engage::{Engage, EngageCommand, MAX_BACKOFF_S, PX4_OFFBOARD};

use skylane_model::fixed_wing::FwLimits;

use crate::geometry::Vec3;
use crate::mpc::reference::PathReference;
use crate::mpc::{Horizon, Mpc, MpcConfig, MpcStats, Source, safety};
use crate::surveil::{Reference, airframe_limit};
use crate::vehicle::{Profile, ProfileKind, State};

/// A rollout reference is flown only while it reaches this far (seconds) past now: a shorter
/// one means the planner stalled.
pub const MIN_REFERENCE_AHEAD_S: f64 = 2.0;

/// Streaming this long (seconds) before the engage commands start.
pub const ENGAGE_AFTER_S: f64 = 1.0;

/// What to send while there is no guide.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Hold {
    /// Brake to a stop and hold (a multicopter).
    Brake,
    /// Zero acceleration: fly on straight (a fixed-wing on a goto mission).
    Coast,
    /// Send nothing: the autopilot's own failsafe or loiter flies (a surveillance vehicle).
    Silent,
}

/// How one vehicle is controlled.
#[derive(Debug, Clone)]
pub struct ControlSettings {
    /// The MPC's limits.
    pub profile: Profile,
    /// The MPC.
    pub mpc: MpcConfig,
    /// Telemetry older than this (simulated seconds) stops the setpoints.
    pub stale_after_s: f64,
    /// Arm and switch to OFFBOARD by ourselves.
    pub auto_engage: bool,
    /// Without a guide.
    pub hold: Hold,
    /// The fixed-wing airframe split applied after the MPC (surveillance), if any.
    pub airframe: Option<FwLimits>,
}

impl ControlSettings {
    /// A goto mission's vehicle: multicopters brake without a plan, fixed-wings coast.
    pub fn goto(profile: Profile, mpc: MpcConfig, stale_after_s: f64, auto_engage: bool) -> Self {
        let hold = match profile.kind {
            ProfileKind::Multicopter => Hold::Brake,
            ProfileKind::FixedWing => Hold::Coast,
        };
        ControlSettings {
            profile,
            mpc,
            stale_after_s,
            auto_engage,
            hold,
            airframe: None,
        }
    }
}

/// The newest telemetry of the vehicle, as the core needs it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Observation {
    /// Position and velocity, z up.
    pub state: State,
    /// When it was measured, simulated seconds (`None`: never).
    pub at: Option<f64>,
    /// Heading (radians from north), for the airframe split when too slow for a track.
    pub heading: f64,
    /// Armed, from the heartbeat.
    pub armed: bool,
    /// The autopilot's custom mode, from the heartbeat.
    pub custom_mode: u32,
}

/// What the vehicle follows this tick.
#[derive(Debug)]
pub enum Guide<'a> {
    /// Nothing: hold ([`Hold`]).
    None,
    /// A goto plan's path reference and its goal.
    Path(&'a mut PathReference, Vec3),
    /// A surveillance rollout (time-indexed).
    Rollout(&'a Reference),
}

/// What happened in a tick (each true at most on the tick it happened, except `fresh` and
/// `at_goal`, which are states).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Events {
    /// Telemetry was fresh this tick.
    pub fresh: bool,
    /// Telemetry just went stale: setpoints stop.
    pub went_stale: bool,
    /// Telemetry just came back: setpoints resume.
    pub resumed: bool,
    /// The MPC fell back to the unconstrained optimum projected on the limits.
    pub fallback: bool,
    /// A command failed the last check (not finite, or beyond `a_max`) and was not sent.
    pub refused: bool,
    /// The path is finished and the vehicle is at its goal ([`crate::flight::arrived`]).
    pub at_goal: bool,
    /// The heartbeat just confirmed armed and OFFBOARD.
    pub engaged: bool,
}

/// One tick's outcome.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Tick {
    /// The acceleration setpoint to send (finite, `|a| <= a_max`), if any.
    pub setpoint: Option<Vec3>,
    /// An engage command to send, if one is due.
    pub command: Option<EngageCommand>,
    /// What happened.
    pub events: Events,
}

/// One vehicle's controller.
pub struct VehicleControl {
    settings: ControlSettings,
    mpc: Mpc,
    horizon: Horizon,
    engage: Engage,
    stale: bool,
    streaming_since: Option<f64>,
}

impl std::fmt::Debug for VehicleControl {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VehicleControl")
            .field("settings", &self.settings)
            .field("stale", &self.stale)
            .field("streaming_since", &self.streaming_since)
            .finish_non_exhaustive()
    }
}

impl VehicleControl {
    /// A controller for `settings` (errors: invalid profile or MPC settings).
    pub fn new(settings: ControlSettings) -> Result<Self, String> {
        let mpc = Mpc::new(settings.profile, settings.mpc.clone())?;
        Ok(VehicleControl {
            settings,
            mpc,
            horizon: Horizon::default(),
            engage: Engage::default(),
            stale: false,
            streaming_since: None,
        })
    }

    /// The MPC's model step, seconds.
    pub fn dt(&self) -> f64 {
        self.mpc.dt()
    }

    /// The MPC's counters.
    pub fn mpc_stats(&self) -> MpcStats {
        self.mpc.stats()
    }

    /// The settings.
    pub fn settings(&self) -> &ControlSettings {
        &self.settings
    }

    /// One tick at simulated time `now`.
    pub fn tick(&mut self, now: f64, obs: &Observation, guide: Guide<'_>) -> Tick {
        let mut tick = Tick::default();
        let ev = &mut tick.events;
        let fresh = obs
            .at
            .is_some_and(|at| now - at <= self.settings.stale_after_s);
        if !fresh {
            if !self.stale && obs.at.is_some() {
                self.stale = true;
                ev.went_stale = true;
            }
            self.streaming_since = None;
            return tick;
        }
        ev.fresh = true;
        if self.stale {
            self.stale = false;
            ev.resumed = true;
            self.mpc.reset(Vec3::zeros());
        }
        let state = &obs.state;
        let dt = self.mpc.dt();
        let profile = self.settings.profile;
        let acc = match guide {
            Guide::Path(reference, goal) => {
                reference.horizon(state, dt, &mut self.horizon);
                let acc = self.track(state, obs.heading, ev);
                ev.at_goal =
                    reference.finished() && crate::flight::arrived(profile.kind, state, &goal);
                acc
            }
            Guide::Rollout(r) if r.end() - now >= MIN_REFERENCE_AHEAD_S => {
                r.horizon(now, dt, &mut self.horizon);
                self.track(state, obs.heading, ev)
            }
            Guide::Rollout(_) | Guide::None => match self.settings.hold {
                Hold::Brake => safety::limit(&(-state.vel * 0.8), &state.vel, &profile, dt),
                Hold::Coast => Vec3::zeros(),
                Hold::Silent => {
                    if self.streaming_since.take().is_some() {
                        self.mpc.reset(Vec3::zeros());
                    }
                    return tick;
                }
            },
        };
        // The last check before anything leaves: finite and within the limit.
        if !acc.iter().all(|c| c.is_finite()) || acc.norm() > profile.a_max * (1.0 + 1e-9) {
            ev.refused = true;
            return tick;
        }
        tick.setpoint = Some(acc);
        let since = *self.streaming_since.get_or_insert(now);
        if self.settings.auto_engage && now - since >= ENGAGE_AFTER_S {
            tick.command = self.engage.step(now, obs.armed, obs.custom_mode);
            tick.events.engaged = self.engage.confirmed(obs.armed, obs.custom_mode);
        }
        tick
    }

    /// The MPC on the horizon already filled in, then the airframe split (if any).
    fn track(&mut self, state: &State, heading: f64, ev: &mut Events) -> Vec3 {
        let cmd = self.mpc.control(state, &self.horizon);
        ev.fallback = cmd.source == Source::Fallback;
        match &self.settings.airframe {
            Some(lim) => {
                let acc = airframe_limit(&cmd.acc, &state.vel, heading, lim);
                // The MPC's next increment starts from what is actually flown.
                self.mpc.reset(acc);
                acc
            }
            None => cmd.acc,
        }
    }
}

#[cfg(test)]
mod tests;
