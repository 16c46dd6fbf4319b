//! The tests of `telemetry.rs` (beside it, for its length).

use super::*;
use mavlink::dialects::ardupilotmega::{MavAutopilot, MavType};
use skylane_model::px4;

const AUTO: AutopilotChoice = AutopilotChoice::Auto;

#[test]
fn the_journal_hears_the_first_heartbeat_mode_changes_and_arming() {
    let hb = |armed, custom_mode| Report::Heartbeat {
        armed,
        custom_mode,
        mav_type: MavType::MAV_TYPE_QUADROTOR,
        autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
    };
    let mut t = Telemetry {
        sysid: 1,
        ..Telemetry::default()
    };
    let first = t.news(&hb(false, px4::HOLD), AUTO).unwrap();
    assert!(
        first.contains("autopilot heard: system 1") && first.contains("PX4"),
        "{first}"
    );
    t.apply(&hb(false, px4::HOLD), 1.0);
    assert_eq!(t.news(&hb(false, px4::HOLD), AUTO), None, "nothing new");
    assert_eq!(
        t.news(&hb(true, px4::HOLD), AUTO).unwrap(),
        "system 1 armed"
    );
    t.apply(&hb(true, px4::OFFBOARD), 2.0);
    let left = t.news(&hb(true, px4::HOLD), AUTO).unwrap();
    assert!(
        left.contains("OFFBOARD -> HOLD") && left.contains("override"),
        "{left}"
    );
}

#[test]
fn ardupilot_modes_are_named_from_its_own_table() {
    let hb = |custom_mode, autopilot| Report::Heartbeat {
        armed: false,
        custom_mode,
        mav_type: MavType::MAV_TYPE_QUADROTOR,
        autopilot,
    };
    let ap = MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA;
    let mut t = Telemetry::default();
    let first = t.news(&hb(5, ap), AUTO).unwrap();
    assert!(first.contains("ArduCopter; mode LOITER"), "{first}");
    t.apply(&hb(4, ap), 1.0);
    let rtl = t.news(&hb(6, ap), AUTO).unwrap();
    assert!(
        rtl.contains("GUIDED -> RTL") && rtl.contains("override"),
        "{rtl}"
    );
    let generic = MavAutopilot::MAV_AUTOPILOT_GENERIC;
    let unknown = Telemetry::default().news(&hb(0, generic), AUTO).unwrap();
    assert!(
        unknown.contains("will not engage: autopilot 0"),
        "{unknown}"
    );
    let forced = Telemetry::default().news(&hb(4, generic), AutopilotChoice::Ardupilot);
    assert!(forced.unwrap().contains("ArduCopter; mode GUIDED"));
}

/// Issue 25, item 8: EXTENDED_SYS_STATE's `vtol_state` was not read, so the core could
/// not tell a VTOL in forward flight from one hovering.
#[test]
fn extended_sys_state_vtol_state_is_read_and_goes_stale() {
    use mavlink::dialects::ardupilotmega::{MavLandedState, MavVtolState};
    let mut t = Telemetry {
        sysid: 1,
        ..Telemetry::default()
    };
    let state = |vtol| Report::Extended {
        vtol,
        landed: MavLandedState::MAV_LANDED_STATE_IN_AIR,
    };
    let fw = state(MavVtolState::MAV_VTOL_STATE_FW);
    let mc = state(MavVtolState::MAV_VTOL_STATE_MC);
    let undefined = state(MavVtolState::MAV_VTOL_STATE_UNDEFINED);
    assert_eq!(t.news(&undefined, AUTO), None, "not a VTOL: nothing to say");
    assert_eq!(t.news(&mc, AUTO).unwrap(), "system 1: VTOL state MC");
    t.apply(&mc, 1.0);
    assert_eq!(t.observation(1.5).vtol_state, Some(VtolState::Multicopter));
    assert_eq!(t.news(&mc, AUTO), None);
    assert_eq!(t.news(&fw, AUTO).unwrap(), "system 1: VTOL state MC -> FW");
    t.apply(&fw, 2.0);
    assert_eq!(t.observation(2.0).vtol_state, Some(VtolState::FixedWing));
    // PX4 sends it at 1 Hz: one older than 3 s is not known any more.
    assert_eq!(
        t.observation(2.0 + VTOL_STATE_MAX_AGE_S + 0.1).vtol_state,
        None
    );
    t.apply(&undefined, 3.0);
    assert_eq!(t.observation(3.0).vtol_state, None);
}

