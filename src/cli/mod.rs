//! The command line (DESIGN.md's CLI contract). Arguments are parsed and checked here, then
//! handed to the library's pure cores; `main.rs` only sets up logging and reports errors.
//!
//! The edge: may import every module of the library; nothing in the library imports it.

mod bench;
mod demo;
mod demo_summary;
mod import;
mod outputs;
mod plan;
pub mod preflight;
mod random_city;
mod report;
mod run;
mod simulate;
mod surveil;
mod train;

pub use bench::CityScaleArgs;
pub use import::ImportGeojsonArgs;
pub use plan::PlanArgs;
pub use surveil::SurveilArgs;
pub use train::TrainArgs;

use std::path::PathBuf;

use clap::builder::{EnumValueParser, TypedValueParser};
use clap::{Parser, Subcommand};

use crate::geometry::Vec3;
use crate::planner::{Algorithm, VertexMode};
use crate::vehicle::ProfileKind;

/// Command-line interface of `skylane`.
#[derive(Debug, Parser)]
#[command(
    name = "skylane",
    version,
    about = "UAV flight companion: Grossberg-network 3-D path planning and MPC tracking over MAVLink"
)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Plan an obstacle-free path offline and print it.
    Plan(PlanArgs),
    /// Run the flight-companion daemon (what systemd starts).
    Run(RunArgs),
    /// Fly the default city against the built-in SITL, in one process, and summarise it.
    Demo(DemoArgs),
    /// Validate a config file and print it resolved, or one clear error.
    CheckConfig(CheckConfigArgs),
    /// Fly a plan in closed loop (planner + MPC + vehicle model, no MAVLink).
    Simulate(SimulateArgs),
    /// Measure planner performance and path quality on seeded random cities (JSON).
    Bench(BenchArgs),
    /// Write a seeded random city as a world file (for tests and experiments).
    RandomCity(RandomCityArgs),
    /// Train the surveillance networks (segment dynamics, camera view) from the exact model.
    Train(TrainArgs),
    /// Fly the fleet-surveillance closed loop offline and judge it (JSON, optional SVG).
    Surveil(SurveilArgs),
    /// Summarise a flight log (tlog) and plot it: track planned vs flown, speed, setpoints.
    Report(ReportArgs),
    /// Convert GeoJSON building footprints (lon/lat) to a world file of boxes.
    ImportGeojson(ImportGeojsonArgs),
}

/// `skylane report` arguments.
#[derive(Debug, clap::Args)]
pub struct ReportArgs {
    /// The tlog (its plan sidecar FILE.plan.jsonl is read when present).
    pub log: PathBuf,
    /// Where to write the figure.
    #[arg(long)]
    pub svg: PathBuf,
    /// Also write the summary, track, setpoints and plan as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// World file to draw (default: the sidecar's, if it still exists).
    #[arg(long)]
    pub world: Option<PathBuf>,
    /// Report this vehicle alone (default: every vehicle in the log, the figure of the
    /// sidecar's autopilot if the log holds it, else of the first heard).
    #[arg(long, allow_negative_numbers = true)]
    pub system: Option<u8>,
    /// Limits to draw (default: the sidecar's, else multicopter).
    #[arg(long, value_parser = profile_parser())]
    pub profile: Option<ProfileKind>,
}

