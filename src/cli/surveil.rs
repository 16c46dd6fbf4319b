//! `skylane surveil`: the fleet-surveillance closed loop offline (exact model as the plant),
//! judged and written as JSON, optionally drawn as SVG.

use std::path::PathBuf;

use anyhow::Context;
use skylane_model::world::World;

use crate::plot::write_surveil_svg;
use crate::surveil::{
    Backend, FleetPlanner, Guidance, Networks, OrbitBaseline, PlanTime, PlannerConfig, Scenario,
    fly, fly_compared,
};

/// `skylane surveil` arguments.
#[derive(Debug, clap::Args)]
pub struct SurveilArgs {
    /// Number of UAVs (default start: UAV i at x = -800, y = -300 + 600 i, heading north).
    #[arg(long, allow_negative_numbers = true, default_value_t = 2, value_parser = clap::value_parser!(u32).range(1..=8))]
    pub vehicles: u32,
    /// Target position at t = 0, "X,Y" metres (x north, y east).
    #[arg(long, value_parser = parse_pair, allow_hyphen_values = true)]
    pub target: [f64; 2],
    /// Target velocity "VX,VY" m/s (the paper's moving case: 4.6,0).
    #[arg(long, default_value = "0,0", value_parser = parse_pair, allow_hyphen_values = true)]
    pub target_velocity: [f64; 2],
    /// Wind "N,E" m/s, the air's velocity (the ground track is airspeed plus wind; below the
    /// airframe's 18 m/s minimum airspeed).
    #[arg(long, default_value = "0,0", value_parser = parse_pair, allow_hyphen_values = true)]
    pub wind: [f64; 2],
    /// World file whose `no_fly_zones` reaching 100 m are avoided (default: none).
    #[arg(long)]
    pub world: Option<PathBuf>,
    /// Simulated seconds.
    #[arg(long, allow_negative_numbers = true, default_value_t = 300.0, value_parser = parse_duration)]
    pub duration: f64,
    /// Nodes of the horizon (segments + 1).
    #[arg(long, allow_negative_numbers = true, default_value_t = 9)]
    pub nodes: usize,
    /// Horizon, seconds.
    #[arg(long, allow_negative_numbers = true, default_value_t = 16.0)]
    pub horizon: f64,
    /// Optimise on the exact model (finite differences) instead of the networks.
    #[arg(long, conflicts_with = "baseline")]
    pub exact: bool,
    /// Also time the `--exact` optimiser on the same replans (its plans are discarded), so the
    /// networks' speed-up is read from one run.
    #[arg(long, conflicts_with_all = ["exact", "baseline"])]
    pub compare_exact: bool,
    /// Fly a baseline law instead of the optimiser.
    #[arg(long, value_enum)]
    pub baseline: Option<BaselineKind>,
    /// Write the run (trajectory and summary) here as JSON.
    #[arg(long)]
    pub json: PathBuf,
    /// Also draw ground tracks and coverage timelines here.
    #[arg(long)]
    pub svg: Option<PathBuf>,
}

/// Baseline guidance laws.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum BaselineKind {
    /// Each UAV orbits the predicted target clockwise on its own radius.
    Orbit,
}

fn parse_pair(s: &str) -> anyhow::Result<[f64; 2]> {
    let [a, b] = skylane_model::parse::numbers::<2>(s, "X,Y")?;
    if a.abs() <= 1e6 && b.abs() <= 1e6 {
        Ok([a, b])
    } else {
        anyhow::bail!("'{s}' must be two finite numbers \"X,Y\" within 1e6")
    }
}

fn parse_duration(s: &str) -> anyhow::Result<f64> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && (1.0..=7200.0).contains(&v) => Ok(v),
        _ => anyhow::bail!("'{s}' is not a duration in [1, 7200] seconds"),
    }
}

/// Refuses a target faster than the daemon's config allows (`surveil.target_velocity`), so
/// the offline loop flies only what the daemon could.
fn check_target_velocity([vn, ve]: [f64; 2]) -> anyhow::Result<()> {
    let max = crate::config::MAX_TARGET_SPEED;
    if vn.hypot(ve) <= max {
        return Ok(());
    }
    Err(anyhow::anyhow!(
        "--target-velocity: {vn},{ve} is {:.1} m/s; allowed at most {max} m/s",
        vn.hypot(ve)
    ))
}

/// Refuses a wind at or above the airframe's minimum airspeed `v_min`: the fleet could not
/// hold its ground against it.
fn check_wind([wn, we]: [f64; 2], v_min: f64) -> anyhow::Result<()> {
    let wind = wn.hypot(we);
    if wind < v_min {
        return Ok(());
    }
    Err(anyhow::anyhow!(
        "--wind: {wind:.1} m/s is not below the airframe's {v_min} m/s minimum airspeed: the \
         fleet could not hold its ground against it"
    ))
}

