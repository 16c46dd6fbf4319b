//! `skylane report`: a flight log (tlog, and its plan sidecar when there is one) to a short
//! summary, the flight figure (ground track planned vs flown, speed and acceleration setpoint
//! against their limits) and optionally JSON. A damaged log is read as far as it checks.

use anyhow::{Context, anyhow};
use serde_json::json;
use skylane_model::files::{read_bytes, read_text};

use super::ReportArgs;
use crate::plot::{TrajectoryFigure, write_trajectory_svg};
use crate::tlog::report::{Flight, Sidecar, analyse_all};
use crate::tlog::sidecar_path;
use crate::vehicle::Profile;
use crate::world::World;

/// The largest tlog `report` reads: 1 GiB (about a day of one vehicle's telemetry).
pub const MAX_TLOG_BYTES: u64 = 1 << 30;
/// The largest plan sidecar `report` reads: 256 MiB.
pub const MAX_SIDECAR_BYTES: u64 = 256 << 20;

pub fn run(args: &ReportArgs) -> anyhow::Result<()> {
    let side_path = sidecar_path(&args.log);
    super::outputs::refuse_writing_onto_inputs(
        &[("--svg", Some(&args.svg)), ("--json", args.json.as_deref())],
        &[
            ("the tlog it reads", Some(&args.log)),
            ("the tlog's plan sidecar", Some(&side_path)),
            ("the world file it reads", args.world.as_deref()),
        ],
    )?;
    let data = read_bytes(&args.log, MAX_TLOG_BYTES)
        .with_context(|| format!("cannot read tlog '{}'", args.log.display()))?;
    let side = match read_text(&side_path, MAX_SIDECAR_BYTES) {
        Ok(text) => Sidecar::parse(&text),
        Err(e) if e.io_kind() == Some(std::io::ErrorKind::NotFound) => Sidecar::default(),
        Err(e) => {
            eprintln!(
                "warning: tlog sidecar '{}' not read ({e}); reporting without the plan",
                side_path.display()
            );
            Sidecar::default()
        }
    };
    if let Some((line, e)) = &side.first_bad {
        eprintln!(
            "warning: tlog sidecar '{}' line {line} does not parse ({e}); {} bad line(s) skipped",
            side_path.display(),
            side.bad_lines
        );
    }
    let profile = Profile::of(
        args.profile
            .unwrap_or(crate::vehicle::ProfileKind::Multicopter),
    );
    let mut flights = analyse_all(&data, &side, args.system, profile);
    if let Some(kind) = args.profile {
        for f in &mut flights {
            f.profile = Profile::of(kind);
            let p = &f.profile;
            (f.summary.v_min, f.summary.v_max, f.summary.a_max) = (p.v_min, p.v_max, p.a_max);
        }
    }
    let Some(f) = flights.first() else {
        return Err(anyhow!("'{}': no flight to report", args.log.display()));
    };
    let s = &f.summary;
    if s.read.records == 0 {
        return Err(anyhow!(
            "'{}' holds no MAVLink record that checks ({} bytes)",
            args.log.display(),
            data.len()
        ));
    }
    if let Some(n) = args.system {
        if !f.systems.contains(&n) {
            let held: Vec<String> = f.systems.iter().map(u8::to_string).collect();
            return Err(anyhow!(
                "--system {n}: '{}' holds no position of system {n}; it holds {}",
                args.log.display(),
                if held.is_empty() {
                    "none".to_string()
                } else {
                    format!("system(s) {}", held.join(", "))
                }
            ));
        }
    }
    let scale = if s.time_scale == 1.0 {
        String::new()
    } else {
        format!(
            " ({:.1} s simulated at time scale {})",
            s.sim_duration_s, s.time_scale
        )
    };
    let p = &f.profile;
    let from = match (args.profile, &side.header) {
        (Some(_), _) => "--profile".to_string(),
        (None, Some(h)) => format!("the sidecar, {} mission", h.mission),
        (None, None) => "no sidecar: multicopter, or give --profile".to_string(),
    };
    let mut text = String::new();
    text += &format!("log: {}\n", args.log.display());
    text += &format!("duration: {:.1} s{scale}\n", s.duration_s);
    text += &format!(
        "frames: {} in, {} out ({} records; skipped: {} corrupt stretches, {} bytes; truncated tail {} bytes)\n",
        s.frames_in,
        s.frames_out,
        s.read.records,
        s.read.corrupt,
        s.read.skipped_bytes,
        s.read.truncated_bytes
    );
    text += &format!(
        "limits: v {:.1}-{:.1} m/s, a_max {:.1} m/s² (from {from})\n",
        p.v_min, p.v_max, p.a_max
    );
    for f in &flights {
        text += &vehicle_block(f);
    }
    // A closed stdout (`| head`) is not an error of the report.
    let _ = std::io::Write::write_all(&mut std::io::stdout(), text.as_bytes());
    let world_path = args.world.clone().or_else(|| {
        side.header
            .as_ref()
            .and_then(|h| h.world.clone())
            .filter(|w| w.exists())
    });
    let world = match &world_path {
        Some(p) => World::load(p)?,
        None => World::from_boxes(0.0, []),
    };
    let row = |p: &crate::geometry::Vec3| [p.x, p.y, p.z];
    let track = |f: &Flight| {
        let t = f.samples.iter();
        t.map(|m| json!({"t": m.t, "pos": row(&m.pos), "vel": row(&m.vel)}))
            .collect::<Vec<_>>()
    };
    let setpoints = |f: &Flight| {
        let t = f.setpoints.iter();
        t.map(|(t, a)| json!({"t": t, "acc": row(a)}))
            .collect::<Vec<_>>()
    };
    if let Some(path) = &args.json {
        let vehicles = flights
            .iter()
            .map(|f| json!({"summary": f.summary, "track": track(f), "setpoints": setpoints(f)}));
        let out = json!({
            "summary": s,
            "profile": f.profile,
            "plan": f.plan.iter().map(row).collect::<Vec<_>>(),
            "track": track(f),
            "setpoints": setpoints(f),
            "vehicles": vehicles.collect::<Vec<_>>(),
        });
        std::fs::write(path, serde_json::to_string(&out)?)
            .with_context(|| format!("cannot write --json '{}'", path.display()))?;
    }
    let fleet = if flights.len() > 1 {
        let ids: Vec<String> = flights
            .iter()
            .map(|f| f.summary.system.to_string())
            .collect();
        format!(", top view: vehicles {}", ids.join(", "))
    } else {
        String::new()
    };
    let title = format!(
        "{}, vehicle {}: {:.0} s, max |v| {:.1} m/s, max |a| setpoint {:.1} m/s² (held between setpoints){fleet}",
        args.log
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
        s.system,
        s.sim_duration_s,
        s.max_speed,
        s.max_accel
    );
    let others: Vec<(String, &[crate::vehicle::Sample])> = (flights.iter().skip(1))
        .map(|o| (format!("vehicle {}", o.summary.system), &o.samples[..]))
        .collect();
    let fig = TrajectoryFigure {
        world: &world,
        plan: &f.plan,
        samples: &f.samples,
        others: &others,
        profile: &f.profile,
        title: &title,
    };
    write_trajectory_svg(&args.svg, &fig)?;
    Ok(())
}

/// One vehicle's lines of the summary.
fn vehicle_block(f: &Flight) -> String {
    let s = &f.summary;
    let mut text = format!(
        "vehicle {}: {} positions, {} setpoints, {} plans\n",
        s.system, s.positions, s.setpoints, s.plans
    );
    let v_min = if f.profile.v_min > 0.0 {
        format!("v_min {:.1}, ", f.profile.v_min)
    } else {
        String::new()
    };
    text += &format!(
        "  max speed: {:.2} m/s ({v_min}v_max {:.1})\n",
        s.max_speed, f.profile.v_max
    );
    text += &format!(
        "  max |a| setpoint: {:.2} m/s² (a_max {:.1})\n",
        s.max_accel, f.profile.a_max
    );
    if let Some(d) = s.final_distance_to_goal {
        text += &format!("  last position to goal: {d:.1} m\n");
    }
    text
}
