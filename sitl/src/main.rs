//! The `skylane-sitl` binary: parse arguments, load the world, run until Ctrl-C or --duration.
//! The CLI edge: errors are `anyhow` here, typed in the library; it may use any public
//! library item.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use anyhow::{Context, bail};
use clap::builder::{EnumValueParser, TypedValueParser};
use clap::{Parser, ValueEnum};
use mavlink::dialects::common::MavVtolState;
use skylane_model::geometry::Vec3;
use skylane_model::vehicle::{Profile, ProfileKind};
use skylane_model::world::World;
use skylane_sitl::config::LinkMode;
use skylane_sitl::faults::FaultConfig;
use skylane_sitl::fixed_wing::FwStart;
use skylane_sitl::stack::Stack;
use skylane_sitl::telemetry::Home;
use skylane_sitl::{SitlConfig, VehicleModel, run};

/// Start height of a fixed-wing when no --start is given, metres.
const FIXED_WING_DEFAULT_Z: f64 = 50.0;

/// The `--model` values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum ModelKind {
    /// A point mass with the --profile limits, disarmed on the ground or in the air.
    DoubleIntegrator,
    /// The surveillance fixed-wing at constant altitude, armed and loitering from the start.
    FixedWing,
}

/// The `--profile` values: the command-line face of [`ProfileKind`] (the model crate does not
/// depend on clap). The names are [`ProfileKind::name`]'s, pinned by a test.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum ProfileArg {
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
fn profile_parser() -> impl TypedValueParser<Value = ProfileKind> {
    EnumValueParser::<ProfileArg>::new().map(ProfileKind::from)
}

