//! The binary's argument tests (beside `main.rs`, kept apart for its length).

use super::*;

fn parse(args: &[&str]) -> anyhow::Result<SitlConfig> {
    let mut all = vec!["skylane-sitl"];
    all.extend_from_slice(args);
    config(Args::try_parse_from(all)?)
}

#[test]
fn the_double_integrator_stays_the_default() {
    let c = parse(&[]).unwrap();
    assert_eq!(c.model, VehicleModel::DoubleIntegrator);
    assert_eq!(c.profile, Profile::multicopter());
    assert_eq!(c.starts, vec![Vec3::zeros()]);
    assert_eq!(c.first_sysid, 1);
    assert!(parse(&["--heading", "90"]).is_err());
    assert!(parse(&["--model", "glider"]).is_err());
}

#[test]
fn profile_args_are_spelled_like_the_model() {
    let names: Vec<String> = ProfileArg::value_variants()
        .iter()
        .filter_map(|p| p.to_possible_value().map(|v| v.get_name().to_owned()))
        .collect();
    let model: Vec<&str> = ProfileKind::ALL.iter().map(|k| k.name()).collect();
    assert_eq!(names, model);
    let c = parse(&["--profile", "fixed-wing"]).unwrap();
    assert_eq!(c.profile, Profile::fixed_wing());
    assert!(parse(&["--profile", "glider"]).is_err());
}

#[test]
fn start_and_home_are_comma_separated_numbers() {
    let c = parse(&["--start", "-5, 2,10", "--origin", "-33.9,151.2,3"]).unwrap();
    assert_eq!(c.starts, vec![Vec3::new(-5.0, 2.0, 10.0)]);
    assert_eq!((c.home.lat, c.home.lon, c.home.alt), (-33.9, 151.2, 3.0));
    let err = |args: &[&str]| parse(args).unwrap_err().to_string();
    assert!(err(&["--start", "1,2"]).contains("not X,Y,Z"));
    assert!(err(&["--start", "1,2,nan"]).contains("finite"));
    assert!(err(&["--origin", "47,8"]).contains("not LAT,LON,ALT"));
    assert!(err(&["--ekf-origin", "47,x,0"]).contains("'x'"));
    let c = parse(&["--home", "1,2,3", "--ekf-origin", "1.001,2,5"]).unwrap();
    assert_eq!((c.home.lat, c.ekf_origin.map(|o| o.alt)), (1.0, Some(5.0)));
}

#[test]
fn values_are_checked_by_the_library_with_the_field_named() {
    let err = |args: &[&str]| parse(args).unwrap_err().to_string();
    assert_eq!(
        err(&["--time-scale", "0"]),
        "--time-scale 0 must be in 1..=50"
    );
    assert!(err(&["--duration", "0"]).starts_with("--duration 0 "));
    assert!(err(&["--duration=-3"]).starts_with("--duration -3 "));
    assert!(err(&["--duration", "-3"]).starts_with("--duration -3 "));
    assert!(err(&["--loss", "2"]).starts_with("--loss 2 "));
    assert!(err(&["--latency-ms", "20000"]).starts_with("--latency-ms 20 s"));
    assert!(err(&["--start", "0,0,-1"]).starts_with("--start (vehicle 1) "));
    assert!(err(&["--origin", "95,8,0"]).starts_with("--origin 95 "));
    assert!(err(&["--ekf-origin", "47,200,0"]).starts_with("--ekf-origin 200 "));
    assert!(err(&["--ekf-origin-after", "-1"]).starts_with("--ekf-origin-after -1 "));
    assert!(parse(&["--duration", "0.5", "--time-scale", "50"]).is_ok());
    assert!(err(&["--time-scale", "1000"]).starts_with("--time-scale 1000 "));
    assert!(parse(&["--vehicles", "2", "--start", "0,0,0", "--start", "1,0,0"]).is_ok());
    assert!(
        err(&["--vehicles", "3", "--start", "0,0,0", "--start", "1,0,0"])
            .contains("--start given 2 times")
    );
}

#[test]
fn sysid_names_the_first_vehicle() {
    let c = parse(&["--sysid", "11", "--vehicles", "3"]).unwrap();
    assert_eq!(c.first_sysid, 11);
    let ids: Vec<u8> = skylane_sitl::core::Core::new(&c)
        .vehicles()
        .iter()
        .map(|v| v.sysid)
        .collect();
    assert_eq!(ids, vec![11, 12, 13]);
    assert!(parse(&["--sysid", "255"]).is_ok());
    assert!(parse(&["--sysid", "254", "--vehicles", "3"]).is_err());
    assert!(parse(&["--sysid", "0"]).is_err());
}

