//! Validation: every refusal names its key (and the file); what a valid config resolves to.

use super::*;
use crate::config::{Direction, GuidanceKind, LinkAddr};
use crate::vehicle::ProfileKind;

fn err(text: &str) -> String {
    Config::from_yaml(text, "c.yaml").unwrap_err().to_string()
}

#[test]
fn errors_name_the_file_and_key() {
    let e = err("mpc:\n  dt: 5\n");
    assert!(
        e.contains("c.yaml") && e.contains("mpc.dt is 5; allowed 0.01..=0.5"),
        "{e}"
    );
    let e = err("mpc:\n  dtt: 0.1\n");
    assert!(e.contains("unknown field `dtt`"), "{e}");
    let e = err("vehicle:\n  profile: fixed-wing\n  cruise: 50\n");
    assert!(e.contains("vehicle.cruise"), "{e}");
    let e = err("planner:\n  network:\n    mu: -1\n");
    assert!(e.contains("planner.network.mu"), "{e}");
    let e = err("control:\n  rate_hz: 0\n");
    assert!(e.contains("control.rate_hz is 0; allowed 1..=100"), "{e}");
}

#[test]
fn the_error_carries_the_key_apart_from_the_problem() {
    let mut raw = RawConfig::default();
    raw.mpc.dt = 5.0;
    let e = raw.validate().unwrap_err();
    assert_eq!(e.key, "mpc.dt");
    assert_eq!(e.problem, "is 5; allowed 0.01..=0.5");
    match e.in_file("f.yaml") {
        ConfigError::Invalid { path, key, .. } => {
            assert_eq!((path, key), ("f.yaml".into(), "mpc.dt".into()))
        }
        other => panic!("{other}"),
    }
}

#[test]
fn a_goto_config_resolves_its_links_profile_and_goal() {
    let c = Config::from_yaml(
        "vehicle:\n  profile: fixed-wing\n  cruise: 25\nmission:\n  goal: [1, 2, 3]\n\
         mavlink:\n  links: ['udpin:0.0.0.0:14540', 'udpout:[::1]:14550']\n",
        "c.yaml",
    )
    .unwrap();
    let mut want = Profile::fixed_wing();
    want.cruise = 25.0;
    assert_eq!(c.profile(), want);
    assert_eq!(c.profile(), c.vehicle.resolve());
    assert_eq!(
        c.mission(),
        &Mission::Goto {
            goal: Some(Vec3::new(1.0, 2.0, 3.0))
        }
    );
    assert_eq!(c.mission().kind(), MissionKind::Goto);
    let l = c.links();
    assert_eq!(l.len(), 2);
    assert!(matches!(
        l[0],
        LinkAddr::Net {
            direction: Direction::Inbound,
            port: 14540,
            ..
        }
    ));
    assert!(matches!(
        &l[1],
        LinkAddr::Net { direction: Direction::Outbound, host, .. } if host == "::1"
    ));
    let text: Vec<String> = l.iter().map(ToString::to_string).collect();
    assert_eq!(text, c.mavlink.links, "each link prints back as written");
}

#[test]
fn an_unresolvable_link_host_validates_offline() {
    let c = Config::from_yaml(
        "mavlink:\n  links: ['udpout:no-such-host.invalid:14550']\n",
        "c.yaml",
    )
    .unwrap();
    assert_eq!(
        c.links()[0].host_port(),
        Some(("no-such-host.invalid", 14550))
    );
}