/// A simulated vehicle (double integrator or fixed-wing) that speaks MAVLink 2 over UDP like
/// PX4 SITL.
#[derive(Debug, Parser)]
#[command(
    name = "skylane-sitl",
    version,
    after_help = "Fixed-wing (--model fixed-wing): 18-27 m/s, bank <= 30 deg at <= 45 deg/s, \
|u_a| <= 1.5 m/s², at the\n\
constant height of its start (z > 0; default start 0,0,50), armed and flying from the start; \
Hold loiters\n\
clockwise at 15 deg bank, speed held. Acceleration setpoints: the along-track part is u_a, the \
cross-track\n\
part a_c (toward the right wing) gives the bank atan(a_c/g). Velocity and position setpoints \
are flown by\n\
a heading/speed law. The vertical part is ignored. ATTITUDE (roll = bank, yaw = heading) at \
50 Hz;\n\
--record adds heading,bank columns (radians)."
)]
struct Args {
    /// World file whose raw buildings judge collisions.
    #[arg(long)]
    world: Option<PathBuf>,
    /// MAVLink link (repeatable): `udpout:HOST:PORT`, `udpin:HOST:PORT`, `tcpout:HOST:PORT`
    /// (connect, reconnect), `tcpin:HOST:PORT` (listen) or `serial:PATH:BAUD`.
    #[arg(long = "mavlink")]
    links: Vec<String>,
    /// Shorthand for `--mavlink udpin:ADDR`.
    #[arg(long)]
    listen: Option<String>,
    /// Number of vehicles (system ids SYSID..SYSID+N-1).
    #[arg(long, allow_negative_numbers = true, default_value_t = 1, value_parser = clap::value_parser!(u8).range(1..=250))]
    vehicles: u8,
    /// System id of the first vehicle; the others count up from it.
    #[arg(long, allow_negative_numbers = true, default_value_t = 1, value_parser = clap::value_parser!(u8).range(1..=255))]
    sysid: u8,
    /// Start X,Y,Z (z up), repeatable per vehicle; with one start and N vehicles they are
    /// spaced 20 m apart eastwards.
    #[arg(long = "start", value_parser = parse_point, allow_hyphen_values = true)]
    starts: Vec<Vec3>,
    /// Airframe limits of the double integrator [default: multicopter] (a fixed-wing has its
    /// own).
    #[arg(long, value_parser = profile_parser())]
    profile: Option<ProfileKind>,
    /// Vehicle model.
    #[arg(long, value_enum, default_value = "double-integrator")]
    model: ModelKind,
    /// Fixed-wing start heading, degrees from north toward east [default: 0].
    #[arg(long, allow_hyphen_values = true)]
    heading: Option<f64>,
    /// Fixed-wing start airspeed, m/s, 18..=27 [default: 22].
    #[arg(long, allow_negative_numbers = true)]
    speed: Option<f64>,
    /// Simulated seconds per wall-clock second, 1..=50.
    #[arg(long, allow_negative_numbers = true, default_value_t = 1.0)]
    time_scale: f64,
    /// Probability a datagram is lost (each direction).
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0)]
    loss: f64,
    /// One-way latency, milliseconds of simulated time.
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0)]
    latency_ms: f64,
    /// Probability a datagram is duplicated.
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0)]
    duplicate: f64,
    /// Probability a datagram is reordered.
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0)]
    reorder: f64,
    /// The weather and the airframe's response.
    #[command(flatten)]
    weather: skylane_sitl::weather_args::WeatherArgs,
    /// Seed of the fault injection (and of the gusts and the position noise).
    #[arg(long, allow_negative_numbers = true, default_value_t = 1)]
    seed: u64,
    /// Write the ground-truth trajectory as CSV.
    #[arg(long)]
    record: Option<PathBuf>,
    /// Where the world's origin is, LAT,LON,ALT (degrees, metres AMSL of world z = 0); default:
    /// the world file's `origin`, else 47.397742,8.545594,488 (PX4 SITL's Zurich).
    #[arg(long, alias = "home", value_parser = parse_home, allow_hyphen_values = true)]
    origin: Option<[f64; 3]>,
    /// The autopilot's EKF origin, LAT,LON,ALT: its LOCAL_POSITION_NED is metres from here
    /// (default: the world's origin, so the world is its local frame).
    #[arg(long, value_parser = parse_home, allow_hyphen_values = true)]
    ekf_origin: Option<[f64; 3]>,
    /// Seconds of simulated time before the EKF has its origin: no LOCAL_POSITION_NED and no
    /// GPS_GLOBAL_ORIGIN until then.
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0)]
    ekf_origin_after: f64,
    /// No GPS (motion capture, optical flow): LOCAL_POSITION_NED only; never
    /// GPS_GLOBAL_ORIGIN (not even on request) nor HOME_POSITION; GLOBAL_POSITION_INT as the
    /// stack sends it without a fix (PX4: none; ArduPilot: latitude and longitude 0).
    #[arg(long)]
    no_gps: bool,
    /// Stop after this many simulated seconds.
    #[arg(long, allow_negative_numbers = true)]
    duration: Option<f64>,
    /// PX4's MAVLink instance mode (MAV_n_MODE): onboard sends LOCAL_POSITION_NED at 50 Hz and
    /// ODOMETRY at 10 Hz, normal LOCAL_POSITION_NED at 1 Hz and no ODOMETRY until a
    /// SET_MESSAGE_INTERVAL asks for more.
    #[arg(long, value_enum, default_value = "onboard")]
    link_mode: LinkModeArg,
    /// The flight stack to behave as: px4, or ardupilot (ArduCopter: GUIDED 4, LOITER 5,
    /// take-off by MAV_CMD_NAV_TAKEOFF, no streams until requested; start it on the ground,
    /// z 0).
    #[arg(long, value_enum, default_value = "px4")]
    autopilot: AutopilotArg,
    /// Geofence every vehicle holds from the start: a YAML file of `exclusion_polygons`,
    /// `inclusion_polygons` ([[lat, lon], ...] each), `exclusion_circles`,
    /// `inclusion_circles` ({lat, lon, radius}) and an optional `return_point`.
    #[arg(long)]
    fence: Option<PathBuf>,
    /// Mission every vehicle holds from the start, as if a ground station had uploaded it: a
    /// QGroundControl `.plan` or a QGC WPL 110 `.waypoints` file (ArduPilot: its planned home
    /// is item 0), checked as the stack checks an upload.
    #[arg(long)]
    mission: Option<PathBuf>,
    /// Set an autopilot parameter at the start (repeatable): the fence limits PX4's
    /// GF_MAX_VER_DIST / GF_MAX_HOR_DIST, ArduPilot's FENCE_ENABLE, FENCE_AUTOENABLE,
    /// FENCE_TYPE, FENCE_ALT_MAX, FENCE_RADIUS (a GCS may also set them with PARAM_SET).
    #[arg(long = "param", value_name = "NAME=VALUE", value_parser = skylane_sitl::params::parse_assignment)]
    params: Vec<(String, f32)>,
    /// Present a PX4 VTOL (HEARTBEAT VTOL_FIXEDROTOR) held in this EXTENDED_SYS_STATE
    /// vtol_state; in fw and to-fw it flies only setpoints with a position, as PX4's
    /// FixedwingPositionControl does (double integrator, --autopilot px4).
    #[arg(long, value_enum)]
    vtol: Option<VtolArg>,
}

