//! The fleet's slow task, on a thread of its own (a guidance law may take a while; it must
//! never sit on a runtime worker the control loop needs): every guidance period it turns the
//! fresh vehicles' telemetry into model states, rolls the guidance forward over
//! `surveil.horizon_s` and publishes one reference per vehicle through a `watch` (only the
//! newest matters). The scenario and the guidance are rebuilt when the target, the world or
//! the set of vehicles with fresh telemetry changes. Without a target it publishes nothing
//! (the vehicles get no setpoints and their autopilots loiter) and says so.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;
use std::sync::atomic::Ordering;

use mavlink::dialects::ardupilotmega::MavSeverity;
use skylane_model::fixed_wing::{FwLimits, FwState};
use tokio::sync::{mpsc, watch};
use tokio_util::sync::CancellationToken;

use super::FleetTelemetry;
use super::{FleetPlan, SharedPlan, TargetFix, guidance};
use crate::daemon::{Dest, Outgoing, Shared, messages};
use crate::surveil::{
    Guidance, Reference, Scenario, camera_shortfall, fw_state, rollout, zones_at,
};
use crate::world::World;

/// Seconds (simulated) between reminders that there is no target.
const NAG_S: f64 = 10.0;

/// A change of the fleet's wind (m/s) beyond this builds the guidance again.
const WIND_CHANGE_MPS: f64 = 1.0;

/// What the current guidance was built for.
struct Built {
    guidance: Box<dyn Guidance + Send>,
    scenario: Scenario,
    target: TargetFix,
    active: Vec<usize>,
    /// The wind the guidance was built for (the scenario's follows the newest estimate).
    wind: [f64; 2],
}

/// Starts the fleet planner thread.
pub fn spawn(
    shared: Arc<Shared>,
    fleet: watch::Receiver<FleetTelemetry>,
    target: watch::Receiver<Option<TargetFix>>,
    mut world: watch::Receiver<Arc<World>>,
    plan: watch::Sender<SharedPlan>,
    out: mpsc::Sender<Outgoing>,
    cancel: CancellationToken,
) -> std::thread::JoinHandle<()> {
    std::thread::spawn(move || {
        let cfg = &shared.config;
        let say = |sev, text: &str| {
            let _ = out.try_send(Outgoing {
                dest: Dest::All,
                msg: messages::statustext(sev, text),
            });
        };
        let limits = FwLimits::default();
        let mut built: Option<Built> = None;
        let mut nagged: Option<f64> = None;
        let mut last_active: Option<usize> = None;
        let mut failed = false;
        let mut short_said = false;
        while !cancel.is_cancelled() {
            let started = shared.now();
            let period = built
                .as_ref()
                .map_or(0.1, |b| b.guidance.period())
                .clamp(0.01, 5.0);
            let now = shared.now();
            let snapshot = *fleet.borrow();
            let fix = *target.borrow();
            let fresh = cfg.control.stale_after_s;
            let active: Vec<usize> = snapshot
                .vehicles()
                .iter()
                .enumerate()
                .filter(|(_, v)| v.fresh(now, fresh))
                .map(|(i, _)| i)
                .collect();
            if last_active != Some(active.len()) && !active.is_empty() {
                let text = format!(
                    "skylane: surveil fleet {} of {} fresh",
                    active.len(),
                    snapshot.vehicles().len()
                );
                say(MavSeverity::MAV_SEVERITY_INFO, &text);
            }
            last_active = Some(active.len());
            let Some(fix) = fix else {
                built = None;
                if plan.borrow().is_some() {
                    plan.send_replace(None);
                }
                // Said once someone can hear it (a vehicle is up), then every NAG_S.
                if !active.is_empty() && nagged.is_none_or(|t| now - t >= NAG_S) {
                    say(
                        MavSeverity::MAV_SEVERITY_NOTICE,
                        "skylane: no surveil target, vehicles loiter",
                    );
                    nagged = Some(now);
                }
                pace(&shared, &cancel, started, period);
                continue;
            };
            nagged = None;
            if active.is_empty() {
                if plan.borrow().is_some() {
                    plan.send_replace(None);
                }
                pace(&shared, &cancel, started, period);
                continue;
            }
            // Planned in the air mass: the fleet's own wind estimate (still air without one).
            let wind = super::wind::fleet_wind(snapshot.vehicles(), &active, now);
            let mut states: Vec<FwState> = Vec::with_capacity(active.len());
            let mut heights = Vec::with_capacity(active.len());
            for &i in &active {
                let v = &snapshot.vehicles()[i];
                let att = v.attitude_at.is_some_and(|at| now - at <= fresh);
                let age = v.at.map_or(0.0, |at| (now - at).max(0.0));
                let s = fw_state(
                    &super::wind::through_the_air(&v.state, wind),
                    att.then_some(v.attitude.roll),
                    att.then_some(v.attitude.yaw),
                    age,
                    &limits,
                );
                if let Some(s) = s {
                    states.push(s);
                    heights.push(v.state.pos.z);
                }
            }
            if states.len() != active.len() {
                // The router checks every number; this cannot happen, but never fly on it.
                shared
                    .counters
                    .bad_telemetry
                    .fetch_add(1, Ordering::Relaxed);
                pace(&shared, &cancel, started, period);
                continue;
            }
            let world_changed = world.has_changed().unwrap_or(false);
            let stale_build = built.as_ref().is_none_or(|b| {
                let [dn, de] = [b.wind[0] - wind[0], b.wind[1] - wind[1]];
                b.target != fix || b.active != active || dn.hypot(de) > WIND_CHANGE_MPS
            });
            if world_changed || stale_build {
                let w = world.borrow_and_update().clone();
                let mut scenario = Scenario::new(active.len(), fix.pos, fix.vel, &w);
                scenario.altitude = cfg.surveil.altitude;
                scenario.zones = zones_at(&w, cfg.surveil.altitude);
                scenario.starts = states.clone();
                scenario.wind = wind;
                let air = scenario.seen_from_the_air(0.0);
                let short = camera_shortfall(&air);
                if short.is_some() != short_said {
                    short_said = short.is_some();
                    say_shortfall(&say, wind, short);
                }
                // Rebuilt for the same target and fleet (new wind, new world): who has had
                // the target in view stays, so a settled orbit does not chase it again.
                let seen = built
                    .as_ref()
                    .filter(|b| b.target == fix && b.active == active)
                    .map(|b| b.guidance.acquired());
                let made = catch_unwind(AssertUnwindSafe(|| guidance(cfg.surveil.guidance, &air)));
                match made {
                    Ok(mut g) => {
                        if let Some(seen) = seen {
                            g.keep_acquired(&seen);
                        }
                        built = Some(Built {
                            guidance: g,
                            scenario,
                            target: fix,
                            active: active.clone(),
                            wind,
                        })
                    }
                    Err(_) => {
                        fail(&shared, &plan, &say, &mut failed);
                        built = None;
                        pace(&shared, &cancel, started, period);
                        continue;
                    }
                }
            }
            let Some(b) = built.as_mut() else {
                pace(&shared, &cancel, started, period);
                continue;
            };
            let dt = cfg.mpc.dt;
            // The states, the air mass and the way back to the ground all in the newest wind.
            b.scenario.wind = wind;
            let t = now - fix.at;
            let air = b.scenario.seen_from_the_air(t);
            let result = catch_unwind(AssertUnwindSafe(|| {
                rollout(
                    b.guidance.as_mut(),
                    &air,
                    t,
                    &states,
                    &heights,
                    cfg.surveil.horizon_s,
                    dt,
                )
            }));
            let Ok((samples, _)) = result else {
                fail(&shared, &plan, &say, &mut failed);
                built = None;
                pace(&shared, &cancel, started, period);
                continue;
            };
            let mut refs = vec![None; snapshot.vehicles().len()];
            for (&i, mut s) in active.iter().zip(samples) {
                super::wind::onto_the_ground(&mut s, b.scenario.wind, dt);
                let r = Reference {
                    t0: now,
                    dt,
                    samples: s,
                };
                if r.is_finite() && !r.samples.is_empty() {
                    refs[i] = Some(r);
                } else {
                    shared
                        .counters
                        .plan_failures
                        .fetch_add(1, Ordering::Relaxed);
                }
            }
            plan.send_replace(Some(Arc::new(FleetPlan { refs })));
            shared.counters.replans.fetch_add(1, Ordering::Relaxed);
            failed = false;
            pace(&shared, &cancel, started, period);
        }
    })
}

