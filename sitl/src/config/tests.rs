//! The SITL config rules, one by one.
use super::*;

fn quiet() -> SitlConfig {
    SitlConfig::new(
        Vec::new(),
        vec![Vec3::new(0.0, 0.0, 10.0)],
        Profile::multicopter(),
    )
}

fn field(cfg: &SitlConfig) -> String {
    cfg.validate()
        .map(|()| String::new())
        .unwrap_or_else(|e| e.field)
}

#[test]
fn refuses_a_start_inside_a_building_naming_both() {
    let world = World::from_yaml(
        "buffer: 10\nobstacles:\n  - {name: block, box: [250, -60, 0, 350, 60, 80]}\n",
        "w.yaml",
    )
    .unwrap();
    let cfg = SitlConfig {
        world: Some(world),
        starts: vec![Vec3::new(0.0, 0.0, 10.0), Vec3::new(300.0, 0.0, 30.0)],
        ..quiet()
    };
    let e = cfg.validate().unwrap_err();
    assert_eq!(e.field, "starts[1]");
    assert!(
        e.to_string().contains("is inside obstacles[0] (block)"),
        "{e}"
    );
    // In the buffer but outside the building: the SITL flies it (the daemon plans around).
    let near = SitlConfig {
        starts: vec![Vec3::new(245.0, 0.0, 30.0)],
        ..cfg
    };
    assert_eq!(near.validate(), Ok(()));
}

#[test]
fn the_defaults_are_valid() {
    assert_eq!(quiet().validate(), Ok(()));
    let fw = SitlConfig {
        model: VehicleModel::FixedWing(FwStart::default()),
        ..SitlConfig::new(
            Vec::new(),
            vec![Vec3::new(0.0, 0.0, 50.0)],
            Profile::fixed_wing(),
        )
    };
    assert_eq!(fw.validate(), Ok(()));
}

#[test]
fn time_scale_zero_is_refused_not_a_panic() {
    let cfg = SitlConfig {
        time_scale: 0.0,
        ..quiet()
    };
    let e = cfg.validate().unwrap_err();
    assert_eq!(e.field, "time_scale");
    assert_eq!(e.to_string(), "time_scale 0 must be in 1..=50");
    for ts in [-1.0, f64::NAN, f64::INFINITY, 1000.5] {
        let cfg = SitlConfig {
            time_scale: ts,
            ..quiet()
        };
        assert_eq!(field(&cfg), "time_scale", "{ts}");
    }
    let cfg = SitlConfig {
        time_scale: 50.0,
        ..quiet()
    };
    assert_eq!(cfg.validate(), Ok(()));
}

#[test]
fn duration_must_be_positive_and_finite() {
    for d in [0.0, -5.0, f64::NAN, f64::INFINITY] {
        let cfg = SitlConfig {
            duration: Some(d),
            ..quiet()
        };
        assert_eq!(field(&cfg), "duration", "{d}");
    }
    let cfg = SitlConfig {
        duration: Some(0.5),
        ..quiet()
    };
    assert_eq!(cfg.validate(), Ok(()));
}

#[test]
fn starts_are_checked_one_by_one() {
    let mut cfg = quiet();
    cfg.starts.clear();
    assert_eq!(field(&cfg), "starts");
    for bad in [
        Vec3::new(0.0, 0.0, -1.0),
        Vec3::new(f64::NAN, 0.0, 1.0),
        Vec3::new(2e6, 0.0, 1.0),
    ] {
        cfg.starts = vec![Vec3::zeros(), bad];
        assert_eq!(field(&cfg), "starts[1]", "{bad:?}");
    }
    cfg.starts = vec![Vec3::zeros()];
    assert_eq!(cfg.validate(), Ok(()));
    cfg.model = VehicleModel::FixedWing(FwStart::default());
    let e = cfg.validate().unwrap_err();
    assert!(e.field == "starts[0]" && e.problem.contains("z > 0"), "{e}");
}

#[test]
fn system_ids_must_fit_a_byte_and_not_be_broadcast() {
    let mut cfg = quiet();
    cfg.first_sysid = 0;
    assert_eq!(field(&cfg), "first_sysid");
    cfg.first_sysid = 255;
    assert_eq!(cfg.validate(), Ok(()));
    cfg.first_sysid = 254;
    cfg.starts = (0..3).map(|i| Vec3::new(0.0, f64::from(i), 0.0)).collect();
    let e = cfg.validate().unwrap_err();
    assert_eq!(
        e.to_string(),
        "first_sysid 254 with 3 vehicles would need system ids above 255"
    );
    cfg.first_sysid = 253;
    assert_eq!(cfg.validate(), Ok(()));
}

