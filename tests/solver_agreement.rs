//! The specialised interior-point solver and Clarabel solve the same program: along
//! closed-loop flights of both profiles, tick by tick, their first accelerations agree and the
//! specialised solver never fails where Clarabel succeeds.
// clippy.toml lets #[test] fns unwrap but not their helpers (rust-clippy#11119).
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "test code")]

use skylane::geometry::Vec3;
use skylane::mpc::{Horizon, Mpc, MpcConfig, SolverKind};
use skylane::planner::PlannerConfig;
use skylane::sim::{Scenario, prepare};
use skylane::vehicle::{Profile, State};
use skylane::world::World;

#[test]
fn ipm_and_clarabel_agree_tick_by_tick() {
    let world = World::from_yaml(skylane::DEFAULT_CITY, "city").unwrap();
    for profile in [Profile::multicopter(), Profile::fixed_wing()] {
        let sc = Scenario {
            world: world.clone(),
            start: Vec3::new(20.0, 20.0, 40.0),
            goal: Vec3::new(1980.0, 1980.0, 60.0),
            initial_velocity: None,
        };
        let plan = prepare(&sc, profile, &PlannerConfig::default()).unwrap();
        let config = MpcConfig {
            solver: SolverKind::Clarabel,
            tolerance: 1e-8,
            ..MpcConfig::default()
        };
        let mut mpc = Mpc::new(profile, config).unwrap();
        let mut reference = plan.reference();
        let mut state = State {
            pos: sc.start,
            vel: plan.initial_velocity,
        };
        let mut horizon = Horizon::default();
        let (mut worst, mut compared) = (0.0f64, 0);
        for tick in 0..1500 {
            reference.horizon(&state, mpc.dt(), &mut horizon);
            let (ipm, cla) = mpc.compare_solvers(&state, &horizon);
            if let Some(c) = cla {
                let i = ipm.unwrap_or_else(|| {
                    panic!(
                        "{:?} tick {tick}: ipm failed where clarabel solved",
                        profile.kind
                    )
                });
                worst = worst.max((i - c).norm());
                compared += 1;
            }
            let cmd = mpc.control(&state, &horizon);
            state = state.step(&cmd.acc, mpc.dt());
        }
        println!(
            "{:?}: {compared} ticks compared, largest difference {worst:.2e} m/s²",
            profile.kind
        );
        assert!(compared > 1000);
        // 0.1 % of a_max: both stop at a 1e-8 tolerance on a program that can be ill-conditioned
        // near the minimum-speed halfspaces.
        assert!(
            worst < 5e-3,
            "{:?}: solutions differ by {worst} m/s²",
            profile.kind
        );
    }
}
