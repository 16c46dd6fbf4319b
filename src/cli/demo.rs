//! `skylane demo`: the built-in SITL and the daemon in one process on loopback, flying the
//! default city to the goal, with a progress bar, a summary and the flight figure.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use anyhow::{Context, anyhow};
use indicatif::{ProgressBar, ProgressStyle};
use tokio_util::sync::CancellationToken;

use super::DemoArgs;
use super::demo_summary::{AirWatch, PathError, Summary};
use crate::config::RawConfig;
use crate::daemon::{Clock, Daemon};
use crate::plot::{TrajectoryFigure, write_trajectory_svg};
use crate::vehicle::ProfileKind;
use crate::world::World;

pub fn run(args: &DemoArgs) -> anyhow::Result<()> {
    super::outputs::refuse_writing_onto_inputs(
        &[("--svg", Some(&args.svg))],
        &[("the world file it flies in", args.world.as_deref())],
    )?;
    let world = match &args.world {
        Some(p) => World::load(p)?,
        None => World::from_yaml(crate::DEFAULT_CITY, "config/worlds/city.yaml (embedded)")?,
    };
    skylane_model::check_time_scale(args.time_scale).map_err(|e| anyhow!("--time-scale {e}"))?;
    // A start or goal inside a building could never fly: say so now, not after the timeout.
    let file = args.world.as_deref();
    super::preflight::check_point(&world, file, "start", args.from).context("--from")?;
    super::preflight::check_point(&world, file, "goal", args.to).context("--to")?;
    let air = args.weather.air();
    air.check().map_err(|e| {
        let flag = skylane_sitl::weather_args::flag_of(e.field);
        anyhow!("{flag} {}", e.problem)
    })?;
    if !air.is_still() && args.profile == ProfileKind::FixedWing {
        return Err(anyhow!(
            "the weather flags are for the multicopter: the demo's fixed-wing is the double \
             integrator with a plane's speed limits, which has no airspeed and sends no wind \
             estimate; fly a plane in wind with `skylane-sitl --model fixed-wing` and \
             `skylane run` (README, \"A fixed-wing's limits are airspeed limits\")"
        ));
    }
    let mut cfg = RawConfig::default();
    cfg.vehicle.profile = args.profile;
    // The daemon binds a port the OS picks and the SITL is pointed at the bound address, so no
    // other process can take the port between choosing it and using it.
    cfg.mavlink.links = vec!["udpin:127.0.0.1:0".to_string()];
    cfg.mission.goal = Some([args.to.x, args.to.y, args.to.z]);
    cfg.mission.auto_engage = true;
    cfg.control.time_scale = args.time_scale;
    if let Some(w) = args.disturbance_bandwidth {
        cfg.mpc.disturbance_bandwidth = w;
    }
    let cfg = cfg.validate()?;
    let profile = cfg.profile();
    // A start enclosed by buildings (or a goal no path reaches) could never fly either: plan
    // once as the daemon will, and say so now.
    let scenario = crate::flight::Scenario {
        world: world.clone(),
        start: args.from,
        goal: args.to,
        initial_velocity: None,
    };
    let planned = crate::flight::prepare(&scenario, profile, &cfg.planner)
        .map_err(|e| anyhow!("--from/--to: {e}"))?;
    let rt = crate::daemon::runtime().context("tokio runtime")?;
    rt.block_on(async move {
        let cancel = CancellationToken::new();
        // One simulated clock for both: a busy machine slows the flight down, never changes it.
        let sim = skylane_model::sim_clock::SimClock::new();
        let clock = Clock::lockstep(args.time_scale, sim.clone());
        let daemon = Daemon::start_with(cfg, world.clone(), cancel.clone(), true, 0, clock).await?;
        let daemon_addr = daemon.shared.links[0]
            .local_addr()
            .context("the daemon's link has no local address")?;
        let sitl_cfg = skylane_sitl::SitlConfig {
            world: Some(world.clone()),
            time_scale: args.time_scale,
            lockstep: Some(sim),
            air,
            seed: args.seed,
            ..skylane_sitl::SitlConfig::new(
                vec![format!("udpout:{daemon_addr}")],
                vec![args.from],
                profile,
            )
        };
        let stop = Arc::new(AtomicBool::new(false));
        let sitl_stop = stop.clone();
        let sitl = std::thread::spawn(move || skylane_sitl::run(sitl_cfg, sitl_stop));
        let total = (args.to - args.from).norm();
        let bar = ProgressBar::new(total.ceil() as u64);
        bar.set_style(
            ProgressStyle::with_template("{bar:40} {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        let limit = 3.0 * total / profile.cruise + 120.0;
        let mut outcome = Err(anyhow!(
            "the flight did not reach the goal within {limit:.0} s"
        ));
        // The demo is also the pilot: skylane never reverses the autopilot's failsafe by
        // itself, so if the daemon stalls past the SITL's lockstep wait (0.25 s of wall time)
        // and then its offboard-loss failsafe (1 s simulated), the demo asks again, as a
        // ground station would by sending the goal again, and counts it.
        let (mut was_offboard, mut reengaged) = (false, 0u32);
        let mut air_watch = AirWatch::default();
        loop {
            tokio::time::sleep(Duration::from_millis(20)).await;
            let t = *daemon.telemetry.borrow();
            let offboard = t.custom_mode == skylane_model::px4::OFFBOARD;
            let counters = &daemon.shared.counters;
            let air = counters.no_headway.load(Ordering::Relaxed) > 0;
            let engaged = offboard && t.armed;
            // A hold for want of headway is watched from the first one on (air that left no
            // headway once is judged by that hold); a position step's hold while it lasts.
            let holding = air || daemon.shared.holding.load(Ordering::Relaxed);
            let watched = air_watch.saw(daemon.shared.now(), engaged, holding, t.state.pos);
            // A flight at its goal has arrived, whatever held it on the way.
            if watched && !daemon.shared.goal_reached.load(Ordering::Relaxed) {
                let why = if air {
                    "the air is beyond the airframe"
                } else {
                    "the position estimate stepped"
                };
                outcome = Err(anyhow!("held: {why}"));
                break;
            }
            if was_offboard && !offboard && t.custom_mode == skylane_model::px4::HOLD {
                daemon
                    .shared
                    .engage_requests
                    .fetch_add(1, Ordering::Relaxed);
                reengaged += 1;
            }
            was_offboard = offboard;
            let to_go = (args.to - t.state.pos).norm();
            let mode = skylane_model::px4::mode_name(t.custom_mode);
            bar.set_position((total - to_go).max(0.0) as u64);
            bar.set_message(format!(
                "{to_go:6.0} m to go  {:5.1} m/s  {mode}{}",
                t.state.vel.norm(),
                if t.armed { " armed" } else { "" }
            ));
            if daemon.shared.goal_reached.load(Ordering::Relaxed) {
                outcome = Ok(());
                break;
            }
            if daemon.shared.now() > limit || sitl.is_finished() {
                break;
            }
        }
        bar.finish_and_clear();
        let plan = daemon.plan.borrow().clone();
        cancel.cancel();
        let counters = daemon.shared.counters.snapshot();
        let samples = daemon
            .shared
            .flight
            .as_ref()
            .and_then(|f| f.lock().ok().map(|f| f.clone()))
            .unwrap_or_default();
        let _ = tokio::time::timeout(Duration::from_secs(3), daemon.join()).await;
        stop.store(true, Ordering::Relaxed);
        let sitl_counters = sitl
            .join()
            .map_err(|_| anyhow!("the SITL thread panicked"))?
            .map_err(|e| anyhow!(e))?;
        let raw: Vec<_> = world.obstacles.iter().map(|o| o.bounds).collect();
        let clearance = samples
            .iter()
            .map(|s| {
                raw.iter()
                    .map(|b| b.distance(&s.pos))
                    .fold(f64::INFINITY, f64::min)
            })
            .fold(f64::INFINITY, f64::min);
        let flown: f64 = samples
            .windows(2)
            .map(|w| (w[1].pos - w[0].pos).norm())
            .sum();
        let speeds = samples.iter().map(|s| s.vel.norm());
        let (vmin, vmax) = speeds.fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
        let amax = samples.iter().map(|s| s.acc.norm()).fold(0.0f64, f64::max);
        let time = samples.last().map(|s| s.t).unwrap_or(0.0);
        let engaged_at = air_watch.report().engaged_at_s.unwrap_or(f64::INFINITY);
        let engaged = samples.iter().filter(|s| s.t >= engaged_at).map(|s| s.pos);
        let path_error = PathError::of(engaged, &planned.plan.path);
        let summary = Summary {
            profile: profile.kind.name(),
            from: args.from,
            to: args.to,
            reached: outcome.is_ok(),
            flown_m: flown,
            straight_m: total,
            time_s: time,
            time_scale: args.time_scale,
            clearance_m: clearance,
            true_clearance_m: sitl_counters.closest_approach_m(),
            buffer_m: world.buffer,
            speed_mps: (vmin, vmax),
            v_max: profile.v_max,
            acc_max: amax,
            a_max: profile.a_max,
            counters,
            reengaged,
            sitl: sitl_counters,
            air: air_watch.report(),
            path_error,
        };
        summary.print(args.json)?;
        if let Some(p) = plan {
            let title = format!("skylane demo: {flown:.0} m flown, min clearance {clearance:.1} m");
            let fig = TrajectoryFigure {
                world: &world,
                plan: &p.plan.path,
                samples: &samples,
                others: &[],
                profile: &profile,
                title: &title,
            };
            write_trajectory_svg(&args.svg, &fig)?;
            if !args.json {
                println!("  figure             {}", args.svg.display());
            }
        }
        if clearance <= 0.0 {
            return Err(anyhow!("the flight touched a building"));
        }
        outcome
    })
}
