//! MPC benchmarks: per-tick times of the controller in a closed-loop flight.

use std::time::Instant;

use super::summarize;
use crate::geometry::Vec3;
use crate::planner::PlannerConfig;
use crate::world::World;

/// Per-tick MPC timings (microseconds) over a closed-loop flight of `profile` through the
/// default city: the full tick (reference + cost update + conic solve + limits), the
/// unconstrained optimum alone, and a naive baseline that builds a fresh Clarabel solver
/// every tick. Also the fallback count and mean solver iterations, and (with `replays` > 0)
/// the ticks' own cost: the flight's ticks replayed `replays` times on fresh controllers,
/// each tick's fastest time kept, so that the machine's interrupts and neighbours drop out.
pub fn mpc_ticks(
    profile: crate::vehicle::Profile,
    cfg: &crate::mpc::MpcConfig,
    ticks: usize,
    replays: usize,
) -> serde_json::Value {
    use crate::mpc::{Horizon, Mpc};
    use crate::sim::{Scenario, prepare};
    use crate::vehicle::State;
    let world = match World::from_yaml(crate::DEFAULT_CITY, "city.yaml") {
        Ok(w) => w,
        Err(e) => return serde_json::json!({"error": e.to_string()}),
    };
    let scenario = Scenario {
        world,
        start: Vec3::new(20.0, 20.0, 40.0),
        goal: Vec3::new(1980.0, 1980.0, 60.0),
        initial_velocity: None,
    };
    let plan = match prepare(&scenario, profile, &PlannerConfig::default()) {
        Ok(p) => p,
        Err(e) => return serde_json::json!({"error": e.to_string()}),
    };
    let (Ok(mut mpc), Ok(naive)) = (
        Mpc::new(profile, cfg.clone()),
        Mpc::new(profile, cfg.clone()),
    ) else {
        return serde_json::json!({"error": "mpc setup failed"});
    };
    let mut reference = plan.reference();
    let mut state = State {
        pos: scenario.start,
        vel: plan.initial_velocity,
    };
    let mut horizon = Horizon::default();
    // Between two timed ticks the flight only records the tick (into memory written before
    // the flight) and steps the vehicle. Everything else is timed after the flight: a fresh
    // solver (the rebuild baseline, every tenth tick) or a first touch of fresh pages between
    // two ticks evicts the flight's working set and charges that to the next tick (measured:
    // recording into untouched pages made the median tick 18 % slower).
    let mut full = Vec::with_capacity(ticks);
    let mut flown = vec![(state, horizon, Vec3::zeros()); ticks];
    for slot in flown.iter_mut() {
        let t0 = Instant::now();
        reference.horizon(&state, cfg.dt, &mut horizon);
        let cmd = mpc.control(&state, &horizon);
        full.push(t0.elapsed().as_secs_f64() * 1e6);
        *slot = (state, horizon, cmd.acc);
        state = state.step(&cmd.acc, cfg.dt);
    }
    let mut unc = Vec::with_capacity(ticks);
    for (state, horizon, _) in &flown {
        let t1 = Instant::now();
        std::hint::black_box(mpc.unconstrained(state, horizon));
        unc.push(t1.elapsed().as_secs_f64() * 1e6);
    }
    let mut rebuild = Vec::new();
    for (state, horizon, acc) in flown.iter().step_by(10) {
        let t2 = Instant::now();
        if let Ok(mut fresh) = Mpc::new(profile, cfg.clone()) {
            fresh.reset(*acc);
            std::hint::black_box(fresh.control(state, horizon));
        }
        rebuild.push(t2.elapsed().as_secs_f64() * 1e6);
        std::hint::black_box(naive.stats());
    }
    let mut best = vec![f64::INFINITY; if replays > 0 { flown.len() } else { 0 }];
    for _ in 0..replays {
        let Ok(mut again) = Mpc::new(profile, cfg.clone()) else {
            break;
        };
        for ((state, horizon, _), b) in flown.iter().zip(best.iter_mut()) {
            let t = Instant::now();
            std::hint::black_box(again.control(state, horizon));
            *b = b.min(t.elapsed().as_secs_f64() * 1e6);
        }
    }
    let stats = mpc.stats();
    let mut out = serde_json::json!({
        "tick_us": summarize(&mut full),
        "unconstrained_us": summarize(&mut unc),
        "clarabel_rebuild_us": summarize(&mut rebuild),
        "fallbacks": stats.fallbacks,
        "mean_iterations": stats.iterations as f64 / stats.ticks.max(1) as f64,
        "unconstrained_ticks": stats.unconstrained,
        "active_set_ticks": stats.active_set,
        "interior_point_ticks": stats.ticks.saturating_sub(stats.unconstrained + stats.active_set),
        "max_iterations": stats.max_iterations,
    });
    if replays > 0 {
        out[format!("tick_best_of_{replays}_us")] = serde_json::json!(summarize(&mut best));
    }
    out
}
