//! What can never fly is refused at the door: each command exits non-zero at once with one
//! line naming the file, key, flag or building, never after a timeout and never a panic.
// clippy.toml lets #[test] fns unwrap but not their helpers (rust-clippy#11119).
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "test code")]

mod common;

use common::skylane;

/// The test world: one building, `obstacles[0] (block)`, around (300, 0, 30).
const WORLD: &str = "config/worlds/single.yaml";

/// Runs a command that must be refused; returns its stderr. Refused at the door, not after
/// a flight: the error is the refusal's, never a timeout's (no wall-clock bound here).
fn refused(args: &[&str]) -> String {
    let out = skylane(args);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(1), "{args:?} should fail: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        !err.contains("timed out") && !err.contains("timeout"),
        "{err}"
    );
    err
}

fn world_abs() -> String {
    format!("{}/{WORLD}", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn check_config_refuses_a_world_file_that_does_not_exist() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("c.yaml");
    std::fs::write(&cfg, "world: no-such-world.yaml\n").unwrap();
    let err = refused(&["check-config", cfg.to_str().unwrap()]);
    assert!(err.contains("no-such-world.yaml"), "{err}");
}

#[test]
fn check_config_refuses_a_goal_inside_a_building() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("c.yaml");
    let text = format!("world: {}\nmission:\n  goal: [300, 0, 30]\n", world_abs());
    std::fs::write(&cfg, &text).unwrap();
    let err = refused(&["check-config", cfg.to_str().unwrap()]);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains("c.yaml")
            && err.contains("mission.goal")
            && err.contains("obstacles[0] (block)"),
        "{err}"
    );
    // Outside the building the same file passes.
    std::fs::write(&cfg, text.replace("300, 0, 30", "0, 0, 30")).unwrap();
    let ok = skylane(&["check-config", cfg.to_str().unwrap()]);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
}

#[test]
fn check_config_refuses_a_tlog_it_cannot_write_and_leaves_a_good_one_alone() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("c.yaml");
    std::fs::write(&cfg, "log:\n  tlog: no-such-dir/flight.tlog\n").unwrap();
    let err = refused(&["check-config", cfg.to_str().unwrap()]);
    assert!(
        err.contains("cannot create tlog") && err.contains("no-such-dir/flight.tlog"),
        "{err}"
    );
    std::fs::write(dir.path().join("old.tlog"), b"frames").unwrap();
    std::fs::write(&cfg, "log:\n  tlog: old.tlog\n").unwrap();
    let ok = skylane(&["check-config", cfg.to_str().unwrap()]);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    assert_eq!(
        std::fs::read(dir.path().join("old.tlog")).unwrap(),
        b"frames"
    );
    assert!(!dir.path().join("old.tlog.plan.jsonl").exists());
}

/// A goal in a building is refused before a link is opened or the vehicle armed: without
/// the check `run --auto-engage` would start and hold forever.
#[test]
fn run_refuses_a_goal_inside_a_building_at_start() {
    let err = refused(&[
        "run",
        "--world",
        WORLD,
        "--mavlink",
        "udpin:127.0.0.1:0",
        "--auto-engage",
        "--goal",
        "300,0,30",
    ]);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains("--goal") && err.contains("obstacles[0] (block)") && err.contains(WORLD),
        "{err}"
    );
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("c.yaml");
    std::fs::write(&cfg, "mission:\n  goal: [300, 0, -5]\n").unwrap();
    let err = refused(&[
        "run",
        "--config",
        cfg.to_str().unwrap(),
        "--world",
        WORLD,
        "--mavlink",
        "udpin:127.0.0.1:0",
    ]);
    assert!(err.contains("mission.goal"), "{err}");
}

#[test]
fn demo_refuses_a_start_or_goal_inside_a_building_before_flying() {
    let err = refused(&[
        "demo", "--world", WORLD, "--from", "300,0,30", "--to", "0,0,30",
    ]);
    assert!(
        err.contains("--from") && err.contains("obstacles[0] (block)"),
        "{err}"
    );
    let err = refused(&[
        "demo", "--world", WORLD, "--from", "0,0,30", "--to", "300,0,30",
    ]);
    assert!(
        err.contains("--to") && err.contains("obstacles[0] (block)"),
        "{err}"
    );
}

