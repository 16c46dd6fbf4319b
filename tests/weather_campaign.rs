//! Issue 28's campaign: `skylane demo` (the real daemon and the real SITL over UDP on
//! loopback, in lockstep) flies six seeded dense random cities (buffer 15 m) corner to corner
//! in the SITL's weather, the wind turned 60° further for each city (the first straight
//! against the flight, the fourth straight behind it), at two levels:
//!
//! - lag 0.3 s, wind 10 m/s + 3 m/s gusts, drag 0.2/s, position noise 0.5 m: every flight
//!   arrives with 0 collisions and the true track (the SITL's) keeps at least buffer - 2 m
//!   from the raw buildings;
//! - lag 0.5 s, wind 14 m/s + 4 m/s gusts, drag 0.3/s, noise 1 m: 0 collisions; a flight
//!   arrives or says it has no headway and holds (strays at most [`HOLD_STRAY_M`] from where it
//!   said so in the 20 s the demo watches); straight into the wind (0.3 (14 + v) <= 5 m/s²
//!   leaves at most 2.7 m/s of the 8 asked) it says so within 10 s of engaging.
//!
//! And steps of the position estimate mid-flight: 20 m is said and held clear of the
//! buildings; 5 m (within half the buffer) is said, held, then flown on from: it arrives.
//!
//! And a flight pushed beyond half its buffer from its path while making headway says so.
//!
//! And in a steady 8 m/s wind the disturbance estimate cuts the mean path error at least 3x
//! against the same flight without it.
//!
//! Prints one line per flight (the README's table). Run alone:
//! `cargo test --release --test weather_campaign -- --nocapture`.
// clippy.toml lets #[test] fns unwrap but not their helpers (rust-clippy#11119).
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "test code")]

mod common;

use std::path::Path;

use serde_json::Value;
use skylane::geometry::Vec3;
use skylane::world::{RandomCity, World, random_city};

/// The cities' seeds.
const SEEDS: [u64; 6] = [1, 2, 3, 4, 5, 6];
/// Buffer of the campaign's cities, metres.
const BUFFER_M: f64 = 15.0;
/// The largest stray from a hold point allowed in the 14 m/s air (metres): the push there
/// (4.2 m/s² at rest, gusts up to 1.2 m/s² more) leaves the hold little authority; the hold
/// points are 20 m clear of the buffered buildings.
const HOLD_STRAY_M: f64 = 20.0;

/// A weather level.
struct Level {
    wind_mps: f64,
    gust: &'static str,
    drag: &'static str,
    lag: &'static str,
    noise: &'static str,
}

const CALM_ENOUGH: Level = Level {
    wind_mps: 10.0,
    gust: "3",
    drag: "0.2",
    lag: "0.3",
    noise: "0.5",
};

const BEYOND: Level = Level {
    wind_mps: 14.0,
    gust: "4",
    drag: "0.3",
    lag: "0.5",
    noise: "1",
};

/// A dense city: 45 buildings in 1 km x 1 km, streets 10 m between the buffered footprints.
fn city(seed: u64) -> World {
    let spec = RandomCity {
        buildings: 45,
        extent: 1000.0,
        buffer: BUFFER_M,
        footprint: (30.0, 120.0),
        street: 10.0,
    };
    random_city(seed, &spec)
}

/// A point near (x, y) at height z, at least 5 m clear of every buffered building.
fn free_near(world: &World, x: f64, y: f64, z: f64) -> Vec3 {
    let buffered = world.buffered();
    (0..20)
        .flat_map(|i| (0..20).map(move |j| Vec3::new(x - 20.0 * i as f64, y - 20.0 * j as f64, z)))
        .map(|p| Vec3::new(p.x.abs(), p.y.abs(), p.z))
        .find(|p| buffered.iter().all(|b| b.distance(p) > 5.0))
        .expect("a free point")
}

/// The summary `skylane demo --json` printed (its last JSON line) in `out`.
fn summary(out: &std::process::Output) -> Value {
    let text = String::from_utf8_lossy(&out.stdout);
    text.lines()
        .rev()
        .find_map(|l| serde_json::from_str(l).ok())
        .unwrap_or_else(|| {
            let err = String::from_utf8_lossy(&out.stderr);
            panic!("no summary\n{text}\n{err}")
        })
}