/// `--vtol`.
#[derive(Debug, Clone, Copy, ValueEnum)]
enum VtolArg {
    /// Multicopter (MAV_VTOL_STATE_MC).
    Mc,
    /// Forward flight (MAV_VTOL_STATE_FW).
    Fw,
    /// Front transition (MAV_VTOL_STATE_TRANSITION_TO_FW).
    ToFw,
    /// Back transition (MAV_VTOL_STATE_TRANSITION_TO_MC).
    ToMc,
}

/// `--autopilot`.
#[derive(Debug, Clone, Copy, ValueEnum)]
enum AutopilotArg {
    /// PX4.
    Px4,
    /// ArduCopter.
    Ardupilot,
}

/// `--link-mode`.
#[derive(Debug, Clone, Copy, ValueEnum)]
enum LinkModeArg {
    /// Companion-computer rates.
    Onboard,
    /// A ground station's rates.
    Normal,
}

/// Parses `--start X,Y,Z`.
fn parse_point(s: &str) -> anyhow::Result<Vec3> {
    let [x, y, z] = skylane_model::parse::numbers::<3>(s, "X,Y,Z").map_err(anyhow::Error::msg)?;
    Ok(Vec3::new(x, y, z))
}

/// Parses `--origin LAT,LON,ALT` (and `--ekf-origin`).
fn parse_home(s: &str) -> anyhow::Result<[f64; 3]> {
    skylane_model::parse::numbers::<3>(s, "LAT,LON,ALT").map_err(anyhow::Error::msg)
}

/// The model and the profile named by --model, --profile, --heading and --speed (the
/// combinations the options allow; the values are [`SitlConfig::validate`]'s to check).
fn model(a: &Args) -> anyhow::Result<(VehicleModel, Profile)> {
    match a.model {
        ModelKind::DoubleIntegrator => {
            if a.heading.is_some() || a.speed.is_some() {
                bail!("--heading and --speed are for --model fixed-wing");
            }
            let kind = a.profile.unwrap_or(ProfileKind::Multicopter);
            Ok((VehicleModel::DoubleIntegrator, Profile::of(kind)))
        }
        ModelKind::FixedWing => {
            if a.profile == Some(ProfileKind::Multicopter) {
                bail!("--profile multicopter does not apply to --model fixed-wing");
            }
            let start = FwStart {
                heading: a.heading.unwrap_or(0.0).to_radians(),
                speed: a.speed.unwrap_or(FwStart::default().speed),
            };
            Ok((VehicleModel::FixedWing(start), Profile::fixed_wing()))
        }
    }
}

