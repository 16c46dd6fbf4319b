//! `skylane simulate`: the closed loop without MAVLink; summary on stdout, trajectory as JSON.

use anyhow::{Context, anyhow};
use serde_json::json;

use super::SimulateArgs;
use crate::config::RawConfig;
use crate::geometry::Vec3;
use crate::plot::{TrajectoryFigure, write_trajectory_svg};
use crate::sim::{Scenario, prepare, simulate};
use crate::world::World;

pub fn run(args: &SimulateArgs) -> anyhow::Result<()> {
    super::outputs::refuse_writing_onto_inputs(
        &[
            ("--json", args.json.as_deref()),
            ("--svg", args.svg.as_deref()),
        ],
        &[
            ("the world file it flies in", args.world.as_deref()),
            ("the config file it reads", args.config.as_deref()),
        ],
    )?;
    let mut config = match &args.config {
        Some(path) => RawConfig::load(path)?,
        None => RawConfig::default(),
    };
    let mut flags = Vec::new();
    if let Some(kind) = args.profile {
        config.vehicle.profile = kind;
        flags.push(("vehicle.", "--profile"));
    }
    let config = super::validate(config, args.config.as_deref(), &flags)?;
    let world_path = args
        .world
        .clone()
        .or_else(|| config.world.clone())
        .ok_or_else(|| anyhow!("no world: give --world FILE or set `world` in the config file"))?;
    let world = World::load(&world_path)?;
    let profile = config.profile();
    if let Some(v) = args.initial_velocity {
        // The vehicle cannot fly faster than its profile's v_max: no start above it.
        if v.norm() > profile.v_max {
            return Err(anyhow!(
                "--initial-velocity: {:.1} m/s is above the {} profile's v_max {} m/s",
                v.norm(),
                config.vehicle.profile.name(),
                profile.v_max
            ));
        }
    }
    let scenario = Scenario {
        world,
        start: args.from,
        goal: args.to,
        initial_velocity: args.initial_velocity,
    };
    let plan = prepare(&scenario, profile, &config.planner)?;
    let flight = simulate(plan, &scenario, &config.mpc)?;
    let s = &flight.summary;
    match s.arrival_time_s {
        Some(t) => println!("arrived after {t:.1} s"),
        None => println!("did NOT reach the goal"),
    }
    println!(
        "path {:.1} m, flown {:.1} m; min clearance {:.1} m (buffer {:.1} m), min altitude {:.1} m",
        s.path_length_m, s.flown_length_m, s.min_clearance_m, s.planning_buffer_m, s.min_altitude_m
    );
    println!(
        "speed {:.2}..{:.2} m/s (limits {}..{}), max |a| {:.2} m/s² (limit {}); solver fallbacks {} of {} ticks; collision: {}",
        s.speed_range[0],
        s.speed_range[1],
        profile.v_min,
        profile.v_max,
        s.max_acc,
        profile.a_max,
        s.solver_failures,
        s.ticks,
        s.collision
    );
    if let Some(path) = &args.json {
        let row = |p: &Vec3| [p.x, p.y, p.z];
        let trajectory: Vec<_> = flight
            .samples
            .iter()
            .map(|m| json!({"t": m.t, "pos": row(&m.pos), "vel": row(&m.vel), "acc": row(&m.acc)}))
            .collect();
        let out = json!({
            "trajectory": trajectory,
            "summary": s,
            "plan": {"path": flight.plan.plan.path.iter().map(row).collect::<Vec<_>>(), "length_m": flight.plan.plan.length},
            "profile": profile,
            "dt": config.mpc.dt,
            "loiter": flight.plan.loiter.map(|l| json!({"center": row(&l.center), "radius_m": l.radius, "speed": l.speed})),
        });
        std::fs::write(path, serde_json::to_string(&out)?)
            .with_context(|| format!("cannot write --json {}", path.display()))?;
    }
    if let Some(svg) = &args.svg {
        let title = format!(
            "{}: {:.0} m path, flown {:.0} m",
            profile.kind.name(),
            s.path_length_m,
            s.flown_length_m
        );
        let fig = TrajectoryFigure {
            world: &scenario.world,
            plan: &flight.plan.plan.path,
            samples: &flight.samples,
            others: &[],
            profile: &profile,
            title: &title,
        };
        write_trajectory_svg(svg, &fig)?;
    }
    if s.arrival_time_s.is_none() || s.collision {
        return Err(anyhow!(
            "the simulated flight failed (arrived: {}, collision: {})",
            s.arrival_time_s.is_some(),
            s.collision
        ));
    }
    Ok(())
}
