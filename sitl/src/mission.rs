//! The mission protocol's server for `mission_type` FENCE, one per vehicle: upload
//! (MISSION_COUNT, then MISSION_REQUEST_INT for each item in turn, MISSION_ACK with the new
//! fence id), download (MISSION_REQUEST_LIST, MISSION_REQUEST_INT or the deprecated
//! MISSION_REQUEST, answered with MISSION_ITEM_INT) and MISSION_CLEAR_ALL. One transfer at a
//! time: a new MISSION_COUNT restarts it. An upload whose next item does not come asks for it
//! again, and gives up after a while, as each stack does (see [`MissionProtocol`]). Other mission
//! types are not served (no reply):
//! the SITL flies no missions. Pure: time is passed in, replies are appended with the peer
//! they go to. The stored fence changes only when a whole upload is accepted.
//!
//! An item whose command the dialect lacks (ArduPilot's home circle, 5005) is served as a
//! MISSION_ITEM_INT written by its wire layout ([`Wire::MissionItem`]).
//!
//! May import: `codec`, `earth`, `fence`, `telemetry`, `stack`. Never `core`, which serves it.

#[allow(deprecated)]
use mavlink::dialects::common::MISSION_REQUEST_DATA;
use mavlink::dialects::common::{
    MISSION_ACK_DATA, MISSION_COUNT_DATA, MISSION_ITEM_INT_DATA, MISSION_REQUEST_INT_DATA,
    MavMessage, MavMissionResult, MavMissionType, MavSeverity,
};

use crate::codec::{RawMissionItem, Wire};
use crate::earth::Earth;
use crate::fence::{Fence, FenceItem, check_item, cmd};
use crate::stack::{MissionProtocol, Stack};
use crate::telemetry::statustext;

const FENCE: MavMissionType = MavMissionType::MAV_MISSION_TYPE_FENCE;

struct Upload<P> {
    peer: P,
    requester: (u8, u8),
    count: u16,
    items: Vec<FenceItem>,
    heard: f64,
    asked: f64,
}

/// The fence and its transfer.
pub struct FenceServer<P> {
    fence: Fence,
    upload: Option<Upload<P>>,
    /// Whether the stack reports fence ids (PX4 does; ArduPilot has none: 0).
    ids: bool,
    protocol: MissionProtocol,
}

impl<P: Copy> FenceServer<P> {
    /// A server holding `fence`, behaving as `stack` (PX4 reports fence ids, ArduPilot none).
    pub fn new(fence: Fence, stack: Stack) -> Self {
        FenceServer {
            fence,
            upload: None,
            ids: stack.personality().fence_ids(),
            protocol: stack.personality().mission_protocol(),
        }
    }

    /// The stored fence.
    pub fn fence(&self) -> &Fence {
        &self.fence
    }

    /// The fence id as reported (MISSION_CURRENT.fence_id, opaque_id): 0 without a fence or
    /// for a stack without fence ids.
    pub fn fence_id(&self) -> u32 {
        if self.ids { self.fence.id() } else { 0 }
    }

    /// Whether an upload is in progress.
    pub fn uploading(&self) -> bool {
        self.upload.is_some()
    }

