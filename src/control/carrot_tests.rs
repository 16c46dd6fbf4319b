//! ArduPlane's carrots: a refusal holds them (said once per burst) until a new goal; each
//! comes with the plan's own point, the fallback when the carrot is outside the fence.

use mavlink::dialects::ardupilotmega::{MavAutopilot, MavType};

use super::*;
use crate::surveil::Reference;

const PLANE_GUIDED: u32 = 15;

/// An ArduPlane in GUIDED at 100 m flying north at 22 m/s, a rollout along its way, and a
/// fixed-wing core.
fn plane() -> (VehicleControl, Reference, impl Fn(f64) -> Observation) {
    let fw = ControlSettings::goto(Profile::fixed_wing(), MpcConfig::default(), 0.5, false);
    let c = VehicleControl::new(fw).unwrap();
    let r = super::stack_tests::north_at_22_m_s(200);
    let obs = |at: f64| Observation {
        state: State {
            pos: Vec3::new(22.0 * at, 0.0, 100.0),
            vel: Vec3::new(22.0, 0.0, 0.0),
        },
        at: Some(at),
        armed: true,
        custom_mode: PLANE_GUIDED,
        identity: Some(Identity {
            autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            mav_type: MavType::MAV_TYPE_FIXED_WING,
        }),
        position_rate_hz: Some(50.0),
        ..Observation::default()
    };
    (c, r, obs)
}

#[test]
fn a_refused_carrot_holds_the_carrots_until_a_new_goal() {
    let (mut c, r, obs) = plane();
    assert!(c.tick(0.0, &obs(0.0), Guide::Rollout(&r)).carrot.is_some());
    // The DENIED answer: said once, however many carrots of the burst it answers.
    assert!(c.carrot_refused(0.1), "the first refusal starts the hold");
    assert!(!c.carrot_refused(0.2), "the rest of the burst is not said");
    assert!(c.carrots_held());
    for k in 1..20 {
        let t = 0.25 * f64::from(k);
        let tick = c.tick(t, &obs(t), Guide::Rollout(&r));
        assert!(tick.carrot.is_none(), "held at {t}: {tick:?}");
    }
    // A new goal: carrots again.
    c.request_engage();
    assert!(!c.carrots_held());
    assert!(c.tick(5.0, &obs(5.0), Guide::Rollout(&r)).carrot.is_some());
    // Refused again 5 s on: held, not said again so soon; a new plan tries again.
    assert!(!c.carrot_refused(5.1));
    assert!(c.tick(5.5, &obs(5.5), Guide::Rollout(&r)).carrot.is_none());
    c.resume_carrots();
    assert!(c.tick(6.0, &obs(6.0), Guide::Rollout(&r)).carrot.is_some());
    // A new burst 10 s after the last line is said.
    assert!(c.carrot_refused(10.2));
    assert!(c.carrots_held());
}

#[test]
fn a_carrot_comes_with_the_plans_own_point_nearer_than_it() {
    let (mut c, r, obs) = plane();
    let t = c.tick(0.0, &obs(0.0), Guide::Rollout(&r));
    let (carrot, on_plan) = (t.carrot.unwrap(), t.carrot_on_plan.unwrap());
    let here = obs(0.0).state.pos;
    assert!((on_plan - here).norm() < (carrot - here).norm());
    assert!(
        on_plan.y.abs() < 1.0 && (on_plan.z - 100.0).abs() < 1.0,
        "{on_plan:?}"
    );
}