/// One flight's summary (`skylane demo --json`).
fn fly(dir: &Path, seed: u64, level: &Level) -> Value {
    let world = city(seed);
    let file = dir.join(format!("city-{seed}.yaml"));
    std::fs::write(&file, world.to_yaml()).unwrap();
    let from = free_near(&world, 0.0, 0.0, 30.0);
    let to = free_near(&world, 1000.0, 1000.0, 35.0);
    // Toward the start for the first city, then 60° further round for each.
    let toward = (225.0 + 60.0 * (seed - 1) as f64).to_radians();
    let (n, e) = (level.wind_mps * toward.cos(), level.wind_mps * toward.sin());
    let point = |p: &Vec3| format!("{},{},{}", p.x, p.y, p.z);
    let (from_s, to_s, wind) = (point(&from), point(&to), format!("{n:.3},{e:.3}"));
    let svg = dir.join(format!("flight-{seed}-{}.svg", level.wind_mps));
    let args = [
        "demo",
        "--world",
        file.to_str().unwrap(),
        "--from",
        &from_s,
        "--to",
        &to_s,
        "--time-scale",
        "50",
        "--json",
        "--svg",
        svg.to_str().unwrap(),
        "--seed",
        &seed.to_string(),
        "--wind",
        &wind,
        "--gust",
        level.gust,
        "--drag",
        level.drag,
        "--lag",
        level.lag,
        "--position-noise",
        level.noise,
    ];
    let v = summary(&common::skylane(&args));
    let f = |k: &str| v[k].as_f64().unwrap_or(f64::NAN);
    println!(
        "wind {:>2} m/s toward {:>3.0}° seed {seed}: reached {:<5} true clearance {:>5.2} m, \
         collisions {}, held at {:>5.1} s (engaged {:.1} s, held within {:.1} m; no headway \
         {}, position jumps {}), {:.0} s, path error mean {:.2} max {:.2} m",
        level.wind_mps,
        toward.to_degrees().rem_euclid(360.0),
        v["reached"],
        f("true_clearance_m"),
        v["collisions"],
        f("held_at_s"),
        f("engaged_at_s"),
        f("held_within_m"),
        v["no_headway"],
        v["position_jumps"],
        f("time_s"),
        f("path_error_mean_m"),
        f("path_error_max_m"),
    );
    v
}

/// The six flights of a level, three at a time.
fn campaign(level: &'static Level) -> Vec<(u64, Value)> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().to_path_buf();
    let mut all = Vec::new();
    for chunk in SEEDS.chunks(3) {
        let runs: Vec<_> = chunk
            .iter()
            .map(|&seed| {
                let path = path.clone();
                std::thread::spawn(move || (seed, fly(&path, seed, level)))
            })
            .collect();
        all.extend(runs.into_iter().map(|r| r.join().unwrap()));
    }
    all
}

#[test]
fn in_10_mps_of_gusty_wind_every_flight_arrives_clear_of_the_buildings() {
    for (seed, v) in campaign(&CALM_ENOUGH) {
        assert_eq!(v["reached"], true, "seed {seed}: {v}");
        assert_eq!(v["collisions"], 0, "seed {seed}: {v}");
        assert_eq!(v["no_headway"], 0, "seed {seed}: {v}");
        // The estimate's wander and noise are no step.
        assert_eq!(v["position_jumps"], 0, "seed {seed}: {v}");
        let clearance = v["true_clearance_m"].as_f64().unwrap_or(f64::NAN);
        assert!(clearance >= BUFFER_M - 2.0, "seed {seed}: {v}");
    }
}