#[test]
fn surveil_refuses_a_target_faster_than_the_config_allows() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("s.json");
    let err = refused(&[
        "surveil",
        "--target",
        "0,0",
        "--target-velocity",
        "100,0",
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(
        err.contains("--target-velocity") && err.contains("15"),
        "{err}"
    );
    assert!(!json.exists());
}

#[test]
fn simulate_refuses_an_initial_velocity_above_v_max() {
    let err = refused(&[
        "simulate",
        "--world",
        WORLD,
        "--from",
        "0,0,30",
        "--to",
        "600,0,30",
        "--initial-velocity",
        "20,0,0",
    ]);
    assert!(
        err.contains("--initial-velocity") && err.contains("v_max 15"),
        "{err}"
    );
}

#[test]
fn report_refuses_a_system_the_log_does_not_hold_and_warns_of_a_bad_sidecar_line() {
    use mavlink::MavHeader;
    use mavlink::dialects::common::{LOCAL_POSITION_NED_DATA, MavMessage};
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("f.tlog");
    let mut data = Vec::new();
    for (i, sys) in [1u8, 1, 2].into_iter().enumerate() {
        let msg = MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
            x: i as f32,
            z: -10.0,
            ..Default::default()
        });
        let h = MavHeader {
            system_id: u32::from(sys),
            component_id: 1,
            sequence: i as u8,
        };
        let frame = skylane::daemon::link::encode(h, &msg);
        skylane::tlog::encode_record(
            1_700_000_000_000_000 + i as u64 * 100_000,
            &frame,
            &mut data,
        );
    }
    std::fs::write(&log, &data).unwrap();
    std::fs::write(dir.path().join("f.tlog.plan.jsonl"), "\nnot json\n").unwrap();
    let svg = dir.path().join("f.svg");
    let (log, svg) = (log.to_str().unwrap(), svg.to_str().unwrap());
    let err = refused(&["report", log, "--svg", svg, "--system", "7"]);
    assert!(
        err.contains("--system 7") && err.contains("system(s) 1, 2"),
        "{err}"
    );
    let ok = skylane(&["report", log, "--svg", svg, "--system", "2"]);
    let err = String::from_utf8_lossy(&ok.stderr);
    assert!(ok.status.success(), "{err}");
    assert!(
        err.contains("warning: tlog sidecar") && err.contains("line 2"),
        "{err}"
    );
}

/// A missing required argument: clap's whole message, naming each missing argument, with the
/// usage line (exit 2), for every subcommand that has one.
#[test]
fn a_missing_argument_is_named_with_the_usage_line() {
    let cases: [(&str, &[&str]); 7] = [
        ("plan", &["--world <WORLD>", "--from <FROM>", "--to <TO>"]),
        ("surveil", &["--target <TARGET>", "--json <JSON>"]),
        ("report", &["--svg <SVG>", "<LOG>"]),
        ("import-geojson", &["--origin <ORIGIN>", "<FILE>"]),
        ("simulate", &["--from <FROM>", "--to <TO>"]),
        ("check-config", &["<FILE>"]),
        ("run", &[]),
    ];
    for (cmd, missing) in cases {
        let out = skylane(&[cmd, "--no-such-flag"]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{cmd}: {err}");
        assert!(
            err.contains(&format!("Usage: skylane {cmd}")),
            "{cmd}: {err}"
        );
        if missing.is_empty() {
            continue;
        }
        let out = skylane(&[cmd]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{cmd}: {err}");
        assert!(
            err.contains("the following required arguments were not provided"),
            "{cmd}: {err}"
        );
        for arg in missing {
            assert!(err.contains(arg), "{cmd}: {arg} not named in {err}");
        }
        assert!(
            err.contains(&format!("Usage: skylane {cmd}")),
            "{cmd}: {err}"
        );
    }
}