/// `skylane random-city` arguments.
#[derive(Debug, clap::Args)]
pub struct RandomCityArgs {
    /// Seed; the same seed gives the same city.
    #[arg(long, allow_negative_numbers = true, default_value_t = 1)]
    pub seed: u64,
    /// Number of buildings (the side grows with it: 100 buildings per 2 km x 2 km).
    #[arg(long, allow_negative_numbers = true, default_value_t = 100, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    pub buildings: u32,
    /// Output file (YAML); standard output when absent.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// `skylane run` arguments (each overrides the config file's key).
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Config file (skylane.yaml); without it the documented defaults apply.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// MAVLink link, repeatable; the first is the autopilot's (`udpin:`, `udpout:`, `tcpin:`,
    /// `tcpout:HOST:PORT`, `serial:PATH:BAUD`).
    #[arg(long = "mavlink")]
    pub links: Vec<String>,
    /// World file (YAML).
    #[arg(long)]
    pub world: Option<PathBuf>,
    /// Goal X,Y,Z in metres, z up.
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true)]
    pub goal: Option<Vec3>,
    /// Vehicle profile.
    #[arg(long, value_parser = profile_parser())]
    pub profile: Option<ProfileKind>,
    /// Switch to the stack's control mode (PX4 OFFBOARD, ArduCopter GUIDED) and arm by
    /// ourselves, once per request (at start and on each new goal).
    #[arg(long)]
    pub auto_engage: bool,
    /// Where the goals come from: `autopilot` flies the mission the autopilot holds (uploaded
    /// from QGroundControl or Mission Planner), item by item (config `mission.source`).
    #[arg(long, value_enum)]
    pub mission: Option<MissionSourceArg>,
    /// Whose rules to follow: auto (from the HEARTBEAT), px4 or ardupilot.
    #[arg(long, value_enum)]
    pub autopilot: Option<AutopilotArg>,
    /// Simulated seconds per wall second (SITL runs only), 1..=50.
    #[arg(long, allow_negative_numbers = true)]
    pub time_scale: Option<f64>,
    /// Write every MAVLink frame received and sent to this tlog file (and the plans to
    /// FILE.plan.jsonl).
    #[arg(long)]
    pub tlog: Option<PathBuf>,
    /// Keep the mission here to resume it after a crash (default: `$STATE_DIRECTORY`).
    #[arg(long)]
    pub state_dir: Option<PathBuf>,
}

/// `--autopilot`.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum AutopilotArg {
    /// From the autopilot's HEARTBEAT.
    Auto,
    /// PX4.
    Px4,
    /// ArduPilot.
    Ardupilot,
}

impl From<AutopilotArg> for crate::control::AutopilotChoice {
    fn from(a: AutopilotArg) -> Self {
        match a {
            AutopilotArg::Auto => crate::control::AutopilotChoice::Auto,
            AutopilotArg::Px4 => crate::control::AutopilotChoice::Px4,
            AutopilotArg::Ardupilot => crate::control::AutopilotChoice::Ardupilot,
        }
    }
}

/// `skylane demo` arguments.
#[derive(Debug, clap::Args)]
pub struct DemoArgs {
    /// World file (default: the embedded config/worlds/city.yaml).
    #[arg(long)]
    pub world: Option<PathBuf>,
    /// Start X,Y,Z (z up).
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true, default_value = "20,20,40")]
    pub from: Vec3,
    /// Goal X,Y,Z (z up).
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true, default_value = "1980,1980,60")]
    pub to: Vec3,
    /// Vehicle profile.
    #[arg(long, value_parser = profile_parser(), default_value = "multicopter")]
    pub profile: ProfileKind,
    /// Simulated seconds per wall second, 1..=50.
    #[arg(long, allow_negative_numbers = true, default_value_t = 8.0)]
    pub time_scale: f64,
    /// Where to write the flight figure.
    #[arg(long, default_value = "skylane-demo.svg")]
    pub svg: PathBuf,
    /// The SITL's air (multicopter only; default: still air, an ideal airframe, exact
    /// telemetry), as `skylane-sitl` takes it.
    #[command(flatten)]
    pub weather: skylane_sitl::weather_args::WeatherArgs,
    /// Seed of the gusts and the position noise.
    #[arg(long, allow_negative_numbers = true, default_value_t = 1)]
    pub seed: u64,
    /// `mpc.disturbance_bandwidth` (rad/s; 0 turns the air's estimate off).
    #[arg(long, allow_negative_numbers = true)]
    pub disturbance_bandwidth: Option<f64>,
    /// The summary as one JSON object on standard output instead of text.
    #[arg(long)]
    pub json: bool,
}

/// `skylane check-config` arguments.
#[derive(Debug, clap::Args)]
pub struct CheckConfigArgs {
    /// The config file.
    pub file: PathBuf,
}

/// `skylane simulate` arguments.
#[derive(Debug, clap::Args)]
pub struct SimulateArgs {
    /// World file (YAML); defaults to the config file's `world`.
    #[arg(long)]
    pub world: Option<PathBuf>,
    /// Start X,Y,Z in metres (x north, y east, z up).
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true)]
    pub from: Vec3,
    /// Goal X,Y,Z in metres.
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true)]
    pub to: Vec3,
    /// Vehicle profile (overrides the config file's).
    #[arg(long, value_parser = profile_parser())]
    pub profile: Option<ProfileKind>,
    /// Initial velocity VX,VY,VZ in m/s (default: rest, or cruise along the first leg for a
    /// fixed-wing).
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true)]
    pub initial_velocity: Option<Vec3>,
    /// Config file (skylane.yaml: vehicle, planner and mpc sections).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Write the trajectory and summary as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write the figures (path vs flight, position, speed and |a| against time) as SVG.
    #[arg(long)]
    pub svg: Option<PathBuf>,
}

