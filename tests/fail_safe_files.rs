//! Issue 25, items 4 and 5, from the outside: no command truncates a log or writes onto one
//! of its own inputs, and no file is read without a bound (a device such as `/dev/zero` is
//! refused at once, naming the file, instead of being read until memory runs out).
// clippy.toml lets #[test] fns unwrap but not their helpers (rust-clippy#11119).
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "test code")]

mod common;

use common::skylane;
use std::process::Output;

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn refused(o: &Output, want: &str) {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(
        e.contains(want) && !e.contains("panicked"),
        "want {want:?} in {e}"
    );
}

#[test]
fn report_svg_onto_its_own_tlog_is_refused_and_the_log_kept() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("x.tlog");
    std::fs::write(&log, b"not a log but precious").unwrap();
    let log_s = log.to_str().unwrap();
    let o = skylane(&["report", log_s, "--svg", log_s]);
    refused(
        &o,
        &format!(
            "--svg '{log_s}' is the tlog it reads: skylane never writes onto one of its own inputs"
        ),
    );
    assert_eq!(std::fs::read(&log).unwrap(), b"not a log but precious");
}

#[test]
fn import_geojson_out_onto_its_input_is_refused_and_the_input_kept() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("a.geojson");
    let text = r#"{"type": "FeatureCollection", "features": []}"#;
    std::fs::write(&input, text).unwrap();
    let s = input.to_str().unwrap();
    let o = skylane(&["import-geojson", s, "--origin", "47.4,8.5", "--out", s]);
    refused(&o, "is the GeoJSON file it imports");
    assert_eq!(std::fs::read_to_string(&input).unwrap(), text);
}

#[test]
fn plan_svg_onto_its_world_file_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let world = dir.path().join("w.yaml");
    std::fs::copy("config/worlds/empty.yaml", &world).unwrap();
    let before = std::fs::read(&world).unwrap();
    let w = world.to_str().unwrap();
    let o = skylane(&[
        "plan", "--world", w, "--from", "0,0,10", "--to", "50,0,10", "--svg", w,
    ]);
    refused(&o, "is the world file it plans in");
    assert_eq!(std::fs::read(&world).unwrap(), before);
}

#[test]
fn a_world_or_config_of_dev_zero_is_refused_not_read_until_memory_runs_out() {
    let o = skylane(&[
        "plan",
        "--world",
        "/dev/zero",
        "--from",
        "0,0,10",
        "--to",
        "5,0,10",
    ]);
    refused(
        &o,
        "cannot read world file '/dev/zero': not a regular file but a character device",
    );
    let o = skylane(&["check-config", "/dev/zero"]);
    refused(
        &o,
        "cannot read config file '/dev/zero': not a regular file but a character device",
    );
    let o = skylane(&[
        "report",
        "/dev/zero",
        "--svg",
        "/tmp/skylane-never-written.svg",
    ]);
    refused(
        &o,
        "cannot read tlog '/dev/zero': not a regular file but a character device",
    );
}

#[test]
fn a_world_file_over_its_cap_is_refused_with_the_sizes() {
    let dir = tempfile::tempdir().unwrap();
    let big = dir.path().join("big.yaml");
    let f = std::fs::File::create(&big).unwrap();
    f.set_len(65 << 20).unwrap(); // sparse: no 65 MiB written
    let o = skylane(&[
        "plan",
        "--world",
        big.to_str().unwrap(),
        "--from",
        "0,0,10",
        "--to",
        "5,0,10",
    ]);
    refused(&o, "65.0 MiB is more than the limit of 64.0 MiB");
}

#[test]
fn a_world_origin_above_85_degrees_is_refused_at_the_door_not_ignored_in_flight() {
    let dir = tempfile::tempdir().unwrap();
    let world = dir.path().join("north.yaml");
    std::fs::write(
        &world,
        "buffer: 5\norigin: {lat: 86, lon: 8.5, alt: 10}\nobstacles: []\n",
    )
    .unwrap();
    let w = world.to_str().unwrap();
    for args in [
        vec!["plan", "--world", w, "--from", "0,0,10", "--to", "5,0,10"],
        vec!["run", "--world", w, "--mavlink", "udpin:127.0.0.1:0"],
    ] {
        let o = skylane(&args);
        refused(&o, "origin.lat: 86 is not a latitude within ±85 degrees");
    }
}
