//! A download as each stack sends it back (not as uploaded): PX4's int frames, the params its
//! commands keep, `current` from its current item, autocontinue kept; ArduPilot's frames 0, 3,
//! 10, autocontinue 1, the params its commands store, home all zeros before it is set; the
//! answer to an item with no upload in progress; PX4 keeping its current item when the same
//! mission comes again.
#![allow(
    deprecated,
    reason = "GLOBAL_RELATIVE_ALT_INT: what ground stations send"
)]

use mavlink::dialects::common::*;

use super::plan_tests::{GCS, Gcs, ack, download, mission, upload, wp};
use crate::stack::{SetCurrent, Stack};

fn with(
    mut it: MISSION_ITEM_INT_DATA,
    params: [f32; 4],
    autocontinue: u8,
) -> MISSION_ITEM_INT_DATA {
    [it.param1, it.param2, it.param3, it.param4] = params;
    it.autocontinue = autocontinue;
    it
}

fn shape(it: &MISSION_ITEM_INT_DATA) -> (MavCmd, MavFrame, [f32; 4], i32, f32, u8, u8) {
    (
        it.command,
        it.frame,
        [it.param1, it.param2, it.param3, it.param4],
        it.x,
        it.z,
        it.current,
        it.autocontinue,
    )
}

#[test]
fn px4_downloads_report_int_frames_per_command_params_and_current_from_the_current_seq() {
    use MavCmd::*;
    use MavFrame::*;
    let mut g = Gcs::new(Stack::Px4);
    let m = [
        with(
            wp(MAV_CMD_NAV_TAKEOFF, MAV_FRAME_GLOBAL_RELATIVE_ALT, 0, 20.0),
            [15.0, 1.0, 2.0, 0.0],
            1,
        ),
        with(
            wp(MAV_CMD_NAV_WAYPOINT, MAV_FRAME_GLOBAL, 4_000, 500.0),
            [2.0, 3.0, 7.0, -90.0],
            0,
        ),
        with(
            wp(
                MAV_CMD_NAV_LOITER_TIME,
                MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                9_000,
                25.0,
            ),
            [10.0, 0.5, 30.0, 0.0],
            1,
        ),
        with(
            wp(MAV_CMD_NAV_RETURN_TO_LAUNCH, MAV_FRAME_MISSION, 0, 0.0),
            [3.0, 0.0, 0.0, 0.0],
            1,
        ),
    ];
    let (result, _) = ack(&upload(&mut g, &m));
    assert_eq!(result, MavMissionResult::MAV_MISSION_ACCEPTED);
    let a = g
        .server
        .store_mut()
        .set_current(SetCurrent::Command(1.0, 0.0));
    assert_eq!(a.current, Some(1));
    let (_, back) = download(&mut g);
    let x0 = 473_977_420;
    assert_eq!(
        back.iter().map(shape).collect::<Vec<_>>(),
        [
            (
                MAV_CMD_NAV_TAKEOFF,
                MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                [0.0, 0.0, 0.0, 0.0],
                x0,
                20.0,
                0,
                1
            ),
            // `yaw` wrap_2pi: -90 comes back 270; param3 not kept.
            (
                MAV_CMD_NAV_WAYPOINT,
                MAV_FRAME_GLOBAL_INT,
                [2.0, 3.0, 0.0, back[1].param4],
                x0 + 4_000,
                500.0,
                1,
                0
            ),
            (
                MAV_CMD_NAV_LOITER_TIME,
                MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                [10.0, 1.0, 30.0, 0.0],
                x0 + 9_000,
                25.0,
                0,
                1
            ),
            (
                MAV_CMD_NAV_RETURN_TO_LAUNCH,
                MAV_FRAME_MISSION,
                [3.0, 0.0, 0.0, 0.0],
                x0,
                0.0,
                0,
                1
            ),
        ]
    );
    assert!((back[1].param4 - 270.0).abs() < 1e-3, "{}", back[1].param4);
}

