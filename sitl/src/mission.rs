//! The mission protocol's server, one per vehicle and mission type: [`FenceServer`] for
//! `mission_type` FENCE, [`MissionServer`] for MISSION, one [`Server`] over what each type
//! stores ([`Store`]: [`FenceStore`], [`Plan`]). Upload (MISSION_COUNT, then
//! MISSION_REQUEST_INT for each item in turn, MISSION_ACK with the new id), download
//! (MISSION_REQUEST_LIST, MISSION_REQUEST_INT or the deprecated MISSION_REQUEST, answered with
//! MISSION_ITEM_INT) and MISSION_CLEAR_ALL. One transfer at a time per type: a new
//! MISSION_COUNT restarts it. A count above the store's bound is refused with
//! MAV_MISSION_NO_SPACE. An upload whose next item does not come asks for it again, and gives up
//! after a while, as each stack does (see [`MissionProtocol`]). Rally points are not served (no
//! reply). Pure: time is passed in, replies are appended with the peer they go to. What is
//! stored changes only when a whole upload is accepted.
//!
//! A download sends each item as its stack re-encodes it ([`Store::item`]: PX4's and
//! ArduPilot's own frames and params, their `current` and `autocontinue`). An item whose
//! command the dialect lacks (ArduPilot's home circle, 5005) is served as a MISSION_ITEM_INT
//! written by its wire layout ([`Wire::Raw`]); one uploaded is read by its wire layout too
//! ([`Server::handle_item`]). An item with no upload in progress is answered as each stack
//! answers it.
//!
//! May import: `codec`, `earth`, `fence`, `telemetry`, `stack`. Never `core`, which serves it.

#[allow(deprecated)]
use mavlink::dialects::common::MISSION_REQUEST_DATA;
use mavlink::dialects::common::{
    MISSION_ACK_DATA, MISSION_COUNT_DATA, MISSION_ITEM_INT_DATA, MISSION_REQUEST_INT_DATA,
    MavMessage, MavMissionResult, MavMissionType, MavSeverity,
};

use crate::codec::{ItemIn, RawMissionItem, Wire, mission_item_wire};
use crate::earth::Earth;
use crate::stack::MissionProtocol;
use crate::telemetry::statustext;

mod plan;
mod store;

pub use plan::Plan;
pub use store::{FenceStore, Store};

/// The fence and its transfer (`mission_type` FENCE).
pub type FenceServer<P> = Server<P, FenceStore>;

/// The mission and its transfer (`mission_type` MISSION).
pub type MissionServer<P> = Server<P, Plan>;

struct Upload<P, I> {
    peer: P,
    requester: (u8, u8),
    count: u16,
    items: Vec<I>,
    /// The item flagged `current`, if any.
    current: Option<u16>,
    heard: f64,
    asked: f64,
}

/// The server of one mission type: what is stored, and the upload in progress.
pub struct Server<P, S: Store> {
    store: S,
    upload: Option<Upload<P, S::Item>>,
    protocol: MissionProtocol,
}

impl<P: Copy, S: Store> Server<P, S> {
    /// A server holding `store`, its uploads waiting as `protocol` says.
    pub fn with_store(store: S, protocol: MissionProtocol) -> Self {
        Server {
            store,
            upload: None,
            protocol,
        }
    }

    /// What is stored.
    pub fn store(&self) -> &S {
        &self.store
    }

    /// What is stored, to change outside the protocol (a set-current).
    pub fn store_mut(&mut self) -> &mut S {
        &mut self.store
    }

    /// Whether an upload is in progress.
    pub fn uploading(&self) -> bool {
        self.upload.is_some()
    }

