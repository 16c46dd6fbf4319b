//! The router and the autopilot's mission (`mission.source: autopilot`): its answers to our
//! download and MISSION_CURRENT go to the mission task, never answered as a ground station's
//! goals or refused as an unlisted sender's mission items.

use mavlink::dialects::ardupilotmega::{
    MISSION_COUNT_DATA, MISSION_CURRENT_DATA, MISSION_ITEM_INT_DATA, MavCmd, MavFrame, MavMessage,
    MavMissionType,
};

use super::tests::{decide_with, from, goto_config, world};
use super::*;
use crate::config::{Config, MissionSource, RawConfig};
use crate::daemon::Telemetry;
use crate::daemon::autopilot_mission::MissionNews;
use crate::daemon::surveil::FleetTelemetry;

fn autopilot_source() -> Config {
    let mut c = RawConfig::default();
    c.mission.source = MissionSource::Autopilot;
    c.validate().unwrap()
}

fn hear(cfg: &Config, h: MavHeader, msg: MavMessage) -> Effects {
    let fleet = FleetTelemetry::new(&[], None);
    decide_with(
        cfg,
        &world(),
        (&fleet, &Telemetry::default()),
        h,
        msg,
        Auth::Unsigned,
    )
}

#[allow(deprecated)] // the _INT frame ground stations send
fn item() -> MavMessage {
    MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
        seq: 3,
        command: MavCmd::MAV_CMD_NAV_WAYPOINT,
        frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        param1: 2.0,
        x: 473_977_420,
        y: 85_455_940,
        z: 10.0,
        target_system: 1,
        target_component: 191,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        ..Default::default()
    })
}

#[test]
fn the_autopilots_mission_items_in_our_download_are_mission_news_not_a_refused_goal() {
    let cfg = autopilot_source();
    let fx = hear(&cfg, from(1, 1), item());
    let Some(MissionNews::Item(it)) = fx.mission else {
        panic!("{fx:?}")
    };
    assert_eq!(
        (it.seq, it.command, it.frame, it.params[0]),
        (3, 16, 6, 2.0)
    );
    assert!(fx.replies.is_empty() && fx.count.is_none(), "{fx:?}");
    let count = MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: 7,
        target_system: 1,
        target_component: 191,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        opaque_id: 5,
    });
    assert_eq!(
        hear(&cfg, from(1, 1), count.clone()).mission,
        Some(MissionNews::Count(7, 5))
    );
    let current = MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
        seq: 2,
        total: 6,
        mission_id: 77,
        fence_id: 9,
        ..Default::default()
    });
    let fx = hear(&cfg, from(1, 1), current);
    assert_eq!(
        fx.mission,
        Some(MissionNews::Current {
            seq: 2,
            total: 6,
            id: 77
        })
    );
    assert!(
        fx.fence.is_some(),
        "the fence id still goes to the fence task"
    );
    // From a ground station: as before (a guided goal or a refused upload), no news.
    assert_eq!(hear(&cfg, from(255, 190), count).mission, None);
    // Without mission.source autopilot: as before.
    assert_eq!(hear(&goto_config(), from(1, 1), item()).mission, None);
}
