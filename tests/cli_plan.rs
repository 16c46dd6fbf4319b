//! `skylane plan` from the outside: JSON output on good input, one clear error line and a
//! non-zero exit on every kind of bad input.
// clippy.toml lets #[test] fns unwrap but not their helpers (rust-clippy#11119).
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "test code")]

mod common;

use common::skylane;

fn plan_json(world: &str, from: &str, to: &str, extra: &[&str]) -> serde_json::Value {
    let mut args = vec![
        "plan", "--world", world, "--from", from, "--to", to, "--json",
    ];
    args.extend_from_slice(extra);
    let out = skylane(&args);
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON object")
}

/// Runs a command that must fail; returns its single stderr line (clap's own hint line
/// "For more information, try '--help'." aside).
fn one_error_line(args: &[&str]) -> String {
    let out = skylane(args);
    assert!(!out.status.success(), "{args:?} should fail");
    let full = String::from_utf8_lossy(&out.stderr);
    let err = full
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with("For more information"))
        .collect::<Vec<_>>()
        .join("\n");
    assert_eq!(err.lines().count(), 1, "{args:?}: not one line:\n{full}");
    assert!(!err.contains("panicked"), "{err}");
    err
}

#[test]
fn plan_json_has_the_contract_fields() {
    let v = plan_json("config/worlds/paper.yaml", "0,0,60", "1000,1000,100", &[]);
    for key in [
        "path",
        "length_m",
        "collision_free",
        "vertices",
        "edges",
        "iterations",
        "fallback",
        "plan_time_us",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    let path = v["path"].as_array().unwrap();
    assert_eq!(path.first().unwrap(), &serde_json::json!([0.0, 0.0, 60.0]));
    assert_eq!(
        path.last().unwrap(),
        &serde_json::json!([1000.0, 1000.0, 100.0])
    );
    assert_eq!(v["collision_free"], true);
    assert!(v["iterations"].as_u64().unwrap() > 0);
    assert!(
        path.len() > 2,
        "the paper scenario blocks the straight line"
    );
}

#[test]
fn both_algorithms_and_vertex_modes_run() {
    for alg in ["grossberg", "dijkstra"] {
        for mode in ["sections", "corners"] {
            let v = plan_json(
                "config/worlds/city.yaml",
                "20,20,40",
                "1980,1980,60",
                &["--algorithm", alg, "--vertices", mode],
            );
            assert_eq!(v["collision_free"], true, "{alg}/{mode}");
            assert_eq!(v["vertex_mode"], mode);
        }
    }
}

#[test]
fn no_shortcut_keeps_the_raw_network_path() {
    let raw = plan_json(
        "config/worlds/city.yaml",
        "20,20,40",
        "1980,1980,60",
        &["--no-shortcut"],
    );
    let cut = plan_json("config/worlds/city.yaml", "20,20,40", "1980,1980,60", &[]);
    assert_eq!(raw["path"], raw["raw_path"]);
    assert!(cut["length_m"].as_f64().unwrap() <= raw["length_m"].as_f64().unwrap() + 1e-9);
}

#[test]
fn bad_world_files_get_one_clear_line() {
    let cases = [
        ("malformed.yaml", "malformed.yaml"),
        ("unknown_key.yaml", "unknown field `buildings`"),
        ("nan.yaml", "obstacles[1]"),
        ("inverted.yaml", "zmin 80 is not less than zmax 20"),
        ("negative_buffer.yaml", "buffer"),
        ("below_ground.yaml", "below the ground"),
    ];
    for (file, expect) in cases {
        let path = format!("tests/data/bad/{file}");
        let err = one_error_line(&[
            "plan", "--world", &path, "--from", "0,0,10", "--to", "50,50,10",
        ]);
        assert!(err.starts_with("error: world file"), "{err}");
        assert!(err.contains(expect), "{file}: {err}");
    }
    let err = one_error_line(&[
        "plan",
        "--world",
        "no/such.yaml",
        "--from",
        "0,0,10",
        "--to",
        "5,5,5",
    ]);
    assert!(
        err.contains("cannot read world file 'no/such.yaml'"),
        "{err}"
    );
}

#[test]
fn bad_start_and_goal_get_one_clear_line() {
    let w = "config/worlds/single.yaml";
    let err = one_error_line(&[
        "plan", "--world", w, "--from", "300,0,30", "--to", "600,0,30",
    ]);
    assert!(
        err.contains("start") && err.contains("inside the buffer zone of obstacles[0] (block)"),
        "{err}"
    );
    let err = one_error_line(&["plan", "--world", w, "--from", "0,0,30", "--to", "600,0,-1"]);
    assert!(
        err.contains("goal") && err.contains("below the ground"),
        "{err}"
    );
    let err = one_error_line(&[
        "plan", "--world", w, "--from", "0,0,nan", "--to", "600,0,30",
    ]);
    assert!(err.contains("--from") && err.contains("finite"), "{err}");
    let err = one_error_line(&["plan", "--world", w, "--from", "0,0", "--to", "600,0,30"]);
    assert!(err.contains("X,Y,Z"), "{err}");
}

#[test]
fn an_unreachable_goal_gets_one_clear_line() {
    let err = one_error_line(&[
        "plan",
        "--world",
        "tests/data/sealed.yaml",
        "--from",
        "0,0,10",
        "--to",
        "100,100,10",
    ]);
    assert!(err.contains("no obstacle-free path"), "{err}");
}

#[test]
fn the_documented_config_file_is_valid_and_is_the_default() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/config/skylane.yaml"))
        .unwrap();
    let cfg = skylane::config::Config::from_yaml(&text, "config/skylane.yaml").unwrap();
    assert_eq!(cfg.raw(), &skylane::config::RawConfig::default());
}

