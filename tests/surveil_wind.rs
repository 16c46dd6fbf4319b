//! Issue 28, item 3: the surveillance fleet in wind. `skylane surveil` (the networks, two
//! UAVs, 300 s, a stationary target) flown calm and in an 8 m/s wind from four directions, in
//! parallel: in every direction coverage stays within 2 points of the calm figure, over the
//! whole run and from 60 s on. Toward the south (a headwind from the start, in which the
//! orbiter cannot be on station before about 40 s against 28 s calm) the margin is the
//! narrowest, about half a point (README, "Surveillance in wind"). Run alone:
//! `cargo test --release --test surveil_wind -- --nocapture`.
// clippy.toml lets #[test] fns unwrap but not their helpers (rust-clippy#11119).
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "test code")]

mod common;

use serde_json::Value;

/// Seconds after which the fleet has come from its start 850 m away and settled round the
/// target in every direction of the wind (the last blind spell toward the south ends 40 s in).
const SETTLED_S: f64 = 60.0;

/// Coverage (0..1) of one run in `wind` ("N,E"): over the whole run, and from [`SETTLED_S`].
fn coverage(wind: &'static str) -> (f64, f64) {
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
    let settled: Vec<bool> = run["trajectory"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s["t"].as_f64().unwrap_or(f64::NAN) >= SETTLED_S)
        .map(|s| {
            s["vehicles"]
                .as_array()
                .unwrap()
                .iter()
                .any(|v| v["in_view"] == true)
        })
        .collect();
    assert!(!settled.is_empty());
    let after = settled.iter().filter(|&&v| v).count() as f64 / settled.len() as f64;
    println!(
        "wind {wind}: coverage {:.1} %, from {SETTLED_S} s {:.1} %",
        c * 100.0,
        after * 100.0
    );
    (c, after)
}

#[test]
fn in_an_8_mps_wind_the_fleet_keeps_the_target_in_view() {
    let winds = ["0,0", "8,0", "0,8", "-8,0", "0,-8"];
    let runs: Vec<_> = winds
        .iter()
        .map(|&w| std::thread::spawn(move || coverage(w)))
        .collect();
    let c: Vec<(f64, f64)> = runs.into_iter().map(|r| r.join().unwrap()).collect();
    let (calm, calm_after) = c[0];
    assert!(calm > 0.9, "calm {calm}");
    // Within 2 points of calm over the whole run and once settled, in every direction.
    for (w, (cov, after)) in winds.iter().zip(&c).skip(1) {
        assert!(*cov >= calm - 0.02, "wind {w}: {cov} against calm {calm}");
        assert!(
            *after >= calm_after - 0.02,
            "wind {w}: {after} from {SETTLED_S} s against calm {calm_after}"
        );
    }
}
