//! What a mission type stores, as the protocol's [`Server`](super::Server) sees it
//! ([`Store`]), and the fence's ([`FenceStore`]: the [`Fence`], its items checked by
//! [`check_item`] and its shapes made by [`Fence::new`]).
//!
//! Part of `mission`: imports as it does.

use mavlink::dialects::common::{MavFrame, MavMissionResult, MavMissionType};

use crate::codec::{ItemIn, RawMissionItem};
use crate::earth::Earth;
use crate::fence::{Fence, FenceItem, check_item};
use crate::stack::Stack;

/// What one mission type stores, and how an upload of it is judged.
pub trait Store {
    /// One stored item.
    type Item;

    /// The mission type served.
    const TYPE: MavMissionType;

    /// The most items an upload may have (more: MAV_MISSION_NO_SPACE).
    fn max_items(&self) -> u16;

    /// Item `seq` of an upload as it will be stored, or the MISSION_ACK result refusing it.
    fn check(&self, seq: usize, it: &ItemIn) -> Result<Self::Item, MavMissionResult>;

    /// Stores a whole accepted upload (`current`: the item flagged current), or refuses it.
    fn commit(
        &mut self,
        items: Vec<Self::Item>,
        current: Option<u16>,
        earth: &Earth,
    ) -> Result<(), MavMissionResult>;

    /// Forgets every item; whether there were any.
    fn clear(&mut self) -> bool;

    /// How many items a download has.
    fn len(&self) -> usize;

    /// Whether a download has no item.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Item `seq` of a download as the stack sends it back (targets and type are the
    /// server's), if there is one.
    /// `t`: the simulated time (ArduPilot's home exists once the EKF has its origin).
    fn item(&self, seq: u16, t: f64, earth: &Earth) -> Option<ItemIn>;

    /// The result for a download's request of an item there is not, and whether MISSION_COUNT
    /// goes first (ArduPilot tells the ground station the size of its mission).
    fn missing(&self) -> (MavMissionResult, bool);

    /// Whether `it` is the last stored item (sent again: our MISSION_ACK was lost).
    fn is_last(&self, it: &RawMissionItem) -> bool;

    /// The id (`opaque_id`) reported: 0 for none.
    fn id(&self) -> u32;

    /// The STATUSTEXT after an accepted upload, if the stack sends one.
    fn accepted_text(&self) -> Option<&'static str>;

    /// The STATUSTEXT with a count refused as too large, if the stack sends one.
    fn too_many_text(&self) -> Option<String>;
}

/// The fence (`mission_type` FENCE) a vehicle holds.
#[derive(Debug, Clone)]
pub struct FenceStore {
    fence: Fence,
    /// Whether the stack reports fence ids (PX4 does; ArduPilot has none: 0).
    ids: bool,
}

impl FenceStore {
    /// The fence, as it is held.
    pub fn fence(&self) -> &Fence {
        &self.fence
    }
}

fn fence_item(it: &RawMissionItem) -> Option<FenceItem> {
    // An uploaded item was decoded by the dialect: its frame is one of the dialect's.
    let frame = frame_of(it.frame)?;
    Some(FenceItem {
        command: it.command,
        frame,
        param1: it.params[0],
        x: it.x,
        y: it.y,
        z: it.z,
    })
}

impl Store for FenceStore {
    type Item = FenceItem;
    const TYPE: MavMissionType = MavMissionType::MAV_MISSION_TYPE_FENCE;

    fn max_items(&self) -> u16 {
        u16::MAX
    }

    fn check(&self, seq: usize, it: &ItemIn) -> Result<FenceItem, MavMissionResult> {
        let item = fence_item(&it.raw).ok_or(MavMissionResult::MAV_MISSION_UNSUPPORTED)?;
        check_item(seq, &item).map_err(|e| e.result)?;
        Ok(item)
    }

    fn commit(
        &mut self,
        items: Vec<FenceItem>,
        _current: Option<u16>,
        earth: &Earth,
    ) -> Result<(), MavMissionResult> {
        self.fence = Fence::new(items, earth).map_err(|e| e.result)?;
        Ok(())
    }

    fn clear(&mut self) -> bool {
        let had = !self.fence.is_empty();
        self.fence = Fence::default();
        had
    }

    fn len(&self) -> usize {
        self.fence.items().len()
    }

    fn item(&self, seq: u16, _t: f64, _earth: &Earth) -> Option<ItemIn> {
        let it = self.fence.items().get(usize::from(seq))?;
        let raw = RawMissionItem {
            params: [it.param1, 0.0, 0.0, 0.0],
            x: it.x,
            y: it.y,
            z: it.z,
            seq,
            command: it.command,
            target_system: 0,
            target_component: 0,
            frame: it.frame as u8,
            mission_type: Self::TYPE as u8,
        };
        Some(ItemIn {
            raw,
            current: 0,
            autocontinue: 0,
        })
    }

    fn missing(&self) -> (MavMissionResult, bool) {
        (MavMissionResult::MAV_MISSION_INVALID_SEQUENCE, false)
    }

    fn is_last(&self, it: &RawMissionItem) -> bool {
        let items = self.fence.items();
        let n = items.len();
        n > 0 && usize::from(it.seq) == n - 1 && fence_item(it).as_ref() == items.last()
    }

    fn id(&self) -> u32 {
        if self.ids { self.fence.id() } else { 0 }
    }

    fn accepted_text(&self) -> Option<&'static str> {
        None
    }

    fn too_many_text(&self) -> Option<String> {
        None
    }
}

impl<P: Copy> super::FenceServer<P> {
    /// A server holding `fence`, behaving as `stack` (PX4 reports fence ids, ArduPilot none).
    pub fn new(fence: Fence, stack: Stack) -> Self {
        let p = stack.personality();
        let store = FenceStore {
            fence,
            ids: p.fence_ids(),
        };
        super::Server::with_store(store, p.mission_protocol())
    }

    /// The stored fence.
    pub fn fence(&self) -> &Fence {
        self.store().fence()
    }

    /// The fence id as reported (MISSION_CURRENT.fence_id, opaque_id): 0 without a fence or
    /// for a stack without fence ids.
    pub fn fence_id(&self) -> u32 {
        self.store().id()
    }
}

/// A frame number as the dialect's, if it has one.
pub fn frame_of(n: u8) -> Option<MavFrame> {
    let probe = RawMissionItem {
        params: [0.0; 4],
        x: 0,
        y: 0,
        z: 0.0,
        seq: 0,
        command: 16,
        target_system: 0,
        target_component: 0,
        frame: n,
        mission_type: 0,
    };
    match crate::codec::dialect_message(&probe) {
        Some(mavlink::dialects::common::MavMessage::MISSION_ITEM_INT(d)) => Some(d.frame),
        _ => None,
    }
}
