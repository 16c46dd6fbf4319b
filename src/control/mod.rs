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
//! - **engage** ([`Engage`]) after a second of streaming, once per request when `auto_engage`
//!   is on and only with a guide (no plan: no mode, arm or take-off command), in the stack's
//!   own terms ([`dialect`]), handing over to the pilot on an override.
//!
//! The goto loop (a fleet of one), the surveillance loop (one core per vehicle) and the
//! offline closed loop (`sim::simulate`) all run this one tick.
//!
//! May import: `flight`, `mpc`, `surveil` (the airframe split) and the model crate; never the
//! daemon, whose tasks adapt it.

mod carrot;
pub mod dialect;
pub mod disturbance;
mod engage;
pub mod headway;
mod holds;
pub mod jump;
pub mod lean;
pub mod off_path;
mod push;
pub mod streams;
mod tick_io;
mod tracking;
pub mod uncertain;
pub mod vtol;

pub use carrot::{
    CARROT_AHEAD_S, CARROT_EDGE_BUFFER_M, CARROT_MIN_M, CARROT_PERIOD_S, CARROT_REFUSAL_SAID_S,
    LOITER_RADIUS_M, carrot_margin,
};
pub use dialect::{Airframe, AutopilotChoice, Dialect, Identity, Refusal, SetpointKind};
pub use engage::{Change, Engage, EngageCommand, Heard, MAX_BACKOFF_S, Phase};
pub use lean::Attitude;
pub use streams::{Known, MIN_ENGAGE_RATE_HZ, RateMeter, StreamRequest, StreamRequests};
pub use tick_io::{
    ATTITUDE_MAX_AGE_S, Events, Guide, LANDED_STATE_MAX_AGE_S, Observation, SIGMA_MAX_AGE_S, Tick,
    Track, WIND_MAX_AGE_S,
};
pub use vtol::{VtolState, Withheld, WithheldChange};

use skylane_model::fixed_wing::FwLimits;

use crate::geometry::Vec3;
use crate::mpc::{Horizon, Mpc, MpcConfig, MpcError, MpcStats, safety};
use crate::vehicle::{Profile, ProfileKind, State};
use disturbance::DisturbanceObserver;
use headway::{Headway, Sample};
use jump::JumpWatch;
use off_path::OffPathWatch;
use uncertain::UncertainWatch;

/// A rollout reference is flown only while it reaches this far (seconds) past now: a shorter
/// one means the planner stalled.
pub const MIN_REFERENCE_AHEAD_S: f64 = 2.0;

/// Streaming this long (seconds) before the engage commands start.
pub const ENGAGE_AFTER_S: f64 = 1.0;

/// An ArduCopter take-off climbs at least this far (metres) above where it is.
pub const MIN_TAKEOFF_M: f64 = 2.0;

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
    /// Switch to the stack's control mode and arm by ourselves, once per request, once there
    /// is a guide.
    pub auto_engage: bool,
    /// Which stack's rules to follow (`mavlink.autopilot`).
    pub autopilot: AutopilotChoice,
    /// Without a guide.
    pub hold: Hold,
    /// The fixed-wing airframe split applied after the MPC (surveillance), if any.
    pub airframe: Option<FwLimits>,
}

impl ControlSettings {
    /// A goto mission's vehicle: multicopters brake without a plan, fixed-wings coast; the
    /// autopilot's stack from its heartbeat (see [`ControlSettings::autopilot`]).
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
            autopilot: AutopilotChoice::Auto,
            hold,
            airframe: None,
        }
    }
}

/// Longest gap, seconds, over which a measured state is carried forward to the tick.
pub const MAX_PREDICT_S: f64 = 0.1;

