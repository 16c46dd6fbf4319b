//! The lower layer in closed loop (planner + MPC + exact double integrator), from the public
//! API: limits hold at every tick, the flight reaches the goal without touching a raw building,
//! runs are bit-reproducible, and a solver that always fails still yields safe commands.
// clippy.toml lets #[test] fns unwrap but not their helpers (rust-clippy#11119).
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "test code")]

use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use skylane::geometry::Vec3;
use skylane::mpc::MpcConfig;
use skylane::planner::PlannerConfig;
use skylane::sim::{Flight, FlightError, Scenario, prepare, simulate};
use skylane::vehicle::{Profile, ProfileKind};
use skylane::world::{RandomCity, World, random_city};

fn fly(scenario: &Scenario, profile: Profile, mpc: &MpcConfig) -> Result<Flight, FlightError> {
    let plan = prepare(scenario, profile, &PlannerConfig::default())?;
    simulate(plan, scenario, mpc)
}

/// Checks every tick of `flight` against the limits and the double integrator.
fn check_flight(flight: &Flight, profile: &Profile, dt: f64) -> Result<(), String> {
    let s = &flight.samples;
    for (k, m) in s.iter().enumerate() {
        let (acc, speed) = (m.acc.norm(), m.vel.norm());
        if acc.is_nan() || acc > profile.a_max * (1.0 + 1e-9) {
            return Err(format!(
                "tick {k}: |a| = {} > {}",
                m.acc.norm(),
                profile.a_max
            ));
        }
        if speed.is_nan() || speed > profile.v_max * (1.0 + 1e-6) {
            return Err(format!(
                "tick {k}: |v| = {} > {}",
                m.vel.norm(),
                profile.v_max
            ));
        }
        if k + 1 < s.len() {
            let n = &s[k + 1];
            let v = m.vel + m.acc * dt;
            let p = m.pos + m.vel * dt + m.acc * (0.5 * dt * dt);
            if (n.vel - v).norm() > 1e-9 || (n.pos - p).norm() > 1e-9 {
                return Err(format!(
                    "tick {k}: state does not follow the applied acceleration"
                ));
            }
        }
    }
    if flight.summary.collision {
        return Err("entered a raw building or the ground".into());
    }
    if flight.summary.arrival_time_s.is_none() {
        return Err("did not reach the goal".into());
    }
    if profile.kind == ProfileKind::FixedWing
        && flight.summary.min_speed_after_5s < profile.v_min - 1e-6
    {
        return Err(format!(
            "fixed-wing at {} m/s, below v_min",
            flight.summary.min_speed_after_5s
        ));
    }
    Ok(())
}

fn small_city(seed: u64) -> (World, RandomCity) {
    let mut spec = RandomCity::with_density(25);
    spec.extent = 1000.0;
    (random_city(seed, &spec), spec)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, ..ProptestConfig::default() })]

    #[test]
    fn random_closed_loops_respect_the_limits_and_the_buildings(seed in any::<u64>(), fixed_wing in any::<bool>()) {
        let (world, spec) = small_city(seed);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (Some(start), Some(goal)) = (spec.free_point(&world, &mut rng, (15.0, 60.0)), spec.free_point(&world, &mut rng, (15.0, 60.0))) else {
            return Ok(());
        };
        let profile = if fixed_wing { Profile::fixed_wing() } else { Profile::multicopter() };
        let scenario = Scenario { world, start, goal, initial_velocity: None };
        match fly(&scenario, profile, &MpcConfig::default()) {
            Ok(flight) => check_flight(&flight, &profile, 0.1).map_err(TestCaseError::fail)?,
            // A fixed-wing may be refused a route or goal it cannot fly; say so, never crash.
            Err(e) if fixed_wing => {
                let why = e.to_string();
                prop_assert!(why.contains("fixed-wing"), "unclear refusal: {}", why);
            }
            Err(e) => return Err(TestCaseError::fail(format!("multicopter: {e}"))),
        }
    }
}

fn paper_scenario() -> Scenario {
    let world = World::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/config/worlds/paper.yaml"
    )))
    .unwrap();
    Scenario {
        world,
        start: Vec3::new(0.0, 0.0, 60.0),
        goal: Vec3::new(1000.0, 1000.0, 100.0),
        initial_velocity: None,
    }
}

#[test]
fn the_paper_scenario_flies_within_limits_for_both_profiles() {
    let sc = paper_scenario();
    for profile in [Profile::multicopter(), Profile::fixed_wing()] {
        let flight = fly(&sc, profile, &MpcConfig::default()).unwrap();
        check_flight(&flight, &profile, 0.1).unwrap();
        assert_eq!(flight.summary.solver_failures, 0, "{:?}", profile.kind);
    }
}

#[test]
fn simulation_is_bit_for_bit_deterministic() {
    let sc = paper_scenario();
    for profile in [Profile::multicopter(), Profile::fixed_wing()] {
        let a = fly(&sc, profile, &MpcConfig::default()).unwrap();
        let b = fly(&sc, profile, &MpcConfig::default()).unwrap();
        assert_eq!(a.samples.len(), b.samples.len());
        for (x, y) in a.samples.iter().zip(&b.samples) {
            assert_eq!(x, y, "at t = {}", x.t);
        }
    }
}

