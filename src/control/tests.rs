//! The core in simulated time: every test drives `tick` with explicit instants and asserts
//! the exact tick at which the core acts.

use super::*;
use crate::flight::{Scenario, prepare};
use crate::mpc::reference::PathReference;
use crate::planner::PlannerConfig;
use crate::surveil::Reference;
use crate::world::World;

pub(super) const DT: f64 = 0.05;

pub(super) fn settings(auto_engage: bool) -> ControlSettings {
    ControlSettings::goto(
        Profile::multicopter(),
        MpcConfig::default(),
        0.5,
        auto_engage,
    )
}

pub(super) fn plan(goal: Vec3) -> crate::flight::FlightPlan {
    let sc = Scenario {
        world: World::from_boxes(0.0, []),
        start: Vec3::new(0.0, 0.0, 20.0),
        goal,
        initial_velocity: None,
    };
    prepare(&sc, Profile::multicopter(), &PlannerConfig::default()).unwrap()
}

/// A plan from where [`hovering`] is (a guide: nothing is engaged without one).
pub(super) fn ahead() -> (PathReference, Vec3) {
    let r = plan(Vec3::new(200.0, 0.0, 20.0)).reference();
    let goal = r.goal();
    (r, goal)
}

pub(super) fn hovering(at: f64) -> Observation {
    Observation {
        state: State {
            pos: Vec3::new(0.0, 0.0, 20.0),
            vel: Vec3::zeros(),
        },
        at: Some(at),
        identity: Some(PX4_QUAD),
        position_rate_hz: Some(50.0),
        ..Observation::default()
    }
}

/// A PX4 quadrotor's HEARTBEAT identity.
pub(super) const PX4_QUAD: Identity = Identity {
    autopilot: mavlink::dialects::ardupilotmega::MavAutopilot::MAV_AUTOPILOT_PX4,
    mav_type: mavlink::dialects::ardupilotmega::MavType::MAV_TYPE_QUADROTOR,
};

pub(super) const PX4_OFFBOARD: u32 = skylane_model::px4::OFFBOARD;

#[test]
fn setpoints_stop_within_stale_after_s_of_the_last_telemetry_and_resume_on_the_first_fresh_sample()
{
    let mut c = VehicleControl::new(settings(false)).unwrap();
    let last_telemetry = 2.0;
    let mut last_setpoint = None;
    let mut went_stale_at = None;
    for k in 0..=100 {
        let now = k as f64 * DT;
        // Telemetry at 50 Hz until 2.0 s, then silence.
        let at = (now * 50.0).floor() / 50.0;
        let obs = hovering(at.min(last_telemetry));
        let t = c.tick(now, &obs, Guide::None);
        if t.setpoint.is_some() {
            last_setpoint = Some(now);
        }
        if t.events.went_stale {
            assert!(went_stale_at.is_none(), "stale reported twice");
            went_stale_at = Some(now);
        }
    }
    let last = last_setpoint.unwrap();
    assert!(last <= last_telemetry + 0.5 + 1e-9, "setpoint at {last} s");
    assert!(
        last > last_telemetry + 0.5 - DT,
        "stopped early at {last} s"
    );
    assert!((went_stale_at.unwrap() - (last + DT)).abs() < 1e-9);
    // The first fresh sample: a setpoint at once, the resume reported.
    let now = 10.0;
    let t = c.tick(now, &hovering(now - 0.01), Guide::None);
    assert!(
        t.events.resumed && t.events.fresh && t.setpoint.is_some(),
        "{t:?}"
    );
    let t = c.tick(now + DT, &hovering(now), Guide::None);
    assert!(!t.events.resumed && t.setpoint.is_some());
}

#[test]
fn never_heard_is_not_stale_and_sends_nothing() {
    let mut c = VehicleControl::new(settings(true)).unwrap();
    let t = c.tick(5.0, &Observation::default(), Guide::None);
    assert_eq!(t, Tick::default());
}