    /// Handles `msg` from `peer` (system, component `requester`) at time `t`; replies go to
    /// `out`. Returns whether what is stored changed. Messages of other mission types and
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
        let ty = S::TYPE;
        match msg {
            MavMessage::MISSION_COUNT(d) if d.mission_type == ty => {
                self.upload = None;
                if d.count > self.store.max_items() {
                    out.push((
                        peer,
                        self.ack(requester, MavMissionResult::MAV_MISSION_NO_SPACE),
                    ));
                    if let Some(text) = self.store.too_many_text() {
                        let text = statustext(MavSeverity::MAV_SEVERITY_WARNING, &text);
                        out.push((peer, text.into()));
                    }
                    return false;
                }
                if d.count == 0 {
                    self.store.clear();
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
                    items: Vec::with_capacity(usize::from(d.count.min(256))),
                    current: None,
                    heard: t,
                    asked: t,
                });
                out.push((peer, request(0, requester, ty)));
            }
            MavMessage::MISSION_ITEM_INT(d) if d.mission_type == ty => {
                return self.item(&item_in(d), t, peer, requester, earth, out);
            }
            MavMessage::MISSION_REQUEST_LIST(d) if d.mission_type == ty => {
                out.push((peer, self.count_msg(requester)));
            }
            MavMessage::MISSION_REQUEST_INT(d) if d.mission_type == ty => {
                self.item_for(d.seq, t, requester, earth, peer, out);
            }
            #[allow(deprecated)] // PX4 still answers it, with MISSION_ITEM_INT
            MavMessage::MISSION_REQUEST(d) if d.mission_type == ty => {
                self.item_for(d.seq, t, requester, earth, peer, out);
            }
            MavMessage::MISSION_CLEAR_ALL(d) if d.mission_type == ty => {
                self.upload = None;
                let had = self.store.clear();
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
                request_deprecated(seq, u.requester, S::TYPE)
            } else {
                request(seq, u.requester, S::TYPE)
            };
            out.push((u.peer, again));
        }
    }

    /// A MISSION_ITEM_INT read by its wire layout (a command the dialect lacks), from `peer`
    /// at time `t`: handled as [`Server::handle`] handles one the dialect decodes. Returns
    /// whether what is stored changed; an item of another mission type is ignored.
    pub fn handle_item(
        &mut self,
        it: &ItemIn,
        t: f64,
        peer: P,
        requester: (u8, u8),
        earth: &Earth,
        out: &mut Vec<(P, Wire)>,
    ) -> bool {
        if it.raw.mission_type != S::TYPE as u8 {
            return false;
        }
        self.item(it, t, peer, requester, earth, out)
    }

    fn item(
        &mut self,
        d: &ItemIn,
        t: f64,
        peer: P,
        requester: (u8, u8),
        earth: &Earth,
        out: &mut Vec<(P, Wire)>,
    ) -> bool {
        let raw = d.raw;
        let Some(u) = self.upload.as_mut() else {
            self.stray(&raw, peer, requester, out);
            return false;
        };
        let expected = u.items.len();
        if usize::from(raw.seq) != expected {
            // A duplicate or an item out of turn: ask again for the one we need.
            u.heard = t;
            u.asked = t;
            out.push((u.peer, request(expected as u16, u.requester, S::TYPE)));
            return false;
        }
        let it = match self.store.check(expected, d) {
            Ok(it) => it,
            Err(result) => {
                let requester = u.requester;
                self.upload = None;
                out.push((peer, self.ack(requester, result)));
                return false;
            }
        };
        u.items.push(it);
        if d.current != 0 {
            u.current = Some(raw.seq);
        }
        u.heard = t;
        u.asked = t;
        if u.items.len() < usize::from(u.count) {
            out.push((u.peer, request(u.items.len() as u16, u.requester, S::TYPE)));
            return false;
        }
        let Some(u) = self.upload.take() else {
            return false;
        };
        match self.store.commit(u.items, u.current, earth) {
            Ok(()) => {
                out.push((
                    peer,
                    self.ack(u.requester, MavMissionResult::MAV_MISSION_ACCEPTED),
                ));
                if let Some(text) = self.store.accepted_text() {
                    out.push((
                        peer,
                        statustext(MavSeverity::MAV_SEVERITY_INFO, text).into(),
                    ));
                }
                true
            }
            Err(result) => {
                out.push((peer, self.ack(u.requester, result)));
                false
            }
        }
    }

    /// An item with no upload in progress. PX4 `handle_mission_item_both` in IDLE: the last
    /// item again (our ACK was lost) is accepted again, any other gets "IGN MISSION_ITEM: No
    /// transfer" and MAV_MISSION_ERROR. ArduPilot `GCS_MAVLINK::handle_mission_item`: not
    /// `receiving`, MAV_MISSION_ERROR, whatever the item.
    fn stray(&self, raw: &RawMissionItem, peer: P, requester: (u8, u8), out: &mut Vec<(P, Wire)>) {
        if !self.protocol.ardupilot && self.store.is_last(raw) {
            out.push((
                peer,
                self.ack(requester, MavMissionResult::MAV_MISSION_ACCEPTED),
            ));
            return;
        }
        if !self.protocol.ardupilot {
            let text = statustext(
                MavSeverity::MAV_SEVERITY_CRITICAL,
                "IGN MISSION_ITEM: No transfer",
            );
            out.push((peer, text.into()));
        }
        out.push((
            peer,
            self.ack(requester, MavMissionResult::MAV_MISSION_ERROR),
        ));
    }

    fn count_msg(&self, requester: (u8, u8)) -> Wire {
        Wire::Msg(MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: u16::try_from(self.store.len()).unwrap_or(u16::MAX),
            target_system: requester.0,
            target_component: requester.1,
            mission_type: S::TYPE,
            opaque_id: self.store.id(),
        }))
    }

    fn item_for(
        &self,
        seq: u16,
        t: f64,
        requester: (u8, u8),
        earth: &Earth,
        peer: P,
        out: &mut Vec<(P, Wire)>,
    ) {
        let Some(it) = self.store.item(seq, t, earth) else {
            let (result, recount) = self.store.missing();
            if recount {
                out.push((peer, self.count_msg(requester)));
            }
            out.push((peer, self.ack(requester, result)));
            return;
        };
        let raw = RawMissionItem {
            seq,
            target_system: requester.0,
            target_component: requester.1,
            mission_type: S::TYPE as u8,
            ..it.raw
        };
        out.push((peer, mission_item_wire(&raw, it.current, it.autocontinue)));
    }

    fn ack(&self, requester: (u8, u8), result: MavMissionResult) -> Wire {
        Wire::Msg(MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system: requester.0,
            target_component: requester.1,
            mavtype: result,
            mission_type: S::TYPE,
            opaque_id: if result == MavMissionResult::MAV_MISSION_ACCEPTED {
                self.store.id()
            } else {
                0
            },
        }))
    }
}