/// `skylane bench` arguments.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// Print JSON (the only format; kept for the CLI contract).
    #[arg(long)]
    pub json: bool,
    /// Fewer repetitions, for a smoke run.
    #[arg(long)]
    pub quick: bool,
    /// Seed of the random cities.
    #[arg(long, allow_negative_numbers = true, default_value_t = 1)]
    pub seed: u64,
    /// Config file whose `mpc` section the controller benchmark uses.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Only the MPC figures (skip the planner and daemon benchmarks).
    #[arg(long)]
    pub mpc_only: bool,
    /// Only the daemon figures (latency, jitter, CPU, memory at 20 and 100 Hz).
    #[arg(long)]
    pub daemon_only: bool,
    /// The street-grid city bench (`--city-scale`, `--city-sizes`).
    #[command(flatten)]
    pub city: CityScaleArgs,
}

/// `--algorithm` values.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum AlgorithmArg {
    /// The paper's Grossberg network.
    Grossberg,
    /// Shortest path on the same graph.
    Dijkstra,
}

/// `--vertices` values.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum VerticesArg {
    /// The paper's two section planes.
    Sections,
    /// Corners and edge points.
    Corners,
}

/// `--profile` values: the command-line face of [`ProfileKind`] (the model crate does not
/// depend on clap). The names are [`ProfileKind::name`]'s, pinned by a test.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ProfileArg {
    /// Hovers: may stop, holds at the goal.
    Multicopter,
    /// Must keep flying: minimum speed, loiters at the goal.
    FixedWing,
}

impl From<ProfileArg> for ProfileKind {
    fn from(p: ProfileArg) -> Self {
        match p {
            ProfileArg::Multicopter => ProfileKind::Multicopter,
            ProfileArg::FixedWing => ProfileKind::FixedWing,
        }
    }
}

/// The `--profile` parser: a [`ProfileArg`] (so `--help` lists the values) turned into the
/// model's [`ProfileKind`].
pub fn profile_parser() -> impl TypedValueParser<Value = ProfileKind> {
    EnumValueParser::<ProfileArg>::new().map(ProfileKind::from)
}

impl From<AlgorithmArg> for Algorithm {
    fn from(a: AlgorithmArg) -> Self {
        match a {
            AlgorithmArg::Grossberg => Algorithm::Grossberg,
            AlgorithmArg::Dijkstra => Algorithm::Dijkstra,
        }
    }
}

impl From<VerticesArg> for VertexMode {
    fn from(v: VerticesArg) -> Self {
        match v {
            VerticesArg::Sections => VertexMode::Sections,
            VerticesArg::Corners => VertexMode::Corners,
        }
    }
}

/// Parses `X,Y,Z` (three finite numbers, metres).
pub fn parse_point(s: &str) -> anyhow::Result<Vec3> {
    let [x, y, z] = skylane_model::parse::numbers::<3>(s, "X,Y,Z")?;
    Ok(Vec3::new(x, y, z))
}

/// Validates a config the command line has applied its overrides to (once). The error names
/// the flag when its key starts with one of `flags`' keys (`("vehicle.", "--profile")`: the
/// keys that flag set), else the config file it came from, if any.
fn validate(
    raw: crate::config::RawConfig,
    file: Option<&std::path::Path>,
    flags: &[(&str, &str)],
) -> anyhow::Result<crate::config::Config> {
    let e = match raw.validate() {
        Ok(cfg) => return Ok(cfg),
        Err(e) => e,
    };
    if let Some((_, flag)) = flags.iter().find(|(key, _)| e.key.starts_with(key)) {
        return Err(anyhow::anyhow!("{flag}: {e}"));
    }
    match file {
        Some(path) => Err(e.in_file(path.display().to_string()).into()),
        None => Err(e.into()),
    }
}

