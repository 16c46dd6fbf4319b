//! `skylane bench`: the performance figures as one JSON object (stdout); with `--city-scale`
//! also the street-grid cities' section and its tables (stderr, Markdown).

use super::BenchArgs;
use crate::bench;
use crate::vehicle::Profile;

/// `skylane bench` city-scale arguments.
#[derive(Debug, clap::Args)]
pub struct CityScaleArgs {
    /// Also plan through street-grid cities (500 to 32,000 buildings): corner to corner at
    /// 30 m, across at 60 m and short hops; adds `city_scale` to the JSON and prints its tables
    /// on stderr. About 2-3 minutes.
    #[arg(long, conflicts_with_all = ["mpc_only", "daemon_only"])]
    pub city_scale: bool,
    /// City sizes in buildings, comma-separated (20..=100000) [default: 500,2000,8000,32000].
    #[arg(
        long,
        requires = "city_scale",
        value_delimiter = ',',
        value_parser = clap::value_parser!(u64).range(20..=100_000)
    )]
    pub city_sizes: Vec<u64>,
    /// Compare every flight of every city up to 8,000 buildings with its full-roadmap plan,
    /// not a sample of the long ones (about 10 minutes in all: a full plan through 8,000
    /// buildings takes 1-6 s).
    #[arg(long, requires = "city_scale")]
    pub city_reference_all: bool,
}

/// The `city_scale` section; prints its tables (with the random cities' `random` figures of the
/// same run) on stderr.
fn city_scale(
    args: &BenchArgs,
    random: &[bench::RandomFigure],
) -> anyhow::Result<serde_json::Value> {
    let mut run = bench::CityRun::new(args.seed, args.quick);
    if args.city.city_reference_all {
        run.reference_every_flight();
    }
    let sizes: Vec<usize> = if args.city.city_sizes.is_empty() {
        bench::CITY_SIZES.to_vec()
    } else {
        args.city
            .city_sizes
            .iter()
            .map(|&n| usize::try_from(n))
            .collect::<Result<_, _>>()?
    };
    let figures: Vec<bench::SizeFigures> = sizes
        .iter()
        .map(|&n| {
            let f = bench::size_figures(&run, n);
            eprintln!(
                "city scale: {} buildings measured ({:.1} s of plans)",
                f.buildings,
                f.kinds
                    .iter()
                    .map(|k| k.plan_ms.median * k.flights as f64 / 1e3)
                    .sum::<f64>()
            );
            f
        })
        .collect();
    eprintln!("\n{}", bench::city_table(&figures, random));
    let meter = bench::HEAP.is_fed();
    Ok(serde_json::json!({
        "sizes": figures,
        "heap_meter": if meter {
            "bytes allocated at the plan's peak above what was live before it, counted by the skylane binary's global allocator (System wrapped with two relaxed atomics)"
        } else {
            "not counted: no counting allocator in this program"
        },
        "heap_meter_cost_ns": bench::meter_cost_ns(1_000_000),
        "flights": format!(
            "per size: {} corner to corner at 30 m (both diagonals, both ways, from 15-35 m outside the corners), {} across at 60 m (both axes, both ways, within a tenth of the side of the middle), {} hops of 200-500 m at 20-60 m; start and goal pass Planner::check_point; each kind stops after {} s of plans",
            run.flights[0], run.flights[1], run.flights[2], run.budget_s
        ),
        "planner": "grossberg/sections (defaults, corridor on); plan_ms times Planner::plan with the index built once (world_load times it); full_roadmap: the same flights with corridor off, on the first flights of each kind",
        "city": "skylane_model::world::street_grid(seed, StreetGrid::with_buildings(n)): ~100 m blocks, 15-30 m streets, 2x3 lots, heights 8-120 m, buffer 5 m",
    }))
}

