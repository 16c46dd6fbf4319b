//! The goto mission's fast task: a thin adapter around the vehicle-control core
//! ([`crate::control`]). On each new position ([`super::pacer`]) it hands the core the
//! clock's time, the newest telemetry and plan, and carries out what the core decides: one acceleration setpoint to
//! the autopilot, an engage command, STATUSTEXTs and counters for what happened, and a
//! systemd watchdog kick for each setpoint queued (so a stale link or a stuck loop stops the
//! kicks).

use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Duration;

use mavlink::dialects::ardupilotmega::{MavCmd, MavSeverity};
use tokio::sync::{mpsc, watch};
use tokio_util::sync::CancellationToken;

use super::anchor::OriginRequests;
use super::carrot::CarrotJournal;
use super::fence::Fence;
use super::loop_waits::{GotoSeen, LoopWaits};
use super::pacer::Pacer;
use super::{Dest, Outgoing, Shared, Telemetry, messages};
use crate::control::{
    Change, ControlSettings, Dialect, Events, Guide, Refusal, Tick, Track, VehicleControl,
    WithheldChange,
};
use crate::flight::FlightPlan;
use crate::geometry::Vec3;
use crate::mpc::reference::PathReference;
use crate::vehicle::Sample;

/// Runs until cancelled.
pub async fn run(
    shared: Arc<Shared>,
    mut tel: watch::Receiver<Telemetry>,
    mut plan: watch::Receiver<Option<Arc<FlightPlan>>>,
    goal: watch::Receiver<Option<Vec3>>,
    fence: watch::Receiver<Arc<Fence>>,
    out: mpsc::Sender<Outgoing>,
    cancel: CancellationToken,
) {
    let cfg = &shared.config;
    let settings = ControlSettings {
        autopilot: cfg.mavlink.autopilot,
        ..ControlSettings::goto(
            cfg.profile(),
            cfg.mpc.clone(),
            cfg.control.stale_after_s,
            cfg.mission.auto_engage,
        )
    };
    let Some(mut cores) = cores(&settings, 1, &cancel) else {
        return;
    };
    let target = (
        cfg.mavlink.autopilot_system,
        cfg.mavlink.autopilot_component,
    );
    // On each new position (at most control.rate_hz), not on a timer of its own.
    let mut pacer = Pacer::new(&shared);
    let mut requests = Requests::default();
    let mut origin = OriginRequests::default();
    let mut reference: Option<PathReference> = None;
    let mut waits = LoopWaits::new(cfg.mavlink.origin_wait_s, None);
    let mut carrots = CarrotJournal::default();
    let margin = crate::control::carrot_margin(&settings.profile);
    while let Some(started) = pacer.next(&shared, &mut tel, &cancel).await {
        let t = *tel.borrow();
        let replanned = plan.has_changed().unwrap_or(false);
        let Some(core) = cores.first_mut() else { break };
        if replanned {
            let latest = plan.borrow_and_update();
            reference = latest.as_ref().map(|p| p.reference());
            if let Some(p) = latest.as_ref() {
                core.set_planning_buffer(p.buffer);
            }
            // A refused carrot holds until a new plan: it is tried on the new one.
            core.resume_carrots();
        }
        let now = shared.now();
        // A goal from the ground is a new request to engage (and clears an override).
        if requests.changed(&shared) {
            core.request_engage();
        }
        carrot_refusal(&shared, &out, core, now);
        // A fence not understood: no plan is flown (a multicopter brakes and holds) and
        // nothing engages, until it is read (the fence task says why every 10 s).
        let blocked = shared.fence_blocked.load(Ordering::Relaxed);
        // The goal's generation, read before the goal: a goal sent meanwhile is newer.
        let began = shared.goal_tag.began();
        let guide = match (reference.as_mut(), *goal.borrow()) {
            (Some(r), Some(g)) if !blocked => Guide::Path(r, g),
            _ => Guide::None,
        };
        let obs = t.observation(now);
        let settled = shared.fence_settled.load(Ordering::Relaxed) && !blocked;
        core.hold_engage(!settled);
        let mut decided = core.tick(now, &obs, guide);
        if let Some(c) = decided.carrot {
            let on_plan = decided.carrot_on_plan;
            let f = &fence.borrow();
            let (send, line) = carrots.judge(f, obs.state.pos, c, on_plan, margin, now);
            if let Some((line, outside)) = line {
                tracing::warn!("{line}");
                if outside {
                    let text = "skylane: carrot outside fence, not sent";
                    shared.say(&out, MavSeverity::MAV_SEVERITY_WARNING, text);
                }
            }
            decided.carrot = send;
        }
        let ev = &decided.events;
        report(&shared, &out, ev, core.dialect(&obs), None);
        shared.holding.store(ev.holding, Ordering::Relaxed);
        if ev.went_stale || ev.resumed {
            shared.healthy.store(ev.resumed, Ordering::Relaxed);
        }
        // Only the goal this tick began on counts (the router or the mission may have handed
        // out a new one meanwhile); the flag is said once, cleared with each new goal.
        if ev.at_goal
            && shared.goal_tag.reached_at(began)
            && !shared.goal_reached.swap(true, Ordering::Relaxed)
        {
            tracing::info!("goal reached");
            shared.say(
                &out,
                MavSeverity::MAV_SEVERITY_INFO,
                "skylane: Goal reached",
            );
        }
        // Alive while setpoints flow, and while fresh telemetry asks for none (our take-off,
        // ArduPlane between carrots, a refused or withheld vehicle, no heartbeat yet).
        let quiet = ev.fresh
            && (t.identity.is_none() || decided.setpoint.is_none() && decided.carrot.is_none());
        let queued = send(&shared, &out, Dest::Autopilot, target, now, &decided, &t);
        let to = (Dest::Autopilot, target);
        ask_origin(&shared, &out, to, &t, &mut origin, now);
        let goto = GotoSeen {
            settled,
            blocked,
            replanned,
            planned: reference.is_some(),
            goal: goal.borrow().is_some(),
        };
        let fresh = ev.fresh;
        waits.tick(&shared, &out, (core, &t, &origin), fresh, now, Some(goto));
        if queued || quiet {
            shared.notify.watchdog(shared.clock.elapsed());
        }
        if let Some(acc) = decided.setpoint {
            record(&shared, &t, acc, started);
        }
        pacer.done(&shared, started);
    }
}

