//! The slow planner, on its own thread so it never blocks the runtime or the control loop:
//! replans when the goal or the world changes, when the vehicle strays from the plan, at most
//! once per `replan_interval_s`, and publishes `Arc<FlightPlan>` through a `watch`. On failure
//! it publishes no plan (the control loop holds) and reports once. A planner that panics is
//! caught, counted and reported like a failure; the thread lives on. When to replan is a pure
//! rule ([`Replan`]) on the daemon's simulated time.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;
use std::sync::atomic::Ordering;

use mavlink::dialects::ardupilotmega::MavSeverity;
use tokio::sync::{mpsc, watch};
use tokio_util::sync::CancellationToken;

use super::{Outgoing, Shared, Telemetry};
use crate::flight::{FlightPlan, Prepared};
use crate::geometry::Vec3;
use crate::planner::PlannerConfig;
use crate::vehicle::Profile;
use crate::world::World;

/// Seconds (simulated) between two looks at the goal, the world and the vehicle.
const POLL_S: f64 = 0.05;

/// When to replan: at once for a new goal or world, after a stray or a failure at most once
/// per `interval` (simulated seconds).
#[derive(Debug, Clone, PartialEq)]
pub struct Replan {
    interval: f64,
    planned_for: Option<Vec3>,
    last: Option<f64>,
    failed: bool,
}

impl Replan {
    /// A rule with the shortest time `interval` between throttled replans.
    pub fn new(interval: f64) -> Self {
        Replan {
            interval,
            planned_for: None,
            last: None,
            failed: false,
        }
    }

    /// True if a plan for `goal` is due at `now`; the caller then plans and reports the
    /// outcome with [`Replan::done`].
    pub fn due(&self, now: f64, goal: Vec3, world_changed: bool, strayed: bool) -> bool {
        let throttle_over = self.last.is_none_or(|at| now - at >= self.interval);
        self.planned_for != Some(goal)
            || world_changed
            || (strayed && throttle_over)
            || (self.failed && throttle_over)
    }

    /// Records a planning attempt for `goal` at `now` and whether it failed.
    pub fn done(&mut self, now: f64, goal: Vec3, failed: bool) {
        self.planned_for = Some(goal);
        self.last = Some(now);
        self.failed = failed;
    }
}

/// The world prepared for planning ([`Prepared`]: its spatial index over every buffered
/// building), kept across replans: built again only when a new world is published (a new
/// `Arc`: the world file reloaded, a fence's volumes added) or the planning buffer changes (a
/// fixed-wing's clearance at a new cruise), never for a stray, a failure's retry, a new goal
/// or a new EKF origin. The world's `Arc` is held, so a pointer match is the same world.
#[derive(Debug, Default)]
pub struct PreparedWorld {
    made: Option<(Arc<World>, Prepared)>,
    /// Preparations built (for tests and the journal).
    builds: u64,
    /// How long the newest build took, until the journal takes it.
    built_in: Option<std::time::Duration>,
}

impl PreparedWorld {
    /// The preparation of `world` for `profile` with `config`, built if it is not the one
    /// held.
    pub fn get(
        &mut self,
        world: &Arc<World>,
        profile: &Profile,
        config: &PlannerConfig,
    ) -> &Prepared {
        let fits = self
            .made
            .as_ref()
            .is_some_and(|(w, p)| Arc::ptr_eq(w, world) && p.fits(profile, world.buffer, config));
        if !fits {
            // The old index goes first: two cities' indexes are never held at once.
            self.made = None;
        }
        let (builds, built_in) = (&mut self.builds, &mut self.built_in);
        let (_, p) = self.made.get_or_insert_with(|| {
            *builds += 1;
            let began = std::time::Instant::now();
            let p = Prepared::new((**world).clone(), profile, config);
            *built_in = Some(began.elapsed());
            (world.clone(), p)
        });
        p
    }

    /// Drops the preparation held (after a panic, which may have left it half-made).
    pub fn forget(&mut self) {
        self.made = None;
    }

    /// How long the newest build took, once (`None` when nothing was built since).
    pub fn take_built_in(&mut self) -> Option<std::time::Duration> {
        self.built_in.take()
    }