    /// Handles `msg` from `peer` (system, component `requester`) at time `t`; replies go to
    /// `out`. Returns whether the stored fence changed. Messages of other mission types and
    /// other messages are ignored.
    pub fn handle(
        &mut self,
        msg: &MavMessage,
        t: f64,
        peer: P,
        requester: (u8, u8),
        earth: &Earth,
        out: &mut Vec<(P, Wire)>,
    ) -> bool {
        match msg {
            MavMessage::MISSION_COUNT(d) if d.mission_type == FENCE => {
                if d.count == 0 {
                    self.upload = None;
                    self.fence = Fence::default();
                    out.push((
                        peer,
                        self.ack(requester, MavMissionResult::MAV_MISSION_ACCEPTED),
                    ));
                    return true;
                }
                self.upload = Some(Upload {
                    peer,
                    requester,
                    count: d.count,
                    items: Vec::with_capacity(usize::from(d.count)),
                    heard: t,
                    asked: t,
                });
                out.push((peer, request(0, requester)));
            }
            MavMessage::MISSION_ITEM_INT(d) if d.mission_type == FENCE => {
                return self.item(d, t, peer, requester, earth, out);
            }
            MavMessage::MISSION_REQUEST_LIST(d) if d.mission_type == FENCE => {
                out.push((
                    peer,
                    MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                        count: u16::try_from(self.fence.items().len()).unwrap_or(u16::MAX),
                        target_system: requester.0,
                        target_component: requester.1,
                        mission_type: FENCE,
                        opaque_id: self.fence_id(),
                    })
                    .into(),
                ));
            }
            MavMessage::MISSION_REQUEST_INT(d) if d.mission_type == FENCE => {
                out.push((peer, self.item_for(d.seq, requester)));
            }
            #[allow(deprecated)] // PX4 still answers it, with MISSION_ITEM_INT
            MavMessage::MISSION_REQUEST(d) if d.mission_type == FENCE => {
                out.push((peer, self.item_for(d.seq, requester)));
            }
            MavMessage::MISSION_CLEAR_ALL(d) if d.mission_type == FENCE => {
                self.upload = None;
                let had = !self.fence.is_empty();
                self.fence = Fence::default();
                out.push((
                    peer,
                    self.ack(requester, MavMissionResult::MAV_MISSION_ACCEPTED),
                ));
                return had;
            }
            // The client's MISSION_ACK ends a download; nothing to answer.
            _ => {}
        }
        false
    }

    /// At time `t`: asks again for the item an upload waits for (every
    /// [`MissionProtocol::retry_s`]), or drops an upload that took no item for
    /// [`MissionProtocol::timeout_s`], telling its peer as the stack does.
    pub fn tick(&mut self, t: f64, out: &mut Vec<(P, Wire)>) {
        let p = self.protocol;
        let Some(u) = self.upload.as_mut() else {
            return;
        };
        if t - u.heard > p.timeout_s {
            let (peer, requester) = (u.peer, u.requester);
            self.upload = None;
            let said = if p.ardupilot {
                self.ack(requester, MavMissionResult::MAV_MISSION_OPERATION_CANCELLED)
            } else {
                statustext(MavSeverity::MAV_SEVERITY_CRITICAL, "Operation timeout").into()
            };
            out.push((peer, said));
        } else if t - u.asked > p.retry_s {
            u.asked = t;
            let seq = u.items.len() as u16;
            let again = if p.ardupilot {
                request_deprecated(seq, u.requester)
            } else {
                request(seq, u.requester)
            };
            out.push((u.peer, again));
        }
    }

    fn item(
        &mut self,
        d: &MISSION_ITEM_INT_DATA,
        t: f64,
        peer: P,
        requester: (u8, u8),
        earth: &Earth,
        out: &mut Vec<(P, Wire)>,
    ) -> bool {
        let it = FenceItem {
            command: cmd(d.command),
            frame: d.frame,
            param1: d.param1,
            x: d.x,
            y: d.y,
            z: d.z,
        };
        let Some(u) = self.upload.as_mut() else {
            // The last item again: our ACK was lost; say it again.
            let n = self.fence.items().len();
            if n > 0 && usize::from(d.seq) == n - 1 && self.fence.items()[n - 1] == it {
                out.push((
                    peer,
                    self.ack(requester, MavMissionResult::MAV_MISSION_ACCEPTED),
                ));
            }
            return false;
        };
        let expected = u.items.len();
        if usize::from(d.seq) != expected {
            // A duplicate or an item out of turn: ask again for the one we need.
            u.heard = t;
            u.asked = t;
            out.push((u.peer, request(expected as u16, u.requester)));
            return false;
        }
        if let Err(e) = check_item(expected, &it) {
            let requester = u.requester;
            self.upload = None;
            out.push((peer, self.ack(requester, e.result)));
            return false;
        }
        u.items.push(it);
        u.heard = t;
        u.asked = t;
        if u.items.len() < usize::from(u.count) {
            out.push((u.peer, request(u.items.len() as u16, u.requester)));
            return false;
        }
        let Some(u) = self.upload.take() else {
            return false;
        };
        match Fence::new(u.items, earth) {
            Ok(f) => {
                self.fence = f;
                out.push((
                    peer,
                    self.ack(u.requester, MavMissionResult::MAV_MISSION_ACCEPTED),
                ));
                true
            }
            Err(e) => {
                out.push((peer, self.ack(u.requester, e.result)));
                false
            }
        }
    }

    fn item_for(&self, seq: u16, requester: (u8, u8)) -> Wire {
        let Some(it) = self.fence.items().get(usize::from(seq)) else {
            return self.ack(requester, MavMissionResult::MAV_MISSION_INVALID_SEQUENCE);
        };
        let raw = RawMissionItem {
            params: [it.param1, 0.0, 0.0, 0.0],
            x: it.x,
            y: it.y,
            z: it.z,
            seq,
            command: it.command,
            target_system: requester.0,
            target_component: requester.1,
            frame: it.frame as u8,
            mission_type: FENCE as u8,
        };
        match crate::codec::dialect_message(&raw) {
            Some(msg) => msg.into(),
            None => Wire::MissionItem(raw),
        }
    }

    fn ack(&self, requester: (u8, u8), result: MavMissionResult) -> Wire {
        Wire::Msg(MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system: requester.0,
            target_component: requester.1,
            mavtype: result,
            mission_type: FENCE,
            opaque_id: if result == MavMissionResult::MAV_MISSION_ACCEPTED {
                self.fence_id()
            } else {
                0
            },
        }))
    }
}

/// MISSION_REQUEST, deprecated for MISSION_REQUEST_INT but what ArduPilot's retries send.
#[allow(deprecated)]
fn request_deprecated(seq: u16, requester: (u8, u8)) -> Wire {
    Wire::Msg(MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
        seq,
        target_system: requester.0,
        target_component: requester.1,
        mission_type: FENCE,
    }))
}

fn request(seq: u16, requester: (u8, u8)) -> Wire {
    Wire::Msg(MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
        seq,
        target_system: requester.0,
        target_component: requester.1,
        mission_type: FENCE,
    }))
}

#[cfg(test)]
mod tests;
