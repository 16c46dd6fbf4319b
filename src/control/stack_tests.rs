//! The control core per stack: PX4 and ArduPilot planes, the ArduCopter take-off, and no
//! engage command on any stack without a plan (split from `tests.rs` by concern).

use super::tests::{DT, PX4_OFFBOARD, PX4_QUAD, hovering, plan, settings};
use super::*;
use crate::surveil::Reference;

/// An ArduPilot identity of `mav_type`.
fn ardupilot(mav_type: mavlink::dialects::ardupilotmega::MavType) -> Identity {
    Identity {
        autopilot: mavlink::dialects::ardupilotmega::MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
        mav_type,
    }
}

#[test]
fn a_px4_plane_gets_position_and_velocity_an_arduplane_a_carrot_only_in_guided() {
    use mavlink::dialects::ardupilotmega::MavType;
    let fw = ControlSettings::goto(Profile::fixed_wing(), MpcConfig::default(), 0.5, false);
    let mut c = VehicleControl::new(fw).unwrap();
    let r = north_at_22_m_s(60);
    let state = State {
        pos: Vec3::new(0.0, 0.0, 100.0),
        vel: Vec3::new(22.0, 0.0, 0.0),
    };
    let px4_plane = Identity {
        mav_type: MavType::MAV_TYPE_FIXED_WING,
        ..PX4_QUAD
    };
    let obs = |identity, custom_mode, at| Observation {
        state,
        at: Some(at),
        armed: true,
        custom_mode,
        identity: Some(identity),
        position_rate_hz: Some(50.0),
        ..Observation::default()
    };
    let t = c.tick(0.0, &obs(px4_plane, 0, 0.0), Guide::Rollout(&r));
    let (acc, track) = (t.setpoint.unwrap(), t.track.unwrap());
    let dt = c.dt();
    assert!((track.pos - (state.pos + state.vel * dt + acc * (0.5 * dt * dt))).norm() < 1e-9);
    assert!((track.vel - (state.vel + acc * dt)).norm() < 1e-9 && t.carrot.is_none());

    let plane = ardupilot(MavType::MAV_TYPE_FIXED_WING);
    let t = c.tick(0.05, &obs(plane, 12, 0.05), Guide::Rollout(&r));
    assert!(t.setpoint.is_none() && t.carrot.is_none(), "LOITER: {t:?}");
    let t = c.tick(0.1, &obs(plane, 15, 0.1), Guide::Rollout(&r));
    let carrot = t.carrot.unwrap();
    assert!(t.setpoint.is_none());
    let ahead = (carrot - state.pos).norm();
    let want = (22.0 * CARROT_AHEAD_S).max(CARROT_MIN_M);
    assert!((ahead - want).abs() < 5.0, "{ahead}");
    assert!(
        c.tick(0.2, &obs(plane, 15, 0.2), Guide::Rollout(&r))
            .carrot
            .is_none()
    );
    assert!(
        c.tick(0.35, &obs(plane, 15, 0.35), Guide::Rollout(&r))
            .carrot
            .is_some()
    );
    // A multicopter under a fixed-wing profile is not engaged.
    let wrong = c.dialect(&obs(PX4_QUAD, 0, 0.3));
    assert!(
        matches!(wrong, Some(Err(Refusal::Profile(_, true)))),
        "{wrong:?}"
    );
    let t = c.tick(0.4, &obs(PX4_QUAD, 0, 0.4), Guide::Rollout(&r));
    assert!(
        t.setpoint.is_none() && t.track.is_none(),
        "nothing it could fly: {t:?}"
    );
}

#[test]
fn an_arducopter_on_the_ground_is_armed_taken_off_and_only_then_given_setpoints() {
    use mavlink::dialects::ardupilotmega::{MavCmd, MavType};
    let mut c = VehicleControl::new(settings(true)).unwrap();
    let p = plan(Vec3::new(200.0, 0.0, 30.0));
    let mut reference = p.reference();
    let goal = reference.goal();
    let mut obs = Observation {
        state: State::default(),
        identity: Some(ardupilot(MavType::MAV_TYPE_QUADROTOR)),
        custom_mode: 4,
        position_rate_hz: Some(50.0),
        ..Observation::default()
    };
    let mut sent = Vec::new();
    let mut held = 0;
    for k in 0..2000 {
        let now = k as f64 * DT;
        obs.at = Some(now);
        let t = c.tick(now, &obs, Guide::Path(&mut reference, goal));
        if let Some((cmd, params)) = t.command {
            sent.push((cmd, params[6]));
            match cmd {
                MavCmd::MAV_CMD_COMPONENT_ARM_DISARM => obs.armed = true,
                MavCmd::MAV_CMD_NAV_TAKEOFF => {}
                other => panic!("{other:?}"),
            }
        }
        if t.events.taking_off {
            assert!(t.setpoint.is_none(), "a setpoint would end the take-off");
            held += 1;
            obs.state.vel.z = 2.5; // ArduCopter climbs
            obs.state.pos.z += 2.5 * DT;
        }
        if t.events.engage == Change::Engaged {
            break;
        }
    }
    let first = reference.first_altitude().max(MIN_TAKEOFF_M);
    assert_eq!(sent[0].0, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM);
    assert_eq!(
        sent[1],
        (MavCmd::MAV_CMD_NAV_TAKEOFF, first as f32),
        "{sent:?}"
    );
    assert_eq!(sent.len(), 2, "{sent:?}");
    assert!(held > 10 && c.engage_phase() == Phase::Engaged);
    let t = c.tick(
        200.0,
        &Observation {
            at: Some(200.0),
            ..obs
        },
        Guide::Path(&mut reference, goal),
    );
    assert!(t.setpoint.is_some() && !t.events.taking_off);
}

