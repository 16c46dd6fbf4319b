//! `skylane report`: a flight log (tlog, and its plan sidecar when there is one) to a short
//! summary, the flight figure (ground track planned vs flown, speed and acceleration setpoint
//! against their limits) and optionally JSON. A damaged log is read as far as it checks.

use anyhow::{Context, anyhow};
use serde_json::json;

use super::ReportArgs;
use crate::plot::{TrajectoryFigure, write_trajectory_svg};
use crate::tlog::report::{Sidecar, analyse};
use crate::tlog::sidecar_path;
use crate::vehicle::Profile;
use crate::world::World;

pub fn run(args: &ReportArgs) -> anyhow::Result<()> {
    let data = std::fs::read(&args.log)
        .with_context(|| format!("cannot read tlog '{}'", args.log.display()))?;
    let side_path = sidecar_path(&args.log);
    let side = match std::fs::read_to_string(&side_path) {
        Ok(text) => Sidecar::parse(&text),
        Err(_) => Sidecar::default(),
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
    let mut f = analyse(&data, &side, args.system, profile);
    if let Some(kind) = args.profile {
        f.profile = Profile::of(kind);
        let p = &f.profile;
        (f.summary.v_min, f.summary.v_max, f.summary.a_max) = (p.v_min, p.v_max, p.a_max);
    }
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
        "vehicle {}: {} positions, {} setpoints, {} plans\n",
        s.system, s.positions, s.setpoints, s.plans
    );
    text += &format!(
        "max speed: {:.2} m/s (v_max {:.1})\n",
        s.max_speed, f.profile.v_max
    );
    text += &format!(
        "max |a| setpoint: {:.2} m/s² (a_max {:.1})\n",
        s.max_accel, f.profile.a_max
    );
    if let Some(d) = s.final_distance_to_goal {
        text += &format!("last position to goal: {d:.1} m\n");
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
    if let Some(path) = &args.json {
        let row = |p: &crate::geometry::Vec3| [p.x, p.y, p.z];
        let out = json!({
            "summary": s,
            "profile": f.profile,
            "plan": f.plan.iter().map(row).collect::<Vec<_>>(),
            "track": f.samples.iter().map(|m| json!({"t": m.t, "pos": row(&m.pos), "vel": row(&m.vel)})).collect::<Vec<_>>(),
            "setpoints": f.setpoints.iter().map(|(t, a)| json!({"t": t, "acc": row(a)})).collect::<Vec<_>>(),
        });
        std::fs::write(path, serde_json::to_string(&out)?)
            .with_context(|| format!("cannot write --json '{}'", path.display()))?;
    }
    let title = format!(
        "{}: {:.0} s, max |v| {:.1} m/s, max |a| setpoint {:.1} m/s² (held between setpoints)",
        args.log
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
        s.sim_duration_s,
        s.max_speed,
        s.max_accel
    );
    let fig = TrajectoryFigure {
        world: &world,
        plan: &f.plan,
        samples: &f.samples,
        profile: &f.profile,
        title: &title,
    };
    write_trajectory_svg(&args.svg, &fig).map_err(anyhow::Error::msg)?;
    Ok(())
}
