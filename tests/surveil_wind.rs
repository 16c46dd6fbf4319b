//! Issue 28, item 3: the surveillance fleet in wind. `skylane surveil` (the networks, two
//! UAVs, 300 s, a stationary target) flown calm and in an 8 m/s wind from four directions, in
//! parallel. With the wind toward the north and the east coverage stays within 2 points of
//! the calm figure; toward the south and the west it is 3-4 points below (README, "Surveillance
//! in wind"), and stays above 85 % (it was 76-78 % before the orbit's radius came from the
//! camera's geometry). Run alone: `cargo test --release --test surveil_wind -- --nocapture`.
// clippy.toml lets #[test] fns unwrap but not their helpers (rust-clippy#11119).
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "test code")]

mod common;

use serde_json::Value;

/// Coverage (0..1) of one run in `wind` ("N,E").
fn coverage(wind: &'static str) -> f64 {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("run.json");
    let out = common::skylane(&[
        "surveil",
        "--target",
        "0,0",
        "--wind",
        wind,
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let run: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let c = run["summary"]["coverage"].as_f64().unwrap_or(f64::NAN);
    println!("wind {wind}: coverage {:.1} %", c * 100.0);
    c
}

#[test]
fn in_an_8_mps_wind_the_fleet_keeps_the_target_in_view() {
    let winds = ["0,0", "8,0", "0,8", "-8,0", "0,-8"];
    let runs: Vec<_> = winds
        .iter()
        .map(|&w| std::thread::spawn(move || coverage(w)))
        .collect();
    let c: Vec<f64> = runs.into_iter().map(|r| r.join().unwrap()).collect();
    let calm = c[0];
    assert!(calm > 0.9, "calm {calm}");
    for (w, cov) in winds.iter().zip(&c).skip(1).take(2) {
        assert!(*cov >= calm - 0.02, "wind {w}: {cov} against calm {calm}");
    }
    for (w, cov) in winds.iter().zip(&c).skip(3) {
        assert!(*cov >= 0.85, "wind {w}: {cov}");
    }
}
