//! The router and the autopilot's geofence: its download answers and parameter values go to
//! the fence task (addressed to us, decoded as the stack packs them), and a goal inside the
//! fence is DENIED with the reason.

use mavlink::dialects::ardupilotmega::{
    MISSION_COUNT_DATA, MISSION_ITEM_INT_DATA, MavCmd, MavFrame, MavMessage, MavMissionResult,
    MavResult,
};

use super::global_tests::{
    anchored_world, command_int, hear_anchored, mission_acks, on_earth, vehicle,
};
use super::tests::{acks, decide_with, from, goto_config};
use super::*;
use std::sync::Arc;

use crate::daemon::Telemetry;
use crate::daemon::fence::{Fence, FenceNews};
use crate::daemon::goal_index::GoalIndex;
use crate::daemon::router::effects::{Context, Reply};
use crate::daemon::surveil::FleetTelemetry;

#[test]
fn the_autopilots_fence_download_answers_go_to_the_fence_task() {
    use mavlink::dialects::ardupilotmega::{MISSION_ACK_DATA, MavMissionType};
    let fence = MavMissionType::MAV_MISSION_TYPE_FENCE;
    let count = MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: 4,
        target_system: 1,
        target_component: 191,
        mission_type: fence,
        opaque_id: 99,
    });
    let hear = hear_anchored;
    assert_eq!(
        hear(from(1, 1), count.clone()).fence,
        Some(FenceNews::Count(4, 99))
    );
    // From a ground station it is a mission upload to us: refused, not a fence.
    let fx = hear(from(255, 190), count);
    assert_eq!(
        (fx.fence, mission_acks(&fx)),
        (None, vec![MavMissionResult::MAV_MISSION_UNSUPPORTED])
    );
    let item = MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
        seq: 2,
        command: MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
        param1: 4.0,
        x: 1,
        y: 2,
        target_system: 1,
        target_component: 191,
        mission_type: fence,
        ..Default::default()
    });
    let Some(FenceNews::Item(2, it)) = hear(from(1, 1), item).fence else {
        panic!("an item")
    };
    assert_eq!((it.command, it.param1, it.x, it.y), (5002, 4.0, 1, 2));
    let refused = MavMessage::MISSION_ACK(MISSION_ACK_DATA {
        mavtype: MavMissionResult::MAV_MISSION_UNSUPPORTED,
        mission_type: fence,
        target_system: 1,
        target_component: 191,
        ..Default::default()
    });
    assert_eq!(hear(from(1, 1), refused).fence, Some(FenceNews::Refused));
}

#[test]
fn the_autopilots_parameter_values_go_to_the_fence_task_as_its_stack_encodes_them() {
    use crate::control::dialect::Identity;
    use mavlink::dialects::ardupilotmega::{MavAutopilot, MavParamType, MavType, PARAM_VALUE_DATA};
    let value = |name: &str, param_value: f32, param_type| {
        MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
            param_value,
            param_id: name.into(),
            param_type,
            ..Default::default()
        })
    };
    let cfg = goto_config();
    let fleet = FleetTelemetry::new(&[], None);
    let mut t = vehicle();
    let hear = |t: &Telemetry, h, msg| {
        decide_with(&cfg, &anchored_world(), (&fleet, t), h, msg, Auth::Unsigned).fence
    };
    let real = value("GF_MAX_VER_DIST", 30.0, MavParamType::MAV_PARAM_TYPE_REAL32);
    assert_eq!(
        hear(&t, from(1, 1), real.clone()),
        None,
        "no stack known yet"
    );
    t.identity = Some(Identity {
        autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
        mav_type: MavType::MAV_TYPE_QUADROTOR,
    });
    let mut name = [0u8; 16];
    name[..15].copy_from_slice(b"GF_MAX_VER_DIST");
    assert_eq!(
        hear(&t, from(1, 1), real.clone()),
        Some(FenceNews::Param(name, 30.0))
    );
    assert_eq!(
        hear(&t, from(255, 190), real),
        None,
        "a GCS's is not the autopilot's"
    );
    // PX4 packs an integer's bytes into the float.
    let int = value(
        "GF_ACTION",
        f32::from_bits(3),
        MavParamType::MAV_PARAM_TYPE_INT32,
    );
    assert!(matches!(
        hear(&t, from(1, 1), int.clone()),
        Some(FenceNews::Param(_, 3.0))
    ));
    // ArduPilot casts it.
    t.identity = Some(Identity {
        autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
        mav_type: MavType::MAV_TYPE_QUADROTOR,
    });
    let cast = value("FENCE_TYPE", 7.0, MavParamType::MAV_PARAM_TYPE_INT8);
    assert!(matches!(
        hear(&t, from(1, 1), cast),
        Some(FenceNews::Param(_, 7.0))
    ));
    let nan = value(
        "FENCE_ALT_MAX",
        f32::NAN,
        MavParamType::MAV_PARAM_TYPE_REAL32,
    );
    assert_eq!(hear(&t, from(1, 1), nan), None, "not a number: dropped");
}

#[test]
fn a_goal_inside_the_geofence_is_denied_with_the_reason() {
    use crate::daemon::fence::volumes::Shape;
    let fence = Fence {
        exclusions: vec![Shape::Polygon(vec![
            [250.0, -50.0],
            [350.0, -50.0],
            [300.0, 50.0],
        ])],
        ..Fence::default()
    };
    let cfg = goto_config();
    let fleet = FleetTelemetry::new(&[], None);
    let (w, t) = (anchored_world(), vehicle());
    let (w, goals) = (Arc::new(w), GoalIndex::default());
    let ctx = Context {
        config: &cfg,
        world: &w,
        goals: &goals,
        fleet: &fleet,
        vehicle: &t,
        fence: &fence,
        now: 0.0,
    };
    let repo = MavCmd::MAV_CMD_DO_REPOSITION;
    let msg = command_int(repo, MavFrame::MAV_FRAME_GLOBAL, on_earth(300.0, 0.0, 40.0));
    let fx = route(&ctx, &from(255, 190), &msg, Auth::Unsigned);
    assert_eq!(acks(&fx), vec![MavResult::MAV_RESULT_DENIED]);
    assert!(
        matches!(&fx.replies[1], Reply::Text(_, t) if t.contains("geofence's exclusion zone 1")),
        "{fx:?}"
    );
    let outside = command_int(
        repo,
        MavFrame::MAV_FRAME_GLOBAL,
        on_earth(300.0, 80.0, 40.0),
    );
    assert!(
        route(&ctx, &from(255, 190), &outside, Auth::Unsigned)
            .goal
            .is_some()
    );
}
