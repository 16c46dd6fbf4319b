//! Closed loop without MAVLink: the plan, the daemon's own vehicle-control core
//! ([`crate::control`]) and the exact double integrator. Time is the tick count, so runs are
//! bit-reproducible.
//!
//! May import: `control`, `flight`, `mpc` and the model crate.

pub use crate::flight::{FlightError, FlightPlan, Scenario, prepare};

use crate::control::{ControlSettings, Guide, Observation, VehicleControl};
use crate::geometry::{Vec3, segment_below_ground, segment_hits_box};
use crate::mpc::{MpcConfig, MpcStats};
use crate::vehicle::{ProfileKind, Sample, State};
use crate::world::World;

/// Figures of one flight.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Summary {
    /// Seconds until the goal was reached (`None`: not reached in time).
    pub arrival_time_s: Option<f64>,
    /// Length of the planned path, metres.
    pub path_length_m: f64,
    /// Length flown, metres.
    pub flown_length_m: f64,
    /// Smallest distance from any sample to a raw building, metres.
    pub min_clearance_m: f64,
    /// Lowest altitude flown, metres.
    pub min_altitude_m: f64,
    /// Largest |a| applied, m/s².
    pub max_acc: f64,
    /// Smallest and largest speed.
    pub speed_range: [f64; 2],
    /// Smallest speed after the first 5 s (a fixed-wing's start-up excluded).
    pub min_speed_after_5s: f64,
    /// Ticks where the MPC used the fallback.
    pub solver_failures: u64,
    /// Control ticks.
    pub ticks: u64,
    /// Ticks whose unconstrained optimum met every limit (exact without a solver iteration).
    pub unconstrained_ticks: u64,
    /// Ticks settled on the last tick's active set (no interior-point iteration).
    pub active_set_ticks: u64,
    /// Mean solver iterations per tick.
    pub mean_iterations: f64,
    /// A sample-to-sample segment entered a raw building or went below ground.
    pub collision: bool,
    /// Planning buffer used (a fixed-wing may need more than the world's).
    pub planning_buffer_m: f64,
}

/// A flown simulation.
#[derive(Debug, Clone)]
pub struct Flight {
    /// The plan flown (path and the loiter, if any).
    pub plan: FlightPlan,
    /// One sample per tick.
    pub samples: Vec<Sample>,
    /// Figures.
    pub summary: Summary,
}

/// Flies `scenario` with `mpc_config` and the planner/profile of `plan_setup`.
pub fn simulate(
    plan: FlightPlan,
    scenario: &Scenario,
    mpc_config: &MpcConfig,
) -> Result<Flight, FlightError> {
    let profile = plan.profile;
    // Telemetry is exact and fresh every tick; nothing engages.
    let settings = ControlSettings::goto(profile, mpc_config.clone(), 1.0, false);
    let mut core = VehicleControl::new(settings)?;
    let dt = core.dt();
    let mut reference = plan.reference();
    let mut state = State {
        pos: scenario.start,
        vel: plan.initial_velocity,
    };
    let length = reference.length();
    let max_time = 3.0 * length / profile.cruise + 60.0;
    let lap = plan
        .loiter
        .map(|l| std::f64::consts::TAU * l.radius / l.speed)
        .unwrap_or(0.0);
    let settle = if profile.kind == ProfileKind::FixedWing {
        lap
    } else {
        3.0
    };
    let mut samples = Vec::with_capacity((max_time / dt) as usize + 2);
    let mut arrival: Option<f64> = None;
    let mut tick: u64 = 0;
    let mut t;
    loop {
        t = tick as f64 * dt;
        let obs = Observation {
            state,
            at: Some(t),
            ..Observation::default()
        };
        let decided = core.tick(t, &obs, Guide::Path(&mut reference, scenario.goal));
        // The core never lets a non-finite or out-of-limit command through; coast if so.
        let acc = decided.setpoint.unwrap_or_else(Vec3::zeros);
        samples.push(Sample {
            t,
            pos: state.pos,
            vel: state.vel,
            acc,
        });
        if arrival.is_none() && decided.events.at_goal {
            arrival = Some(t);
        }
        state = state.step(&acc, dt);
        tick += 1;
        let done = arrival.is_some_and(|a| tick as f64 * dt >= a + settle);
        if done || tick as f64 * dt > max_time || !state.is_finite() {
            break;
        }
    }
    samples.push(Sample {
        t: t + dt,
        pos: state.pos,
        vel: state.vel,
        acc: Vec3::zeros(),
    });
    let summary = summarize(&scenario.world, &plan, &samples, arrival, core.mpc_stats());
    Ok(Flight {
        plan,
        samples,
        summary,
    })
}

fn summarize(
    world: &World,
    plan: &FlightPlan,
    samples: &[Sample],
    arrival: Option<f64>,
    stats: MpcStats,
) -> Summary {
    let raw: Vec<_> = world.obstacles.iter().map(|o| o.bounds).collect();
    let mut s = Summary {
        arrival_time_s: arrival,
        path_length_m: plan.path_length(),
        flown_length_m: samples
            .windows(2)
            .map(|w| (w[1].pos - w[0].pos).norm())
            .sum(),
        min_clearance_m: f64::INFINITY,
        min_altitude_m: f64::INFINITY,
        max_acc: 0.0,
        speed_range: [f64::INFINITY, 0.0],
        min_speed_after_5s: f64::INFINITY,
        solver_failures: stats.fallbacks,
        ticks: stats.ticks,
        unconstrained_ticks: stats.unconstrained,
        active_set_ticks: stats.active_set,
        mean_iterations: stats.iterations as f64 / stats.ticks.max(1) as f64,
        collision: false,
        planning_buffer_m: plan.buffer,
    };
    for (k, smp) in samples.iter().enumerate() {
        s.min_clearance_m = s.min_clearance_m.min(
            raw.iter()
                .map(|b| b.distance(&smp.pos))
                .fold(f64::INFINITY, f64::min),
        );
        s.min_altitude_m = s.min_altitude_m.min(smp.pos.z);
        s.max_acc = s.max_acc.max(smp.acc.norm());
        let v = smp.vel.norm();
        s.speed_range = [s.speed_range[0].min(v), s.speed_range[1].max(v)];
        if smp.t >= 5.0 {
            s.min_speed_after_5s = s.min_speed_after_5s.min(v);
        }
        if k > 0 {
            let (a, b) = (samples[k - 1].pos, smp.pos);
            s.collision |=
                segment_below_ground(&a, &b) || raw.iter().any(|bx| segment_hits_box(&a, &b, bx));
        }
    }
    s
}
