//! What `skylane-sitl` refuses at the door: one line naming the flag and the allowed range,
//! exit non-zero, no panic, before a socket is opened.
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "test code")]

use std::process::Command;

/// Runs `skylane-sitl ARGS` (from the workspace root) that must be refused; returns stderr.
fn refused(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_skylane-sitl"))
        .args(args)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
        .output()
        .expect("the skylane-sitl binary runs");
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(1), "{args:?} should fail: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    err
}

#[test]
fn a_start_inside_a_building_is_refused_naming_the_flag_and_the_building() {
    let err = refused(&[
        "--world",
        "config/worlds/single.yaml",
        "--start",
        "300,0,30",
        "--duration",
        "1",
    ]);
    assert!(
        err.contains("--start (vehicle 1)") && err.contains("obstacles[0] (block)"),
        "{err}"
    );
}

#[test]
fn a_duration_of_zero_or_below_is_refused_with_the_range() {
    for (d, shown) in [("0", "0"), ("-3", "-3"), ("nan", "NaN")] {
        let err = refused(&["--duration", d]);
        assert!(
            err.contains(&format!("--duration {shown} ")) && err.contains("above 0"),
            "{err}"
        );
    }
}