/// Every key of the config structs' defaults, as dotted paths (`mpc.solver`).
fn key_paths(v: &serde_yaml::Value, prefix: &str, out: &mut Vec<String>) {
    if let serde_yaml::Value::Mapping(m) = v {
        for (k, v) in m {
            let path = format!("{prefix}{}", k.as_str().unwrap_or("?"));
            key_paths(v, &format!("{path}."), out);
            out.push(path);
        }
    }
}

#[test]
fn the_documented_config_file_names_every_key() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/config/skylane.yaml"))
        .unwrap();
    let doc: serde_yaml::Value = serde_yaml::from_str(&text).unwrap();
    let defaults = serde_yaml::to_value(skylane::config::RawConfig::default()).unwrap();
    let mut keys = Vec::new();
    key_paths(&defaults, "", &mut keys);
    assert!(keys.iter().any(|k| k == "mpc.solver"), "{keys:?}");
    // A key is documented when the file sets it, or (an optional one, e.g. vehicle.v_min)
    // shows it commented out: `# v_min: ...`.
    let missing: Vec<&String> = (keys.iter())
        .filter(|k| {
            let set = k.split('.').try_fold(&doc, |v, part| v.get(part)).is_some();
            let last = k.rsplit('.').next().unwrap_or(k);
            let commented = text.lines().any(|l| {
                let l = l.trim_start();
                l.strip_prefix('#')
                    .is_some_and(|r| r.trim_start().starts_with(&format!("{last}:")))
            });
            !set && !commented
        })
        .collect();
    assert!(missing.is_empty(), "config/skylane.yaml lacks {missing:?}");
}