/// One vehicle's controller.
pub struct VehicleControl {
    settings: ControlSettings,
    mpc: Mpc,
    horizon: Horizon,
    engage: Engage,
    streams: StreamRequests,
    low_rate_said: bool,
    stale: bool,
    streaming_since: Option<f64>,
    carrot_at: f64,
    carrots_held: bool,
    carrot_refusal_said: Option<f64>,
    engage_held: bool,
    withheld: Option<Withheld>,
    /// The acceleration last sent (what the autopilot flies between two ticks).
    sent: Vec3,
    /// The air's disturbance (`mpc.disturbance_bandwidth` above 0, multicopters only).
    disturbance: Option<DisturbanceObserver>,
    /// The judge of headway against the air (multicopters only, [`headway`]).
    headway: Option<Headway>,
    /// The watches for steps in the position estimate ([`jump`]) and for its reported
    /// accuracy ([`uncertain`]), and the flown plan's buffer.
    jumps: JumpWatch,
    uncertain: UncertainWatch,
    buffer_m: f64,
    /// The watch on the margin the buffer leaves ([`off_path`], multicopters only).
    off_path: Option<OffPathWatch>,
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
    pub fn new(settings: ControlSettings) -> Result<Self, MpcError> {
        let mpc = Mpc::new(settings.profile, settings.mpc.clone())?;
        let omega = settings.mpc.disturbance_bandwidth;
        let multicopter = settings.profile.kind == ProfileKind::Multicopter;
        let own = multicopter && settings.airframe.is_none();
        let a_max = settings.profile.a_max;
        let disturbance = (omega > 0.0 && own).then(|| DisturbanceObserver::new(omega, a_max));
        let headway = own.then(|| Headway::new(a_max));
        let off_path = own.then(OffPathWatch::default);
        let mut engage = Engage::default();
        if settings.auto_engage {
            engage.request();
        }
        Ok(VehicleControl {
            settings,
            mpc,
            horizon: Horizon::default(),
            engage,
            streams: StreamRequests::default(),
            low_rate_said: false,
            stale: false,
            streaming_since: None,
            carrot_at: f64::NEG_INFINITY,
            carrots_held: false,
            carrot_refusal_said: None,
            engage_held: false,
            withheld: None,
            sent: Vec3::zeros(),
            disturbance,
            headway,
            jumps: JumpWatch::default(),
            uncertain: UncertainWatch::default(),
            buffer_m: 0.0,
            off_path,
        })
    }

    /// The air's disturbance as estimated now, m/s² (`None`: not estimated).
    pub fn disturbance(&self) -> Option<Vec3> {
        self.disturbance.as_ref().map(DisturbanceObserver::estimate)
    }

