use mavlink::dialects::common::*;

use super::*;
use crate::fence::tests::{earth, square};
use crate::fence::{Fence, FenceItem};
use crate::stack::Stack;

const GCS: (u8, u8) = (245, 190);
const FENCE: MavMissionType = MavMissionType::MAV_MISSION_TYPE_FENCE;
const EXCL: MavCmd = MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION;

fn count(n: u16) -> MavMessage {
    MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: n,
        target_system: 1,
        target_component: 1,
        mission_type: FENCE,
        opaque_id: 0,
    })
}

fn item_msg(seq: u16, it: &FenceItem) -> MavMessage {
    MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
        param1: it.param1,
        x: it.x,
        y: it.y,
        z: it.z,
        seq,
        command: crate::codec::mav_cmd(it.command).expect("a command of the dialect"),
        target_system: 1,
        target_component: 1,
        frame: it.frame,
        mission_type: FENCE,
        ..Default::default()
    })
}

/// A reply of the dialect (every reply but an item of a command it lacks).
fn dialect_msg(w: Wire) -> MavMessage {
    match w {
        Wire::Msg(m) => m,
        w @ Wire::Raw { .. } => panic!("an item the dialect cannot express: {w:?}"),
    }
}

struct Gcs {
    server: FenceServer<u8>,
    out: Vec<(u8, Wire)>,
    t: f64,
}

impl Gcs {
    fn new(stack: Stack) -> Self {
        Gcs {
            server: FenceServer::new(Fence::default(), stack),
            out: Vec::new(),
            t: 0.0,
        }
    }

    /// Sends `msg`, returns the replies.
    fn send(&mut self, msg: MavMessage) -> Vec<MavMessage> {
        self.t += 0.1;
        self.out.clear();
        self.server
            .handle(&msg, self.t, 7, GCS, &earth(), &mut self.out);
        assert!(self.out.iter().all(|(p, _)| *p == 7));
        self.out.drain(..).map(|(_, m)| dialect_msg(m)).collect()
    }
}

fn requested(replies: &[MavMessage]) -> Vec<u16> {
    replies
        .iter()
        .map(|m| match m {
            MavMessage::MISSION_REQUEST_INT(r) => {
                assert_eq!(
                    (r.mission_type, r.target_system, r.target_component),
                    (FENCE, 245, 190)
                );
                r.seq
            }
            other => panic!("not a request: {other:?}"),
        })
        .collect()
}

fn acked(replies: &[MavMessage]) -> (MavMissionResult, u32) {
    match replies {
        [MavMessage::MISSION_ACK(a)] => {
            assert_eq!(a.mission_type, FENCE);
            (a.mavtype, a.opaque_id)
        }
        other => panic!("not one ack: {other:?}"),
    }
}

/// Sends `items` from `first` on, each after the request for it; the result of the final ACK.
fn send_from(g: &mut Gcs, items: &[FenceItem], first: u16) -> MavMissionResult {
    let last = items.len() as u16 - 1;
    for k in first..last {
        assert_eq!(
            requested(&g.send(item_msg(k, &items[usize::from(k)]))),
            [k + 1]
        );
    }
    acked(&g.send(item_msg(last, &items[usize::from(last)]))).0
}

fn upload(g: &mut Gcs, items: &[FenceItem]) -> (MavMissionResult, u32) {
    assert_eq!(requested(&g.send(count(items.len() as u16))), [0]);
    for (k, it) in items.iter().enumerate() {
        let r = g.send(item_msg(k as u16, it));
        if k + 1 < items.len() {
            assert_eq!(requested(&r), [k as u16 + 1]);
        } else {
            return acked(&r);
        }
    }
    unreachable!("no items")
}

#[test]
fn an_upload_requests_each_item_and_acks_with_the_fence_id() {
    let mut g = Gcs::new(Stack::Px4);
    let sq = square(EXCL, 30.0, 50.0, -10.0, 10.0);
    let (result, id) = upload(&mut g, &sq);
    assert_eq!(result, MavMissionResult::MAV_MISSION_ACCEPTED);
    assert_eq!(id, g.server.fence().id());
    assert_ne!(id, 0);
    assert_eq!(g.server.fence_id(), id);
    assert_eq!(g.server.fence().items(), &sq[..]);
    // Another fence, another id.
    let (_, id2) = upload(&mut g, &square(EXCL, 30.0, 60.0, -10.0, 10.0));
    assert_ne!(id2, id);
}

