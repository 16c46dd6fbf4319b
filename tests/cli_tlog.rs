//! `skylane run --tlog` and `skylane report` from the outside: clear one-line errors, never a
//! panic, on a log that cannot be created or read.
// clippy.toml lets #[test] fns unwrap but not their helpers (rust-clippy#11119).
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "test code")]

mod common;

use common::skylane;
use std::process::Output;

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn run_refuses_a_tlog_it_cannot_create_at_start() {
    let o = skylane(&[
        "run",
        "--world",
        "config/worlds/empty.yaml",
        "--mavlink",
        "udpin:127.0.0.1:0",
        "--tlog",
        "/nonexistent-dir/flight.tlog",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("error: cannot create tlog '/nonexistent-dir/flight.tlog'"),
        "{e}"
    );
    assert!(!e.contains("panicked"), "{e}");
}

#[test]
fn report_says_what_is_wrong_with_a_log_it_cannot_use() {
    let dir = std::env::temp_dir().join(format!("skylane-cli-tlog-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let noise = dir.join("noise.tlog");
    std::fs::write(
        &noise,
        (0..4000u32)
            .map(|i| (i * 7919 % 251) as u8)
            .collect::<Vec<_>>(),
    )
    .unwrap();
    let svg = dir.join("x.svg");
    let svg = svg.to_str().unwrap();
    for (log, want) in [
        (
            noise.to_str().unwrap(),
            "holds no MAVLink record that checks",
        ),
        (
            "/nonexistent-dir/x.tlog",
            "cannot read tlog '/nonexistent-dir/x.tlog'",
        ),
    ] {
        let o = skylane(&["report", log, "--svg", svg]);
        assert_eq!(o.status.code(), Some(1), "{log}: {}", stderr(&o));
        assert!(
            stderr(&o).contains(want) && !stderr(&o).contains("panicked"),
            "{}",
            stderr(&o)
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A surveillance fleet's log: systems 11 and 12 (ours is 1/191, `autopilot_system` of a
/// surveil mission being only ours), with the sidecar header of the surveillance airframe.
fn write_fleet_log(dir: &std::path::Path) -> std::path::PathBuf {
    use mavlink::MavHeader;
    use mavlink::dialects::ardupilotmega::{LOCAL_POSITION_NED_DATA, MavMessage};
    use skylane::vehicle::{Profile, ProfileKind};
    let log = dir.join("fleet.tlog");
    let mut data = Vec::new();
    for k in 0..4u8 {
        for sys in [11u8, 12] {
            let msg = MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
                x: f32::from(k) * 20.0,
                y: f32::from(sys) * 100.0,
                z: -100.0,
                vx: 20.0,
                ..Default::default()
            });
            let h = MavHeader {
                system_id: u32::from(sys),
                component_id: 1,
                sequence: k,
            };
            let t = 1_700_000_000_000_000 + u64::from(k) * 1_000_000 + u64::from(sys);
            skylane::tlog::encode_record(t, &skylane::daemon::link::encode(h, &msg), &mut data);
        }
    }
    std::fs::write(&log, &data).unwrap();
    let header = skylane::tlog::SidecarLine::Header(skylane::tlog::SidecarHeader {
        version: 1,
        mission: "surveil".into(),
        profile: Profile {
            kind: ProfileKind::FixedWing,
            v_min: 18.0,
            v_max: 27.0,
            a_max: 5.86,
            cruise: 22.5,
        },
        world: None,
        goal: None,
        time_scale: 1.0,
        autopilot_system: 1,
        autopilot_component: 1,
        component: 191,
    });
    let side = serde_json::to_string(&header).unwrap() + "\n";
    std::fs::write(dir.join("fleet.tlog.plan.jsonl"), side).unwrap();
    log
}

#[test]
fn report_summarises_every_vehicle_of_a_fleet_log_with_its_airframe_limits() {
    let dir = tempfile::tempdir().unwrap();
    let log = write_fleet_log(dir.path());
    let svg = dir.path().join("fleet.svg");
    let (log, svg_s) = (log.to_str().unwrap(), svg.to_str().unwrap());
    let o = skylane(&["report", log, "--svg", svg_s]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        out.contains("vehicle 11: 4 positions") && out.contains("vehicle 12: 4 positions"),
        "{out}"
    );
    assert!(!out.contains("vehicle 1:"), "{out}");
    assert!(
        out.contains("limits: v 18.0-27.0 m/s, a_max 5.9 m/s² (from the sidecar, surveil mission)"),
        "{out}"
    );
    assert_eq!(out.matches("(v_min 18.0, v_max 27.0)").count(), 2, "{out}");
    let fig = std::fs::read_to_string(&svg).unwrap();
    assert!(
        fig.contains("vehicle 12 flown"),
        "the top view draws the other vehicle"
    );
    // --system picks one vehicle: its block alone, its figure.
    let o = skylane(&["report", log, "--svg", svg_s, "--system", "12"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        out.contains("vehicle 12: 4 positions") && !out.contains("vehicle 11"),
        "{out}"
    );
    let fig = std::fs::read_to_string(&svg).unwrap();
    assert!(!fig.contains("vehicle 11 flown") && fig.contains("vehicle 12"));
}