/// Issue 25, item 3: with `auto_engage` and no plan (no goal yet, or the plan failed) a PX4
/// was switched to OFFBOARD and armed, an ArduPilot to GUIDED. No mode, arm or take-off
/// command on any stack until there is a guide; then engaging goes on as before.
#[test]
fn auto_engage_sends_no_mode_or_arm_without_a_plan() {
    use mavlink::dialects::ardupilotmega::MavType;
    let copter = ardupilot(MavType::MAV_TYPE_QUADROTOR);
    for (identity, mode) in [(PX4_QUAD, 0), (copter, 5)] {
        let mut c = VehicleControl::new(settings(true)).unwrap();
        let obs = |at: f64| Observation {
            identity: Some(identity),
            custom_mode: mode,
            ..hovering(at)
        };
        for k in 0..400 {
            let now = k as f64 * DT;
            let t = c.tick(now, &obs(now), Guide::None);
            assert!(t.setpoint.is_some(), "the hold streams");
            assert_eq!(t.command, None, "{identity:?} at {now}");
        }
        // The plan arrives: the mode command at once (a second of streaming is behind us).
        let p = plan(Vec3::new(200.0, 0.0, 20.0));
        let (mut reference, goal) = (p.reference(), p.plan.path[p.plan.path.len() - 1]);
        let t = c.tick(20.0, &obs(20.0), Guide::Path(&mut reference, goal));
        assert_eq!(
            t.command.map(|c| c.0),
            Some(mavlink::dialects::ardupilotmega::MavCmd::MAV_CMD_DO_SET_MODE),
            "{identity:?}"
        );
    }
    // An ArduPlane flying in LOITER: no GUIDED without a plan.
    let fw = ControlSettings::goto(Profile::fixed_wing(), MpcConfig::default(), 0.5, true);
    let mut c = VehicleControl::new(fw).unwrap();
    let state = State {
        pos: Vec3::new(0.0, 0.0, 100.0),
        vel: Vec3::new(22.0, 0.0, 0.0),
    };
    let obs = |at: f64| Observation {
        state,
        at: Some(at),
        armed: true,
        custom_mode: 12,
        identity: Some(ardupilot(MavType::MAV_TYPE_FIXED_WING)),
        position_rate_hz: Some(50.0),
        ..Observation::default()
    };
    for k in 0..400 {
        let now = k as f64 * DT;
        assert_eq!(c.tick(now, &obs(now), Guide::None).command, None, "{now}");
    }
    assert_eq!(
        c.engage_phase(),
        Phase::Engaging,
        "still waiting for a plan"
    );
}

/// A plan lost after engaging (the goal moved somewhere it cannot be planned to) holds as
/// before: no command, no disarm, still engaged.
#[test]
fn a_plan_failing_after_engaging_holds_without_a_command() {
    let mut c = VehicleControl::new(settings(true)).unwrap();
    let p = plan(Vec3::new(200.0, 0.0, 20.0));
    let (mut reference, goal) = (p.reference(), p.plan.path[p.plan.path.len() - 1]);
    let engaged = |at: f64| Observation {
        armed: true,
        custom_mode: PX4_OFFBOARD,
        ..hovering(at)
    };
    for k in 0..=30 {
        let now = k as f64 * DT;
        c.tick(now, &engaged(now), Guide::Path(&mut reference, goal));
    }
    assert_eq!(c.engage_phase(), Phase::Engaged);
    for k in 31..400 {
        let now = k as f64 * DT;
        let t = c.tick(now, &engaged(now), Guide::None);
        assert!(t.setpoint.is_some() && t.command.is_none(), "{now}: {t:?}");
    }
    assert_eq!(c.engage_phase(), Phase::Engaged);
}

/// A PX4 VTOL (HEARTBEAT type `VTOL_FIXEDROTOR`, PX4's standard VTOL).
const PX4_VTOL: Identity = Identity {
    mav_type: mavlink::dialects::ardupilotmega::MavType::MAV_TYPE_VTOL_FIXEDROTOR,
    ..PX4_QUAD
};