#[test]
fn engage_starts_after_a_second_of_streaming_and_backs_off() {
    let (mut r, g) = ahead();
    let mut c = VehicleControl::new(settings(true)).unwrap();
    let mut sent = Vec::new();
    for k in 0..200 {
        let now = 3.0 + k as f64 * DT;
        let t = c.tick(now, &hovering(now), Guide::Path(&mut r, g));
        assert!(t.setpoint.is_some());
        if let Some((cmd, _)) = t.command {
            sent.push((now, cmd));
        }
    }
    let times: Vec<f64> = sent.iter().map(|s| s.0 - 3.0).collect();
    let want = [1.0, 2.0, 4.0, 8.0];
    for (got, want) in times.iter().zip(want) {
        assert!((got - want).abs() < 1e-9, "{times:?}");
    }
    // The vehicle never switches: the mode request (OFFBOARD first) is what is retried.
    assert!(
        sent.iter()
            .all(|s| s.1 == mavlink::dialects::ardupilotmega::MavCmd::MAV_CMD_DO_SET_MODE)
    );
    // Stale telemetry restarts the second of streaming before any command.
    let mut c = VehicleControl::new(settings(true)).unwrap();
    c.tick(0.0, &hovering(0.0), Guide::Path(&mut r, g));
    assert!(
        c.tick(0.9, &hovering(0.9), Guide::Path(&mut r, g))
            .command
            .is_none()
    );
    assert!(
        c.tick(1.5, &hovering(0.9), Guide::Path(&mut r, g))
            .setpoint
            .is_none(),
        "stale"
    );
    assert!(
        c.tick(1.6, &hovering(1.6), Guide::Path(&mut r, g))
            .command
            .is_none(),
        "stream restarted"
    );
    assert!(
        c.tick(2.6, &hovering(2.6), Guide::Path(&mut r, g))
            .command
            .is_some()
    );
    // Armed and in OFFBOARD: nothing more to send, reported once.
    let mut engaged = Observation {
        armed: true,
        custom_mode: PX4_OFFBOARD,
        ..hovering(2.7)
    };
    let t = c.tick(2.7, &engaged, Guide::Path(&mut r, g));
    assert!(t.events.engage == Change::Engaged && t.command.is_none());
    engaged.at = Some(2.8);
    assert_eq!(
        c.tick(2.8, &engaged, Guide::Path(&mut r, g)).events.engage,
        Change::None
    );
}

#[test]
fn an_override_stops_every_command_until_a_new_goal_requests_engage_again() {
    let (mut r, g) = ahead();
    let mut c = VehicleControl::new(settings(true)).unwrap();
    let posctl = skylane_model::px4::custom_mode(skylane_model::px4::MAIN_POSCTL, 0);
    let obs = |at: f64, armed: bool, custom_mode: u32| Observation {
        armed,
        custom_mode,
        ..hovering(at)
    };
    for k in 0..=30 {
        let now = k as f64 * DT;
        c.tick(now, &obs(now, true, PX4_OFFBOARD), Guide::Path(&mut r, g));
    }
    assert_eq!(c.engage_phase(), Phase::Engaged);
    let t = c.tick(1.6, &obs(1.6, true, posctl), Guide::Path(&mut r, g));
    assert_eq!(t.events.engage, Change::ModeOverride(PX4_OFFBOARD, posctl));
    // The stream goes on (PX4 needs it for the pilot to re-select OFFBOARD), commands do not.
    for k in 33..400 {
        let now = k as f64 * DT;
        let t = c.tick(now, &obs(now, true, posctl), Guide::Path(&mut r, g));
        assert!(t.setpoint.is_some() && t.command.is_none(), "{now}: {t:?}");
    }
    c.request_engage();
    let t = c.tick(20.0, &obs(20.0, true, posctl), Guide::Path(&mut r, g));
    let cmd = t.command.map(|c| c.0);
    assert_eq!(
        cmd,
        Some(mavlink::dialects::ardupilotmega::MavCmd::MAV_CMD_DO_SET_MODE)
    );
}

#[test]
fn without_auto_engage_nothing_is_commanded_even_on_a_new_goal() {
    let mut c = VehicleControl::new(settings(false)).unwrap();
    c.request_engage();
    for k in 0..200 {
        let now = k as f64 * DT;
        assert!(c.tick(now, &hovering(now), Guide::None).command.is_none());
    }
}

#[test]
fn an_autopilot_skylane_does_not_know_is_refused_once_and_never_commanded() {
    let mut c = VehicleControl::new(settings(true)).unwrap();
    let unknown = Identity {
        autopilot: mavlink::dialects::ardupilotmega::MavAutopilot::MAV_AUTOPILOT_GENERIC,
        ..PX4_QUAD
    };
    let mut refusals = 0;
    for k in 0..200 {
        let now = k as f64 * DT;
        let obs = Observation {
            identity: Some(unknown),
            ..hovering(now)
        };
        let t = c.tick(now, &obs, Guide::None);
        assert!(t.command.is_none());
        if let Change::Refused(r) = t.events.engage {
            assert!(r.to_string().contains("neither PX4 nor ArduPilot"), "{r}");
            refusals += 1;
        }
    }
    assert_eq!(refusals, 1);
}