#[test]
fn a_duplicate_or_out_of_turn_item_gets_the_expected_one_requested() {
    let mut g = Gcs::new(Stack::Px4);
    let sq = square(EXCL, 30.0, 50.0, -10.0, 10.0);
    assert_eq!(requested(&g.send(count(4))), [0]);
    assert_eq!(requested(&g.send(item_msg(0, &sq[0]))), [1]);
    // Item 0 again (our request for 1 was lost): ask for 1 again.
    assert_eq!(requested(&g.send(item_msg(0, &sq[0]))), [1]);
    // Item 3 before 1: ask for 1.
    assert_eq!(requested(&g.send(item_msg(3, &sq[3]))), [1]);
    assert_eq!(
        send_from(&mut g, &sq, 1),
        MavMissionResult::MAV_MISSION_ACCEPTED
    );
    assert_eq!(g.server.fence().items(), &sq[..]);
    // The last item again (our ACK was lost): the ACK again.
    let (r, id) = acked(&g.send(item_msg(3, &sq[3])));
    assert_eq!(
        (r, id),
        (MavMissionResult::MAV_MISSION_ACCEPTED, g.server.fence_id())
    );
}

#[test]
fn count_0_clears_the_fence() {
    let mut g = Gcs::new(Stack::Px4);
    upload(&mut g, &square(EXCL, 30.0, 50.0, -10.0, 10.0));
    assert_eq!(
        acked(&g.send(count(0))),
        (MavMissionResult::MAV_MISSION_ACCEPTED, 0)
    );
    assert!(g.server.fence().is_empty());
    assert_eq!(g.server.fence_id(), 0);
}

/// A fence upload stalled after its first item at `heard`, on a server that holds `old`.
fn stalled(stack: Stack) -> (Gcs, Vec<FenceItem>, Fence, f64) {
    let mut g = Gcs::new(stack);
    let sq = square(EXCL, 30.0, 50.0, -10.0, 10.0);
    upload(&mut g, &sq);
    let old = g.server.fence().clone();
    g.send(count(4));
    g.send(item_msg(0, &sq[0]));
    let heard = g.t;
    (g, sq, old, heard)
}

fn tick(g: &mut Gcs, t: f64) -> Vec<MavMessage> {
    let mut out = Vec::new();
    g.server.tick(t, &mut out);
    out.into_iter().map(|(_, m)| dialect_msg(m)).collect()
}

#[test]
fn px4_asks_again_every_250_ms_then_times_out_after_5_s_without_an_ack() {
    let (mut g, sq, old, heard) = stalled(Stack::Px4);
    assert!(tick(&mut g, heard + 0.2).is_empty());
    assert_eq!(requested(&tick(&mut g, heard + 0.26)), [1]);
    assert!(
        tick(&mut g, heard + 0.4).is_empty(),
        "250 ms from the retry"
    );
    assert_eq!(requested(&tick(&mut g, heard + 0.52)), [1]);
    assert!(g.server.uploading());
    let said = tick(&mut g, heard + 5.01);
    assert!(
        matches!(&said[..], [MavMessage::STATUSTEXT(t)] if t.severity == MavSeverity::MAV_SEVERITY_CRITICAL),
        "{said:?}"
    );
    assert!(!g.server.uploading());
    assert_eq!(g.server.fence(), &old);
    // A late item is not taken: PX4 `handle_mission_item_both` in IDLE says so.
    let late = g.send(item_msg(1, &sq[1]));
    assert!(
        matches!(&late[..], [MavMessage::STATUSTEXT(_), MavMessage::MISSION_ACK(a)] if a.mavtype == MavMissionResult::MAV_MISSION_ERROR),
        "{late:?}"
    );
    assert_eq!(g.server.fence(), &old);
}

#[test]
fn a_retried_request_answered_completes_the_upload() {
    let (mut g, sq, _, heard) = stalled(Stack::Px4);
    assert_eq!(requested(&tick(&mut g, heard + 0.3)), [1]);
    assert_eq!(
        send_from(&mut g, &sq, 1),
        MavMissionResult::MAV_MISSION_ACCEPTED
    );
}

