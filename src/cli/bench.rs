//! `skylane bench`: the performance figures as one JSON object.

use super::BenchArgs;
use crate::bench;

pub fn run(args: &BenchArgs) -> anyhow::Result<()> {
    let (n100, n1000, nq) = if args.quick { (5, 1, 5) } else { (60, 12, 40) };
    // Start and goal between 10 and 60 m: most buildings are 15-60 m tall (70 %), so routes
    // mix flying over and around. "low": 5-15 m, below nearly every roof, mostly around.
    let mid = (10.0, 60.0);
    let low = (5.0, 15.0);
    let city100 = bench::cases(args.seed, 100, n100, mid);
    let city1000 = bench::cases(args.seed + 1, 1000, n1000, mid);
    let out = serde_json::json!({
        "plan_city100_us": bench::plan_times(&city100),
        "plan_city1000_us": bench::plan_times(&city1000),
        "plan_city1000_low_us": bench::plan_times(&bench::cases(args.seed + 4, 1000, n1000, low)),
        "path_quality_city100": bench::quality(&bench::cases(args.seed + 2, 100, nq, mid)),
        "path_quality_city100_low": bench::quality(&bench::cases(args.seed + 3, 100, nq, low)),
        "planner": "grossberg/sections (defaults), index build included, one thread",
    });
    println!("{}", serde_json::to_string_pretty(&out)?);
    Ok(())
}
