//! The mission server (`mission_type` MISSION) as each personality serves it: upload and
//! download round trips, ArduPilot's home item, PX4's mission id, the count bound, the stack's
//! refusals at upload and the set-current answers.
#![allow(
    deprecated,
    reason = "GLOBAL_RELATIVE_ALT_INT: what ground stations send"
)]

use mavlink::dialects::common::*;

use super::*;
use crate::fence::tests::earth;
use crate::stack::{SetCurrent, Stack};

pub(super) const GCS: (u8, u8) = (245, 190);
const MISSION: MavMissionType = MavMissionType::MAV_MISSION_TYPE_MISSION;

pub(super) struct Gcs {
    pub(super) server: MissionServer<u8>,
    pub(super) out: Vec<(u8, Wire)>,
    pub(super) t: f64,
}

impl Gcs {
    pub(super) fn new(stack: Stack) -> Self {
        Gcs {
            server: MissionServer::new(Plan::new(stack)),
            out: Vec::new(),
            t: 0.0,
        }
    }

    pub(super) fn send(&mut self, msg: MavMessage) -> Vec<MavMessage> {
        self.t += 0.1;
        self.out.clear();
        self.server
            .handle(&msg, self.t, 7, GCS, &earth(), &mut self.out);
        self.out
            .drain(..)
            .map(|(_, w)| match w {
                Wire::Msg(m) => m,
                w @ Wire::Raw { .. } => panic!("not a dialect item: {w:?}"),
            })
            .collect()
    }
}

pub(super) fn wp(command: MavCmd, frame: MavFrame, north: i32, z: f32) -> MISSION_ITEM_INT_DATA {
    MISSION_ITEM_INT_DATA {
        param1: 0.0,
        x: 473_977_420 + north,
        y: 85_455_940,
        z,
        command,
        target_system: 1,
        target_component: 1,
        frame,
        mission_type: MISSION,
        autocontinue: 1,
        ..Default::default()
    }
}

/// Take-off, two waypoints, RTL (in the frame PX4 takes it in): a QGC-style mission.
pub(super) fn mission(first_north: i32) -> Vec<MISSION_ITEM_INT_DATA> {
    use MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT as REL;
    vec![
        wp(MavCmd::MAV_CMD_NAV_TAKEOFF, REL, 0, 20.0),
        wp(MavCmd::MAV_CMD_NAV_WAYPOINT, REL, first_north, 20.0),
        wp(MavCmd::MAV_CMD_NAV_WAYPOINT, REL, 9_000, 25.0),
        wp(
            MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH,
            MavFrame::MAV_FRAME_MISSION,
            0,
            0.0,
        ),
    ]
}

pub(super) fn count(n: u16) -> MavMessage {
    MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: n,
        target_system: 1,
        target_component: 1,
        mission_type: MISSION,
        opaque_id: 0,
    })
}

/// Uploads `items`; the replies to the last one.
pub(super) fn upload(g: &mut Gcs, items: &[MISSION_ITEM_INT_DATA]) -> Vec<MavMessage> {
    let r = g.send(count(items.len() as u16));
    assert!(
        matches!(r.as_slice(), [MavMessage::MISSION_REQUEST_INT(q)] if q.seq == 0),
        "{r:?}"
    );
    let mut last = Vec::new();
    for (k, it) in items.iter().enumerate() {
        let it = MISSION_ITEM_INT_DATA {
            seq: k as u16,
            ..it.clone()
        };
        last = g.send(MavMessage::MISSION_ITEM_INT(it));
        if k + 1 < items.len() {
            let want = k as u16 + 1;
            assert!(
                matches!(last.as_slice(), [MavMessage::MISSION_REQUEST_INT(q)] if q.seq == want),
                "{last:?}"
            );
        }
    }
    last
}

pub(super) fn ack(r: &[MavMessage]) -> (MavMissionResult, u32) {
    match r.first() {
        Some(MavMessage::MISSION_ACK(a)) => {
            assert_eq!(a.mission_type, MISSION);
            (a.mavtype, a.opaque_id)
        }
        other => panic!("not an ack: {other:?}"),
    }
}

/// Downloads the mission: MISSION_COUNT's count and opaque id, and the items.
pub(super) fn download(g: &mut Gcs) -> (u32, Vec<MISSION_ITEM_INT_DATA>) {
    let r = g.send(MavMessage::MISSION_REQUEST_LIST(
        MISSION_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
            mission_type: MISSION,
        },
    ));
    let [MavMessage::MISSION_COUNT(c)] = r.as_slice() else {
        panic!("{r:?}")
    };
    let (n, id) = (c.count, c.opaque_id);
    let items = (0..n)
        .map(|seq| {
            let r = g.send(MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                seq,
                target_system: 1,
                target_component: 1,
                mission_type: MISSION,
            }));
            match r.as_slice() {
                [MavMessage::MISSION_ITEM_INT(d)] => {
                    assert_eq!(
                        (d.seq, d.target_system, d.target_component),
                        (seq, 245, 190)
                    );
                    d.clone()
                }
                other => panic!("{other:?}"),
            }
        })
        .collect();
    (id, items)
}

