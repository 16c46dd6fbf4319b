//! What a control loop's wait reporter ([`super::waits`]) reads of one vehicle at each tick,
//! and the saying of it: the goto loop's one vehicle and each fleet vehicle. The reporter is
//! pure; this adapter reads the loop's core, telemetry and shared flags into a
//! [`super::waits::Seen`] and tells what is due (journal, STATUSTEXT).

use std::sync::atomic::Ordering;

use mavlink::dialects::ardupilotmega::MavSeverity;
use tokio::sync::mpsc;

use super::anchor::{LocalFrame, OriginRequests, OriginWait};
use super::waits::{FenceStage, MissionWait, Moment, NoPlan, Saying, Seen, Waits};
use super::{Outgoing, Shared, Telemetry};
use crate::control::{ENGAGE_AFTER_S, MIN_ENGAGE_RATE_HZ, Phase, VehicleControl};

/// What only the goto loop knows: its fence and its plan.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct GotoSeen {
    /// The fence task has settled (downloaded and read, or unanswered).
    pub settled: bool,
    /// The fence is not understood (the fence task says why itself).
    pub blocked: bool,
    /// A new plan, or none, came this tick.
    pub replanned: bool,
    /// A plan is flown.
    pub planned: bool,
    /// There is a goal.
    pub goal: bool,
}

/// One vehicle's waits, with what they need to remember between ticks.
#[derive(Debug, Clone)]
pub struct LoopWaits {
    waits: Waits,
    bounded: OriginWait,
    fresh_since: Option<f64>,
    failures_at_plan: u64,
    vehicle: Option<u8>,
}

impl LoopWaits {
    /// For a vehicle whose world without origin waits `origin_wait_s` for the EKF origin;
    /// `vehicle` names a fleet vehicle (`None`: the goto mission's).
    pub fn new(origin_wait_s: f64, vehicle: Option<u8>) -> Self {
        LoopWaits {
            waits: Waits::default(),
            bounded: OriginWait::new(origin_wait_s),
            fresh_since: None,
            failures_at_plan: 0,
            vehicle,
        }
    }

    /// Raises what holds at `now` and tells what is due; `fresh`: the core had fresh
    /// telemetry this tick; `goto`: the goto loop's fence and plan.
    pub fn tick(
        &mut self,
        shared: &Shared,
        out: &mpsc::Sender<Outgoing>,
        (core, t, requests): (&VehicleControl, &Telemetry, &OriginRequests),
        fresh: bool,
        now: f64,
        goto: Option<GotoSeen>,
    ) {
        let mut seen = self.seen(shared, core, t, requests, fresh, now);
        if let Some(g) = goto {
            seen.fence = (!g.settled && !g.blocked)
                .then(|| FenceStage::from_u8(shared.fence_stage.load(Ordering::Relaxed)));
            seen.no_plan = self.no_plan(shared, g).filter(|_| !g.blocked);
            seen.mission = MissionWait::from_u32(shared.mission_wait.load(Ordering::Relaxed));
        }
        self.waits.raise_seen(&seen, now);
        if let Some(saying) = self.waits.next(now) {
            shared.tell(out, &saying, self.vehicle);
        }
    }

    /// Heard, the EKF origin awaited (with the bounded wait of a world without origin), a
    /// position rate too low to engage on, an override.
    fn seen(
        &mut self,
        shared: &Shared,
        core: &VehicleControl,
        t: &Telemetry,
        requests: &OriginRequests,
        fresh: bool,
        now: f64,
    ) -> Seen {
        let heard = t.identity.is_some() || t.heartbeat_at.is_some();
        let unanswered = requests.unanswered();
        let origin = if t.anchor.waiting() {
            Some((unanswered, None))
        } else {
            match self.bounded.at(now, heard, &t.anchor) {
                LocalFrame::In(left) if !shared.local_frame.load(Ordering::Relaxed) => {
                    Some((unanswered, Some(left)))
                }
                _ => None,
            }
        };
        if !fresh {
            self.fresh_since = None;
        }
        let since = *self.fresh_since.get_or_insert(now);
        let obs = t.observation(now);
        let dialect = core.dialect(&obs).and_then(Result::ok);
        let rate = obs.position_rate_hz.unwrap_or(0.0);
        // As the core: a low rate holds engaging once a second has streamed.
        let low = core.engage_phase() == Phase::Engaging
            && dialect.is_some()
            && fresh
            && now - since >= ENGAGE_AFTER_S
            && rate < MIN_ENGAGE_RATE_HZ;
        Seen {
            heard,
            origin,
            low_rate: low.then_some(rate),
            overridden: (core.engage_phase() == Phase::Overridden)
                .then(|| dialect.map_or("OFFBOARD", |d| d.control_mode_name())),
            ..Seen::default()
        }
    }

    /// Why the goto loop flies no plan: no goal (or the last ones refused), the planner still
    /// at it, or its last attempt failed (failures counted since the last plan).
    fn no_plan(&mut self, shared: &Shared, g: GotoSeen) -> Option<NoPlan> {
        let c = &shared.counters;
        let failures = c.plan_failures.load(Ordering::Relaxed);
        if g.replanned && g.planned {
            self.failures_at_plan = failures;
        }
        match (g.planned, g.goal) {
            (true, _) => None,
            (false, false) if c.goals_denied.load(Ordering::Relaxed) > 0 => {
                Some(NoPlan::GoalRefused)
            }
            (false, false) => Some(NoPlan::NoGoal),
            (false, true) if failures > self.failures_at_plan => Some(NoPlan::Failed),
            (false, true) => Some(NoPlan::Planning),
        }
    }
}

impl Shared {
    /// Says a wait's moment ([`super::waits::Waits::next`]): the journal and a STATUSTEXT to every
    /// peer; `vehicle` names a fleet vehicle.
    pub fn tell(&self, out: &mpsc::Sender<Outgoing>, saying: &Saying, vehicle: Option<u8>) {
        let who = vehicle.map_or_else(String::new, |id| format!("vehicle {id}: "));
        let line = saying.journal(&who);
        let severity = if saying.moment == Moment::Ended {
            tracing::info!("{line}");
            MavSeverity::MAV_SEVERITY_INFO
        } else {
            tracing::warn!("{line}");
            MavSeverity::MAV_SEVERITY_WARNING
        };
        self.say(out, severity, &saying.text(vehicle));
    }
}
