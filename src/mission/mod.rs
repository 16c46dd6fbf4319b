//! A ground station's mission read into flight steps, pure (no daemon state, no I/O): the
//! items as the wire holds them ([`RawMissionItem`], what a download and the plan-file parsers
//! give) become [`Step`]s in world coordinates, or the whole mission is refused with the item
//! number and why ([`MissionError`]); never half a mission. Invariants of a [`Mission`]: every
//! point is finite, above the ground, outside every buffered building and every no-fly volume
//! of the world it was checked against (the flown world holds the autopilot's fence), and
//! every speed within the profile's limits. Items that do not change where the vehicle goes
//! nor the order (camera, servo, gimbal, ROI, ...) are listed as not performed; every other
//! item skylane does not fly (DO_JUMP, DO_REPOSITION, an unknown command, ...) refuses the
//! mission ([`commands`]).
//!
//! Use: [`read`] with the items, whether item 0 is home ([`ItemZero`]), where the frames are
//! ([`Frames`]; [`WorldFrames`] offline) and what to check against ([`Checks`]); then
//! [`Mission::summary`] and [`Mission::resume_at`].
//!
//! May import: `planner`, `flight` and the model crate (`geo`, `geometry`, `vehicle`, `world`,
//! `transport`).

pub mod commands;
mod read;
#[cfg(test)]
mod tests;

pub use read::{Breach, Checks, MAX_HOLD_S, read};
pub use skylane_model::transport::mission_item::RawMissionItem;

use skylane_model::geo::{GeoFrame, GeoPoint, Plane};

use crate::geometry::Vec3;

/// Metres above home ArduCopter returns at by default (`RTL_ALT`, 1500 cm): an RTL item with
/// no altitude of its own climbs to at least this before flying home.
pub const RTL_ALT_M: f64 = 15.0;
/// Most items read (ArduPilot stores a few hundred to a few thousand; more is not a mission).
pub const MAX_ITEMS: usize = 4096;

/// Whether the first item of a list is the home position (ArduPilot: `AP_Mission` stores home
/// as command 0 and serves it in a download; a `.waypoints` file's first line) or the first
/// item to fly (PX4; a QGroundControl `.plan`'s items).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ItemZero {
    /// Item 0 is flown.
    Flown,
    /// Item 0 is home: not flown, not counted.
    Home,
}

/// Where a mission's frames are in the world.
pub trait Frames {
    /// The world point of a position on the Earth (altitude AMSL); `None` if it cannot be
    /// placed (no origin).
    fn global(&self, p: &GeoPoint) -> Option<Vec3>;
    /// The world point of a point of the autopilot's local frame (north, east, up); `None` if
    /// it cannot be placed (the EKF origin not known).
    fn local(&self, p: &Vec3) -> Option<Vec3>;
    /// Home on the Earth (GLOBAL_RELATIVE_ALT heights are above it); `None` if not known.
    fn home(&self) -> Option<GeoPoint>;
}

/// The frames of a world file, offline (`skylane plan --mission`): global points through the
/// world's origin on its own plane, the local frame taken as the world's, home as given.
#[derive(Debug, Clone, Copy)]
pub struct WorldFrames {
    geo: Option<GeoFrame>,
    home: Option<GeoPoint>,
}

impl WorldFrames {
    /// Frames around the world `origin` (none: global points cannot be placed) with `home`.
    pub fn new(origin: Option<GeoPoint>, home: Option<GeoPoint>) -> Self {
        WorldFrames {
            geo: origin.and_then(|o| GeoFrame::new(o, Plane::World)),
            home,
        }
    }
}

impl Frames for WorldFrames {
    fn global(&self, p: &GeoPoint) -> Option<Vec3> {
        self.geo.as_ref()?.to_local(p)
    }
    fn local(&self, p: &Vec3) -> Option<Vec3> {
        Some(*p)
    }
    fn home(&self) -> Option<GeoPoint> {
        self.home
    }
}