#[test]
fn simulate_writes_a_trajectory_that_follows_the_double_integrator() {
    let dir = std::env::temp_dir().join(format!("skylane-sim-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let json = dir.join("flight.json");
    let svg = dir.join("flight.svg");
    let out = skylane(&[
        "simulate",
        "--world",
        "config/worlds/paper.yaml",
        "--from",
        "0,0,60",
        "--to",
        "1000,1000,100",
        "--profile",
        "fixed-wing",
        "--json",
        json.to_str().unwrap(),
        "--svg",
        svg.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let traj = v["trajectory"].as_array().unwrap();
    let dt = v["dt"].as_f64().unwrap();
    let vec = |x: &serde_json::Value| -> [f64; 3] {
        [
            x[0].as_f64().unwrap(),
            x[1].as_f64().unwrap(),
            x[2].as_f64().unwrap(),
        ]
    };
    for w in traj.windows(2) {
        let (v0, a0, v1) = (vec(&w[0]["vel"]), vec(&w[0]["acc"]), vec(&w[1]["vel"]));
        for k in 0..3 {
            assert!((v0[k] + a0[k] * dt - v1[k]).abs() < 1e-9);
        }
        let speed = v0.iter().map(|c| c * c).sum::<f64>().sqrt();
        let acc = a0.iter().map(|c| c * c).sum::<f64>().sqrt();
        assert!(speed <= 35.7 + 1e-6 && acc <= 4.9 + 1e-9);
    }
    assert!(v["summary"]["arrival_time_s"].as_f64().is_some());
    assert_eq!(v["summary"]["collision"], false);
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn simulate_rejects_a_bad_config_with_one_line() {
    let dir = std::env::temp_dir().join(format!("skylane-cfg-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("bad.yaml");
    std::fs::write(&cfg, "mpc:\n  dt: 3\n").unwrap();
    let err = one_error_line(&[
        "simulate",
        "--world",
        "config/worlds/paper.yaml",
        "--from",
        "0,0,60",
        "--to",
        "1000,1000,100",
        "--config",
        cfg.to_str().unwrap(),
    ]);
    assert!(err.contains("mpc.dt is 3; allowed 0.01..=0.5"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

/// The paper's city placed on the Earth (Zurich), in a temporary directory.
fn world_with_origin(dir: &std::path::Path) -> String {
    let text = std::fs::read_to_string("config/worlds/paper.yaml").unwrap();
    let path = dir.join("paper_geo.yaml");
    std::fs::write(
        &path,
        format!("{text}\norigin: {{lat: 47.397742, lon: 8.545594, alt: 488.0}}\n"),
    )
    .unwrap();
    path.display().to_string()
}

#[test]
fn plan_out_refuses_a_world_without_an_origin_and_an_unknown_extension() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p.plan").display().to_string();
    let world = "config/worlds/paper.yaml";
    let base = [
        "plan",
        "--world",
        world,
        "--from",
        "0,0,60",
        "--to",
        "1000,1000,100",
    ];
    let err = one_error_line(&[&base[..], &["--out", &out]].concat());
    assert!(
        err.contains("has no `origin` (origin: {lat, lon, alt})"),
        "{err}"
    );
    let gpx = dir.path().join("p.gpx").display().to_string();
    let err = one_error_line(&[&base[..], &["--out", &gpx]].concat());
    assert!(
        err.contains("write one of .plan, .waypoints, .geojson, .kml"),
        "{err}"
    );
    assert!(!std::path::Path::new(&out).exists());
}

#[test]
fn plan_out_writes_the_path_in_the_four_formats() {
    use skylane_model::plan_file;
    let dir = tempfile::tempdir().unwrap();
    let world = world_with_origin(dir.path());
    let out = |ext: &str| dir.path().join(format!("p.{ext}")).display().to_string();
    let path = plan_json(&world, "0,0,60", "1000,1000,100", &["--out", &out("plan")]);
    let n = path["path"].as_array().unwrap().len();
    for ext in ["waypoints", "geojson", "kml"] {
        plan_json(&world, "0,0,60", "1000,1000,100", &["--out", &out(ext)]);
    }
    let qgc = plan_file::read(std::path::Path::new(&out("plan"))).unwrap();
    let wpl = plan_file::read(std::path::Path::new(&out("waypoints"))).unwrap();
    assert_eq!((qgc.items.len(), wpl.items.len()), (n, n));
    for (a, b) in qgc.items.iter().zip(&wpl.items) {
        assert_eq!((a.command, a.frame, b.command, b.frame), (16, 3, 16, 3));
        for k in 4..7 {
            assert!((a.params[k] - b.params[k]).abs() < 1e-6, "{a:?} {b:?}");
        }
    }
    assert_eq!(qgc.home.unwrap().alt, 488.0);
    let geo: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out("geojson")).unwrap()).unwrap();
    let features = geo["features"].as_array().unwrap();
    assert_eq!(features.len(), 1 + 4, "the path and the four buildings");
    assert_eq!(features[0]["geometry"]["type"], "LineString");
    assert_eq!(features[1]["properties"]["height"], 140.0);
    let kml = std::fs::read_to_string(out("kml")).unwrap();
    assert!(kml.contains("<altitudeMode>relativeToGround</altitudeMode>"));
    assert_eq!(kml.matches("<Placemark>").count(), 5);
}

/// A QGroundControl plan across the paper's city whose straight legs cross buildings, with
/// non-navigation items between them and an exclusion circle.
fn crossing_plan(dir: &std::path::Path, extra_item: Option<serde_json::Value>) -> String {
    let (lat0, lon0) = (47.397742_f64, 8.545594_f64);
    let ll = |x: f64, y: f64| {
        let r = 6_371_000.0_f64;
        [
            lat0 + (x / r).to_degrees(),
            lon0 + (y / (r * lat0.to_radians().cos())).to_degrees(),
        ]
    };
    let wp = |cmd: u16, x: f64, y: f64, z: f64| {
        let [la, lo] = ll(x, y);
        serde_json::json!({"type": "SimpleItem", "command": cmd, "frame": 3, "autoContinue": true,
            "params": [0, 0, 0, null, la, lo, z]})
    };
    let other = |cmd: u16, p: [f64; 7]| serde_json::json!({"type": "SimpleItem", "command": cmd, "frame": 2, "autoContinue": true, "params": p});
    let mut items = vec![
        wp(22, 0.0, 0.0, 30.0),
        wp(16, 20.0, 20.0, 60.0),
        other(178, [1.0, 8.0, -1.0, 0.0, 0.0, 0.0, 0.0]),
        wp(16, 1000.0, 1000.0, 100.0),
        other(206, [25.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0]),
        wp(16, 450.0, 0.0, 80.0),
        other(20, [0.0; 7]),
    ];
    items.extend(extra_item);
    let plan = serde_json::json!({"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
        "mission": {"version": 2, "firmwareType": 12, "vehicleType": 2,
            "plannedHomePosition": [lat0, lon0, 488.0], "items": items},
        "geoFence": {"version": 2, "polygons": [],
            "circles": [{"inclusion": false, "circle": {"center": ll(900.0, 300.0), "radius": 40.0}, "version": 1}]},
        "rallyPoints": {"version": 2, "points": []}});
    let path = dir.join("in.plan");
    std::fs::write(&path, plan.to_string()).unwrap();
    path.display().to_string()
}

#[test]
fn plan_mission_plans_every_crossing_leg_and_keeps_the_operators_items_in_order() {
    use skylane_model::plan_file;
    let dir = tempfile::tempdir().unwrap();
    let world = world_with_origin(dir.path());
    let input = crossing_plan(dir.path(), None);
    for ext in ["plan", "waypoints"] {
        let out = dir.path().join(format!("out.{ext}")).display().to_string();
        let o = skylane(&[
            "plan",
            "--world",
            &world,
            "--mission",
            &input,
            "--out",
            &out,
            "--json",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert!(report["added"].as_u64().unwrap() >= 2, "{report}");
        assert!(
            report["min_clearance_m"].as_f64().unwrap() >= 20.0,
            "{report}"
        );
        let inp = plan_file::read(std::path::Path::new(&input)).unwrap();
        let written = plan_file::read(std::path::Path::new(&out)).unwrap();
        // The operator's items, in order, with their numbers; only waypoints were added.
        let mut k = 0;
        for it in &written.items {
            if k < inp.items.len()
                && it.command == inp.items[k].command
                && it.frame == inp.items[k].frame
                && (it.params[4] - inp.items[k].params[4]).abs() < 1e-8
            {
                k += 1;
            } else {
                assert_eq!((it.command, it.frame), (16, 3), "only waypoints are added");
            }
        }
        assert_eq!(k, inp.items.len(), "every operator item kept in order");
    }
}

#[test]
fn plan_mission_refuses_an_item_inside_a_building_or_the_geofence_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let world = world_with_origin(dir.path());
    let out = dir.path().join("out.plan").display().to_string();
    let (lat0, lon0) = (47.397742_f64, 8.545594_f64);
    let at = |x: f64, y: f64, z: f64| {
        let r = 6_371_000.0_f64;
        serde_json::json!({"type": "SimpleItem", "command": 16, "frame": 3, "autoContinue": true,
            "params": [0, 0, 0, null, lat0 + (x / r).to_degrees(),
                lon0 + (y / (r * lat0.to_radians().cos())).to_degrees(), z]})
    };
    for (item, want) in [
        (at(220.0, 200.0, 50.0), "item 8 waypoint"),
        (at(900.0, 300.0, 50.0), "(fence exclusion 1)"),
    ] {
        let input = crossing_plan(dir.path(), Some(item));
        let err = one_error_line(&[
            "plan",
            "--world",
            &world,
            "--mission",
            &input,
            "--out",
            &out,
        ]);
        assert!(err.contains(want), "{err}");
        assert!(err.contains("nothing written"), "{err}");
    }
    assert!(!std::path::Path::new(&out).exists());
}
