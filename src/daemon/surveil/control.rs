//! The fleet's fast task: one vehicle-control core ([`crate::control`]) per fleet vehicle,
//! each fed that vehicle's telemetry and rollout reference. Each core tracks its reference
//! with the same MPC as a goto mission, splits the command into what the airframe can fly,
//! and stops when its vehicle's telemetry goes stale (its autopilot's offboard failsafe takes
//! over) or there is no reference (no target yet: nothing is sent and the autopilots loiter).
//! The watchdog is kicked while any fleet vehicle is fresh.

use std::sync::Arc;
use std::sync::atomic::Ordering;

use mavlink::dialects::ardupilotmega::MavSeverity;
use tokio::sync::{mpsc, watch};
use tokio_util::sync::CancellationToken;

use super::{FleetTelemetry, SharedPlan, fleet_settings};
use crate::control::{ControlSettings, Guide, VehicleControl};
use crate::daemon::anchor::OriginRequests;
use crate::daemon::control::{Requests, Ticker, ask_origin, cores, report, send};
use crate::daemon::loop_waits::LoopWaits;
use crate::daemon::{Dest, Outgoing, Shared};

/// Runs until cancelled.
pub async fn run(
    shared: Arc<Shared>,
    fleet: watch::Receiver<FleetTelemetry>,
    mut plan: watch::Receiver<SharedPlan>,
    out: mpsc::Sender<Outgoing>,
    cancel: CancellationToken,
) {
    let cfg = &shared.config;
    let settings = ControlSettings {
        autopilot: cfg.mavlink.autopilot,
        ..fleet_settings(&cfg.mpc, cfg.control.stale_after_s, cfg.mission.auto_engage)
    };
    let n = fleet.borrow().vehicles().len();
    let Some(mut cores) = cores(&settings, n, &cancel) else {
        return;
    };
    let mut ticker = Ticker::new(&shared);
    let mut requests = Requests::default();
    let mut current: SharedPlan = None;
    let mut origin = vec![OriginRequests::default(); n];
    let mut waits: Vec<LoopWaits> = (fleet.borrow().vehicles().iter())
        .map(|v| LoopWaits::new(cfg.mavlink.origin_wait_s, Some(v.sysid)))
        .collect();
    let component = cfg.mavlink.autopilot_component;
    while let Some(started) = ticker.next(&shared, &cancel).await {
        let snapshot = *fleet.borrow();
        if plan.has_changed().unwrap_or(false) {
            current = plan.borrow_and_update().clone();
        }
        let now = shared.now();
        // A new target from the ground is a new request to engage every vehicle.
        if requests.changed(&shared) {
            cores.iter_mut().for_each(VehicleControl::request_engage);
        }
        let (mut any_fresh, mut any_stale) = (false, false);
        let refused = shared.fleet_carrots_refused.swap(0, Ordering::Relaxed);
        for (i, (v, core)) in snapshot.vehicles().iter().zip(cores.iter_mut()).enumerate() {
            let bit = 1u32.checked_shl(u32::try_from(i).unwrap_or(u32::MAX));
            if bit.is_some_and(|b| refused & b != 0) && core.carrot_refused(now) {
                // Held until a new target or control handed back (said once per burst).
                tracing::warn!(
                    "vehicle {}: autopilot refused MAV_CMD_DO_REPOSITION: holding its carrots \
                     (ArduPlane circles the last point it took)",
                    v.sysid
                );
                let text = format!("skylane: vehicle {} carrot refused, holding", v.sysid);
                shared.say(&out, MavSeverity::MAV_SEVERITY_WARNING, &text);
            }
            let reference = current
                .as_ref()
                .and_then(|p| p.refs.get(i))
                .and_then(|r| r.as_ref());
            let guide = reference.map_or(Guide::None, Guide::Rollout);
            let obs = v.observation(now);
            let decided = core.tick(now, &obs, guide);
            any_fresh |= decided.events.fresh;
            any_stale |= !decided.events.fresh && v.at.is_some();
            report(
                &shared,
                &out,
                &decided.events,
                core.dialect(&obs),
                Some(v.sysid),
            );
            let target = (v.sysid, component);
            send(&shared, &out, Dest::Vehicle(i), target, now, &decided, v);
            if let Some(r) = origin.get_mut(i) {
                ask_origin(&shared, &out, (Dest::Vehicle(i), target), v, r, now);
                if let Some(w) = waits.get_mut(i) {
                    w.tick(&shared, &out, (core, v, r), decided.events.fresh, now, None);
                }
            }
        }
        shared
            .healthy
            .store(any_fresh && !any_stale, Ordering::Relaxed);
        if any_fresh {
            // The loop and the link are alive even while no target gives setpoints.
            shared.notify.watchdog(shared.clock.elapsed());
        }
        ticker.done(&shared, started);
    }
}
