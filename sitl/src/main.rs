//! The `skylane-sitl` binary: parse arguments, load the world, run until Ctrl-C or --duration.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use anyhow::{Context, bail};
use clap::Parser;
use skylane_model::geometry::Vec3;
use skylane_model::vehicle::{Profile, ProfileKind};
use skylane_model::world::World;
use skylane_sitl::faults::FaultConfig;
use skylane_sitl::telemetry::Home;
use skylane_sitl::{SitlConfig, run};

/// A double-integrator vehicle that speaks MAVLink 2 over UDP like PX4 SITL.
#[derive(Debug, Parser)]
#[command(name = "skylane-sitl", version)]
struct Args {
    /// World file whose raw buildings judge collisions.
    #[arg(long)]
    world: Option<PathBuf>,
    /// MAVLink link, `udpout:HOST:PORT` or `udpin:HOST:PORT` (repeatable).
    #[arg(long = "mavlink")]
    links: Vec<String>,
    /// Shorthand for `--mavlink udpin:ADDR`.
    #[arg(long)]
    listen: Option<String>,
    /// Number of vehicles (system ids 1..=N).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u8).range(1..=250))]
    vehicles: u8,
    /// Start X,Y,Z (z up), repeatable per vehicle; with one start and N vehicles they are
    /// spaced 20 m apart eastwards.
    #[arg(long = "start", allow_hyphen_values = true)]
    starts: Vec<String>,
    /// Airframe limits of the double integrator.
    #[arg(long, value_enum, default_value = "multicopter")]
    profile: ProfileKind,
    /// Vehicle model (only the double integrator so far).
    #[arg(long, default_value = "double-integrator")]
    model: String,
    /// Simulated seconds per wall-clock second.
    #[arg(long, default_value_t = 1.0)]
    time_scale: f64,
    /// Probability a datagram is lost (each direction).
    #[arg(long, default_value_t = 0.0)]
    loss: f64,
    /// One-way latency, milliseconds of simulated time.
    #[arg(long, default_value_t = 0.0)]
    latency_ms: f64,
    /// Probability a datagram is duplicated.
    #[arg(long, default_value_t = 0.0)]
    duplicate: f64,
    /// Probability a datagram is reordered.
    #[arg(long, default_value_t = 0.0)]
    reorder: f64,
    /// Seed of the fault injection.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Write the ground-truth trajectory as CSV.
    #[arg(long)]
    record: Option<PathBuf>,
    /// Geographic home LAT,LON,ALT of the local origin (degrees, metres AMSL).
    #[arg(
        long,
        default_value = "47.397742,8.545594,488.0",
        allow_hyphen_values = true
    )]
    home: String,
    /// Stop after this many simulated seconds.
    #[arg(long)]
    duration: Option<f64>,
}

fn triple(s: &str, what: &str) -> anyhow::Result<[f64; 3]> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("{what} '{s}' is not three numbers"))?;
    match v.as_slice() {
        [a, b, c] if v.iter().all(|x| x.is_finite()) => Ok([*a, *b, *c]),
        _ => bail!("{what} '{s}' is not three finite numbers X,Y,Z"),
    }
}

fn config(a: Args) -> anyhow::Result<SitlConfig> {
    if a.model != "double-integrator" {
        bail!(
            "--model '{}' is not available yet (only double-integrator)",
            a.model
        );
    }
    let prob = |name: &str, p: f64| -> anyhow::Result<f64> {
        if (0.0..=1.0).contains(&p) {
            Ok(p)
        } else {
            bail!("--{name} {p} is not a probability in 0..=1")
        }
    };
    if !(a.time_scale.is_finite() && a.time_scale > 0.0 && a.time_scale <= 1000.0) {
        bail!("--time-scale {} must be in (0, 1000]", a.time_scale);
    }
    if !(a.latency_ms.is_finite() && (0.0..=10_000.0).contains(&a.latency_ms)) {
        bail!("--latency-ms {} must be in 0..=10000", a.latency_ms);
    }
    let world = match &a.world {
        Some(p) => Some(World::load(p)?),
        None => None,
    };
    let mut starts: Vec<Vec3> = a
        .starts
        .iter()
        .map(|s| triple(s, "--start").map(|t| Vec3::new(t[0], t[1], t[2])))
        .collect::<anyhow::Result<_>>()?;
    if starts.is_empty() {
        starts.push(Vec3::new(0.0, 0.0, 0.0));
    }
    let n = usize::from(a.vehicles);
    if starts.len() == 1 && n > 1 {
        let s = starts[0];
        starts = (0..n)
            .map(|i| s + Vec3::new(0.0, 20.0 * i as f64, 0.0))
            .collect();
    } else if starts.len() != n {
        bail!(
            "--start given {} times for {} vehicles (give one, or one per vehicle)",
            starts.len(),
            n
        );
    }
    for s in &starts {
        if s.z < 0.0 || !s.iter().all(|c| c.is_finite() && c.abs() <= 1e6) {
            bail!(
                "--start {:?} must be finite and at or above the ground (z >= 0)",
                [s.x, s.y, s.z]
            );
        }
    }
    let h = triple(&a.home, "--home")?;
    if !(-90.0..=90.0).contains(&h[0]) || !(-180.0..=180.0).contains(&h[1]) {
        bail!("--home {},{} is not a latitude/longitude", h[0], h[1]);
    }
    let mut links = a.links;
    if let Some(l) = a.listen {
        links.push(format!("udpin:{l}"));
    }
    if links.is_empty() {
        links.push("udpout:127.0.0.1:14540".into());
    }
    Ok(SitlConfig {
        links,
        world,
        starts,
        profile: Profile::of(a.profile),
        time_scale: a.time_scale,
        faults: FaultConfig {
            loss: prob("loss", a.loss)?,
            latency: a.latency_ms / 1000.0,
            duplicate: prob("duplicate", a.duplicate)?,
            reorder: prob("reorder", a.reorder)?,
        },
        seed: a.seed,
        record: a.record,
        home: Home {
            lat: h[0],
            lon: h[1],
            alt: h[2],
        },
        duration: a.duration,
    })
}

fn main() {
    let args = match Args::try_parse() {
        Ok(a) => a,
        Err(e) if e.use_stderr() => {
            let text = e.to_string();
            eprintln!(
                "{} (see --help)",
                text.lines().next().unwrap_or("error: invalid arguments")
            );
            std::process::exit(2);
        }
        Err(e) => e.exit(),
    };
    let result = config(args)
        .and_then(|cfg| run(cfg, Arc::new(AtomicBool::new(false))).map_err(anyhow::Error::msg));
    match result {
        Ok(c) => eprintln!(
            "skylane-sitl: {} messages, {} setpoints ({} refused), {} commands, {} MAVLink 1 frames and {} undecodable refused, {} for other systems, {} dropped by fault injection",
            c.decode.decoded,
            c.setpoints,
            c.setpoints_refused,
            c.commands,
            c.decode.mavlink1,
            c.decode.undecodable,
            c.other_targets,
            c.fault_drops
        ),
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::exit(1);
        }
    }
}
