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
