//! `skylane bench`: the performance figures as one JSON object.

use super::BenchArgs;
use crate::bench;
use crate::vehicle::Profile;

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
        out["plan_city100_us"] =
            serde_json::json!(bench::plan_times(&bench::cases(s, 100, n100, mid)));
        out["plan_city1000_us"] =
            serde_json::json!(bench::plan_times(&bench::cases(s + 1, 1000, n1000, mid)));
        out["plan_city1000_low_us"] =
            serde_json::json!(bench::plan_times(&bench::cases(s + 4, 1000, n1000, low)));
        out["path_quality_city100"] = bench::quality(&bench::cases(s + 2, 100, nq, mid));
        out["path_quality_city100_low"] = bench::quality(&bench::cases(s + 3, 100, nq, low));
        out["planner"] =
            serde_json::json!("grossberg/sections (defaults), index build included, one thread");
    }
    println!("{}", serde_json::to_string_pretty(&out)?);
    Ok(())
}