/// Runs the parsed command.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Plan(args) => plan::run(&args),
        Command::Run(args) => run::run(&args),
        Command::Demo(args) => demo::run(&args),
        Command::CheckConfig(args) => {
            // Everything `run` refuses at start (its world, goal, tlog, signing key), but a
            // link's host is not resolved: the verdict is the same with or without a network.
            let cfg = crate::config::Config::load(&args.file)?;
            let world = preflight::load_world(&cfg)?;
            let goal_from = format!("config file '{}': mission.goal", args.file.display());
            preflight::check(&cfg, world.as_ref(), &goal_from)?;
            print!("{}", cfg.to_yaml());
            Ok(())
        }
        Command::Simulate(args) => simulate::run(&args),
        Command::Bench(args) => bench::run(&args),
        Command::Train(args) => train::run(&args),
        Command::Surveil(args) => surveil::run(&args),
        Command::Report(args) => report::run(&args),
        Command::ImportGeojson(args) => import::run(&args),
        Command::RandomCity(args) => random_city::run(&args),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_points() {
        assert_eq!(parse_point("1,-2.5, 3").unwrap(), Vec3::new(1.0, -2.5, 3.0));
        assert!(
            parse_point("1,2")
                .unwrap_err()
                .to_string()
                .contains("X,Y,Z")
        );
        assert!(
            parse_point("1,2,nan")
                .unwrap_err()
                .to_string()
                .contains("finite")
        );
        assert!(parse_point("1,2,inf").is_err());
        assert!(
            parse_point("1,b,3")
                .unwrap_err()
                .to_string()
                .contains("'b'")
        );
    }

    #[test]
    fn profile_args_are_spelled_like_the_model() {
        use clap::ValueEnum;
        let names: Vec<String> = ProfileArg::value_variants()
            .iter()
            .filter_map(|p| p.to_possible_value().map(|v| v.get_name().to_owned()))
            .collect();
        let model: Vec<&str> = ProfileKind::ALL.iter().map(|k| k.name()).collect();
        assert_eq!(names, model);
        for p in ProfileArg::value_variants() {
            assert_eq!(
                ProfileKind::from(*p).name(),
                p.to_possible_value().unwrap().get_name()
            );
        }
        let cli = Cli::try_parse_from(["skylane", "demo", "--profile", "fixed-wing"]).unwrap();
        let Command::Demo(d) = cli.command else {
            panic!("not demo")
        };
        assert_eq!(d.profile, ProfileKind::FixedWing);
        assert!(Cli::try_parse_from(["skylane", "demo", "--profile", "glider"]).is_err());
    }

    #[test]
    fn a_bad_override_names_its_flag_and_a_bad_file_value_the_file() {
        let surveil = || {
            let mut raw = crate::config::RawConfig::default();
            raw.mission.kind = crate::config::MissionKind::Surveil;
            raw.surveil.fleet = vec![1];
            raw
        };
        let file = Some(std::path::Path::new("s.yaml"));
        let mut raw = surveil();
        raw.vehicle.profile = crate::vehicle::ProfileKind::FixedWing;
        let flags = [("vehicle.", "--profile")];
        let e = validate(raw.clone(), file, &flags).unwrap_err().to_string();
        assert!(e.starts_with("--profile: vehicle.profile is set"), "{e}");
        let e = validate(raw, file, &[]).unwrap_err().to_string();
        assert!(
            e.starts_with("config file 's.yaml': vehicle.profile"),
            "{e}"
        );
        let mut raw = surveil();
        raw.surveil.fleet.clear();
        let e = validate(raw, None, &flags).unwrap_err().to_string();
        assert!(e.starts_with("surveil.fleet is empty"), "{e}");
        assert!(validate(surveil(), file, &flags).is_ok());
    }

    #[test]
    fn cli_definition_is_consistent() {
        use clap::CommandFactory;
        Cli::command().debug_assert();
    }
}

/// `skylane run --mission`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MissionSourceArg {
    /// The goal from `--goal`, `mission.goal` or a ground station (the default).
    Goal,
    /// The autopilot's own mission.
    Autopilot,
}

impl From<MissionSourceArg> for crate::config::MissionSource {
    fn from(a: MissionSourceArg) -> Self {
        match a {
            MissionSourceArg::Goal => crate::config::MissionSource::Goal,
            MissionSourceArg::Autopilot => crate::config::MissionSource::Autopilot,
        }
    }
}