#[test]
fn fixed_wing_options() {
    let c = parse(&["--model", "fixed-wing"]).unwrap();
    assert_eq!(c.model, VehicleModel::FixedWing(FwStart::default()));
    assert_eq!(c.starts, vec![Vec3::new(0.0, 0.0, FIXED_WING_DEFAULT_Z)]);
    let c = parse(&[
        "--model",
        "fixed-wing",
        "--heading",
        "-90",
        "--speed",
        "25",
        "--vehicles",
        "2",
        "--start",
        "5,5,80",
    ])
    .unwrap();
    let VehicleModel::FixedWing(s) = c.model else {
        panic!("{:?}", c.model)
    };
    assert!((s.heading + std::f64::consts::FRAC_PI_2).abs() < 1e-12 && s.speed == 25.0);
    assert_eq!(c.starts.len(), 2);
    for bad in [
        &["--model", "fixed-wing", "--speed", "30"][..],
        &["--model", "fixed-wing", "--speed", "NaN"],
        &["--model", "fixed-wing", "--heading", "inf"],
        &["--model", "fixed-wing", "--start", "0,0,0"],
        &["--model", "fixed-wing", "--profile", "multicopter"],
    ] {
        assert!(parse(bad).is_err(), "{bad:?}");
    }
}

#[test]
fn vtol_is_a_px4_double_integrator_state() {
    let c = parse(&["--vtol", "fw"]).unwrap();
    assert_eq!(c.vtol, Some(MavVtolState::MAV_VTOL_STATE_FW));
    assert!(
        skylane_sitl::core::Core::new(&c).vehicles()[0]
            .vtol
            .is_some()
    );
    let err = |args: &[&str]| parse(args).unwrap_err().to_string();
    assert!(err(&["--vtol", "mc", "--autopilot", "ardupilot"]).starts_with("--vtol "));
    assert!(err(&["--vtol", "mc", "--model", "fixed-wing"]).starts_with("--vtol "));
    assert!(parse(&["--vtol", "hover"]).is_err());
}

/// Issue 25, item 9: `--param` values outside the firmware's ranges, and `--origin` /
/// `--ekf-origin` altitudes off the Earth, are refused naming the flag.
#[test]
fn origin_altitudes_and_params_outside_the_firmware_ranges_are_refused_naming_the_flag() {
    let err = |args: &[&str]| parse(args).unwrap_err().to_string();
    assert!(err(&["--origin", "47,8,1e9"]).starts_with("--origin 1e9 "));
    assert!(err(&["--ekf-origin", "47,8,-20000"]).starts_with("--ekf-origin -20000 "));
    let e = err(&["--param", "GF_MAX_VER_DIST=-5"]);
    assert!(
        e.starts_with("--param GF_MAX_VER_DIST = -5 is outside 0..=10000"),
        "{e}"
    );
    let e = err(&["--autopilot", "ardupilot", "--param", "FENCE_RADIUS=1"]);
    assert!(
        e.starts_with("--param FENCE_RADIUS = 1 is outside 30..=10000"),
        "{e}"
    );
    assert!(parse(&["--autopilot", "ardupilot", "--param", "FENCE_RADIUS=30"]).is_ok());
}

/// A file in the temporary directory with `text`, unique to this test process.
fn temp_file(name: &str, text: &str) -> PathBuf {
    let path = std::env::temp_dir().join(format!("skylane-sitl-{}-{name}", std::process::id()));
    std::fs::write(&path, text).unwrap();
    path
}

const PLAN: &str = r#"{"fileType":"Plan","groundStation":"QGroundControl","version":1,
  "geoFence":{"circles":[],"polygons":[],"version":2},"rallyPoints":{"points":[],"version":2},
  "mission":{"version":2,"firmwareType":12,"vehicleType":2,"plannedHomePosition":[47.397742,8.545594,488],
    "items":[
      {"type":"SimpleItem","command":22,"frame":3,"autoContinue":true,"doJumpId":1,"params":[0,0,0,null,47.397742,8.545594,15]},
      {"type":"SimpleItem","command":16,"frame":3,"autoContinue":true,"doJumpId":2,"params":[0,0,0,null,47.3982,8.5456,20]},
      {"type":"SimpleItem","command":20,"frame":2,"autoContinue":true,"doJumpId":3,"params":[0,0,0,0,0,0,0]}
    ]}}"#;