#[test]
fn a_solver_that_always_fails_falls_back_to_safe_commands() {
    // One interior-point iteration never converges: every tick that needs the iterations
    // takes the fallback (a tick whose unconstrained optimum meets every limit, or that
    // settles on the last one's active set, needs none). A stiff position weight makes the
    // unconstrained optimum break the limits often.
    let mpc = MpcConfig {
        max_iter: 1,
        q_pos: 100.0,
        ..MpcConfig::default()
    };
    let sc = paper_scenario();
    for profile in [Profile::multicopter(), Profile::fixed_wing()] {
        let plan = prepare(&sc, profile, &PlannerConfig::default()).unwrap();
        let flight = simulate(plan, &sc, &mpc).unwrap();
        let s = &flight.summary;
        assert!(s.solver_failures > 0, "{:?}", profile.kind);
        assert_eq!(
            s.solver_failures + s.unconstrained_ticks + s.active_set_ticks,
            s.ticks,
            "{:?}",
            profile.kind
        );
        for m in &flight.samples {
            assert!(m.acc.iter().all(|c| c.is_finite()));
            assert!(m.acc.norm() <= profile.a_max * (1.0 + 1e-9));
        }
    }
}

#[test]
fn a_fixed_wing_is_refused_a_goal_it_cannot_loiter_at() {
    // A street canyon 240 m wide; with the fixed-wing's 42 m clearance the free corridor is
    // ~156 m, too narrow for a ~98 m-radius loiter circle on either side.
    let world = World::from_yaml("buffer: 5\nobstacles:\n  - [-1000, -130, 0, 1000, -120, 900]\n  - [-1000, 120, 0, 1000, 130, 900]\n", "w").unwrap();
    let sc = Scenario {
        world,
        start: Vec3::new(-500.0, 0.0, 50.0),
        goal: Vec3::new(0.0, 0.0, 50.0),
        initial_velocity: None,
    };
    let msg = match prepare(&sc, Profile::fixed_wing(), &PlannerConfig::default()) {
        Err(e) => e.to_string(),
        Ok(_) => String::from("accepted"),
    };
    assert!(
        msg.contains("no room for the fixed-wing's loiter circle"),
        "{msg}"
    );
    // The multicopter holds at the goal and needs no circle.
    assert!(prepare(&sc, Profile::multicopter(), &PlannerConfig::default()).is_ok());
}

#[test]
fn fixed_wing_jog_in_the_default_city_stays_clear() {
    // Regression: with sharp corners in the reference, the fixed-wing overshot a jog near
    // (880, 1170) and passed 0.4 m from a building. With rounded corners it stays inside the
    // buffer it planned with.
    let world = World::from_yaml(skylane::DEFAULT_CITY, "city").unwrap();
    let sc = Scenario {
        world,
        start: Vec3::new(20.0, 20.0, 40.0),
        goal: Vec3::new(1980.0, 1980.0, 60.0),
        initial_velocity: None,
    };
    for profile in [Profile::multicopter(), Profile::fixed_wing()] {
        let flight = fly(&sc, profile, &MpcConfig::default()).unwrap();
        check_flight(&flight, &profile, 0.1).unwrap();
        let s = &flight.summary;
        assert!(
            s.min_clearance_m > 0.5 * sc.world.buffer,
            "{:?}: clearance {}",
            profile.kind,
            s.min_clearance_m
        );
    }
}

/// Found by this file's property test (and kept for good): a fixed-wing goal 24 m above the
/// ground was flown into the ground on the descent; such goals are now refused.
#[test]
fn regression_seed_4620748480242911889_low_fixed_wing_goal_is_refused() {
    let seed = 4620748480242911889u64;
    let (world, spec) = small_city(seed);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let start = spec.free_point(&world, &mut rng, (15.0, 60.0)).unwrap();
    let goal = spec.free_point(&world, &mut rng, (15.0, 60.0)).unwrap();
    let scenario = Scenario {
        world,
        start,
        goal,
        initial_velocity: None,
    };
    let err = fly(&scenario, Profile::fixed_wing(), &MpcConfig::default()).unwrap_err();
    assert!(
        err.to_string().contains("below its ground clearance"),
        "{err}"
    );
}

/// Regression (issue 12): a fixed-wing below its minimum speed (at rest before take-off, as
/// in `skylane demo --profile fixed-wing`) made every tick's program infeasible, so the MPC
/// fell back on every tick until the vehicle was fast. The floor now follows what the
/// airframe can reach: no fallback, full acceleration up to `v_min`.
#[test]
fn a_fixed_wing_starting_at_rest_climbs_to_its_minimum_speed_without_a_fallback() {
    let profile = Profile::fixed_wing();
    for v0 in [0.0, 6.0, 15.0] {
        let sc = Scenario {
            world: World::from_boxes(0.0, []),
            start: Vec3::new(0.0, 0.0, 100.0),
            goal: Vec3::new(1500.0, 300.0, 120.0),
            initial_velocity: Some(Vec3::new(v0, 0.0, 0.0)),
        };
        let flight = fly(&sc, profile, &MpcConfig::default()).unwrap();
        let s = &flight.summary;
        assert_eq!(s.solver_failures, 0, "from {v0} m/s: {s:?}");
        assert!(s.arrival_time_s.is_some(), "from {v0} m/s: {s:?}");
        // 0.9 a_max from rest: 17.8 m/s within about 4 s.
        let slow_for = flight
            .samples
            .iter()
            .filter(|m| m.vel.norm() < profile.v_min - 0.5)
            .count() as f64
            * 0.1;
        assert!(
            slow_for <= 5.0,
            "from {v0} m/s: below v_min for {slow_for} s"
        );
    }
}