/// The numbers and flags of an uploaded item.
fn item_in(d: &MISSION_ITEM_INT_DATA) -> ItemIn {
    let raw = RawMissionItem {
        params: [d.param1, d.param2, d.param3, d.param4],
        x: d.x,
        y: d.y,
        z: d.z,
        seq: d.seq,
        command: d.command as u16,
        target_system: d.target_system,
        target_component: d.target_component,
        frame: d.frame as u8,
        mission_type: d.mission_type as u8,
    };
    ItemIn {
        raw,
        current: d.current,
        autocontinue: d.autocontinue,
    }
}

/// MISSION_REQUEST, deprecated for MISSION_REQUEST_INT but what ArduPilot's retries send.
#[allow(deprecated)]
fn request_deprecated(seq: u16, requester: (u8, u8), ty: MavMissionType) -> Wire {
    Wire::Msg(MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
        seq,
        target_system: requester.0,
        target_component: requester.1,
        mission_type: ty,
    }))
}

fn request(seq: u16, requester: (u8, u8), ty: MavMissionType) -> Wire {
    Wire::Msg(MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
        seq,
        target_system: requester.0,
        target_component: requester.1,
        mission_type: ty,
    }))
}

#[cfg(test)]
mod download_tests;
#[cfg(test)]
mod plan_tests;
#[cfg(test)]
mod tests;
