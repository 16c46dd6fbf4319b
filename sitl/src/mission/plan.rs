//! The autopilot's mission (`mission_type` MISSION): the items as uploaded, by their wire
//! layout ([`RawMissionItem`], so a command the dialect lacks is kept), checked at upload as
//! the stack checks them ([`Personality::check_mission_item`]), bounded as the stack bounds
//! them, its current item and its id (PX4: a CRC-32 of the items, changed by an upload that
//! changes them; ArduPilot: none). ArduPilot's item 0 is home: stored as uploaded, served as
//! home. The SITL flies no AUTO mission: the current item moves only by a set-current.
//!
//! Part of `mission`: imports as it does.

use mavlink::dialects::common::{MavMessage, MavMissionResult, MavMissionType};

use super::store::Store;
use crate::codec::{ItemIn, RawMissionItem};
use crate::earth::Earth;
use crate::stack::{CurrentAnswer, MissionRules, MissionStatus, Personality, SetCurrent, Stack};

/// A vehicle's mission.
#[derive(Debug, Clone)]
pub struct Plan {
    personality: &'static dyn Personality,
    rules: MissionRules,
    items: Vec<RawMissionItem>,
    /// Each item's `autocontinue` as uploaded (beside the items: [`RawMissionItem`] has none).
    autocontinue: Vec<u8>,
    current: u16,
    id: u32,
}

impl Plan {
    /// An empty mission of `stack`.
    pub fn new(stack: Stack) -> Plan {
        let personality = stack.personality();
        Plan {
            personality,
            rules: personality.mission_rules(),
            items: Vec::new(),
            autocontinue: Vec::new(),
            current: 0,
            id: 0,
        }
    }

    /// A mission of `stack` holding `items` (a `--mission` file's), each checked as an upload
    /// checks it; `Err`: the first refused item and why.
    pub fn with_items(
        stack: Stack,
        items: Vec<RawMissionItem>,
    ) -> Result<Plan, (usize, MavMissionResult)> {
        let mut plan = Plan::new(stack);
        if items.len() > usize::from(plan.rules.max_items) {
            return Err((items.len(), MavMissionResult::MAV_MISSION_NO_SPACE));
        }
        for (k, it) in items.iter().enumerate() {
            plan.personality
                .check_mission_item(it)
                .map_err(|result| (k, result))?;
        }
        let autocontinue = vec![1; items.len()];
        plan.set_items(items, autocontinue, None);
        Ok(plan)
    }

    /// The items, as uploaded (ArduPilot's item 0 as uploaded, not home).
    pub fn items(&self) -> &[RawMissionItem] {
        &self.items
    }

    /// The current item.
    pub fn current(&self) -> u16 {
        self.current
    }

    /// What MISSION_CURRENT reports, with the fence's id `fence_id`.
    pub fn status(&self, fence_id: u32) -> MissionStatus {
        MissionStatus {
            seq: self.current,
            count: u16::try_from(self.items.len()).unwrap_or(u16::MAX),
            mission_id: self.id(),
            fence_id,
        }
    }

    /// MISSION_CURRENT as the stack sends it, with the fence's id `fence_id`.
    pub fn mission_current(&self, fence_id: u32) -> MavMessage {
        self.personality.mission_current(&self.status(fence_id))
    }

    /// MISSION_CURRENT as the stack sends it right after a set-current (`seq` as it reports).
    pub fn mission_current_at(&self, seq: u16, fence_id: u32) -> MavMessage {
        let s = MissionStatus {
            seq,
            ..self.status(fence_id)
        };
        self.personality.mission_current(&s)
    }

    /// Answers a set-current as the stack does, moving the current item if it is taken.
    pub fn set_current(&mut self, req: SetCurrent) -> CurrentAnswer {
        let a = self.personality.set_current(req, &self.items, self.current);
        if let Some(c) = a.current {
            self.current = c;
        }
        a
    }

    fn set_items(
        &mut self,
        items: Vec<RawMissionItem>,
        autocontinue: Vec<u8>,
        current: Option<u16>,
    ) {
        let id = mission_crc(&items, &autocontinue);
        if self.rules.ids && !items.is_empty() && id == self.id {
            // PX4 `handle_mission_item_both`: the same CRC, no `update_active_mission`: the
            // stored mission and its current item stay.
            return;
        }
        self.id = id;
        self.current = if self.rules.home_item {
            // ArduPilot's stopped mission restarts after an upload: nothing is loaded yet.
            0
        } else {
            current
                .filter(|&c| usize::from(c) < items.len())
                .unwrap_or(0)
        };
        self.items = items;
        self.autocontinue = autocontinue;
    }
}