/// What one step does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Action {
    /// The stack's take-off, where the vehicle is, to world height `z`.
    TakeOff {
        /// World z to climb to.
        z: f64,
    },
    /// Fly to `to` and hold there `hold_s` seconds (NAV_WAYPOINT).
    Waypoint {
        /// The waypoint.
        to: Vec3,
        /// Seconds to hold (param1).
        hold_s: f64,
        /// The item's acceptance radius, metres (param2; `None`: skylane's arrival).
        accept_m: Option<f64>,
    },
    /// Fly to `to` and stay `seconds` (NAV_LOITER_TIME) or until the mission is changed
    /// (`None`: NAV_LOITER_UNLIM).
    Loiter {
        /// The point.
        to: Vec3,
        /// Seconds, or `None` for ever.
        seconds: Option<f64>,
    },
    /// Cruise at `m_s` from here on (DO_CHANGE_SPEED, within the profile's limits).
    Speed {
        /// The cruise speed, m/s.
        m_s: f64,
    },
    /// Fly home through the city at `to` (above home), then the stack's LAND
    /// (NAV_RETURN_TO_LAUNCH).
    ReturnHome {
        /// The point above home.
        to: Vec3,
    },
    /// Fly to `over` (the landing point at the approach height; `None`: where the vehicle
    /// is), then the stack's LAND (NAV_LAND).
    Land {
        /// The point above the landing spot.
        over: Option<Vec3>,
    },
}

impl Action {
    /// The point flown to, if the step flies to one.
    pub fn point(&self) -> Option<Vec3> {
        match *self {
            Action::Waypoint { to, .. } | Action::Loiter { to, .. } | Action::ReturnHome { to } => {
                Some(to)
            }
            Action::Land { over } => over,
            Action::TakeOff { .. } | Action::Speed { .. } => None,
        }
    }

    /// The step ends with the stack's LAND.
    pub fn lands(&self) -> bool {
        matches!(self, Action::ReturnHome { .. } | Action::Land { .. })
    }
}

/// One item skylane flies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// The item's number as the autopilot holds it (`MISSION_CURRENT.seq`,
    /// `MISSION_ITEM_REACHED.seq`).
    pub seq: u16,
    /// What it does.
    pub action: Action,
}

/// An item skylane does not perform (it changes nothing about the route).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NotPerformed {
    /// The item's number.
    pub seq: u16,
    /// The command's name (`DO_SET_CAM_TRIGG_DIST`).
    pub name: String,
}

/// A mission read and checked.
#[derive(Debug, Clone, PartialEq)]
pub struct Mission {
    /// Items read (without a home item 0).
    pub items: usize,
    /// The steps, in mission order.
    pub steps: Vec<Step>,
    /// The items not performed, in mission order.
    pub not_performed: Vec<NotPerformed>,
}

/// Why a mission is refused: always the item number (as the autopilot holds it) and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MissionError {
    /// A command skylane does not fly that changes the route or the order, or is unknown.
    #[error(
        "mission refused: item {seq} ({name}) changes where the vehicle goes or the order of \
         the items, and skylane does not fly it"
    )]
    NotFlown {
        /// The item's number.
        seq: u16,
        /// The command's name.
        name: String,
    },
    /// A terrain-relative frame (skylane has no terrain model).
    #[error(
        "mission refused: item {seq} uses a terrain-relative frame ({frame}); skylane has no \
         terrain model, so it cannot know the height flown"
    )]
    Terrain {
        /// The item's number.
        seq: u16,
        /// The MAV_FRAME number.
        frame: u8,
    },
    /// Any other frame skylane does not read.
    #[error(
        "mission refused: item {seq} uses frame {frame}; skylane reads GLOBAL, \
         GLOBAL_RELATIVE_ALT, their _INT forms and LOCAL_NED"
    )]
    Frame {
        /// The item's number.
        seq: u16,
        /// The MAV_FRAME number.
        frame: u8,
    },
    /// The item's point cannot be placed in the world (no origin, no home, not on the Earth).
    #[error("mission refused: item {seq} cannot be placed: {why}")]
    Unplaceable {
        /// The item's number.
        seq: u16,
        /// Why.
        why: String,
    },
    /// The item's point is inside a building's buffer, below ground, above the ceiling or in
    /// a no-fly volume.
    #[error("mission refused: item {seq} {why}")]
    Blocked {
        /// The item's number.
        seq: u16,
        /// Why (the planner's or the fence's words).
        why: String,
    },
    /// A number that is not finite, or a speed or time out of range.
    #[error("mission refused: item {seq} {why}")]
    BadNumber {
        /// The item's number.
        seq: u16,
        /// Which number, and its value.
        why: String,
    },
    /// More items than [`MAX_ITEMS`].
    #[error("mission refused: {0} items, more than the {MAX_ITEMS} skylane reads")]
    TooMany(usize),
}

