//! `skylane demo --profile fixed-wing` flies the same flight at the lowest and the highest
//! allowed time scale: the goal reached, no solver fallback, nothing refused by the SITL
//! (issue 12: at x50 every tick fell back and the flight never got going; at x8 the start
//! from rest below v_min cost 111 fallbacks).
// clippy.toml lets #[test] fns unwrap but not their helpers (rust-clippy#11119).
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "test code")]

mod common;

use common::skylane;

/// Flies the default fixed-wing demo at `scale`; returns the distance flown, metres.
fn fly_fixed_wing_demo(scale: f64) -> f64 {
    let dir = tempfile::tempdir().unwrap();
    let svg = dir.path().join("demo.svg");
    let out = skylane(&[
        "demo",
        "--profile",
        "fixed-wing",
        "--time-scale",
        &scale.to_string(),
        "--svg",
        svg.to_str().unwrap(),
    ]);
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "x{scale}: {text}\n{err}");
    assert!(text.contains("goal reached"), "x{scale}: {text}");
    assert!(text.contains("solver fallbacks 0;"), "x{scale}: {text}");
    assert!(text.contains(" 0 refused"), "x{scale}: {text}");
    assert!(svg.exists());
    text.lines()
        .find_map(|l| l.trim().strip_prefix("distance flown"))
        .and_then(|l| l.split_whitespace().next())
        .and_then(|m| m.parse::<f64>().ok())
        .expect("a distance flown line")
}

#[test]
fn the_fixed_wing_demo_flies_the_same_flight_at_every_allowed_time_scale() {
    let (lo, hi) = (
        *skylane_model::TIME_SCALES.start(),
        *skylane_model::TIME_SCALES.end(),
    );
    let slow = std::thread::spawn(move || fly_fixed_wing_demo(lo));
    let fast = fly_fixed_wing_demo(hi);
    let slow = slow.join().unwrap();
    // The same flight: the demo's SITL and daemon share one simulated clock (lockstep), so a
    // busy machine slows the x50 flight down without changing it (measured with four busy
    // loops on two cores: 2,946-2,951 m at x50; before lockstep, 3,124 m while a build ran,
    // and collisions).
    assert!(
        (slow - fast).abs() < 0.03 * slow,
        "x{lo} flew {slow} m, x{hi} {fast} m"
    );
}

#[test]
fn time_scales_outside_the_one_range_are_refused_by_every_command() {
    for bad in ["0.5", "51"] {
        let out = skylane(&["demo", "--time-scale", bad]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "demo x{bad}");
        assert!(
            err.contains("--time-scale") && err.contains("1..=50"),
            "{err}"
        );
        let out = skylane(&["run", "--time-scale", bad, "--goal", "10,10,10"]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "run x{bad}");
        assert!(
            err.contains("time_scale") && err.contains("1..=50"),
            "{err}"
        );
    }
}