#[test]
fn mission_loads_a_plan_file_at_the_start_with_ardupilots_home_as_item_0() {
    let path = temp_file("start.plan", PLAN);
    let p = path.to_str().unwrap();
    let c = parse(&["--mission", p]).unwrap();
    assert_eq!(
        c.mission.iter().map(|it| it.command).collect::<Vec<_>>(),
        [22, 16, 20]
    );
    assert_eq!(c.start_plan().items().len(), 3, "PX4 takes it");
    let c = parse(&["--mission", p, "--autopilot", "ardupilot"]).unwrap();
    assert_eq!(
        c.mission.iter().map(|it| it.command).collect::<Vec<_>>(),
        [16, 22, 16, 20],
        "the planned home first"
    );
    let wpl = temp_file(
        "start.waypoints",
        "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.397742\t8.545594\t488\t1\n1\t0\t3\t22\t0\t0\t0\t0\t47.397742\t8.545594\t15\t1\n",
    );
    let c = parse(&["--mission", wpl.to_str().unwrap()]).unwrap();
    assert_eq!(c.mission.len(), 1);
    let _ = std::fs::remove_file(path);
    let _ = std::fs::remove_file(wpl);
}

#[test]
fn a_mission_file_the_stack_would_refuse_is_refused_naming_the_flag_and_the_item() {
    // RTL with a position frame: PX4's parse_mavlink_mission_item has no case for it.
    let path = temp_file(
        "bad.plan",
        &PLAN.replace(r#""command":20,"frame":2"#, r#""command":20,"frame":3"#),
    );
    let err = parse(&["--mission", path.to_str().unwrap()])
        .unwrap_err()
        .to_string();
    assert!(err.contains("--mission") && err.contains("item 2"), "{err}");
    let missing = parse(&["--mission", "/nonexistent/none.plan"])
        .unwrap_err()
        .to_string();
    assert!(missing.contains("none.plan"), "{missing}");
    let _ = std::fs::remove_file(path);
}

#[test]
fn the_weather_flags_fill_the_air_in_the_local_frame() {
    let c = parse(&[]).unwrap();
    assert!(c.air.is_still());
    let c = parse(&[
        "--wind",
        "10,-2,1",
        "--gust",
        "3",
        "--drag",
        "0.2",
        "--lag",
        "0.3",
        "--position-noise",
        "0.5",
        "--glitch",
        "60,5,0",
    ])
    .unwrap();
    // NED in, z up kept: a wind 1 m/s down is -1 up.
    assert_eq!(c.air.wind, Vec3::new(10.0, -2.0, -1.0));
    assert_eq!((c.air.gust_rms, c.air.gust_tau_s), (3.0, 3.0));
    assert_eq!(
        (c.air.drag, c.air.lag_s, c.air.position_noise_m),
        (0.2, 0.3, 0.5)
    );
    let g = c.air.glitch.unwrap();
    assert_eq!((g.at_s, g.north, g.east), (60.0, 5.0, 0.0));
    let c = parse(&["--wind", "0,-8", "--gust", "2,10"]).unwrap();
    assert_eq!(c.air.wind, Vec3::new(0.0, -8.0, 0.0));
    assert_eq!(c.air.gust_tau_s, 10.0);
}

#[test]
fn bad_weather_values_name_their_flag() {
    let err = |args: &[&str]| parse(args).unwrap_err().to_string();
    assert!(
        err(&["--drag", "-1"]).starts_with("--drag "),
        "{}",
        err(&["--drag", "-1"])
    );
    assert!(err(&["--lag", "20"]).starts_with("--lag "));
    assert!(err(&["--position-noise", "nan"]).starts_with("--position-noise "));
    assert!(err(&["--wind", "200,0"]).starts_with("--wind "));
    assert!(err(&["--gust", "1,-3"]).starts_with("--gust (its TAU) "));
    assert!(err(&["--glitch", "-1,5,0"]).starts_with("--glitch "));
    assert!(err(&["--wind", "1"]).contains("N,E"));
    assert!(err(&["--glitch", "1,2"]).contains("T,N,E"));
    // A fixed-wing holds its airspeed: drag is refused, never ignored.
    let fw = err(&["--model", "fixed-wing", "--drag", "0.2"]);
    assert!(
        fw.starts_with("--drag ") && fw.contains("holds its airspeed"),
        "{fw}"
    );
}
