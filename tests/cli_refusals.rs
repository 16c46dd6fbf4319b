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

/// A start sealed in by buildings has no path out: refused before the flight, not after
/// its timeout.
#[test]
fn demo_refuses_a_start_no_path_leaves() {
    let err = refused(&[
        "demo",
        "--world",
        "tests/data/sealed.yaml",
        "--from",
        "100,100,10",
        "--to",
        "600,0,10",
    ]);
    assert!(
        err.contains("--from/--to") && err.contains("no obstacle-free path"),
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
    use mavlink::dialects::ardupilotmega::{LOCAL_POSITION_NED_DATA, MavMessage};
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

/// Asserts a message is for people: no Rust type names, no 309-digit numbers, each cause once.
fn for_people(err: &str) {
    for rust in [
        "struct ",
        "enum ",
        "String(",
        "f64",
        "u32",
        "FixedWing",
        "Some(",
    ] {
        assert!(!err.contains(rust), "Rust's '{rust}' in: {err}");
    }
    let digits = err.split(|c: char| !c.is_ascii_digit()).map(str::len).max();
    assert!(digits.unwrap_or(0) < 20, "a long number in: {err}");
    assert!(
        err.matches("os error").count() <= 1,
        "a doubled cause in: {err}"
    );
}

#[test]
fn config_messages_name_the_key_in_a_users_words() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("c.yaml");
    let cases = [
        (
            "control:\n  rate_hz: 1e308\n",
            "control.rate_hz is 1e308; allowed 1..=100",
        ),
        (
            "planner:\n  shortcut: 1e308\n",
            "planner.shortcut: invalid type: floating point `1e308`",
        ),
        ("foo: 1\n", "unknown field `foo`"),
        ("<svg>\n", "config file"),
    ];
    for (text, expected) in cases {
        std::fs::write(&cfg, text).unwrap();
        let err = refused(&["check-config", cfg.to_str().unwrap()]);
        assert!(err.contains(expected), "{text}: {err}");
        for_people(&err);
    }
    let err = refused(&["check-config", "no-such-config.yaml"]);
    assert!(err.contains("'no-such-config.yaml'"), "{err}");
    for_people(&err);
}

#[test]
fn world_messages_name_the_entry_in_a_users_words() {
    let dir = tempfile::tempdir().unwrap();
    let world = dir.path().join("w.yaml");
    let cases = [
        (
            "buffer: 1\nobstacles:\n  - {name: a, box: [0, 0, 0, 1, 1, 1], extra: 2}\n",
            "unknown key 'extra'",
        ),
        ("[1, 2]\n", "expected a mapping"),
        (
            "buffer: 1\nobstacles:\n  - [0, 0, 0, 1e308, 1, 1]\n",
            "value 4 is 1e308",
        ),
    ];
    for (text, expected) in cases {
        std::fs::write(&world, text).unwrap();
        let w = world.to_str().unwrap();
        let err = refused(&["plan", "--world", w, "--from", "0,0,30", "--to", "600,0,30"]);
        assert!(
            err.contains(expected) && err.contains("w.yaml"),
            "{text}: {err}"
        );
        for_people(&err);
    }
    let err = refused(&[
        "plan",
        "--world",
        "no-such.yaml",
        "--from",
        "0,0,30",
        "--to",
        "9,0,30",
    ]);
    assert!(err.contains("'no-such.yaml'"), "{err}");
    for_people(&err);
    let err = refused(&[
        "plan",
        "--world",
        "tests/data/sealed.yaml",
        "--from",
        "100,100,10",
        "--to",
        "600,0,10",
    ]);
    assert_eq!(err.matches("no obstacle-free path").count(), 1, "{err}");
}

#[test]
fn cli_values_are_checked_whichever_way_they_are_written() {
    for spacing in [["--corner-spacing", "-1"], ["--corner-spacing=-1", ""]] {
        let mut args = vec![
            "plan", "--world", WORLD, "--from", "0,0,30", "--to", "600,0,30",
        ];
        args.extend(["--vertices", "corners"]);
        args.extend(spacing.iter().filter(|a| !a.is_empty()));
        let err = refused(&args);
        assert!(err.contains("corner_spacing is -1"), "{err}");
    }
    let err = refused(&["demo", "--time-scale", "1e308"]);
    assert!(
        err.contains("--time-scale 1e308 must be in 1..=50"),
        "{err}"
    );
    for_people(&err);
    let err = refused(&[
        "simulate",
        "--world",
        WORLD,
        "--from",
        "0,0,30",
        "--to",
        "600,0,30",
        "--svg",
        "no-such-dir/f.svg",
    ]);
    assert!(
        err.contains("cannot write figure 'no-such-dir/f.svg'"),
        "{err}"
    );
    assert!(!err.contains("backend"), "{err}");
    for_people(&err);
}

/// Issue 25, item 3: a fixed-wing goal below its ground clearance, refused by `simulate`,
/// was taken by `run` (which then held, planless) and passed by `check-config`.
#[test]
fn a_fixed_wing_goal_below_its_ground_clearance_is_refused_by_run_and_check_config() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("c.yaml");
    std::fs::write(
        &cfg,
        format!(
            "world: {}\nvehicle: {{profile: fixed-wing}}\nmission:\n  goal: [0, 200, 10]\n",
            world_abs()
        ),
    )
    .unwrap();
    let why = "is below its ground clearance of 41.9 m";
    let err = refused(&["check-config", cfg.to_str().unwrap()]);
    assert!(err.contains("mission.goal") && err.contains(why), "{err}");
    let err = refused(&[
        "run",
        "--world",
        WORLD,
        "--mavlink",
        "udpin:127.0.0.1:0",
        "--profile",
        "fixed-wing",
        "--auto-engage",
        "--goal",
        "0,200,10",
    ]);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("--goal") && err.contains(why), "{err}");
}

/// Issue 25, item 9: config messages printed a Rust float's Debug form (`15000000000.0`,
/// `0.30000000000000004`), `inf`, a Rust `u128`, and "a whole number >= 0" for a field of
/// 0..=255. Each kind now reads as a person would write it.
#[test]
fn config_messages_print_bounded_readable_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("c.yaml");
    let check = |text: &str| {
        std::fs::write(&cfg, text).unwrap();
        let out = skylane(&["check-config", cfg.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(1));
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let e = check("mission:\n  goal: [1.5e10, 0.30000000000000004, 0]\n");
    assert!(
        e.contains("mission.goal [1.5e10, 0.3, 0] must be finite"),
        "{e}"
    );
    let e = check("surveil:\n  target_velocity: [1e20, 0.1]\n");
    assert!(
        e.contains("[1e20, 0.1]") && !e.contains("100000000000000000000"),
        "{e}"
    );
    let e = check("control:\n  rate_hz: .inf\n");
    assert!(e.contains("control.rate_hz is infinity; allowed"), "{e}");
    let e = check("mavlink:\n  autopilot_system: 99999999999999999999999999\n");
    assert!(
        !e.contains("u128") && e.contains("expected a whole number in 0..=255"),
        "{e}"
    );
}

#[test]
fn the_demo_refuses_weather_it_cannot_fly_naming_the_flag() {
    let err = refused(&["demo", "--drag", "-1"]);
    assert!(err.contains("--drag must be in 0..=10"), "{err}");
    let err = refused(&["demo", "--gust", "1,-2"]);
    assert!(err.contains("--gust (its TAU)"), "{err}");
    let err = refused(&["demo", "--profile", "fixed-wing", "--wind", "5,0"]);
    assert!(err.contains("for the multicopter"), "{err}");
}