#[test]
fn in_14_mps_a_flight_that_cannot_make_headway_says_so_and_holds() {
    let flights = campaign(&BEYOND);
    for (seed, v) in &flights {
        assert_eq!(v["collisions"], 0, "seed {seed}: {v}");
        assert_eq!(v["position_jumps"], 0, "seed {seed}: {v}");
        if v["reached"] != true {
            assert!(v["no_headway"].as_u64() >= Some(1), "seed {seed}: {v}");
            let stray = v["held_within_m"].as_f64().unwrap_or(f64::NAN);
            assert!(stray <= HOLD_STRAY_M, "seed {seed}: {v}");
        }
    }
    // Straight into the wind: no headway from the start, said within 10 s of engaging.
    let (_, head) = &flights[0];
    let said = head["held_at_s"].as_f64().unwrap_or(f64::NAN);
    let engaged = head["engaged_at_s"].as_f64().unwrap_or(f64::NAN);
    assert!(said - engaged <= 10.0, "{head}");
}

#[test]
fn pushed_beyond_the_margin_while_making_headway_it_says_so() {
    // The demo's city in gusts stronger than the campaign's (5 m/s rms on 9 m/s, lag 0.6 s):
    // the gusts carry the vehicle past half the 15 m buffer while it makes headway, first as
    // it engages (the disturbance estimate starts from zero there), then mid-flight.
    let out = common::skylane(&[
        "demo",
        "--time-scale",
        "50",
        "--json",
        "--wind",
        "0,9",
        "--gust",
        "5",
        "--lag",
        "0.6",
        "--drag",
        "0.3",
        "--seed",
        "1",
    ]);
    let v = summary(&out);
    let journal = String::from_utf8_lossy(&out.stderr);
    println!("gusts 5 m/s on 9, lag 0.6 s: {v}");
    assert_eq!(v["collisions"], 0, "{v}");
    let worst = v["path_error_max_m"].as_f64().unwrap_or(f64::NAN);
    assert!(worst > 0.5 * BUFFER_M, "never beyond the margin: {v}");
    assert!(
        v["off_path"].as_u64() >= Some(2),
        "said once per excursion: {v}"
    );
    assert!(
        journal.contains("the margin cannot be kept") && journal.contains("the air pushes"),
        "{journal}"
    );
}