pub fn run(args: &BenchArgs) -> anyhow::Result<()> {
    let secs = if args.quick { 3.0 } else { 20.0 };
    if args.daemon_only {
        let out = serde_json::json!({
            "daemon_20hz": bench::daemon_figures(20.0, secs),
            "daemon_100hz": bench::daemon_figures(100.0, secs),
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    let ticks = if args.quick { 200 } else { 2000 };
    let mpc = match &args.config {
        Some(path) => crate::config::Config::load(path)?.into_raw().mpc,
        None => crate::mpc::MpcConfig::default(),
    };
    // Replays of the flight for the ticks' own cost (see `bench::mpc_ticks`); Clarabel's
    // take 20x longer, so it gets fewer.
    let (replays, clarabel_replays) = if args.quick { (3, 1) } else { (30, 3) };
    let fixed_wing = bench::mpc_ticks(Profile::fixed_wing(), &mpc, ticks, replays);
    let multicopter = bench::mpc_ticks(Profile::multicopter(), &mpc, ticks, 0);
    let clarabel_cfg = crate::mpc::MpcConfig {
        solver: crate::mpc::SolverKind::Clarabel,
        ..mpc.clone()
    };
    let clarabel = bench::mpc_ticks(
        Profile::fixed_wing(),
        &clarabel_cfg,
        ticks,
        clarabel_replays,
    );
    let mut out = serde_json::json!({
        "mpc_tick_us": fixed_wing["tick_us"],
        "mpc_unconstrained_us": fixed_wing["unconstrained_us"],
        "mpc_clarabel_rebuild_us": fixed_wing["clarabel_rebuild_us"],
        "mpc_tick_clarabel_us": clarabel["tick_us"],
        "mpc_tick_best_of_replays_us": fixed_wing[format!("tick_best_of_{replays}_us")],
        "mpc_tick_clarabel_best_of_replays_us": clarabel[format!("tick_best_of_{clarabel_replays}_us")],
        "mpc_fixed_wing": fixed_wing,
        "mpc_multicopter": multicopter,
        "mpc": "Hz=20, Hu=5, dt=0.1 s; mpc_* = fixed-wing (every cone: |a|, |v|, min speed, box) on the default city flight; tick = specialised IPM (Clarabel backup), tick_clarabel = Clarabel alone, rebuild = a fresh Clarabel solver per tick; best_of_replays = the flight's ticks replayed (30 times, Clarabel 3), each tick's fastest time: the ticks' own cost without the machine's interrupts",
    });
    if !args.mpc_only {
        let (n100, n1000, nq) = if args.quick { (5, 1, 5) } else { (60, 12, 40) };
        // Start and goal between 10 and 60 m: most buildings are 15-60 m tall (70 %), so
        // routes mix flying over and around. "low": 5-15 m, below nearly every roof.
        let (mid, low) = ((10.0, 60.0), (5.0, 15.0));
        let s = args.seed;
        let city100 = bench::plan_times(&bench::cases(s, 100, n100, mid));
        let city1000 = bench::plan_times(&bench::cases(s + 1, 1000, n1000, mid));
        let city1000_low = bench::plan_times(&bench::cases(s + 4, 1000, n1000, low));
        out["plan_city100_us"] = serde_json::json!(city100);
        out["plan_city1000_us"] = serde_json::json!(city1000);
        out["plan_city1000_low_us"] = serde_json::json!(city1000_low);
        out["path_quality_city100"] = bench::quality(&bench::cases(s + 2, 100, nq, mid));
        out["path_quality_city100_low"] = bench::quality(&bench::cases(s + 3, 100, nq, low));
        out["planner"] =
            serde_json::json!("grossberg/sections (defaults), index build included, one thread");
        if args.city.city_scale {
            let random = [
                ("100 buildings, 10-60 m", &city100, Some(3.0)),
                ("1,000 buildings, 10-60 m", &city1000, Some(150.0)),
                ("1,000 buildings, 5-15 m", &city1000_low, None),
            ];
            out["city_scale"] = city_scale(args, &random)?;
        }
    }
    println!("{}", serde_json::to_string_pretty(&out)?);
    Ok(())
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    use crate::cli::{Cli, Command};

    fn bench(args: &[&str]) -> Result<super::CityScaleArgs, clap::Error> {
        let cli = Cli::try_parse_from([&["skylane", "bench"], args].concat())?;
        match cli.command {
            Command::Bench(b) => Ok(b.city),
            _ => unreachable!("bench parses as bench"),
        }
    }

    #[test]
    fn city_scale_flags_parse_and_refuse_what_they_must() {
        let c = bench(&["--city-scale", "--city-sizes", "500,2000"]).unwrap();
        assert!(c.city_scale);
        assert_eq!(c.city_sizes, [500, 2000]);
        let c = bench(&["--city-scale"]).unwrap();
        assert!(c.city_scale && c.city_sizes.is_empty() && !c.city_reference_all);
        assert!(
            bench(&["--city-scale", "--city-reference-all"])
                .unwrap()
                .city_reference_all
        );
        assert!(bench(&["--city-reference-all"]).is_err());
        assert!(!bench(&[]).unwrap().city_scale);
        // Sizes without the bench, out of range, or with a bench that skips the planner.
        assert!(bench(&["--city-sizes", "500"]).is_err());
        assert!(bench(&["--city-scale", "--city-sizes", "10"]).is_err());
        assert!(bench(&["--city-scale", "--city-sizes", "500,x"]).is_err());
        assert!(bench(&["--city-scale", "--mpc-only"]).is_err());
        assert!(bench(&["--city-scale", "--daemon-only"]).is_err());
    }
}