#[test]
fn rejects_bad_links_with_the_key() {
    for (text, want) in [
        ("mavlink:\n  links: []\n", "mavlink.links is empty"),
        (
            "mavlink:\n  links: ['udpin:0.0.0.0:14540', 'tcp:1.2.3.4:5']\n",
            "mavlink.links[1] is 'tcp:1.2.3.4:5': link kind 'tcp' is not supported",
        ),
        (
            "mavlink:\n  links: ['udpout:127.0.0.1:70000']\n",
            "mavlink.links[0] is 'udpout:127.0.0.1:70000': port '70000' is not a number in \
             0..=65535",
        ),
        (
            "mavlink:\n  links: ['udpout::14550']\n",
            "mavlink.links[0] is 'udpout::14550': the host is empty",
        ),
        (
            "mavlink:\n  links: ['serial:/dev/ttyTHS1:12345']\n",
            "mavlink.links[0] is 'serial:/dev/ttyTHS1:12345': baud 12345 is not a standard rate",
        ),
        (
            "mavlink:\n  links: ['serial::921600']\n",
            "mavlink.links[0] is 'serial::921600': the device path is empty",
        ),
    ] {
        let e = err(text);
        assert!(e.contains(want) && e.contains("c.yaml"), "{text}: {e}");
    }
}

fn surveil(text: &str) -> Result<Config, String> {
    Config::from_yaml(&format!("mission:\n  kind: surveil\n{text}"), "s.yaml")
        .map_err(|e| e.to_string())
}

#[test]
fn goto_stays_the_default_and_ignores_an_empty_fleet() {
    let c = RawConfig::default().validate().unwrap();
    assert_eq!(c.mission.kind, MissionKind::Goto);
    assert_eq!(c.mission(), &Mission::Goto { goal: None });
    assert_eq!(c.profile(), Profile::multicopter());
    assert!(c.surveil.fleet.is_empty());
    assert_eq!(c.surveil.altitude, 100.0);
    assert_eq!(c.surveil.target_velocity, [0.0, 0.0]);
    assert_eq!(c.surveil.guidance, GuidanceKind::Optimizer);
}

#[test]
fn surveil_reads_fleet_target_velocity_altitude_and_guidance() {
    let c = surveil(
        "surveil:\n  fleet: [11, 12]\n  target: [100, -50]\n  target_velocity: [2, 1]\n  \
         altitude: 120\n  guidance: orbit\n  horizon_s: 16\n",
    )
    .unwrap();
    assert_eq!(c.mission.kind, MissionKind::Surveil);
    assert_eq!(
        c.mission(),
        &Mission::Surveil {
            fleet: vec![11, 12],
            target: Some([100.0, -50.0]),
            target_velocity: [2.0, 1.0],
            altitude: 120.0,
            guidance: GuidanceKind::Orbit,
            horizon_s: 16.0,
        }
    );
    assert_eq!(c.surveil.fleet, vec![11, 12]);
    assert_eq!(
        Config::from_yaml(&c.to_yaml(), "again").unwrap(),
        c,
        "round trip"
    );
}

#[test]
fn a_surveil_mission_flies_the_surveillance_airframe() {
    let c = surveil("surveil:\n  fleet: [1]\n").unwrap();
    let p = c.profile();
    assert_eq!(p, crate::surveil::airframe_profile(&FwLimits::default()));
    assert_eq!(
        (p.kind, p.v_min, p.v_max),
        (ProfileKind::FixedWing, 18.0, 27.0)
    );
    assert_ne!(p, c.vehicle.resolve(), "not the (default) vehicle section");
    // The documented default section, written out, is still the default: accepted.
    assert!(surveil("vehicle:\n  profile: multicopter\nsurveil:\n  fleet: [1]\n").is_ok());
}

#[test]
fn a_surveil_mission_refuses_any_vehicle_key() {
    for (text, key) in [
        ("vehicle:\n  profile: fixed-wing\n", "vehicle.profile"),
        ("vehicle:\n  v_max: 12\n", "vehicle.v_max"),
        ("vehicle:\n  v_min: 0\n", "vehicle.v_min"),
        ("vehicle:\n  a_max: 3\n", "vehicle.a_max"),
        ("vehicle:\n  cruise: 20\n", "vehicle.cruise"),
    ] {
        let e = surveil(&format!("{text}surveil:\n  fleet: [1]\n")).unwrap_err();
        let want = format!(
            "{key} is set, but a surveil mission flies the surveillance airframe \
             (18-27 m/s, bank <= 30°, |u_a| <= 1.5 m/s²); remove the vehicle section"
        );
        assert!(e.contains(&want) && e.contains("s.yaml"), "{text}: {e}");
    }
    // The same config as a goto mission is fine.
    assert!(Config::from_yaml("vehicle:\n  profile: fixed-wing\n", "g.yaml").is_ok());
}