    /// How many preparations were built.
    pub fn builds(&self) -> u64 {
        self.builds
    }
}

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
        let profile = cfg.profile();
        let mut rule = Replan::new(cfg.control.replan_interval_s);
        let mut last_error: Option<String> = None;
        let mut anchor_epoch = None;
        let mut cruise_bits = 0u64;
        let mut prepared = PreparedWorld::default();
        while !cancel.is_cancelled() {
            shared.clock.sleep_until(shared.now() + POLL_S, &cancel);
            let now = shared.now();
            let t = *tel.borrow();
            // Prepared ahead of the goal (a new world is indexed while none is flown), so the
            // first plan does not wait for the city's index; the world is not marked seen.
            let ahead = cruised(profile, shared.cruise.load(Ordering::Relaxed));
            if ahead.validate().is_ok() {
                let w = world.borrow().clone();
                let got = catch_unwind(AssertUnwindSafe(|| {
                    prepared.get(&w, &ahead, &cfg.planner);
                }));
                if got.is_err() {
                    prepared.forget();
                }
                say_built(&mut prepared, &w);
            }
            let Some(g) = *goal.borrow() else { continue };
            if t.at.is_none() {
                continue;
            }
            // A new EKF origin moves the world under the vehicle: plan again from where it is.
            let reanchored = anchor_epoch.replace(t.anchor.epoch()) != Some(t.anchor.epoch());
            // A mission's DO_CHANGE_SPEED: the same goal planned again at the new cruise.
            let bits = shared.cruise.load(Ordering::Relaxed);
            let new_cruise = std::mem::replace(&mut cruise_bits, bits) != bits;
            let world_changed = world.has_changed().unwrap_or(false) || reanchored || new_cruise;
            let strayed = plan.borrow().as_ref().is_some_and(|p| {
                distance_to_path(&p.plan.path, &t.state.pos) > cfg.control.stray_m
            });
            if !rule.due(now, g, world_changed, strayed) {
                continue;
            }
            let w = world.borrow_and_update().clone();
            let mut start = t.state.pos;
            start.z = start.z.max(0.0);
            let started = shared.clock.elapsed();
            let profile = cruised(profile, bits);
            let made = catch_unwind(AssertUnwindSafe(|| {
                // Validated first, as `prepare` does: an invalid profile builds nothing.
                profile.validate().map_err(|e| e.to_string())?;
                prepared
                    .get(&w, &profile, &cfg.planner)
                    .fly(start, g, Some(t.state.vel), profile)
                    .map_err(|e| e.to_string())
            }))
            .unwrap_or_else(|_| {
                // A panic may have left the preparation half-made: build it again next time.
                prepared.forget();
                Err("the planner failed (internal error)".into())
            });
            rule.done(now, g, made.is_err());
            say_built(&mut prepared, &w);
            match made {
                Ok(fp) => {
                    shared.counters.replans.fetch_add(1, Ordering::Relaxed);
                    let ms = shared.clock.elapsed().saturating_sub(started).as_secs_f64() * 1e3;
                    tracing::info!(
                        "plan made: {:.0} m, {} waypoints, to {:.0},{:.0},{:.0}, in {ms:.0} ms, by {} on {} vertices",
                        fp.plan.length,
                        fp.plan.path.len(),
                        g.x,
                        g.y,
                        g.z,
                        fp.plan.stats.chosen_by(),
                        fp.plan.stats.vertices
                    );
                    let text = format!(
                        "Plan: {} waypoints, {:.0} m",
                        fp.plan.path.len(),
                        fp.plan.length
                    );
                    shared.say(&out, MavSeverity::MAV_SEVERITY_INFO, &text);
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
                        shared.say(&out, MavSeverity::MAV_SEVERITY_WARNING, &text);
                        last_error = Some(text);
                    }
                    plan.send_replace(None);
                }
            }
        }
    })
}

/// Journals a preparation just built.
fn say_built(prepared: &mut PreparedWorld, world: &World) {
    if let Some(took) = prepared.take_built_in() {
        tracing::info!(
            "planner prepared the world: {} buildings indexed (build {}) in {:.0} ms",
            world.obstacles.len(),
            prepared.builds(),
            took.as_secs_f64() * 1e3
        );
    }
}