/// The autopilot's newest refusal of a carrot (the router's), acted on: the carrots hold
/// until a new plan, a new goal or the pilot hands control back, said once per burst (journal and
/// STATUSTEXT), never streamed on regardless.
fn carrot_refusal(
    shared: &Shared,
    out: &mpsc::Sender<Outgoing>,
    core: &mut VehicleControl,
    now: f64,
) {
    let refused = shared.carrot_refused.swap(0, Ordering::Relaxed);
    if let Some(result) = refused.checked_sub(1) {
        if core.carrot_refused(now) {
            tracing::warn!(
                "autopilot refused MAV_CMD_DO_REPOSITION with MAV_RESULT {result}: holding, no more \
                 carrots until a new plan, a new goal or control handed back (ArduPlane \
                 circles the last point it took)"
            );
            let text = "skylane: carrot refused, holding";
            shared.say(out, MavSeverity::MAV_SEVERITY_WARNING, text);
        }
    }
}

/// `n` vehicle-control cores for `settings` (a goto mission is a fleet of one); on an
/// invalid setting, logged, the daemon is stopped and `None` returned.
pub(super) fn cores(
    settings: &ControlSettings,
    n: usize,
    cancel: &CancellationToken,
) -> Option<Vec<VehicleControl>> {
    match (0..n)
        .map(|_| VehicleControl::new(settings.clone()))
        .collect::<Result<Vec<_>, _>>()
    {
        Ok(c) => Some(c),
        Err(e) => {
            tracing::error!("mpc setup: {e}");
            cancel.cancel();
            None
        }
    }
}

/// The fast loop's fixed rate (`control.rate_hz` of simulated time; missed ticks skipped) and
/// its overrun count.
pub(super) struct Ticker {
    interval: tokio::time::Interval,
    period: Duration,
}

/// The engage requests a loop has seen ([`Shared::engage_requests`]).
#[derive(Debug, Default)]
pub(super) struct Requests(u64);

impl Requests {
    /// True once for each new request since the last call.
    pub(super) fn changed(&mut self, shared: &Shared) -> bool {
        let n = shared.engage_requests.load(Ordering::Relaxed);
        std::mem::replace(&mut self.0, n) != n
    }
}

impl Ticker {
    /// The control rate of `shared`'s config.
    pub(super) fn new(shared: &Shared) -> Self {
        let period = shared.wall(1.0 / shared.config.control.rate_hz);
        let mut interval = tokio::time::interval(period);
        interval.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        Ticker { interval, period }
    }

    /// Waits for the next tick; its start on the daemon's clock, or `None` once cancelled.
    pub(super) async fn next(
        &mut self,
        shared: &Shared,
        cancel: &CancellationToken,
    ) -> Option<Duration> {
        tokio::select! {
            _ = cancel.cancelled() => None,
            _ = self.interval.tick() => Some(shared.clock.elapsed()),
        }
    }

    /// Counts an overrun if the tick that began at `started` took longer than the period.
    pub(super) fn done(&self, shared: &Shared, started: Duration) {
        super::pacer::count_overrun(shared, started, self.period);
    }
}