/// CRC-32 (IEEE, reflected) of `bytes` continuing from `crc`.
fn crc32(mut crc: u32, bytes: &[u8]) -> u32 {
    crc = !crc;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

/// PX4's mission id: a CRC-32 chained over each item's frame, command, autocontinue
/// (`autocontinue[k]`, 1 if missing) and params 1-7 (x and y by their bits), the fields
/// `MavlinkMissionManager::crc32_for_mission_item` feeds; 0 for no items. The byte layout of
/// PX4's `CrcMissionItem_t` was not in the source read: the SITL's id changes when PX4's
/// would, but need not equal it.
pub fn mission_crc(items: &[RawMissionItem], autocontinue: &[u8]) -> u32 {
    items.iter().enumerate().fold(0, |crc, (k, it)| {
        let mut b = Vec::with_capacity(32);
        b.push(it.frame);
        b.extend_from_slice(&it.command.to_le_bytes());
        b.push(autocontinue.get(k).copied().unwrap_or(1));
        for p in it.params {
            b.extend_from_slice(&p.to_le_bytes());
        }
        b.extend_from_slice(&it.x.to_le_bytes());
        b.extend_from_slice(&it.y.to_le_bytes());
        b.extend_from_slice(&it.z.to_le_bytes());
        crc32(crc, &b)
    })
}

impl Store for Plan {
    type Item = ItemIn;
    const TYPE: MavMissionType = MavMissionType::MAV_MISSION_TYPE_MISSION;

    fn max_items(&self) -> u16 {
        self.rules.max_items
    }

    fn check(&self, _seq: usize, it: &ItemIn) -> Result<ItemIn, MavMissionResult> {
        self.personality.check_mission_item(&it.raw)?;
        Ok(*it)
    }

    fn commit(
        &mut self,
        items: Vec<ItemIn>,
        current: Option<u16>,
        _earth: &Earth,
    ) -> Result<(), MavMissionResult> {
        let autocontinue = items.iter().map(|it| it.autocontinue).collect();
        let raw = items.into_iter().map(|it| it.raw).collect();
        self.set_items(raw, autocontinue, current);
        Ok(())
    }

    fn clear(&mut self) -> bool {
        let had = !self.items.is_empty();
        self.set_items(Vec::new(), Vec::new(), None);
        had
    }

    fn len(&self) -> usize {
        self.items.len()
    }

    fn item(&self, seq: u16, t: f64, earth: &Earth) -> Option<ItemIn> {
        let k = usize::from(seq);
        let stored = if self.rules.home_item && seq == 0 {
            // `AP_Mission::read_cmd_from_storage`: index 0 is home (`ahrs.get_home()`, all
            // zeros until home is set), always readable, a NAV_WAYPOINT at an absolute
            // altitude.
            let home = earth.ekf_origin().filter(|_| earth.has_origin(t));
            RawMissionItem {
                params: [0.0; 4],
                x: home.map_or(0, |h| (h.lat * 1e7).round() as i32),
                y: home.map_or(0, |h| (h.lon * 1e7).round() as i32),
                z: home.map_or(0.0, |h| h.alt as f32),
                seq,
                command: 16,
                target_system: 0,
                target_component: 0,
                frame: 0,
                mission_type: Self::TYPE as u8,
            }
        } else {
            *self.items.get(k)?
        };
        let autocontinue = self.autocontinue.get(k).copied().unwrap_or(1);
        Some(
            self.personality
                .download_item(&stored, autocontinue, seq == self.current),
        )
    }

    fn missing(&self) -> (MavMissionResult, bool) {
        // PX4 `handle_mission_request_both`: MAV_MISSION_ERROR; ArduPilot
        // `MissionItemProtocol_Waypoints::get_item`: MISSION_COUNT, then MAV_MISSION_ERROR.
        (MavMissionResult::MAV_MISSION_ERROR, self.rules.home_item)
    }

    fn is_last(&self, it: &RawMissionItem) -> bool {
        let n = self.items.len();
        n > 0 && usize::from(it.seq) == n - 1 && {
            let last = self.items[n - 1];
            (last.command, last.frame, last.params, last.x, last.y)
                == (it.command, it.frame, it.params, it.x, it.y)
                && last.z == it.z
        }
    }

    fn id(&self) -> u32 {
        if self.rules.ids { self.id } else { 0 }
    }

    fn accepted_text(&self) -> Option<&'static str> {
        self.rules.texts.then_some("Flight plan received")
    }

    fn too_many_text(&self) -> Option<String> {
        self.rules
            .texts
            .then(|| format!("Only {} items are supported", self.rules.max_items))
    }
}

impl<P: Copy> super::MissionServer<P> {
    /// A server holding `plan`, its uploads waiting as its stack's do.
    pub fn new(plan: Plan) -> Self {
        let protocol = plan.personality.mission_protocol();
        super::Server::with_store(plan, protocol)
    }

    /// The stored mission.
    pub fn plan(&self) -> &Plan {
        self.store()
    }
}