#[test]
fn rejects_bad_surveil_values_with_the_key() {
    for (text, want) in [
        ("", "surveil.fleet is empty"),
        ("surveil:\n  fleet: []\n", "surveil.fleet is empty"),
        (
            "surveil:\n  fleet: [1,2,3,4,5,6,7,8,9]\n",
            "surveil.fleet has 9 vehicles; allowed 1..=8",
        ),
        ("surveil:\n  fleet: [1, 0]\n", "surveil.fleet[1] is 0"),
        (
            "surveil:\n  fleet: [3, 4, 3]\n",
            "surveil.fleet[2] repeats system id 3",
        ),
        ("surveil:\n  fleet: [256]\n", "surveil.fleet"),
        (
            "surveil:\n  fleet: [1]\n  target: [.nan, 0]\n",
            "surveil.target",
        ),
        (
            "surveil:\n  fleet: [1]\n  target: [2e6, 0]\n",
            "surveil.target",
        ),
        (
            "surveil:\n  fleet: [1]\n  target: [1, 2, 3]\n",
            "surveil.target",
        ),
        (
            "surveil:\n  fleet: [1]\n  target_velocity: [30, 0]\n",
            "surveil.target_velocity",
        ),
        (
            "surveil:\n  fleet: [1]\n  altitude: 5\n",
            "surveil.altitude is 5",
        ),
        (
            "surveil:\n  fleet: [1]\n  altitude: 5\n  guidance: orbit\n",
            "surveil.altitude is 5; allowed",
        ),
        (
            "surveil:\n  fleet: [1]\n  altitude: 150\n",
            "trained for 100 m",
        ),
        (
            "surveil:\n  fleet: [1]\n  horizon_s: .inf\n",
            "surveil.horizon_s",
        ),
        (
            "surveil:\n  fleet: [1]\n  guidance: magic\n",
            "unknown variant `magic`",
        ),
        (
            "surveil:\n  fleet: [1]\n  speed: 3\n",
            "unknown field `speed`",
        ),
        (
            "  goal: [1, 2, 3]\nsurveil:\n  fleet: [1]\n",
            "mission.goal is for",
        ),
    ] {
        let e = surveil(text).unwrap_err();
        assert!(e.contains(want) && e.contains("s.yaml"), "{text:?}: {e}");
    }
    let e = Config::from_yaml("mission:\n  kind: patrol\n", "k.yaml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("unknown variant `patrol`"), "{e}");
    // A fleet in the file does not bother a goto mission, but it is still checked.
    assert!(Config::from_yaml("surveil:\n  fleet: [1, 2]\n", "g.yaml").is_ok());
    assert!(Config::from_yaml("surveil:\n  fleet: [1, 1]\n", "g.yaml").is_err());
}

#[test]
fn the_surveil_example_is_valid() {
    let c = Config::from_yaml(
        include_str!("../../../config/surveil.yaml"),
        "config/surveil.yaml",
    )
    .unwrap();
    assert_eq!(c.mission.kind, MissionKind::Surveil);
    assert_eq!(c.surveil.fleet, vec![1, 2]);
    assert_eq!(c.surveil.target, Some([0.0, 0.0]));
}

#[test]
fn rejects_bad_signing_and_gcs_values_with_the_key() {
    for (text, want) in [
        (
            "mavlink:\n  gcs_systems: [255, 0]\n",
            "mavlink.gcs_systems[1] is 0, the broadcast id",
        ),
        ("mavlink:\n  gcs_systems: [256]\n", "mavlink.gcs_systems"),
        (
            "mavlink:\n  signing: {key_file: ''}\n",
            "mavlink.signing.key_file is empty",
        ),
        (
            "mavlink:\n  signing: {key_file: k, link_id: 300}\n",
            "link_id",
        ),
        (
            "mavlink:\n  signing: {key_file: k, key: x}\n",
            "unknown field `key`",
        ),
        ("mavlink:\n  signing: {}\n", "missing field `key_file`"),
        (
            "mission:\n  goal: [0, 0, -1]\n",
            "mission.goal [0, 0, -1] must be finite",
        ),
    ] {
        let e = err(text);
        assert!(e.contains(want), "{text}: {e}");
    }
}

#[test]
fn check_config_refuses_ids_outside_their_ranges_and_a_link_given_twice() {
    let cases = [
        (
            "mavlink:\n  autopilot_system: 0\n",
            "mavlink.autopilot_system is 0, the broadcast id",
        ),
        (
            "mavlink:\n  autopilot_component: 0\n",
            "mavlink.autopilot_component is 0, the broadcast id",
        ),
        (
            "mavlink:\n  component: 0\n",
            "mavlink.component is 0, the broadcast id",
        ),
        (
            "mavlink:\n  component: 1\n",
            "mavlink.component is 1, an autopilot's component id",
        ),
        (
            "mavlink:\n  links: ['udpin:0.0.0.0:14540', 'udpout:127.0.0.1:14550', 'udpin:0.0.0.0:14540']\n",
            "mavlink.links[2] is 'udpin:0.0.0.0:14540', the same link as mavlink.links[0]",
        ),
    ];
    for (text, want) in cases {
        let e = err(text);
        assert!(e.contains(want), "{text}: {e}");
    }
    assert!(Config::from_yaml("mavlink:\n  component: 190\n", "c.yaml").is_ok());
    // Port 0 is any free port: two such links bind two sockets.
    let two = "mavlink:\n  links: ['udpin:127.0.0.1:0', 'udpin:127.0.0.1:0']\n";
    assert!(Config::from_yaml(two, "c.yaml").is_ok());
}

#[test]
fn check_config_refuses_links_that_can_never_send() {
    for (url, want) in [
        (
            "udpout:127.0.0.1:0",
            "port 0 is no peer's port: udpout sends to one peer",
        ),
        (
            "tcpout:127.0.0.1:0",
            "port 0 is no peer's port: tcpout sends to one peer",
        ),
        (
            "udpout:255.255.255.255:14550",
            "'255.255.255.255' is no peer's address",
        ),
        ("udpout:0.0.0.0:14550", "'0.0.0.0' is no peer's address"),
        ("udpout:[::]:14550", "'::' is no peer's address"),
    ] {
        let e = err(&format!("mavlink:\n  links: ['{url}']\n"));
        assert!(
            e.contains(&format!("mavlink.links[0] is '{url}': {want}")),
            "{url}: {e}"
        );
    }
    assert!(Config::from_yaml("mavlink:\n  links: ['udpin:0.0.0.0:0']\n", "c.yaml").is_ok());
}

#[test]
fn origin_wait_s_defaults_to_10_and_is_refused_outside_0_to_3600() {
    let c = Config::from_yaml("", "c.yaml").unwrap();
    assert_eq!(c.mavlink.origin_wait_s, 10.0);
    let c = Config::from_yaml("mavlink:\n  origin_wait_s: 0\n", "c.yaml").unwrap();
    assert_eq!(c.mavlink.origin_wait_s, 0.0);
    for bad in ["-1", "3601", ".nan", ".inf"] {
        let e = err(&format!("mavlink:\n  origin_wait_s: {bad}\n"));
        assert!(e.contains("mavlink.origin_wait_s is"), "{bad}: {e}");
        assert!(e.contains("0 to 3600"), "{e}");
    }
}