/// Runs `skylane surveil`.
pub fn run(a: &SurveilArgs) -> anyhow::Result<()> {
    super::outputs::refuse_writing_onto_inputs(
        &[("--json", Some(&a.json)), ("--svg", a.svg.as_deref())],
        &[("the world file it flies in", a.world.as_deref())],
    )?;
    check_target_velocity(a.target_velocity)?;
    let world = match &a.world {
        Some(p) => World::load(p)?,
        None => World::from_boxes(0.0, []),
    };
    let mut scenario = Scenario::new(a.vehicles as usize, a.target, a.target_velocity, &world);
    check_wind(a.wind, scenario.limits.v_min)?;
    scenario.wind = a.wind;
    let cfg = PlannerConfig {
        nodes: a.nodes,
        horizon_s: a.horizon,
        ..PlannerConfig::default()
    };
    // Guidance is tuned for the scenario it plans in: the air mass (a target moving against
    // the wind); in still air, the ground.
    let planned_in = scenario.seen_from_the_air(0.0);
    let mut guidance: Box<dyn Guidance> = match a.baseline {
        Some(BaselineKind::Orbit) => Box::new(OrbitBaseline::new(&planned_in)),
        None => {
            let backend = if a.exact {
                Backend::Exact
            } else {
                Backend::Networks(Box::new(
                    Networks::shipped().context("the shipped networks do not load")?,
                ))
            };
            Box::new(FleetPlanner::new(cfg, backend, &planned_in)?)
        }
    };
    let started = std::time::Instant::now();
    let clock = || started.elapsed();
    let run = if a.compare_exact {
        let mut exact = FleetPlanner::new(cfg, Backend::Exact, &planned_in)?;
        fly_compared(&scenario, guidance.as_mut(), &mut exact, a.duration, &clock)
    } else {
        fly(&scenario, guidance.as_mut(), a.duration, &clock)
    };
    let text = serde_json::to_string(&run)?;
    std::fs::write(&a.json, text)
        .with_context(|| format!("cannot write '{}'", a.json.display()))?;
    if let Some(svg) = &a.svg {
        write_surveil_svg(svg, &run, &scenario.zones)?;
    }
    let s = &run.summary;
    println!(
        "coverage {:.1}% (30 s window min {:.1}% mean {:.1}%), replan mean {:.1} ms p99 {:.1} ms \
         over {} replans{}, no-fly violations {}, min separation {:.1} m",
        100.0 * s.coverage,
        100.0 * s.coverage_30s.min,
        100.0 * s.coverage_30s.mean,
        s.plan_time_ms.mean,
        s.plan_time_ms.p99,
        s.plan_time_ms.calls,
        s.plan_time_exact_ms
            .map_or_else(String::new, |e| compared(&s.plan_time_ms, &e)),
        s.no_fly_violations,
        s.min_separation
    );
    Ok(())
}

/// The `--compare-exact` clause of the summary line.
fn compared(nets: &PlanTime, exact: &PlanTime) -> String {
    let ratio = if nets.mean > 0.0 {
        format!(", {:.1}x the networks' mean", exact.mean / nets.mean)
    } else {
        String::new()
    };
    format!(
        " (--exact on the same replans: mean {:.1} ms p99 {:.1} ms over {}{ratio})",
        exact.mean, exact.p99, exact.calls
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairs_are_two_finite_numbers_within_1e6() {
        assert_eq!(parse_pair(" 4.6, 0").unwrap(), [4.6, 0.0]);
        let e = |s: &str| parse_pair(s).unwrap_err().to_string();
        assert!(e("1,2,3").contains("not X,Y"));
        assert!(e("1,x").contains("'x'"));
        assert!(e("1,inf").contains("finite"));
        assert!(e("2e6,0").contains("within 1e6"));
    }

    #[test]
    fn the_comparison_clause_names_both_times_and_the_ratio() {
        let t = |mean, p99| PlanTime {
            mean,
            p99,
            max: p99,
            calls: 150,
        };
        assert_eq!(
            compared(&t(5.0, 9.0), &t(60.0, 120.0)),
            " (--exact on the same replans: mean 60.0 ms p99 120.0 ms over 150, 12.0x the \
             networks' mean)"
        );
        assert!(!compared(&t(0.0, 0.0), &t(1.0, 1.0)).contains("x the"));
    }

    #[test]
    fn refuses_a_target_faster_than_the_config_allows() {
        assert!(check_wind([8.0, 0.0], 18.0).is_ok());
        let e = check_wind([0.0, -18.0], 18.0).unwrap_err().to_string();
        assert!(e.contains("--wind: 18.0 m/s"), "{e}");
        assert!(check_target_velocity([4.6, 0.0]).is_ok());
        assert!(check_target_velocity([15.0, 0.0]).is_ok());
        let e = check_target_velocity([100.0, 0.0]).unwrap_err().to_string();
        assert!(
            e.starts_with("--target-velocity: 100,0 is 100.0 m/s; allowed at most 15 m/s"),
            "{e}"
        );
    }
}
