//! The slow planner, on its own thread so it never blocks the runtime or the control loop:
//! replans when the goal or the world changes, when the vehicle strays from the plan, at most
//! once per `replan_interval_s`, and publishes `Arc<FlightPlan>` through a `watch`. On failure
//! it publishes no plan (the control loop holds) and reports once.

use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Instant;

use mavlink::dialects::common::MavSeverity;
use tokio::sync::{mpsc, watch};
use tokio_util::sync::CancellationToken;

use super::{Dest, Outgoing, Shared, Telemetry, messages};
use crate::geometry::Vec3;
use crate::sim::{FlightPlan, Scenario, prepare};
use crate::world::World;

/// Starts the planner thread.
pub fn spawn(
    shared: Arc<Shared>,
    tel: watch::Receiver<Telemetry>,
    goal: watch::Receiver<Option<Vec3>>,
    mut world: watch::Receiver<Arc<World>>,
    plan: watch::Sender<Option<Arc<FlightPlan>>>,
    out: mpsc::Sender<Outgoing>,
    cancel: CancellationToken,
) -> std::thread::JoinHandle<()> {
    std::thread::spawn(move || {
        let cfg = &shared.config;
        let profile = cfg.vehicle.resolve();
        let mut planned_for: Option<Vec3> = None;
        let mut last_plan: Option<Instant> = None;
        let mut last_error: Option<String> = None;
        while !cancel.is_cancelled() {
            std::thread::sleep(shared.wall(0.05));
            let t = *tel.borrow();
            let Some(g) = *goal.borrow() else { continue };
            if t.at.is_none() {
                continue;
            }
            let world_changed = world.has_changed().unwrap_or(false);
            let goal_changed = planned_for != Some(g);
            let current = plan.borrow().clone();
            let strayed = current.as_ref().is_some_and(|p| {
                distance_to_path(&p.plan.path, &t.state.pos) > cfg.control.stray_m
            });
            let due = last_plan
                .is_none_or(|at| at.elapsed() >= shared.wall(cfg.control.replan_interval_s));
            let retry = last_error.is_some() && due;
            if !(goal_changed || world_changed || (strayed && due) || retry) {
                continue;
            }
            let w = world.borrow_and_update().clone();
            let mut start = t.state.pos;
            start.z = start.z.max(0.0);
            let scenario = Scenario {
                world: (*w).clone(),
                start,
                goal: g,
                initial_velocity: Some(t.state.vel),
            };
            last_plan = Some(Instant::now());
            planned_for = Some(g);
            match prepare(&scenario, profile, &cfg.planner) {
                Ok(fp) => {
                    shared.counters.replans.fetch_add(1, Ordering::Relaxed);
                    let text = format!(
                        "Plan: {} waypoints, {:.0} m",
                        fp.plan.path.len(),
                        fp.plan.length
                    );
                    let _ = out.try_send(Outgoing {
                        dest: Dest::All,
                        msg: messages::statustext(MavSeverity::MAV_SEVERITY_INFO, &text),
                    });
                    plan.send_replace(Some(Arc::new(fp)));
                    last_error = None;
                }
                Err(e) => {
                    shared
                        .counters
                        .plan_failures
                        .fetch_add(1, Ordering::Relaxed);
                    let text = format!("Plan failed, holding: {e}");
                    if last_error.as_deref() != Some(text.as_str()) {
                        tracing::warn!("{text}");
                        let _ = out.try_send(Outgoing {
                            dest: Dest::All,
                            msg: messages::statustext(MavSeverity::MAV_SEVERITY_WARNING, &text),
                        });
                        last_error = Some(text);
                    }
                    plan.send_replace(None);
                }
            }
        }
    })
}

/// Distance from `p` to the polyline.
fn distance_to_path(path: &[Vec3], p: &Vec3) -> f64 {
    path.windows(2)
        .map(|w| {
            let ab = w[1] - w[0];
            let l2 = ab.norm_squared();
            let t = if l2 > 0.0 {
                ((p - w[0]).dot(&ab) / l2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (w[0] + ab * t - p).norm()
        })
        .fold(f64::INFINITY, f64::min)
}