/// The autopilot's land detector (`landed_state`): on the ground or not while fresh,
/// TAKEOFF and LANDING in the air, UNDEFINED as nothing said.
#[test]
fn extended_sys_state_landed_state_is_read_and_goes_stale() {
    use mavlink::dialects::ardupilotmega::{MavLandedState as L, MavVtolState};
    let mut t = Telemetry::new(1, None);
    let landed = |landed| Report::Extended {
        vtol: MavVtolState::MAV_VTOL_STATE_UNDEFINED,
        landed,
    };
    assert_eq!(t.observation(0.0).on_ground, None, "never heard");
    t.apply(&landed(L::MAV_LANDED_STATE_ON_GROUND), 1.0);
    assert_eq!(t.observation(1.0).on_ground, Some(true));
    assert_eq!(
        t.observation(1.0 + LANDED_STATE_MAX_AGE_S + 0.1).on_ground,
        None,
        "stale"
    );
    for (i, s) in [
        L::MAV_LANDED_STATE_TAKEOFF,
        L::MAV_LANDED_STATE_IN_AIR,
        L::MAV_LANDED_STATE_LANDING,
    ]
    .into_iter()
    .enumerate()
    {
        let at = 2.0 + i as f64;
        t.apply(&landed(s), at);
        assert_eq!(t.observation(at).on_ground, Some(false), "{s:?}");
    }
    t.apply(&landed(L::MAV_LANDED_STATE_UNDEFINED), 6.0);
    assert_eq!(t.observation(6.0).on_ground, None);
}

/// Issue 25, item 9: `mavlink.autopilot: ardupilot` forced the stack (modes, commands) but the
/// local frame was still projected as PX4's until a heartbeat said ArduPilot, and never when
/// the heartbeat said something else.
#[test]
fn a_forced_stack_brings_its_projection() {
    let hb = |autopilot| Report::Heartbeat {
        armed: false,
        custom_mode: 4,
        mav_type: MavType::MAV_TYPE_QUADROTOR,
        autopilot,
    };
    let generic = hb(MavAutopilot::MAV_AUTOPILOT_GENERIC);
    let ardupilot = hb(MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA);
    let mut t = Telemetry::new(1, None).forced(AutopilotChoice::Ardupilot);
    assert_eq!(t.plane(), Plane::ArduPilot, "before any heartbeat");
    t.apply(&generic, 1.0);
    assert_eq!(t.plane(), Plane::ArduPilot);
    let mut px4 = Telemetry::new(1, None).forced(AutopilotChoice::Px4);
    px4.apply(&ardupilot, 1.0);
    assert_eq!(px4.plane(), Plane::Px4);
    let fleet = FleetTelemetry::new(&[2, 3], None).forced(AutopilotChoice::Ardupilot);
    assert!(
        fleet
            .vehicles()
            .iter()
            .all(|v| v.plane() == Plane::ArduPilot)
    );
    // Auto follows the heartbeat.
    let mut auto = Telemetry::new(1, None);
    assert_eq!(auto.plane(), Plane::Px4);
    auto.apply(&ardupilot, 1.0);
    assert_eq!(auto.plane(), Plane::ArduPilot);
}

#[test]
fn fleet_slots_follow_the_fleet_order() {
    let mut f = FleetTelemetry::new(&[7, 3], None);
    assert_eq!(f.vehicles().len(), 2);
    assert_eq!(
        (f.index_of(3), f.index_of(7), f.index_of(1)),
        (Some(1), Some(0), None)
    );
    f.get_mut(1).unwrap().armed = true;
    assert!(f.vehicles()[1].armed && !f.vehicles()[0].armed);
    assert!(f.get_mut(2).is_none());
}

#[test]
fn a_global_fix_anchors_the_local_frame_on_the_earth() {
    let mut t = Telemetry::default();
    let global = Report::Global {
        lat: 47.0,
        lon: 8.0,
        alt: 500.0,
    };
    t.apply(&global, 0.0);
    assert!(t.global.is_none(), "no local position to pair it with yet");
    let here = State {
        pos: Vec3::new(10.0, 20.0, 30.0),
        vel: Vec3::zeros(),
    };
    t.apply(&Report::Position(here), 0.1);
    t.apply(&global, 0.1);
    let a = t.global.unwrap();
    let (lat, lon, alt) = a
        .to_global(&Vec3::new(10.0 + 1000.0, 20.0 + 1000.0, 40.0))
        .unwrap();
    // 1 km north is 1/111.19 of a degree; east, divided by cos 47°.
    assert!((lat - 47.0 - 1000.0 / 111_194.9).abs() < 1e-6, "{lat}");
    let east = 1000.0 / (111_194.9 * 47.0_f64.to_radians().cos());
    assert!((lon - 8.0 - east).abs() < 1e-6, "{lon}");
    assert!((alt - 510.0).abs() < 1e-9);
    assert_eq!(a.to_global(&Vec3::new(f64::NAN, 0.0, 0.0)), None);
    let east_edge = GlobalAnchor { lon: 179.9999, ..a };
    let (_, lon, _) = east_edge.to_global(&Vec3::new(10.0, 1000.0, 0.0)).unwrap();
    assert!(lon < -179.98, "wraps: {lon}");
}