#[test]
fn faults_are_probabilities_and_a_bounded_latency() {
    for (name, f) in [
        (
            "faults.loss",
            FaultConfig {
                loss: 1.5,
                ..FaultConfig::default()
            },
        ),
        (
            "faults.duplicate",
            FaultConfig {
                duplicate: -0.1,
                ..FaultConfig::default()
            },
        ),
        (
            "faults.reorder",
            FaultConfig {
                reorder: f64::NAN,
                ..FaultConfig::default()
            },
        ),
        (
            "faults.latency",
            FaultConfig {
                latency: -0.001,
                ..FaultConfig::default()
            },
        ),
        (
            "faults.latency",
            FaultConfig {
                latency: f64::INFINITY,
                ..FaultConfig::default()
            },
        ),
        (
            "faults.latency",
            FaultConfig {
                latency: 11.0,
                ..FaultConfig::default()
            },
        ),
    ] {
        let cfg = SitlConfig {
            faults: f,
            ..quiet()
        };
        assert_eq!(field(&cfg), name, "{f:?}");
    }
    let cfg = SitlConfig {
        faults: FaultConfig {
            loss: 1.0,
            latency: 10.0,
            duplicate: 0.0,
            reorder: 0.5,
        },
        ..quiet()
    };
    assert_eq!(cfg.validate(), Ok(()));
}

#[test]
fn profile_fixed_wing_start_and_home_are_checked() {
    let mut cfg = quiet();
    cfg.profile.a_max = f64::NAN;
    let e = cfg.validate().unwrap_err();
    assert!(
        e.field == "profile" && e.problem.contains("vehicle.a_max"),
        "{e}"
    );
    let mut cfg = SitlConfig {
        model: VehicleModel::FixedWing(FwStart {
            heading: 0.0,
            speed: 30.0,
        }),
        ..quiet()
    };
    assert_eq!(field(&cfg), "model.speed");
    cfg.model = VehicleModel::FixedWing(FwStart {
        heading: f64::INFINITY,
        speed: 22.0,
    });
    assert_eq!(field(&cfg), "model.heading");
    let mut cfg = quiet();
    cfg.home.lat = 91.0;
    assert_eq!(field(&cfg), "home.lat");
    cfg.home.lat = 0.0;
    cfg.home.lon = -181.0;
    assert_eq!(field(&cfg), "home.lon");
    cfg.home.lon = 0.0;
    cfg.home.alt = f64::NAN;
    assert_eq!(field(&cfg), "home.alt");
}

#[test]
fn every_message_is_one_lowercase_line_naming_the_field() {
    let mut cfg = quiet();
    cfg.time_scale = -2.0;
    cfg.home.lat = f64::NAN;
    let e = cfg.validate().unwrap_err();
    let text = e.to_string();
    assert!(text.starts_with(&e.field) && !text.contains('\n'), "{text}");
    assert!(
        text.chars().next().is_some_and(|c| c.is_lowercase()),
        "{text}"
    );
}

#[test]
fn refuses_a_fence_cut_short_naming_the_item() {
    let mut fence = crate::fence::file::parse(
        "exclusion_polygons: [[[47.398, 8.546], [47.398, 8.547], [47.3985, 8.5465]]]\n",
    )
    .unwrap();
    fence.pop();
    let cfg = SitlConfig { fence, ..quiet() };
    let e = cfg.validate().unwrap_err();
    assert_eq!(e.field, "fence");
    assert!(
        e.problem
            .starts_with("item 1: polygon from item 0 has 2 of its 3"),
        "{e}"
    );
    assert!(cfg.start_fence().is_empty());
    let ok =
        crate::fence::file::parse("inclusion_circles: [{lat: 47.3977, lon: 8.5456, radius: 9}]");
    let cfg = SitlConfig {
        fence: ok.unwrap(),
        ..quiet()
    };
    assert_eq!(field(&cfg), "");
    assert_ne!(cfg.start_fence().id(), 0);
}