/// `profile` at the cruise a mission set (`f64` bits; 0 or out of range: the profile's own),
/// kept within its limits.
fn cruised(mut profile: crate::vehicle::Profile, bits: u64) -> crate::vehicle::Profile {
    let v = f64::from_bits(bits);
    if v.is_finite() && v > profile.v_min && v > 0.0 {
        profile.cruise = v.min(profile.v_max);
    }
    profile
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_new_goal_or_world_replans_at_once_a_stray_or_failure_once_per_interval() {
        let (a, b) = (Vec3::new(100.0, 0.0, 20.0), Vec3::new(0.0, 100.0, 20.0));
        let mut r = Replan::new(1.0);
        assert!(r.due(0.0, a, false, false), "first goal");
        r.done(0.0, a, false);
        assert!(!r.due(0.05, a, false, false), "nothing new");
        assert!(r.due(0.05, a, true, false), "world changed: at once");
        assert!(r.due(0.05, b, false, false), "new goal: at once");
        assert!(!r.due(0.99, a, false, true), "strayed, but throttled");
        assert!(r.due(1.0, a, false, true), "strayed, interval over");
        r.done(1.0, a, true);
        assert!(!r.due(1.5, a, false, false), "failed: retry throttled");
        assert!(
            r.due(2.0, a, false, false),
            "failed: retried after the interval"
        );
        r.done(2.0, a, false);
        assert!(!r.due(10.0, a, false, false), "succeeded: no retry");
    }

    /// Issue 27: every replan built a new planner (cloning the world twice and indexing all
    /// of its buildings), so a stray in a 32,000-building city rebuilt the city's index.
    #[test]
    fn a_stray_replan_reuses_the_prepared_planner_until_the_world_or_buffer_changes() {
        use crate::geometry::Aabb;
        let city = Arc::new(World::from_boxes(
            5.0,
            [Aabb::from_row([40.0, -20.0, 0.0, 60.0, 20.0, 50.0])],
        ));
        let cfg = PlannerConfig::default();
        let mc = Profile::multicopter();
        let mut p = PreparedWorld::default();
        let (a, b) = (Vec3::new(0.0, 0.0, 20.0), Vec3::new(100.0, 0.0, 20.0));
        let first = p.get(&city, &mc, &cfg).fly(a, b, None, mc).unwrap();
        assert!(p.take_built_in().is_some(), "the first plan builds");
        // A stray (another start), a new goal, a new cruise: the same preparation.
        let strayed = p
            .get(&city, &mc, &cfg)
            .fly(Vec3::new(10.0, 5.0, 20.0), b, None, mc);
        let mut fast = mc;
        fast.cruise = mc.v_max;
        p.get(&city, &fast, &cfg)
            .fly(a, Vec3::new(100.0, 10.0, 25.0), None, fast)
            .unwrap();
        assert!(strayed.is_ok());
        assert_eq!(p.builds(), 1);
        assert!(p.take_built_in().is_none(), "nothing built since");
        // The same world published again (a new Arc): built again, and plans the same.
        let again = Arc::new((*city).clone());
        let second = p.get(&again, &mc, &cfg).fly(a, b, None, mc).unwrap();
        assert_eq!(p.builds(), 2);
        assert_eq!(first.plan.path, second.plan.path);
        // A fixed-wing's larger clearance: built again at its buffer.
        let fw = Profile::fixed_wing();
        assert!(p.get(&again, &fw, &cfg).buffer() > 5.0);
        assert_eq!(p.builds(), 3);
        // And the daemon's plan equals `prepare`'s (what `simulate` and `demo` fly).
        let scenario = crate::flight::Scenario {
            world: (*city).clone(),
            start: a,
            goal: b,
            initial_velocity: None,
        };
        let offline = crate::flight::prepare(&scenario, mc, &cfg).unwrap();
        assert_eq!(offline.plan.path, first.plan.path);
    }

    #[test]
    fn distance_to_path_is_to_the_nearest_leg() {
        let path = [
            Vec3::zeros(),
            Vec3::new(10.0, 0.0, 0.0),
            Vec3::new(10.0, 10.0, 0.0),
        ];
        assert!((distance_to_path(&path, &Vec3::new(5.0, 3.0, 0.0)) - 3.0).abs() < 1e-12);
        assert!((distance_to_path(&path, &Vec3::new(12.0, 5.0, 0.0)) - 2.0).abs() < 1e-12);
    }
}
