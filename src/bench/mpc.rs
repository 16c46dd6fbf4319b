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
    let (mut full, mut unc, mut rebuild) = (Vec::new(), Vec::new(), Vec::new());
    // Every tenth tick is kept for the rebuild baseline, timed after the flight: a fresh
    // solver between two ticks would evict the flight's working set from the cache and
    // charge that to the next tick.
    let mut kept = Vec::new();
    let mut flown = Vec::with_capacity(ticks);
    for k in 0..ticks {
        let t0 = Instant::now();
        reference.horizon(&state, cfg.dt, &mut horizon);
        let cmd = mpc.control(&state, &horizon);
        full.push(t0.elapsed().as_secs_f64() * 1e6);
        let t1 = Instant::now();
        std::hint::black_box(mpc.unconstrained(&state, &horizon));
        unc.push(t1.elapsed().as_secs_f64() * 1e6);
        if k % 10 == 0 {
            kept.push((state, horizon, cmd.acc));
        }
        if replays > 0 {
            flown.push((state, horizon));
        }
        state = state.step(&cmd.acc, cfg.dt);
    }
    for (state, horizon, acc) in &kept {
        let t2 = Instant::now();
        if let Ok(mut fresh) = Mpc::new(profile, cfg.clone()) {
            fresh.reset(*acc);
            std::hint::black_box(fresh.control(state, horizon));
        }
        rebuild.push(t2.elapsed().as_secs_f64() * 1e6);
        std::hint::black_box(naive.stats());
    }
    let mut best = vec![f64::INFINITY; flown.len()];
    for _ in 0..replays {
        let Ok(mut again) = Mpc::new(profile, cfg.clone()) else {
            break;
        };
        for ((state, horizon), b) in flown.iter().zip(best.iter_mut()) {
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
        "mean_iterations_constrained": stats.iterations as f64
            / stats.ticks.saturating_sub(stats.unconstrained).max(1) as f64,
        "max_iterations": stats.max_iterations,
    });
    if replays > 0 {
        out[format!("tick_best_of_{replays}_us")] = serde_json::json!(summarize(&mut best));
    }
    out
}