fn same(a: &MISSION_ITEM_INT_DATA, b: &MISSION_ITEM_INT_DATA) -> bool {
    (
        a.command, a.frame, a.x, a.y, a.z, a.param1, a.param2, a.param3, a.param4,
    ) == (
        b.command, b.frame, b.x, b.y, b.z, b.param1, b.param2, b.param3, b.param4,
    )
}

#[test]
fn a_mission_uploaded_to_px4_downloads_back_as_uploaded_with_its_id() {
    let mut g = Gcs::new(Stack::Px4);
    let m = mission(4_000);
    let (result, id) = ack(&upload(&mut g, &m));
    assert_eq!(result, MavMissionResult::MAV_MISSION_ACCEPTED);
    assert_ne!(id, 0, "PX4 acks with the mission's CRC");
    let (count_id, back) = download(&mut g);
    assert_eq!(count_id, id, "MISSION_COUNT carries the same id");
    assert_eq!(back.len(), m.len());
    for (a, b) in m.iter().zip(&back) {
        assert!(same(a, b), "{a:?} came back as {b:?}");
    }
    let MavMessage::MISSION_CURRENT(c) = g.server.plan().mission_current(0) else {
        panic!()
    };
    assert_eq!((c.seq, c.total, c.mission_id), (0, 4, id));
    assert_eq!(c.mission_state, MissionState::MISSION_STATE_NOT_STARTED);
}

#[test]
fn ardupilot_serves_home_as_item_0_and_the_rest_as_it_stores_them() {
    let mut g = Gcs::new(Stack::ArduPilot);
    let m = mission(4_000);
    let r = upload(&mut g, &m);
    assert_eq!(
        ack(&r),
        (MavMissionResult::MAV_MISSION_ACCEPTED, 0),
        "no ids"
    );
    assert!(
        matches!(r.get(1), Some(MavMessage::STATUSTEXT(s)) if s.text.to_str().is_ok_and(|t| t.starts_with("Flight plan received"))),
        "{r:?}"
    );
    let (id, back) = download(&mut g);
    assert_eq!((id, back.len()), (0, 4));
    let home = &back[0];
    assert_eq!(
        (home.command, home.frame, home.x, home.y, home.z),
        (
            MavCmd::MAV_CMD_NAV_WAYPOINT,
            MavFrame::MAV_FRAME_GLOBAL,
            473_977_420,
            85_455_940,
            488.0
        ),
        "item 0 is home, not the take-off uploaded there"
    );
    assert_eq!(g.server.plan().items()[0].command, 22, "stored as uploaded");
    // `mission_cmd_to_mavlink_int`: never an `_INT` frame; RTL has no location (frame 0).
    for (a, b) in m.iter().zip(&back).skip(1) {
        let want = if a.command == MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH {
            let frame = MavFrame::MAV_FRAME_GLOBAL;
            MISSION_ITEM_INT_DATA {
                frame,
                x: 0,
                y: 0,
                ..a.clone()
            }
        } else {
            let frame = MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT;
            MISSION_ITEM_INT_DATA { frame, ..a.clone() }
        };
        assert!(same(&want, b), "{a:?} came back as {b:?}");
    }
    let MavMessage::MISSION_CURRENT(c) = g.server.plan().mission_current(0) else {
        panic!()
    };
    assert_eq!((c.total, c.mission_id), (3, 0), "home is not counted");
}

#[test]
fn ardupilot_answers_a_request_for_item_0_of_an_empty_mission_with_home() {
    let mut g = Gcs::new(Stack::ArduPilot);
    let r = g.send(MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
        seq: 0,
        target_system: 1,
        target_component: 1,
        mission_type: MISSION,
    }));
    assert!(
        matches!(r.as_slice(), [MavMessage::MISSION_ITEM_INT(d)] if d.z == 488.0),
        "{r:?}"
    );
    let r = g.send(MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
        seq: 3,
        target_system: 1,
        target_component: 1,
        mission_type: MISSION,
    }));
    assert!(
        matches!(r.as_slice(), [MavMessage::MISSION_COUNT(c), MavMessage::MISSION_ACK(a)]
            if c.count == 0 && a.mavtype == MavMissionResult::MAV_MISSION_ERROR),
        "{r:?}"
    );
}