/// Says that the fleet's wind (`wind`, m/s) leaves the orbit's camera `short` of the target
/// once a lap (radians), or that it no longer does.
fn say_shortfall(say: &impl Fn(MavSeverity, &str), wind: [f64; 2], short: Option<f64>) {
    let speed = wind[0].hypot(wind[1]);
    match short {
        Some(short) => {
            tracing::warn!(
                "the fleet's wind of {speed:.1} m/s is more than an orbit can keep the target in \
                 view in: where the orbit is fastest relative to the target the bank it needs \
                 lifts the camera {:.1}° off it, once a lap (coverage falls steeply past 8 m/s: \
                 73-76 % at 9 m/s); flying on, the pilot should judge",
                short.to_degrees()
            );
            let text = format!("skylane: wind {speed:.1}m/s, orbit loses target");
            say(MavSeverity::MAV_SEVERITY_WARNING, &text);
        }
        None => tracing::info!(
            "the fleet's wind of {speed:.1} m/s lets the orbit keep the target in view again"
        ),
    }
}

/// A guidance that panicked: no plan (the vehicles get no setpoints), counted, said once.
fn fail(
    shared: &Shared,
    plan: &watch::Sender<SharedPlan>,
    say: &impl Fn(MavSeverity, &str),
    failed: &mut bool,
) {
    shared
        .counters
        .plan_failures
        .fetch_add(1, Ordering::Relaxed);
    plan.send_replace(None);
    if !*failed {
        tracing::error!("surveil guidance panicked; setpoints stopped, retrying");
        say(
            MavSeverity::MAV_SEVERITY_CRITICAL,
            "skylane: surveil guidance failed, setpoints stop",
        );
        *failed = true;
    }
}

/// Sleeps out the rest of `period` (simulated seconds) after `started`.
fn pace(shared: &Shared, cancel: &CancellationToken, started: f64, period: f64) {
    shared.clock.sleep_until(started + period, cancel);
}