/// The config the arguments ask for, validated ([`SitlConfig::validate`] holds every rule on
/// the values; this only fills defaults and checks how the options combine).
fn config(a: Args) -> anyhow::Result<SitlConfig> {
    let (model, profile) = model(&a)?;
    let world = match &a.world {
        Some(p) => Some(World::load(p)?),
        None => None,
    };
    let fence = match &a.fence {
        Some(p) => skylane_sitl::fence::file::load(p)?,
        None => Vec::new(),
    };
    let mission = match &a.mission {
        Some(p) => {
            let plan = skylane_model::plan_file::read(p)?;
            let home_item = matches!(a.autopilot, AutopilotArg::Ardupilot);
            plan.mission_raw(home_item)
                .with_context(|| format!("--mission {}", p.display()))?
        }
        None => Vec::new(),
    };
    let n = usize::from(a.vehicles);
    let starts = match a.starts.as_slice() {
        [] => {
            let z = match model {
                VehicleModel::FixedWing(_) => FIXED_WING_DEFAULT_Z,
                VehicleModel::DoubleIntegrator => 0.0,
            };
            spaced(Vec3::new(0.0, 0.0, z), n)
        }
        [s] => spaced(*s, n),
        all if all.len() == n => all.to_vec(),
        all => bail!(
            "--start given {} times for {} vehicles (give one, or one per vehicle)",
            all.len(),
            n
        ),
    };
    let mut links = a.links;
    if let Some(l) = a.listen {
        links.push(format!("udpin:{l}"));
    }
    if links.is_empty() {
        links.push("udpout:127.0.0.1:14540".into());
    }
    let place = |[lat, lon, alt]: [f64; 3]| Home { lat, lon, alt };
    let home = a
        .origin
        .map(place)
        .or(world.as_ref().and_then(|w| w.origin))
        .unwrap_or(Home {
            lat: 47.397742,
            lon: 8.545594,
            alt: 488.0,
        });
    let cfg = SitlConfig {
        links,
        world,
        starts,
        first_sysid: a.sysid,
        profile,
        model,
        time_scale: a.time_scale,
        // A separate process cannot be paced by its peer without a protocol for it.
        lockstep: None,
        faults: FaultConfig {
            loss: a.loss,
            latency: a.latency_ms / 1000.0,
            duplicate: a.duplicate,
            reorder: a.reorder,
        },
        air: a.weather.air(),
        seed: a.seed,
        record: a.record,
        home,
        ekf_origin: a.ekf_origin.map(place),
        ekf_origin_after: a.ekf_origin_after,
        no_gps: a.no_gps,
        duration: a.duration,
        link_mode: match a.link_mode {
            LinkModeArg::Onboard => LinkMode::Onboard,
            LinkModeArg::Normal => LinkMode::Normal,
        },
        autopilot: match a.autopilot {
            AutopilotArg::Px4 => Stack::Px4,
            AutopilotArg::Ardupilot => Stack::ArduPilot,
        },
        fence,
        mission,
        params: a.params.clone(),
        vtol: a.vtol.map(|v| match v {
            VtolArg::Mc => MavVtolState::MAV_VTOL_STATE_MC,
            VtolArg::Fw => MavVtolState::MAV_VTOL_STATE_FW,
            VtolArg::ToFw => MavVtolState::MAV_VTOL_STATE_TRANSITION_TO_FW,
            VtolArg::ToMc => MavVtolState::MAV_VTOL_STATE_TRANSITION_TO_MC,
        }),
    };
    cfg.validate()
        .map_err(|e| anyhow::anyhow!("{} {}", flag_of(&e.field), e.problem))?;
    Ok(cfg)
}

/// The command-line flag that sets a [`SitlConfig`] field, so an error names what the user
/// typed (`starts[1]` is the second `--start`).
fn flag_of(field: &str) -> String {
    if let Some(i) = field
        .strip_prefix("starts[")
        .and_then(|r| r.strip_suffix(']'))
        .and_then(|i| i.parse::<usize>().ok())
    {
        return format!("--start (vehicle {})", i + 1);
    }
    if let Some(air) = field.strip_prefix("air.") {
        return skylane_sitl::weather_args::flag_of(air).to_string();
    }
    let flag = match field {
        "starts" => "--start",
        "time_scale" => "--time-scale",
        "duration" => "--duration",
        "first_sysid" => "--sysid",
        "profile" => "--profile",
        "model.heading" => "--heading",
        "model.speed" => "--speed",
        "faults.loss" => "--loss",
        "autopilot" => "--autopilot",
        "faults.duplicate" => "--duplicate",
        "faults.reorder" => "--reorder",
        "faults.latency" => "--latency-ms",
        "air" => "--wind, --gust, --drag, --lag, --position-noise, --glitch and --gps-loss",
        f if f.starts_with("home.") => "--origin",
        f if f.starts_with("ekf_origin.") => "--ekf-origin",
        "ekf_origin_after" => "--ekf-origin-after",
        "fence" => "--fence",
        "mission" => "--mission",
        "params" => "--param",
        "vtol" => "--vtol",
        f => return f.to_string(),
    };
    flag.to_string()
}

/// `n` starts from `s`, 20 m apart eastwards.
fn spaced(s: Vec3, n: usize) -> Vec<Vec3> {
    (0..n)
        .map(|i| s + Vec3::new(0.0, 20.0 * i as f64, 0.0))
        .collect()
}

fn main() {
    // clap's whole message: the argument, what is wrong, the usage line (exit 2).
    let args = Args::parse();
    // SIGTERM / SIGINT end the run cleanly, so the counters (collisions included) are printed.
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGTERM, signal_hook::consts::SIGINT] {
        if let Err(e) = signal_hook::flag::register(sig, stop.clone()) {
            eprintln!("error: cannot handle signal {sig}: {e}");
            std::process::exit(1);
        }
    }
    let result = config(args).and_then(|cfg| Ok(run(cfg, stop)?));
    match result {
        Ok(c) => eprintln!("{}", skylane_sitl::run::summary(&c)),
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::exit(1);
        }
    }
}

#[cfg(test)]
#[path = "cli_tests.rs"]
mod tests;