#[test]
#[allow(deprecated)]
fn ardupilot_asks_again_each_second_as_mission_request_then_cancels_after_8_s() {
    let (mut g, _, old, heard) = stalled(Stack::ArduPilot);
    assert!(tick(&mut g, heard + 0.9).is_empty());
    let again = tick(&mut g, heard + 1.01);
    assert!(
        matches!(&again[..], [MavMessage::MISSION_REQUEST(r)] if r.seq == 1 && r.mission_type == FENCE),
        "{again:?}"
    );
    assert!(g.server.uploading());
    assert_eq!(
        acked(&tick(&mut g, heard + 8.01)).0,
        MavMissionResult::MAV_MISSION_OPERATION_CANCELLED
    );
    assert!(!g.server.uploading());
    assert_eq!(g.server.fence(), &old);
}

#[test]
fn a_bad_item_ends_the_upload_with_its_result() {
    let mut g = Gcs::new(Stack::Px4);
    let mut sq = square(EXCL, 30.0, 50.0, -10.0, 10.0);
    sq[1].frame = MavFrame::MAV_FRAME_LOCAL_NED;
    g.send(count(4));
    g.send(item_msg(0, &sq[0]));
    let (r, _) = acked(&g.send(item_msg(1, &sq[1])));
    assert_eq!(r, MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME);
    assert!(!g.server.uploading() && g.server.fence().is_empty());
    // Counts that disagree are found when the last item is in.
    let mut odd = square(EXCL, 30.0, 50.0, -10.0, 10.0);
    odd.truncate(3);
    assert_eq!(
        upload(&mut g, &odd).0,
        MavMissionResult::MAV_MISSION_INVALID_PARAM1
    );
    assert!(g.server.fence().is_empty());
}

#[test]
fn a_download_returns_the_items_as_stored() {
    let mut g = Gcs::new(Stack::Px4);
    let sq = square(EXCL, 30.0, 50.0, -10.0, 10.0);
    upload(&mut g, &sq);
    let list = MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
        target_system: 1,
        target_component: 1,
        mission_type: FENCE,
    });
    match g.send(list).as_slice() {
        [MavMessage::MISSION_COUNT(c)] => {
            assert_eq!(
                (c.count, c.mission_type, c.opaque_id),
                (4, FENCE, g.server.fence_id())
            );
            assert_eq!((c.target_system, c.target_component), GCS);
        }
        other => panic!("{other:?}"),
    }
    for seq in 0..4u16 {
        let int = MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq,
            target_system: 1,
            target_component: 1,
            mission_type: FENCE,
        });
        #[allow(deprecated)]
        let old = MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
            seq,
            target_system: 1,
            target_component: 1,
            mission_type: FENCE,
        });
        for req in [int, old] {
            match g.send(req).as_slice() {
                [MavMessage::MISSION_ITEM_INT(d)] => {
                    let it = sq[usize::from(seq)];
                    assert_eq!(
                        (d.seq, d.mission_type, d.command, d.frame),
                        (seq, FENCE, EXCL, it.frame)
                    );
                    assert_eq!((d.param1, d.x, d.y), (it.param1, it.x, it.y));
                }
                other => panic!("{other:?}"),
            }
        }
    }
    let past = MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
        seq: 4,
        target_system: 1,
        target_component: 1,
        mission_type: FENCE,
    });
    assert_eq!(
        acked(&g.send(past)).0,
        MavMissionResult::MAV_MISSION_INVALID_SEQUENCE
    );
    // The client's final ACK is taken silently.
    let ack = MavMessage::MISSION_ACK(MISSION_ACK_DATA {
        target_system: 1,
        target_component: 1,
        mavtype: MavMissionResult::MAV_MISSION_ACCEPTED,
        mission_type: FENCE,
        opaque_id: 0,
    });
    assert!(g.send(ack).is_empty());
}

#[test]
fn the_fence_server_does_not_answer_mission_type_mission() {
    let mut g = Gcs::new(Stack::Px4);
    let m = MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: 3,
        target_system: 1,
        target_component: 1,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        opaque_id: 0,
    });
    assert!(g.send(m).is_empty());
}

#[test]
fn ardupilot_reports_no_fence_id() {
    let mut g = Gcs::new(Stack::ArduPilot);
    let (r, id) = upload(&mut g, &square(EXCL, 30.0, 50.0, -10.0, 10.0));
    assert_eq!(
        (r, id, g.server.fence_id()),
        (MavMissionResult::MAV_MISSION_ACCEPTED, 0, 0)
    );
    assert_ne!(g.server.fence().id(), 0);
}