#[test]
fn px4_mission_id_changes_with_a_new_mission_and_not_with_the_same_one() {
    let mut g = Gcs::new(Stack::Px4);
    let (_, a) = ack(&upload(&mut g, &mission(4_000)));
    let (_, again) = ack(&upload(&mut g, &mission(4_000)));
    let (_, b) = ack(&upload(&mut g, &mission(5_000)));
    assert_eq!(a, again);
    assert_ne!(a, b, "one waypoint moved");
    let MavMessage::MISSION_CURRENT(c) = g.server.plan().mission_current(0) else {
        panic!()
    };
    assert_eq!(c.mission_id, b);
    let r = g.send(MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
        target_system: 1,
        target_component: 1,
        mission_type: MISSION,
    }));
    assert_eq!(ack(&r).0, MavMissionResult::MAV_MISSION_ACCEPTED);
    let MavMessage::MISSION_CURRENT(c) = g.server.plan().mission_current(0) else {
        panic!()
    };
    assert_eq!((c.mission_id, c.total), (0, u16::MAX), "no mission");
    assert_eq!(c.mission_state, MissionState::MISSION_STATE_UNKNOWN);
}

#[test]
fn an_absurd_count_is_refused_with_no_space_as_each_stack_does() {
    for (stack, max, text) in [(Stack::Px4, 2000, false), (Stack::ArduPilot, 700, true)] {
        let mut g = Gcs::new(stack);
        let r = g.send(count(max + 1));
        assert_eq!(
            ack(&r).0,
            MavMissionResult::MAV_MISSION_NO_SPACE,
            "{stack:?}"
        );
        assert_eq!(r.len() == 2, text, "{stack:?}: {r:?}");
        assert!(!g.server.uploading());
        let r = g.send(count(max));
        assert!(
            matches!(r.as_slice(), [MavMessage::MISSION_REQUEST_INT(_)]),
            "{r:?}"
        );
    }
}

#[test]
fn an_item_the_stack_refuses_ends_the_upload_with_its_result_and_keeps_the_mission() {
    let mut g = Gcs::new(Stack::Px4);
    let (_, id) = ack(&upload(&mut g, &mission(4_000)));
    let mut bad = mission(5_000);
    bad[3].frame = MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT;
    let r = upload_until_refused(&mut g, &bad);
    assert_eq!(
        ack(&r).0,
        MavMissionResult::MAV_MISSION_UNSUPPORTED,
        "PX4's RTL has no position"
    );
    assert!(!g.server.uploading());
    assert_eq!(g.server.store().id(), id, "the old mission stays");
    // ArduPilot takes that RTL (its frame is not looked at past the command switch).
    let mut g = Gcs::new(Stack::ArduPilot);
    assert_eq!(
        ack(&upload(&mut g, &bad)).0,
        MavMissionResult::MAV_MISSION_ACCEPTED
    );
}

fn upload_until_refused(g: &mut Gcs, items: &[MISSION_ITEM_INT_DATA]) -> Vec<MavMessage> {
    g.send(count(items.len() as u16));
    for (k, it) in items.iter().enumerate() {
        let r = g.send(MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
            seq: k as u16,
            ..it.clone()
        }));
        if matches!(r.first(), Some(MavMessage::MISSION_ACK(_))) {
            return r;
        }
    }
    panic!("every item taken")
}

#[test]
fn px4_starts_at_the_item_uploaded_as_current() {
    let mut g = Gcs::new(Stack::Px4);
    let mut m = mission(4_000);
    m[2].current = 1;
    upload(&mut g, &m);
    assert_eq!(g.server.plan().current(), 2);
}

#[test]
fn a_set_current_moves_the_item_mission_current_reports() {
    for stack in [Stack::Px4, Stack::ArduPilot] {
        let mut g = Gcs::new(stack);
        upload(&mut g, &mission(4_000));
        let a = g
            .server
            .store_mut()
            .set_current(SetCurrent::Command(2.0, 0.0));
        assert_eq!(
            (a.result, a.current),
            (MavResult::MAV_RESULT_ACCEPTED, Some(2))
        );
        let MavMessage::MISSION_CURRENT(c) = g.server.plan().mission_current(0) else {
            panic!()
        };
        assert_eq!(c.seq, 2, "{stack:?}");
        let a = g
            .server
            .store_mut()
            .set_current(SetCurrent::Command(4.0, 0.0));
        assert_ne!(
            a.result,
            MavResult::MAV_RESULT_ACCEPTED,
            "{stack:?}: past the end"
        );
        assert_eq!(g.server.plan().current(), 2);
    }
}

#[test]
fn a_mission_file_is_checked_as_an_upload_is() {
    let items: Vec<_> = mission(4_000)
        .iter()
        .enumerate()
        .map(|(k, d)| RawMissionItem {
            seq: k as u16,
            ..super::item_in(d).raw
        })
        .collect();
    let plan = Plan::with_items(Stack::Px4, items.clone()).expect("PX4 takes it");
    assert_ne!(plan.id(), 0);
    let mut bad = items;
    bad[1].frame = 1;
    assert_eq!(
        Plan::with_items(Stack::Px4, bad).err(),
        Some((1, MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME))
    );
}
