//! `skylane plan`: offline planning, printed as text or one JSON object, optionally written
//! for a ground station or a map (`--out`), or a ground station's mission made building-safe
//! (`--mission IN --out OUT`). The writers are in `crate::export`.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, bail};
use serde_json::json;

use super::{AlgorithmArg, VerticesArg, parse_point};
use crate::export::{self, ExportFormat, KmlAltitude, MissionSettings};
use crate::geometry::Vec3;
use crate::planner::{Planner, PlannerConfig};
use crate::plot::{PlanFigure, write_plan_svg};
use crate::world::World;

/// `skylane plan` arguments.
#[derive(Debug, clap::Args)]
pub struct PlanArgs {
    /// World file (YAML).
    #[arg(long)]
    pub world: PathBuf,
    /// Start X,Y,Z in metres (x north, y east, z up).
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true, required_unless_present = "mission")]
    pub from: Option<Vec3>,
    /// Goal X,Y,Z in metres (x north, y east, z up).
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true, required_unless_present = "mission")]
    pub to: Option<Vec3>,
    /// Path algorithm.
    #[arg(long, value_enum, default_value = "grossberg")]
    pub algorithm: AlgorithmArg,
    /// Vertex generation mode.
    #[arg(long, value_enum, default_value = "sections")]
    pub vertices: VerticesArg,
    /// Spacing of edge points in `corners` mode (metres; 0 = corners only).
    #[arg(long, allow_negative_numbers = true, default_value_t = 50.0)]
    pub corner_spacing: f64,
    /// Keep the algorithm's raw path (no shortcut pass).
    #[arg(long)]
    pub no_shortcut: bool,
    /// Settle the network once, for the start, instead of again at every vertex of the walk.
    #[arg(long)]
    pub no_receding: bool,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Also write a top and side view as SVG.
    #[arg(long)]
    pub svg: Option<PathBuf>,
    /// Also write the path by extension: .plan (QGroundControl), .waypoints (Mission
    /// Planner, MAVProxy), .geojson (QGIS, geojson.io), .kml (Google Earth); needs the
    /// world's `origin`.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// A ground station's mission (.plan or .waypoints) to make building-safe: every leg is
    /// planned through the city and the mission written to --out (.plan or .waypoints) with
    /// the added waypoints.
    #[arg(long, requires = "out", conflicts_with_all = ["from", "to", "svg"])]
    pub mission: Option<PathBuf>,
    /// The autopilot a written path mission is for (its `firmwareType`).
    #[arg(long, value_enum, default_value = "px4")]
    pub firmware: FirmwareArg,
    /// The planned hover speed of a written path mission, m/s.
    #[arg(long, default_value_t = 5.0)]
    pub hover_speed: f64,
    /// The planned cruise speed of a written path mission, m/s.
    #[arg(long, default_value_t = 15.0)]
    pub cruise_speed: f64,
    /// The altitudes of a .kml path: over the terrain, or above sea level.
    #[arg(long, value_enum, default_value = "relative")]
    pub kml_altitude: KmlAltitudeArg,
}

/// `--firmware` values.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum FirmwareArg {
    /// PX4 (MAV_AUTOPILOT 12).
    Px4,
    /// ArduPilot (MAV_AUTOPILOT 3).
    Ardupilot,
}

/// `--kml-altitude` values.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum KmlAltitudeArg {
    /// `relativeToGround`: z over Google Earth's terrain.
    Relative,
    /// `absolute`: the origin's altitude plus z.
    Absolute,
}

/// Runs `skylane plan`.
pub fn run(args: &PlanArgs) -> anyhow::Result<()> {
    super::outputs::refuse_writing_onto_inputs(
        &[
            ("--svg", args.svg.as_deref()),
            ("--out", args.out.as_deref()),
        ],
        &[
            ("the world file it plans in", Some(&args.world)),
            ("the mission it reads", args.mission.as_deref()),
        ],
    )?;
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
    for (flag, v) in [
        ("--hover-speed", args.hover_speed),
        ("--cruise-speed", args.cruise_speed),
    ] {
        if !(v.is_finite() && v > 0.0 && v <= 100.0) {
            bail!("{flag} {v} must be in (0, 100] m/s");
        }
    }
    let world = World::load(&args.world)?;
    // Refusals before any planning: an unknown extension, then a world without an origin.
    let out = match &args.out {
        Some(out) => {
            let format = ExportFormat::of(out)?;
            let what = format!("--out '{}'", out.display());
            Some((
                out,
                format,
                export::world_frame(&world, &args.world, &what)?,
            ))
        }
        None => None,
    };
    if let (Some(mission), Some((out, format, frame))) = (&args.mission, &out) {
        let report = export::mission::run(&world, frame, config, mission, out, *format)?;
        if args.json {
            println!("{}", report.json());
        } else {
            println!("{report}");
        }
        return Ok(());
    }
    let (Some(from), Some(to)) = (args.from, args.to) else {
        bail!("--from and --to are required without --mission");
    };
    // A mission's legs are flown straight from rounded numbers: plan them a little wider.
    let as_mission = out
        .as_ref()
        .is_some_and(|(_, f, _)| matches!(f, ExportFormat::Plan | ExportFormat::Waypoints));
    let mut planning_world = world.clone();
    if as_mission {
        planning_world.buffer += export::ROUNDING_MARGIN_M;
    }
    let planner = Planner::new(planning_world, config);
    let started = Instant::now();
    let plan = planner.plan(from, to)?;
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
            "direct_m": (to - from).norm(),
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
            "corridor_m": s.corridor,
            "walk_detour": s.walk_detour,
            "detour_fallback": s.detour_fallback,
            "plan_time_us": plan_time_us,
        });
        println!("{out}");
    } else {
        println!(
            "path: {} waypoints, {:.1} m (straight line {:.1} m), collision free: {collision_free}",
            plan.path.len(),
            plan.length,
            (to - from).norm()
        );
        for p in &plan.path {
            println!("  [{:.2}, {:.2}, {:.2}]", p.x, p.y, p.z);
        }
        println!(
            "roadmap: {} vertices, {} edges; network: {} iterations (residual {:.1e}); fallback: {}{}; {} us",
            s.vertices,
            s.edges,
            s.iterations,
            s.residual,
            s.fallback,
            if s.detour_fallback {
                format!(
                    " (the walk was {:.1} % longer than the corridor's shortest path, which is flown)",
                    100.0 * (s.walk_detour - 1.0)
                )
            } else {
                String::new()
            },
            plan_time_us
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
    if let Some((out, _, frame)) = &out {
        let settings = MissionSettings {
            firmware_type: match args.firmware {
                FirmwareArg::Px4 => skylane_model::plan_file::FIRMWARE_PX4,
                FirmwareArg::Ardupilot => skylane_model::plan_file::FIRMWARE_ARDUPILOT,
            },
            hover_speed: args.hover_speed,
            cruise_speed: args.cruise_speed,
            ..MissionSettings::default()
        };
        let kml = match args.kml_altitude {
            KmlAltitudeArg::Relative => KmlAltitude::Relative,
            KmlAltitudeArg::Absolute => KmlAltitude::Absolute,
        };
        export::write_path(out, &world, frame, &plan.path, &settings, kml)?;
        if !args.json {
            println!("wrote '{}'", out.display());
        }
    }
    Ok(())
}
