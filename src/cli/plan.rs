//! `skylane plan`: offline planning, printed as text or one JSON object.

use std::time::Instant;

use anyhow::{Context, bail};
use serde_json::json;

use super::PlanArgs;
use crate::geometry::Vec3;
use crate::planner::{Planner, PlannerConfig};
use crate::plot::{PlanFigure, write_plan_svg};
use crate::world::World;

pub fn run(args: &PlanArgs) -> anyhow::Result<()> {
    super::outputs::refuse_writing_onto_inputs(
        &[("--svg", args.svg.as_deref())],
        &[("the world file it plans in", Some(&args.world))],
    )?;
    let world = World::load(&args.world)?;
    let config = PlannerConfig {
        algorithm: args.algorithm.into(),
        vertices: args.vertices.into(),
        corner_spacing: args.corner_spacing,
        shortcut: !args.no_shortcut,
        receding: !args.no_receding,
        ..PlannerConfig::default()
    };
    if let Err(e) = config.validate() {
        bail!("--corner-spacing: {e}");
    }
    let planner = Planner::new(world, config);
    let started = Instant::now();
    let plan = planner.plan(args.from, args.to)?;
    let plan_time_us = started.elapsed().as_micros() as u64;
    let collision_free = plan
        .path
        .windows(2)
        .all(|w| planner.segment_free(&w[0], &w[1]));
    let row = |p: &Vec3| [p.x, p.y, p.z];
    let s = &plan.stats;
    if args.json {
        let out = json!({
            "path": plan.path.iter().map(row).collect::<Vec<_>>(),
            "raw_path": plan.raw_path.iter().map(row).collect::<Vec<_>>(),
            "length_m": plan.length,
            "direct_m": (args.to - args.from).norm(),
            "collision_free": collision_free,
            "algorithm": planner.config().algorithm,
            "vertex_mode": planner.config().vertices,
            "vertices": s.vertices,
            "edges": s.edges,
            "iterations": s.iterations,
            "residual": s.residual,
            "fallback": s.fallback,
            "vertex_fallback": s.vertex_fallback,
            "roadmaps": s.roadmaps,
            "plan_time_us": plan_time_us,
        });
        println!("{out}");
    } else {
        println!(
            "path: {} waypoints, {:.1} m (straight line {:.1} m), collision free: {collision_free}",
            plan.path.len(),
            plan.length,
            (args.to - args.from).norm()
        );
        for p in &plan.path {
            println!("  [{:.2}, {:.2}, {:.2}]", p.x, p.y, p.z);
        }
        println!(
            "roadmap: {} vertices, {} edges; network: {} iterations (residual {:.1e}); fallback: {}; {} us",
            s.vertices, s.edges, s.iterations, s.residual, s.fallback, plan_time_us
        );
    }
    if let Some(svg) = &args.svg {
        let title = format!(
            "{}/{}: {:.0} m",
            planner.config().algorithm.name(),
            planner.config().vertices.name(),
            plan.length
        );
        let fig = PlanFigure {
            world: planner.world(),
            vertices: &plan.roadmap_vertices,
            path: &plan.path,
            raw_path: &plan.raw_path,
            title: &title,
        };
        write_plan_svg(svg, &fig).with_context(|| format!("--svg {}", svg.display()))?;
    }
    Ok(())
}