#[test]
fn ardupilot_downloads_report_frames_0_3_10_autocontinue_1_and_only_the_params_it_stores() {
    use MavCmd::*;
    use MavFrame::*;
    let mut g = Gcs::new(Stack::ArduPilot);
    let m = [
        wp(MAV_CMD_NAV_WAYPOINT, MAV_FRAME_GLOBAL_INT, 0, 488.0),
        with(
            wp(
                MAV_CMD_NAV_TAKEOFF,
                MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                0,
                20.123,
            ),
            [15.0, 1.0, 2.0, 0.0],
            0,
        ),
        with(
            wp(MAV_CMD_NAV_WAYPOINT, MAV_FRAME_GLOBAL_INT, 4_000, 500.0),
            [2.5, 3.0, 7.0, 90.0],
            0,
        ),
        wp(
            MAV_CMD_NAV_WAYPOINT,
            MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
            6_000,
            30.0,
        ),
        with(
            wp(
                MAV_CMD_NAV_LOITER_UNLIM,
                MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                8_000,
                30.0,
            ),
            [1.0, 2.0, -40.5, 9.0],
            1,
        ),
        // RTL with a position frame and a point: not stored in a location.
        with(
            wp(
                MAV_CMD_NAV_RETURN_TO_LAUNCH,
                MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                9_000,
                20.0,
            ),
            [1.0, 0.0, 0.0, 0.0],
            0,
        ),
    ];
    let (result, _) = ack(&upload(&mut g, &m));
    assert_eq!(result, MavMissionResult::MAV_MISSION_ACCEPTED);
    let (_, back) = download(&mut g);
    let x0 = 473_977_420;
    let got: Vec<_> = back.iter().skip(1).map(shape).collect();
    assert_eq!(
        got,
        [
            (
                MAV_CMD_NAV_TAKEOFF,
                MAV_FRAME_GLOBAL_RELATIVE_ALT,
                [15.0, 0.0, 0.0, 0.0],
                x0,
                2012.0_f32 * 0.01,
                0,
                1
            ),
            // Copter keeps a waypoint's delay, truncated to whole seconds (`cmd.p1`).
            (
                MAV_CMD_NAV_WAYPOINT,
                MAV_FRAME_GLOBAL,
                [2.0, 0.0, 0.0, 0.0],
                x0 + 4_000,
                500.0,
                0,
                1
            ),
            (
                MAV_CMD_NAV_WAYPOINT,
                MAV_FRAME_GLOBAL_TERRAIN_ALT,
                [0.0; 4],
                x0 + 6_000,
                30.0,
                0,
                1
            ),
            (
                MAV_CMD_NAV_LOITER_UNLIM,
                MAV_FRAME_GLOBAL_RELATIVE_ALT,
                [0.0, 0.0, -40.0, 0.0],
                x0 + 8_000,
                30.0,
                0,
                1
            ),
            (
                MAV_CMD_NAV_RETURN_TO_LAUNCH,
                MAV_FRAME_GLOBAL,
                [0.0; 4],
                0,
                0.0,
                0,
                1
            ),
        ]
    );
}

fn stray(seq: u16) -> MavMessage {
    let it = wp(
        MavCmd::MAV_CMD_NAV_WAYPOINT,
        MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        0,
        20.0,
    );
    MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA { seq, ..it })
}

#[test]
fn a_stray_mission_item_outside_an_upload_gets_mav_mission_error() {
    let mut px4 = Gcs::new(Stack::Px4);
    let r = px4.send(stray(3));
    assert!(
        matches!(&r[..], [MavMessage::STATUSTEXT(t), MavMessage::MISSION_ACK(a)]
            if t.text.to_str().is_ok_and(|s| s.starts_with("IGN MISSION_ITEM: No transfer"))
            && a.mavtype == MavMissionResult::MAV_MISSION_ERROR),
        "{r:?}"
    );
    // The last item again (our ACK lost) is still accepted again.
    let m = mission(4_000);
    upload(&mut px4, &m);
    let last = MISSION_ITEM_INT_DATA {
        seq: 3,
        ..m[3].clone()
    };
    let r = px4.send(MavMessage::MISSION_ITEM_INT(last.clone()));
    assert_eq!(ack(&r).0, MavMissionResult::MAV_MISSION_ACCEPTED);
    // ArduPilot: not receiving, MAV_MISSION_ERROR, whatever the item.
    let mut ap = Gcs::new(Stack::ArduPilot);
    let r = ap.send(stray(3));
    assert!(matches!(&r[..], [MavMessage::MISSION_ACK(_)]), "{r:?}");
    assert_eq!(ack(&r).0, MavMissionResult::MAV_MISSION_ERROR);
    upload(&mut ap, &m);
    assert_eq!(
        ack(&ap.send(MavMessage::MISSION_ITEM_INT(last))).0,
        MavMissionResult::MAV_MISSION_ERROR
    );
}

#[test]
fn px4_reuploading_the_same_mission_keeps_the_current_item() {
    let mut g = Gcs::new(Stack::Px4);
    let m = mission(4_000);
    let (_, id) = ack(&upload(&mut g, &m));
    g.server
        .store_mut()
        .set_current(SetCurrent::Command(2.0, 0.0));
    let (_, again) = ack(&upload(&mut g, &m));
    assert_eq!(again, id);
    assert_eq!(
        g.server.plan().current(),
        2,
        "the same CRC: no update_active_mission"
    );
    // Another autocontinue is another mission (`crc32_for_mission_item` covers it).
    let mut other = m.clone();
    other[1].autocontinue = 0;
    let (_, changed) = ack(&upload(&mut g, &other));
    assert_ne!(changed, id);
    assert_eq!(g.server.plan().current(), 0);
}

#[test]
fn ardupilot_item_0_before_home_is_set_is_all_zeros() {
    let mut g = Gcs::new(Stack::ArduPilot);
    let mut late = crate::fence::tests::earth();
    late.origin_after = 100.0;
    let ask = MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
        seq: 0,
        target_system: 1,
        target_component: 1,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
    });
    let mut item0 = |t: f64| {
        let mut out = Vec::new();
        g.server.handle(&ask, t, 7, GCS, &late, &mut out);
        match out
            .first()
            .and_then(|(_, w)| crate::codec::sent_mission_item(w))
        {
            Some((raw, _, _)) => (raw.x, raw.y, raw.z),
            None => panic!("{out:?}"),
        }
    };
    assert_eq!(
        item0(1.0),
        (0, 0, 0.0),
        "`ahrs.get_home()` before home is set"
    );
    assert_ne!(item0(101.0).0, 0, "home once set");
}