/// City 1 flown in still air with the SITL's estimate fault `flag` (`--glitch T,N,E`,
/// `--gps-loss T,D`) at `value`: the demo's summary and its journal (stderr).
fn estimate_flight(flag: &str, value: &str) -> (Value, String) {
    let dir = tempfile::tempdir().unwrap();
    let world = city(1);
    let file = dir.path().join("city.yaml");
    std::fs::write(&file, world.to_yaml()).unwrap();
    let point = |p: &Vec3| format!("{},{},{}", p.x, p.y, p.z);
    let from = point(&free_near(&world, 0.0, 0.0, 30.0));
    let to = point(&free_near(&world, 1000.0, 1000.0, 35.0));
    let svg = dir.path().join("flight.svg");
    let out = common::skylane(&[
        "demo",
        "--world",
        file.to_str().unwrap(),
        "--from",
        &from,
        "--to",
        &to,
        "--time-scale",
        "50",
        "--json",
        "--svg",
        svg.to_str().unwrap(),
        flag,
        value,
    ]);
    let v = summary(&out);
    println!("{flag} {value}: {v}");
    (v, String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn a_large_step_of_the_position_estimate_is_said_and_held_clear_of_the_buildings() {
    // Still air; 40 s into the flight the estimate steps 20 m east (a GPS glitch): flying on
    // would carry the true track 20 m off the plan, across the 15 m buffer.
    let (v, journal) = estimate_flight("--glitch", "40,0,20");
    assert_eq!(v["position_jumps"], 1, "{v}");
    assert_eq!(v["reached"], false, "{v}");
    assert_eq!(v["holds_ended"], 0, "{v}");
    assert_eq!(v["collisions"], 0, "{v}");
    assert!(
        journal.contains("until a new goal or the pilot"),
        "{journal}"
    );
    // The demo looks every 20 ms of wall time: a second of simulated time at x50.
    let held_at = v["held_at_s"].as_f64().unwrap_or(f64::NAN);
    assert!((40.0..42.0).contains(&held_at), "{v}");
    // Stopping from cruise (8 m/s) at a_max takes 6.4 m, along the clear path.
    assert!(v["held_within_m"].as_f64().unwrap_or(f64::NAN) < 8.0, "{v}");
    let clearance = v["true_clearance_m"].as_f64().unwrap_or(f64::NAN);
    assert!(clearance >= BUFFER_M - 2.0, "{v}");
}

#[test]
fn after_a_5_m_step_the_flight_holds_then_flies_on_and_arrives() {
    // Within half the buffer: whichever estimate is wrong, 10 m of the 15 m stay.
    let (v, journal) = estimate_flight("--glitch", "40,5,0");
    assert_eq!(v["position_jumps"], 1, "{v}");
    assert_eq!(v["holds_ended"], 1, "{v}");
    assert_eq!(v["reached"], true, "{v}");
    assert_eq!(v["collisions"], 0, "{v}");
    // The step beyond the motion between the two samples: about 5 m north.
    assert!(
        journal.contains("the position estimate stepped 4.9 m (north 4.9")
            || journal.contains("the position estimate stepped 5.0 m (north 5.0"),
        "{journal}"
    );
    // The demo looks every 20 ms of wall time: a second of simulated time at x50.
    let held_at = v["held_at_s"].as_f64().unwrap_or(f64::NAN);
    assert!((40.0..42.0).contains(&held_at), "{v}");
    let clearance = v["true_clearance_m"].as_f64().unwrap_or(f64::NAN);
    assert!(clearance >= BUFFER_M - 2.0 - 5.0, "{v}");
}

#[test]
fn without_gps_the_uncertain_estimate_is_said_and_held_then_flown_on_to_the_goal() {
    // 40 s in, GPS is lost for 20 s: the estimate drifts 0.3 m/s and its reported deviation
    // grows 0.5 m/s, past the 2.5 m that 3 deviations in half the 15 m buffer allow at 45 s.
    // At 60 s it steps back onto GPS (6 m, within half the buffer).
    let (v, journal) = estimate_flight("--gps-loss", "40,20");
    assert_eq!(v["uncertain"], 1, "{v}");
    assert_eq!(v["position_jumps"], 1, "{v}");
    assert_eq!(v["reached"], true, "{v}");
    assert_eq!(v["collisions"], 0, "{v}");
    assert!(
        journal.contains("the position estimate is uncertain"),
        "{journal}"
    );
    let held_at = v["held_at_s"].as_f64().unwrap_or(f64::NAN);
    assert!((44.0..47.0).contains(&held_at), "{v}");
    let clearance = v["true_clearance_m"].as_f64().unwrap_or(f64::NAN);
    assert!(clearance >= BUFFER_M - 2.0 - 6.0, "{v}");
}

/// The default city's demo flight (2.8 km) in a steady 8 m/s wind (drag 0.2/s, no gusts, no
/// noise: the telemetry is the truth) at disturbance-estimate bandwidth `omega`.
fn steady_wind_flight(omega: &'static str) -> Value {
    let dir = tempfile::tempdir().unwrap();
    let svg = dir.path().join("flight.svg");
    let out = common::skylane(&[
        "demo",
        "--time-scale",
        "50",
        "--json",
        "--svg",
        svg.to_str().unwrap(),
        "--wind",
        "8,0",
        "--drag",
        "0.2",
        "--disturbance-bandwidth",
        omega,
    ]);
    let v = summary(&out);
    println!("steady 8 m/s wind, bandwidth {omega}: {v}");
    v
}

#[test]
fn in_a_steady_8_mps_wind_the_estimate_cuts_the_path_error_at_least_threefold() {
    let runs: Vec<_> = ["0", "1.5"]
        .into_iter()
        .map(|omega| std::thread::spawn(move || steady_wind_flight(omega)))
        .collect();
    let [without, with] = runs
        .into_iter()
        .map(|r| r.join().unwrap())
        .collect::<Vec<_>>()
        .try_into()
        .unwrap();
    for v in [&without, &with] {
        assert_eq!(v["reached"], true, "{v}");
        assert_eq!(v["collisions"], 0, "{v}");
    }
    let mean = |v: &Value| v["path_error_mean_m"].as_f64().unwrap_or(f64::NAN);
    println!(
        "mean path error: {:.3} m without the estimate, {:.3} m with it",
        mean(&without),
        mean(&with)
    );
    assert!(mean(&with) * 3.0 <= mean(&without), "{without}\n{with}");
}