#[test]
fn arrival_is_reported_on_the_first_tick_at_the_goal_finished_and_slow() {
    let goal = Vec3::new(60.0, 0.0, 20.0);
    let fp = plan(goal);
    let mut reference = fp.reference();
    let mut c = VehicleControl::new(settings(false)).unwrap();
    let dt = c.dt();
    let mut state = State {
        pos: Vec3::new(0.0, 0.0, 20.0),
        vel: Vec3::zeros(),
    };
    let mut first = None;
    for k in 0..2000 {
        let now = k as f64 * dt;
        let obs = Observation {
            state,
            at: Some(now),
            ..Observation::default()
        };
        let near_and_slow = crate::flight::arrived(ProfileKind::Multicopter, &state, &goal);
        let t = c.tick(now, &obs, Guide::Path(&mut reference, goal));
        if t.events.at_goal {
            assert!(near_and_slow && reference.finished());
            first = Some(k);
            break;
        }
        state = state.step(&t.setpoint.unwrap(), dt);
    }
    let k = first.expect("never arrived");
    assert!(k > 10, "arrived at tick {k}");
    // Near the goal but fast is not arrival.
    let mut r = fp.reference();
    let fast = Observation {
        state: State {
            pos: goal,
            vel: Vec3::new(2.0, 0.0, 0.0),
        },
        at: Some(0.0),
        ..Observation::default()
    };
    assert!(!c.tick(0.0, &fast, Guide::Path(&mut r, goal)).events.at_goal);
}

#[test]
fn a_silent_hold_sends_nothing_and_a_stalled_rollout_is_not_flown() {
    let mut s = settings(true);
    s.hold = Hold::Silent;
    let mut c = VehicleControl::new(s).unwrap();
    let stalled = Reference {
        t0: 0.0,
        dt: 0.1,
        samples: vec![State::default(); 15],
    };
    let t = c.tick(1.0, &hovering(1.0), Guide::Rollout(&stalled));
    assert!(t.events.fresh && t.setpoint.is_none() && t.command.is_none());
    let ahead = Reference {
        t0: 1.0,
        dt: 0.1,
        samples: vec![hovering(1.0).state; 40],
    };
    assert!(
        c.tick(1.0, &hovering(1.0), Guide::Rollout(&ahead))
            .setpoint
            .is_some()
    );
}

#[test]
fn the_airframe_split_limits_what_a_surveillance_vehicle_is_sent() {
    let lim = FwLimits::default();
    let profile = crate::surveil::airframe_profile(&lim);
    let mut c = VehicleControl::new(ControlSettings {
        profile,
        mpc: MpcConfig::default(),
        stale_after_s: 0.5,
        auto_engage: false,
        autopilot: AutopilotChoice::Auto,
        hold: Hold::Silent,
        airframe: Some(lim),
    })
    .unwrap();
    // Flying north at 22 m/s; the reference turns hard east.
    let state = State {
        pos: Vec3::new(0.0, 0.0, 100.0),
        vel: Vec3::new(22.0, 0.0, 0.0),
    };
    let samples = (0..60)
        .map(|j| State {
            pos: Vec3::new(0.0, 30.0 * j as f64 * 0.1, 100.0),
            vel: Vec3::new(0.0, 27.0, 0.0),
        })
        .collect();
    let r = Reference {
        t0: 0.0,
        dt: 0.1,
        samples,
    };
    let obs = Observation {
        state,
        at: Some(0.0),
        ..Observation::default()
    };
    let a = c.tick(0.0, &obs, Guide::Rollout(&r)).setpoint.unwrap();
    assert!(a.x.abs() <= lim.accel_max + 1e-12, "{a:?}");
    let cross_max = skylane_model::fixed_wing::G * lim.bank_max.tan();
    assert!(a.y.abs() <= cross_max + 1e-12 && a.z == 0.0, "{a:?}");
}

#[test]
fn a_slow_position_stream_is_asked_up_and_never_engaged_on() {
    let (mut r, g) = ahead();
    let mut c = VehicleControl::new(settings(true)).unwrap();
    let slow = |at: f64| Observation {
        position_rate_hz: Some(1.0),
        ..hovering(at)
    };
    let (mut asked, mut low) = (Vec::new(), 0);
    for k in 0..200 {
        let now = k as f64 * DT;
        let t = c.tick(now, &slow(now), Guide::Path(&mut r, g));
        assert!(t.command.is_none(), "engaged on 1 Hz at {now}");
        if t.streams.is_some() {
            asked.push(now);
        }
        if let Change::LowRate(hz) = t.events.engage {
            assert_eq!(hz, 1.0);
            low += 1;
        }
    }
    let want = [0.0, 2.0, 4.0, 6.0, 8.0];
    assert_eq!(asked.len(), want.len(), "{asked:?}");
    assert!(
        asked
            .iter()
            .zip(want)
            .all(|(a, w)| (a - w).abs() < DT / 2.0),
        "{asked:?}"
    );
    assert_eq!(low, 1, "said once");
    // The rate arrives (with the estimator report, the attitude and the landed state): no
    // more asking, and engaging starts.
    let fine = Observation {
        estimator_report: true,
        attitude: Some(Attitude::default()),
        on_ground: Some(false),
        ..hovering(10.0)
    };
    let t = c.tick(10.0, &fine, Guide::Path(&mut r, g));
    assert!(t.streams.is_none() && t.command.is_some(), "{t:?}");
}