/// Counters and STATUSTEXTs for what a vehicle's core reports; `vehicle` names a fleet
/// vehicle (surveil), `None` is the goto mission's one vehicle.
pub(super) fn report(
    shared: &Shared,
    out: &mpsc::Sender<Outgoing>,
    ev: &Events,
    dialect: Option<Result<Dialect, Refusal>>,
    vehicle: Option<u8>,
) {
    let c = &shared.counters;
    let say = |sev, goto: &str, fleet: &str| match vehicle {
        None => shared.say(out, sev, goto),
        Some(id) => shared.say(out, sev, &format!("skylane: vehicle {id} {fleet}")),
    };
    let who = vehicle.map_or_else(String::new, |id| format!("vehicle {id}: "));
    if ev.went_stale {
        tracing::warn!(
            "{who}failsafe: telemetry older than {} s, setpoints stopped (the autopilot's \
             offboard failsafe takes over)",
            shared.config.control.stale_after_s
        );
        c.stale.fetch_add(1, Ordering::Relaxed);
        let text = "skylane: telemetry stale, setpoints stopped";
        say(
            MavSeverity::MAV_SEVERITY_CRITICAL,
            text,
            "stale, its setpoints stop",
        );
    }
    if ev.resumed {
        tracing::info!("{who}failsafe left: telemetry back, setpoints resumed");
        let text = "skylane: telemetry back, setpoints resumed";
        say(
            MavSeverity::MAV_SEVERITY_NOTICE,
            text,
            "back, setpoints resume",
        );
    }
    match ev.withheld {
        WithheldChange::None => {}
        WithheldChange::Started(why) => {
            tracing::warn!("{who}setpoints stopped: {why}");
            say(
                MavSeverity::MAV_SEVERITY_WARNING,
                why.text(),
                "VTOL state, no setpoints",
            );
        }
        WithheldChange::Ended => {
            tracing::info!("{who}the VTOL is in a state skylane flies: setpoints resume");
            let text = "skylane: VTOL state ok, setpoints resume";
            say(
                MavSeverity::MAV_SEVERITY_NOTICE,
                text,
                "VTOL state ok, setpoints",
            );
        }
    }
    super::holds_said::report(shared, out, ev, &who);
    if ev.fallback {
        c.solver_fallbacks.fetch_add(1, Ordering::Relaxed);
    }
    if ev.refused {
        c.refused_commands.fetch_add(1, Ordering::Relaxed);
    }
    let d = dialect.and_then(Result::ok);
    let control = d.map_or("OFFBOARD", |d| d.control_mode_name());
    let name = |mode: u32| d.map_or_else(|| format!("{mode}"), |d| d.mode_label(mode));
    match ev.engage {
        Change::None => {}
        Change::Engaged => {
            tracing::info!("{who}engaged: armed and in {control}");
            let text = format!("skylane: {control} engaged");
            say(MavSeverity::MAV_SEVERITY_INFO, &text, control);
        }
        Change::ModeOverride(from, to) => {
            tracing::warn!(
                "{who}override: mode {} -> {} not commanded by skylane (the pilot, a failsafe \
                 or a ground station); no more mode or arm commands until {control} is selected \
                 again or a new goal arrives",
                name(from),
                name(to)
            );
            let text = format!("skylane: override ({}), hands off", name(to));
            say(
                MavSeverity::MAV_SEVERITY_WARNING,
                &text,
                "override, hands off",
            );
        }
        Change::Disarmed => {
            tracing::warn!(
                "{who}override: disarmed by someone else; skylane will not arm again until a \
                 new goal arrives"
            );
            let text = "skylane: disarmed by pilot, hands off";
            say(
                MavSeverity::MAV_SEVERITY_WARNING,
                text,
                "disarmed, hands off",
            );
        }
        Change::Resumed => {
            tracing::info!("{who}override cleared: {control} selected again, armed");
            let text = format!("skylane: {control} again, flying");
            say(MavSeverity::MAV_SEVERITY_INFO, &text, "back in control");
        }
        Change::LowRate(hz) => {
            tracing::warn!(
                "{who}not engaging yet: LOCAL_POSITION_NED at {hz:.1} Hz, below {} Hz; asking \
                 the autopilot for {} Hz (PX4: MAV_n_MODE Onboard; ArduPilot: SRn_POSITION)",
                crate::control::MIN_ENGAGE_RATE_HZ,
                crate::control::streams::WANTED_RATE_HZ
            );
            // Said every 10 s while it holds by the loop's waits (`super::waits`).
        }
        Change::Refused(why) => {
            tracing::warn!("{who}will not engage: {why}");
            let text = match why {
                Refusal::NotFlying(_) => "skylane: plane not flying, take off first",
                _ => "skylane: will not engage this autopilot (see log)",
            };
            say(
                MavSeverity::MAV_SEVERITY_WARNING,
                text,
                "will not engage (see log)",
            );
        }
    }
}