impl Mission {
    /// The NAV_WAYPOINT steps: how many.
    pub fn waypoints(&self) -> usize {
        self.count(|a| matches!(a, Action::Waypoint { .. }))
    }

    fn count(&self, f: impl Fn(&Action) -> bool) -> usize {
        self.steps.iter().filter(|s| f(&s.action)).count()
    }

    /// The index of the step to fly when the autopilot's current item is `current`
    /// (`MISSION_CURRENT.seq`): the first step at or after it; `None` past the end.
    pub fn resume_at(&self, current: u16) -> Option<usize> {
        self.steps.iter().position(|s| s.seq >= current)
    }

    /// Which waypoint step `i` is, as "k/n" among the NAV_WAYPOINTs (`None` for other steps).
    pub fn waypoint_number(&self, i: usize) -> Option<(usize, usize)> {
        let s = self.steps.get(i)?;
        matches!(s.action, Action::Waypoint { .. }).then(|| {
            let k = self.steps[..=i]
                .iter()
                .filter(|s| matches!(s.action, Action::Waypoint { .. }))
                .count();
            (k, self.waypoints())
        })
    }

    /// One line: "mission 9 items: 6 waypoints flown by skylane, 1 take-off, 1 RTL, 1 not
    /// performed (DO_SET_CAM_TRIGG_DIST)".
    pub fn summary(&self) -> String {
        let plural =
            |n: usize, one: &str, many: &str| format!("{n} {}", if n == 1 { one } else { many });
        let mut parts = Vec::new();
        let wp = self.waypoints();
        if wp > 0 {
            parts.push(format!(
                "{} flown by skylane",
                plural(wp, "waypoint", "waypoints")
            ));
        }
        let names = |a: &Action| match a {
            Action::TakeOff { .. } => Some(("take-off", "take-offs")),
            Action::Loiter { .. } => Some(("loiter", "loiters")),
            Action::Speed { .. } => Some(("speed change", "speed changes")),
            Action::ReturnHome { .. } => Some(("RTL", "RTLs")),
            Action::Land { .. } => Some(("landing", "landings")),
            Action::Waypoint { .. } => None,
        };
        let mut seen: Vec<(&str, &str, usize)> = Vec::new();
        for s in &self.steps {
            if let Some((one, many)) = names(&s.action) {
                match seen.iter_mut().find(|(o, _, _)| *o == one) {
                    Some(e) => e.2 += 1,
                    None => seen.push((one, many, 1)),
                }
            }
        }
        for (one, many, n) in seen {
            parts.push(plural(n, one, many));
        }
        if !self.not_performed.is_empty() {
            let mut names: Vec<&str> = Vec::new();
            for n in &self.not_performed {
                if !names.contains(&n.name.as_str()) {
                    names.push(&n.name);
                }
            }
            parts.push(format!(
                "{} not performed ({})",
                self.not_performed.len(),
                names.join(", ")
            ));
        }
        let body = if parts.is_empty() {
            "nothing to fly".to_string()
        } else {
            parts.join(", ")
        };
        format!("mission {}: {body}", plural(self.items, "item", "items"))
    }
}