/// Issue 25, item 8: every PX4 VTOL was flown as a copter, with acceleration-only setpoints,
/// whatever its `vtol_state`; in forward flight PX4's `FixedwingPositionControl` ignores them.
#[test]
fn a_px4_vtol_in_forward_flight_gets_no_acceleration_only_setpoints() {
    let mut c = VehicleControl::new(settings(false)).unwrap();
    let (mut reference, goal) = super::tests::ahead();
    let obs = |at: f64, vtol_state| Observation {
        identity: Some(PX4_VTOL),
        vtol_state,
        ..hovering(at)
    };
    let t = c.tick(
        0.0,
        &obs(0.0, Some(VtolState::Multicopter)),
        Guide::Path(&mut reference, goal),
    );
    assert!(
        t.setpoint.is_some() && t.track.is_none(),
        "MC: acceleration"
    );
    assert_eq!(t.events.withheld, WithheldChange::None);
    for (k, s) in [VtolState::ToFixedWing, VtolState::FixedWing]
        .into_iter()
        .enumerate()
    {
        let now = DT * (k + 1) as f64;
        let t = c.tick(now, &obs(now, Some(s)), Guide::Path(&mut reference, goal));
        assert!(
            t.setpoint.is_none() && t.track.is_none() && t.command.is_none(),
            "{s:?}: {t:?}"
        );
        assert_eq!(
            t.events.withheld,
            WithheldChange::Started(Withheld::State(s, false))
        );
    }
    let now = 3.0 * DT;
    let t = c.tick(
        now,
        &obs(now, Some(VtolState::FixedWing)),
        Guide::Path(&mut reference, goal),
    );
    assert_eq!(t.events.withheld, WithheldChange::None, "said once");
    // The back transition and MC: the multicopter controller flies again.
    let now = 4.0 * DT;
    let back = obs(now, Some(VtolState::ToMulticopter));
    let t = c.tick(now, &back, Guide::Path(&mut reference, goal));
    assert!(t.setpoint.is_some(), "{t:?}");
    assert_eq!(t.events.withheld, WithheldChange::Ended);
}

/// Issue 25, item 8: a VTOL that has not said its state was flown as a copter.
#[test]
fn a_px4_vtol_whose_vtol_state_is_unknown_gets_no_setpoints_and_no_engage() {
    let mut c = VehicleControl::new(settings(true)).unwrap();
    let (mut reference, goal) = super::tests::ahead();
    let obs = |at: f64| Observation {
        identity: Some(PX4_VTOL),
        ..hovering(at)
    };
    for k in 0..100 {
        let now = k as f64 * DT;
        let t = c.tick(now, &obs(now), Guide::Path(&mut reference, goal));
        assert!(t.setpoint.is_none() && t.command.is_none(), "{now}: {t:?}");
    }
}

/// Issue 25, item 8: a fixed-wing profile flies a PX4 VTOL in forward flight with the
/// fixed-wing setpoints (position and velocity), and in MC not at all; engaging waits.
#[test]
fn a_px4_vtol_in_forward_flight_under_a_fixed_wing_profile_gets_the_fixed_wing_setpoints() {
    let fw = ControlSettings::goto(Profile::fixed_wing(), MpcConfig::default(), 0.5, true);
    let mut c = VehicleControl::new(fw).unwrap();
    let r = north_at_22_m_s(60);
    let obs = |at: f64, vtol_state| Observation {
        state: State {
            pos: Vec3::new(0.0, 0.0, 100.0),
            vel: Vec3::new(22.0, 0.0, 0.0),
        },
        at: Some(at),
        armed: true,
        identity: Some(PX4_VTOL),
        position_rate_hz: Some(50.0),
        vtol_state,
        ..Observation::default()
    };
    assert!(matches!(c.dialect(&obs(0.0, None)), Some(Ok(d)) if d.vtol));
    for k in 0..40 {
        let now = k as f64 * DT;
        let t = c.tick(
            now,
            &obs(now, Some(VtolState::Multicopter)),
            Guide::Rollout(&r),
        );
        assert!(
            t.setpoint.is_none() && t.command.is_none(),
            "MC, fixed-wing profile: {t:?}"
        );
    }
    let t = c.tick(
        2.0,
        &obs(2.0, Some(VtolState::FixedWing)),
        Guide::Rollout(&r),
    );
    assert!(
        t.setpoint.is_some() && t.track.is_some(),
        "FW: position and velocity: {t:?}"
    );
    assert_eq!(t.events.withheld, WithheldChange::Ended);
}

/// A rollout of `n` samples 0.1 s apart: north at 22 m/s, 100 m up, from the origin.
pub(super) fn north_at_22_m_s(n: usize) -> Reference {
    let samples = (0..n)
        .map(|j| State {
            pos: Vec3::new(22.0 * j as f64 * 0.1, 0.0, 100.0),
            vel: Vec3::new(22.0, 0.0, 0.0),
        })
        .collect();
    Reference {
        t0: 0.0,
        dt: 0.1,
        samples,
    }
}