    /// Holds engaging (no mode, arm or take-off command; setpoints still stream) while `held`:
    /// the goto mission waits for the autopilot's geofence.
    pub fn hold_engage(&mut self, held: bool) {
        self.engage_held = held;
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

    /// A new goal or target: engage again (clearing an override) if `auto_engage` is on;
    /// carrots held after a refusal flow again.
    pub fn request_engage(&mut self) {
        self.carrots_held = false;
        if let Some(h) = self.headway.as_mut() {
            h.reset();
        }
        if self.settings.auto_engage {
            self.engage.request();
            self.low_rate_said = false;
        }
    }

    /// Where engaging stands.
    pub fn engage_phase(&self) -> Phase {
        self.engage.phase()
    }

    /// The vehicle's dialect as the settings read its heartbeat (`None`: none heard yet).
    /// A vehicle that is not the profile's airframe is refused; a PX4 VTOL is flown as the
    /// profile's airframe (in the `vtol_state` that airframe flies in: [`vtol`]).
    pub fn dialect(&self, obs: &Observation) -> Option<Result<Dialect, Refusal>> {
        let fixed_wing = self.settings.profile.kind == ProfileKind::FixedWing;
        let airframe = if fixed_wing {
            Airframe::Plane
        } else {
            Airframe::Copter
        };
        obs.identity.map(|id| {
            dialect::detect(self.settings.autopilot, id).and_then(|d| {
                if d.vtol {
                    Ok(Dialect { airframe, ..d })
                } else if d.airframe == airframe {
                    Ok(d)
                } else {
                    Err(Refusal::Profile(d, fixed_wing))
                }
            })
        })
    }

    /// One tick at simulated time `now`.
    pub fn tick(&mut self, now: f64, obs: &Observation, guide: Guide<'_>) -> Tick {
        let mut tick = Tick::default();
        let dialect = self.dialect(obs);
        if let Some(Ok(d)) = &dialect {
            let known = Known {
                vtol_state: obs.vtol_state.is_some(),
                estimator: obs.estimator_report,
                attitude: obs.attitude.is_some(),
                landed: obs.on_ground.is_some(),
            };
            tick.streams = self.streams.due(now, d, obs.position_rate_hz, known);
            tick.events.estimator_unheard =
                self.settings.mpc.estimate_sigmas > 0.0 && self.streams.estimator_unheard(now);
        }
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
            if let Some(d) = self.disturbance.as_mut() {
                d.reset();
            }
            self.jumps.reset();
            return tick;
        }
        ev.fresh = true;
        self.watch_estimate(obs, ev);
        if self.stale {
            self.stale = false;
            ev.resumed = true;
            self.mpc.reset(Vec3::zeros());
        }
        // A VTOL in a state whose controller does not fly this profile's setpoints: nothing.
        let fixed_wing = self.settings.profile.kind == ProfileKind::FixedWing;
        let withheld = match &dialect {
            Some(Ok(d)) if d.vtol => vtol::withheld(obs.vtol_state, fixed_wing),
            _ => None,
        };
        if withheld != self.withheld {
            self.withheld = withheld;
            ev.withheld = withheld.map_or(WithheldChange::Ended, WithheldChange::Started);
        }
        if withheld.is_some() {
            self.streaming_since = None;
            self.mpc.reset(Vec3::zeros());
            // The air's push on a VTOL's other airframe is not this one's.
            if let Some(d) = self.disturbance.as_mut() {
                d.reset();
            }
            return tick;
        }
        // From the instant it was measured to now, under the acceleration last sent: the MPC
        // starts where the vehicle is when the setpoint leaves.
        // (None sent this tick, nothing to carry into the next.)
        let sent = std::mem::replace(&mut self.sent, Vec3::zeros());
        // What the vehicle does under the last command: that command and the air's push
        // (from the difference between skylane's setpoints and the telemetry while the
        // autopilot flies them, from its lean while it flies itself: `push.rs`).
        let flown = obs.armed
            && !self.engage.taking_off()
            && matches!(&dialect, Some(Ok(d)) if d.in_control(obs.custom_mode));
        let pushed = self.observe_push(obs, flown, sent, ev);
        let gap = obs.at.map_or(0.0, |at| now - at).clamp(0.0, MAX_PREDICT_S);
        let predicted = State {
            pos: obs.state.pos + obs.state.vel * gap + pushed * (0.5 * gap * gap),
            vel: obs.state.vel + pushed * gap,
        };
        let state = &predicted;
        if fixed_wing {
            // A fixed-wing's limits are airspeed limits: relative to the autopilot's wind.
            self.mpc.set_wind(obs.wind.unwrap_or_else(Vec3::zeros));
        }
        let dt = self.mpc.dt();
        let profile = self.settings.profile;
        let mut first_altitude = None;
        let mut ahead = None;
        if !matches!(guide, Guide::Path(..)) {
            // No path, nothing to make headway on: judged afresh on the next one.
            self.no_path();
        }
        let acc = match guide {
            Guide::Path(reference, goal) => {
                let hold = self.headway.as_ref().and_then(Headway::hold);
                let acc = match hold {
                    Some(at) => headway::hold_at(&at, state, self.disturbance(), &profile, dt),
                    None => {
                        let push = self.disturbance().map_or(0.0, |d| d.norm());
                        reference.set_authority(profile.a_max - push, profile.a_max, fixed_wing);
                        reference.horizon(state, dt, &mut self.horizon);
                        ev.off_path = self.watch_margin(now, reference.off_path(), flown);
                        self.track(state, obs.heading, ev)
                    }
                };
                let asked = if hold.is_some() {
                    0.0
                } else {
                    self.horizon.vel[0].norm()
                };
                let sample = Sample {
                    now,
                    pos: state.pos,
                    progress: reference.progress(),
                    asked_mps: asked,
                    command: acc.norm(),
                    push: self.disturbance(),
                };
                ev.headway = self.judge_headway(flown, &sample, acc);
                ev.holding = self.holding();
                ev.at_goal =
                    reference.finished() && crate::flight::arrived(profile.kind, state, &goal);
                first_altitude = Some(reference.first_altitude());
                ahead = carrot::ahead(&self.horizon, dt);
                acc
            }
            Guide::Rollout(r) if r.end() - now >= MIN_REFERENCE_AHEAD_S => {
                r.horizon(now, dt, &mut self.horizon);
                first_altitude = self.horizon.pos.last().map(|p| p.z);
                ahead = carrot::ahead(&self.horizon, dt);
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
        let since = *self.streaming_since.get_or_insert(now);
        let rate = obs.position_rate_hz.unwrap_or(0.0);
        let starved = self.engage.phase() == Phase::Engaging
            && matches!(dialect, Some(Ok(_)))
            && rate < MIN_ENGAGE_RATE_HZ;
        if starved {
            // Not below 10 Hz: the autopilot would see a stream with gaps and leave the mode.
            if !self.low_rate_said && now - since >= ENGAGE_AFTER_S {
                self.low_rate_said = true;
                tick.events.engage = Change::LowRate(rate);
            }
        } else if now - since >= ENGAGE_AFTER_S && !self.engage_held {
            let heard = Heard {
                armed: obs.armed,
                mode: obs.custom_mode,
                altitude: state.pos.z,
                climb_rate: state.vel.z,
                home_z: obs.home_z.filter(|z| z.is_finite()),
            };
            let takeoff_alt = first_altitude.map(|z| z.max(state.pos.z + MIN_TAKEOFF_M));
            let (command, change) = self.engage.step(now, dialect, heard, takeoff_alt);
            if matches!(change, Change::Engaged | Change::Resumed) {
                // Control handed (back) to us: the carrots flow again.
                self.carrots_held = false;
            }
            tick.command = command;
            tick.events.engage = change;
        }
        if self.engage.taking_off() {
            // The MPC starts afresh from the hover the take-off ends in.
            tick.events.taking_off = true;
            self.mpc.reset(Vec3::zeros());
            return tick;
        }
        if matches!(dialect, Some(Err(_))) {
            // Refused: nothing that could fly it, should anyone select the mode.
            return tick;
        }
        let kind = match &dialect {
            Some(Ok(d)) => d.setpoint_kind(),
            _ if profile.kind == ProfileKind::FixedWing => SetpointKind::Track,
            _ => SetpointKind::Acceleration,
        };
        if kind == SetpointKind::Carrot {
            // Only in GUIDED: elsewhere ArduPlane fails a DO_REPOSITION.
            let guided = matches!(&dialect, Some(Ok(d)) if d.in_control(obs.custom_mode));
            let finite = |p: &Vec3| p.iter().all(|c| c.is_finite());
            let ahead = ahead.filter(finite);
            let due = now - self.carrot_at >= CARROT_PERIOD_S;
            if guided && obs.armed && !self.carrots_held && due && ahead.is_some() {
                tick.carrot = ahead;
                tick.carrot_on_plan = self.horizon.pos.last().copied().filter(finite);
                self.carrot_at = now;
            }
            return tick;
        }
        tick.setpoint = Some(acc);
        self.sent = acc;
        if kind == SetpointKind::Track {
            tick.track = Some(Track {
                pos: state.pos + state.vel * dt + acc * (0.5 * dt * dt),
                vel: state.vel + acc * dt,
            });
        }
        tick
    }
}

#[cfg(test)]
mod carrot_tests;
#[cfg(test)]
mod disturbance_tests;
#[cfg(test)]
mod stack_tests;
#[cfg(test)]
mod tests;
#[cfg(test)]
mod tick_tests;