/// Asks `t`'s autopilot for its EKF origin and home when due (the wait is said by the loop's
/// [`Waits`], from `requests`' count of the unanswered).
pub(super) fn ask_origin(
    shared: &Shared,
    out: &mpsc::Sender<Outgoing>,
    (dest, target): (Dest, (u8, u8)),
    t: &Telemetry,
    requests: &mut OriginRequests,
    now: f64,
) {
    if requests.due(now, t.heartbeat_at.is_some(), &t.anchor).ask {
        for msg in messages::origin_requests(target) {
            shared.queue(out, dest, msg);
        }
    }
}

/// The position on the Earth of world point `p`: through the world's or the EKF origin, or
/// without either from the newest GLOBAL_POSITION_INT (`None` if none is known).
fn on_earth(t: &Telemetry, p: &Vec3) -> Option<Option<(f64, f64, f64)>> {
    match t.anchor.world_to_global(p) {
        Some(g) => Some(Some((g.lat, g.lon, g.alt))),
        None => t.global.as_ref().map(|a| a.to_global(p)),
    }
}

/// Queues the core's setpoint (positions in the autopilot's local frame; a carrot placed on
/// the Earth) and engage command for `dest` (each counted only once queued); true if one was
/// queued.
pub(super) fn send(
    shared: &Shared,
    out: &mpsc::Sender<Outgoing>,
    dest: Dest,
    target: (u8, u8),
    now: f64,
    decided: &Tick,
    t: &Telemetry,
) -> bool {
    let mut queued = false;
    match decided.carrot.map(|p| on_earth(t, &p)) {
        Some(Some(global)) => match global {
            Some((lat, lon, alt)) => {
                queued = shared.queue(out, dest, messages::reposition(lat, lon, alt, target));
                if queued {
                    shared.counters.setpoints.fetch_add(1, Ordering::Relaxed);
                }
            }
            None => {
                shared
                    .counters
                    .refused_commands
                    .fetch_add(1, Ordering::Relaxed);
            }
        },
        Some(None) => {
            // No GLOBAL_POSITION_INT yet: the plane keeps circling where GUIDED left it.
            shared.counters.no_global.fetch_add(1, Ordering::Relaxed);
        }
        None => {}
    }
    // None before the first heartbeat: who flies (a PX4 VTOL in forward flight ignores an
    // acceleration) is not known yet.
    if let Some(acc) = decided.setpoint.filter(|_| t.identity.is_some()) {
        // A track's position goes to the autopilot in its own frame (velocity: the same axes).
        match decided
            .track
            .map(|tr| t.to_local(&tr.pos).map(|pos| Track { pos, ..tr }))
        {
            Some(None) => {
                // Not on the Earth (the anchor keeps it from happening): nothing sent.
                shared
                    .counters
                    .refused_commands
                    .fetch_add(1, Ordering::Relaxed);
            }
            track => {
                let track = track.flatten();
                let msg = messages::setpoint(&acc, track.as_ref(), (now * 1000.0) as u32, target);
                queued = shared.queue(out, dest, msg);
                if queued {
                    shared.counters.setpoints.fetch_add(1, Ordering::Relaxed);
                }
            }
        }
    }
    if let Some((cmd, params)) = decided.command {
        if cmd == MavCmd::MAV_CMD_NAV_TAKEOFF {
            tracing::info!(
                "system {}: take-off, climbing {:.1} m (MAV_CMD_NAV_TAKEOFF); setpoints once up",
                target.0,
                params[6]
            );
        }
        shared.queue(out, dest, messages::command(cmd, params, target));
    }
    if let Some(req) = decided.streams {
        for msg in messages::stream_requests(req, target) {
            shared.queue(out, dest, msg);
        }
    }
    queued
}

/// The demo's flight record and the benchmark's tick latency (both preallocated or off).
fn record(shared: &Shared, t: &Telemetry, acc: Vec3, started: Duration) {
    if let Some(Ok(mut v)) = shared.tick_us.as_ref().map(|m| m.lock()) {
        if v.len() < v.capacity() {
            let us = shared.clock.elapsed().saturating_sub(started).as_secs_f32() * 1e6;
            v.push(us);
        }
    }
    if let Some(f) = &shared.flight {
        if let Ok(mut f) = f.lock() {
            f.push(Sample {
                t: shared.now(),
                pos: t.state.pos,
                vel: t.state.vel,
                acc,
            });
        }
    }
}
