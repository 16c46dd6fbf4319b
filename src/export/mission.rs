//! `skylane plan --mission IN --out OUT`: a ground station's mission made building-safe. Each
//! leg between consecutive positioned items (navigation commands at a latitude and
//! longitude) is judged as the autopilot flies it, straight; a leg that does not clear every
//! building and the plan's own geofence by the buffer is planned through the city and its
//! path's corners are written as NAV_WAYPOINTs (GLOBAL_RELATIVE_ALT) just before the leg's
//! end item, after the non-navigation items that follow its start (those run when the start
//! is reached, as before). Every operator item is kept, in order, with its numbers; DO_JUMP
//! targets are renumbered. Refused whole, with the item's number (1-based, home is 0, as
//! QGroundControl and Mission Planner number them) and why: an item inside a building's
//! buffer, below the ground, in the geofence, in a terrain or local frame, or a leg that
//! cannot be planned. The plan's geofence (polygons and circles, inclusion and exclusion) is
//! read as the daemon reads the autopilot's ([`crate::daemon::fence::Fence`]) and planned
//! around. Relative altitudes are taken above a home on the ground (z = 0) at the origin's
//! altitude, as the mission's writer assumes for a flat city.

use std::fmt;
use std::path::Path;

use serde_json::json;
use skylane_model::geo::GeoFrame;
use skylane_model::plan_file::{self, DO_JUMP, MissionFileItem, PlanFile};

use super::clearance::{self, has_position, item_point, leg_clearance};
use super::path_mission::waypoint;
use super::{ExportError, ExportFormat};
use crate::daemon::anchor::Anchor;
use crate::daemon::fence::{Fence, FenceError, FenceItem};
use crate::geometry::Vec3;
use crate::planner::{PlanError, Planner, PlannerConfig};
use crate::world::World;

/// MAV_CMD_NAV_TAKEOFF.
const NAV_TAKEOFF: u16 = 22;

/// Why a mission was not made building-safe.
#[derive(Debug, thiserror::Error)]
pub enum MissionError {
    /// `--out` is not a mission file.
    #[error("--out '{0}': plan --mission writes a mission, .plan or .waypoints")]
    OutFormat(String),
    /// The input could not be read.
    #[error(transparent)]
    File(#[from] plan_file::PlanFileError),
    /// One item is refused.
    #[error("mission '{file}': item {item} (MAV_CMD {command}): {why}; nothing written")]
    Item {
        /// The mission file.
        file: String,
        /// The item's number (1-based; home is 0).
        item: usize,
        /// Its MAV_CMD.
        command: u16,
        /// Why.
        why: ItemFault,
    },
    /// The plan's geofence cannot be read.
    #[error("mission '{file}': its geofence: {source}")]
    Fence {
        /// The mission file.
        file: String,
        /// Why.
        source: FenceError,
    },
    /// Writing or the written check failed.
    #[error(transparent)]
    Export(#[from] ExportError),
}

/// Why one item is refused.
#[derive(Debug, thiserror::Error)]
pub enum ItemFault {
    /// In a frame skylane cannot place for the autopilot.
    #[error(
        "in MAV_FRAME {0}: only GLOBAL and GLOBAL_RELATIVE_ALT (and their _INT forms) are planned (terrain and local frames are refused)"
    )]
    Frame(u8),
    /// Not on the world's plane.
    #[error("cannot be placed from the world's origin")]
    Unplaced,
    /// A point the planner refuses (below ground, inside a building's buffer, over the ceiling).
    #[error("{0}")]
    Point(PlanError),
    /// In the plan's geofence.
    #[error("its position is {0}")]
    Fence(String),
    /// The leg to it cannot be planned.
    #[error("cannot be reached from the item before it: {0}")]
    Leg(PlanError),
    /// A DO_JUMP whose straight leg back to its target does not clear the buildings.
    #[error(
        "jumps to item {target}: the straight leg from item {from} to it passes {clearance:.1} m from a building or the geofence, less than the buffer (add waypoints before the jump target)"
    )]
    JumpLeg {
        /// The target's number.
        target: usize,
        /// The positioned item flown from.
        from: usize,
        /// The leg's clearance, metres.
        clearance: f64,
    },
}

/// What was done.
#[derive(Debug, Clone, PartialEq)]
pub struct MissionReport {
    /// Items read.
    pub items_in: usize,
    /// Positioned items among them.
    pub positioned: usize,
    /// Legs between positioned items.
    pub legs: usize,
    /// Legs planned through the city.
    pub replanned: usize,
    /// Waypoints added.
    pub added: usize,
    /// Items written.
    pub items_out: usize,
    /// The smallest clearance of a written leg to a raw building, metres.
    pub min_clearance: f64,
    /// The file written.
    pub out: String,
}

impl MissionReport {
    /// The report as one JSON object.
    pub fn json(&self) -> serde_json::Value {
        json!({
            "items_in": self.items_in,
            "positioned": self.positioned,
            "legs": self.legs,
            "replanned": self.replanned,
            "added": self.added,
            "items_out": self.items_out,
            "min_clearance_m": self.min_clearance,
            "out": self.out,
        })
    }
}

impl fmt::Display for MissionReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "mission: {} items, {} positioned; {} of {} legs planned through the city, {} waypoints added; wrote '{}' ({} items; every straight leg clears the buildings by {:.2} m or more)",
            self.items_in,
            self.positioned,
            self.replanned,
            self.legs,
            self.added,
            self.out,
            self.items_out,
            self.min_clearance
        )
    }
}

/// The plan's geofence as the daemon's [`Fence`] on the world plane.
pub fn plan_fence(world: &World, plan: &PlanFile, file: &str) -> Result<Fence, MissionError> {
    let raw = plan.fence_raw().map_err(|_| MissionError::Fence {
        file: file.to_string(),
        source: FenceError::Unplaced,
    })?;
    let items: Vec<FenceItem> = raw
        .iter()
        .map(|r| FenceItem {
            command: r.command,
            frame: r.frame,
            param1: r.params[0],
            x: r.x,
            y: r.y,
            z: r.z,
        })
        .collect();
    Fence::from_items(&items, &Anchor::new(world.origin), None).map_err(|source| {
        MissionError::Fence {
            file: file.to_string(),
            source,
        }
    })
}

/// Reads `input`, makes it building-safe in `world` (see the module comment) and writes it
/// to `out` in `format`.
pub fn run(
    world: &World,
    frame: &GeoFrame,
    config: PlannerConfig,
    input: &Path,
    out: &Path,
    format: ExportFormat,
) -> Result<MissionReport, MissionError> {
    if !matches!(format, ExportFormat::Plan | ExportFormat::Waypoints) {
        return Err(MissionError::OutFormat(out.display().to_string()));
    }
    let file = input.display().to_string();
    let plan = plan_file::read(input)?;
    let fence = plan_fence(world, &plan, &file)?;
    // Judged against: the raw buildings and the fence's volumes, at the buffer.
    let mut judged = world.clone();
    judged.obstacles.extend(fence.obstacles());
    let mut planning = judged.clone();
    planning.buffer += super::ROUNDING_MARGIN_M;
    let planner = Planner::new(planning, config.clone());
    let checker = Planner::new(judged.clone(), config);
    let (written, report) = make_safe(&plan, frame, &planner, &checker, &fence, format, &file)?;
    clearance::check_written(&judged, frame, &written, format)?;
    plan_file::write(out, &written).map_err(ExportError::from)?;
    Ok(MissionReport {
        out: out.display().to_string(),
        min_clearance: min_clearance(&judged, frame, &written),
        ..report
    })
}

/// The smallest clearance of any leg of `plan` to a raw building (as written to the wire).
fn min_clearance(world: &World, frame: &GeoFrame, plan: &PlanFile) -> f64 {
    clearance::positioned(frame, plan)
        .windows(2)
        .map(|w| leg_clearance(world, &w[0].1, &w[1].1).0)
        .fold(f64::INFINITY, f64::min)
}

/// The mission with the added waypoints, and the counts.
fn make_safe(
    plan: &PlanFile,
    frame: &GeoFrame,
    planner: &Planner,
    checker: &Planner,
    fence: &Fence,
    format: ExportFormat,
    file: &str,
) -> Result<(PlanFile, MissionReport), MissionError> {
    let refuse = |i: usize, why: ItemFault| MissionError::Item {
        file: file.to_string(),
        item: i + 1,
        command: plan.items[i].command,
        why,
    };
    // Each positioned item's world point, checked.
    let mut points: Vec<Option<Vec3>> = vec![None; plan.items.len()];
    for (i, it) in plan.items.iter().enumerate() {
        let nav = (16..=95).contains(&it.command);
        let frame_ok = it.frame == plan_file::FRAME_MISSION
            || (plan_file::is_global_frame(it.frame) && !matches!(it.frame, 10 | 11));
        if nav && !frame_ok {
            return Err(refuse(i, ItemFault::Frame(it.frame)));
        }
        if !has_position(it) {
            continue;
        }
        let p = item_point(frame, it).ok_or_else(|| refuse(i, ItemFault::Unplaced))?;
        if let Some(b) = fence.breach(&p) {
            return Err(refuse(i, ItemFault::Fence(b)));
        }
        checker
            .check_point("its position", &p)
            .map_err(|e| refuse(i, ItemFault::Point(e)))?;
        points[i] = Some(p);
    }
    // A take-off without a position climbs above home: the first leg starts up there.
    let mut chain: Vec<(Option<usize>, Vec3)> = Vec::new();
    if let (Some(h), Some(first)) = (plan.home, points.iter().position(Option::is_some)) {
        let takeoff = plan.items[..first]
            .iter()
            .rposition(|it| it.command == NAV_TAKEOFF);
        if let Some(t) = takeoff {
            let home = frame
                .to_local(&h)
                .ok_or_else(|| refuse(t, ItemFault::Unplaced))?;
            chain.push((None, Vec3::new(home.x, home.y, plan.items[t].params[6])));
        }
    }
    chain.extend(
        points
            .iter()
            .enumerate()
            .filter_map(|(i, p)| p.map(|p| (Some(i), p))),
    );
    // Waypoints to insert before item j.
    let mut before: Vec<Vec<MissionFileItem>> = vec![Vec::new(); plan.items.len()];
    let mut replanned = 0;
    for w in chain.windows(2) {
        let ((_, a), (j, b)) = (w[0], w[1]);
        let Some(j) = j else { continue };
        if leg_clearance(checker.world(), &a, &b).0 >= checker.world().buffer
            && checker.segment_free(&a, &b)
        {
            continue;
        }
        let path = planner
            .plan(a, b)
            .map_err(|e| refuse(j, ItemFault::Leg(e)))?;
        replanned += 1;
        let inner = path
            .path
            .get(1..path.path.len().saturating_sub(1))
            .unwrap_or(&[]);
        for p in inner {
            let wp = waypoint(frame, p, format, || {
                format!("a waypoint before item {}", j + 1)
            })?;
            before[j].push(wp);
        }
    }
    // A DO_JUMP flies straight from the last positioned item before it to its target.
    for (d, it) in plan
        .items
        .iter()
        .enumerate()
        .filter(|(_, it)| it.command == DO_JUMP)
    {
        let t = it.params[0] as usize;
        let from = points[..d].iter().rposition(Option::is_some);
        let to = points
            .get(t.saturating_sub(1)..)
            .and_then(|r| r.iter().position(Option::is_some));
        if let (Some(f), Some(k)) = (from, to) {
            let (a, b) = (points[f], points[t - 1 + k]);
            if let (Some(a), Some(b)) = (a, b) {
                let d_m = leg_clearance(checker.world(), &a, &b).0;
                if d_m < checker.world().buffer {
                    let why = ItemFault::JumpLeg {
                        target: t,
                        from: f + 1,
                        clearance: d_m,
                    };
                    return Err(refuse(d, why));
                }
            }
        }
    }
    // Assemble, renumbering DO_JUMP targets (1-based places).
    let mut place = vec![0usize; plan.items.len() + 1];
    let mut items = Vec::new();
    for (i, it) in plan.items.iter().enumerate() {
        items.extend(before[i].iter().copied());
        items.push(*it);
        place[i + 1] = items.len();
    }
    for it in items.iter_mut().filter(|it| it.command == DO_JUMP) {
        let t = it.params[0];
        if t >= 1.0 && (t as usize) < place.len() {
            it.params[0] = place[t as usize] as f64;
        }
    }
    let added = items.len() - plan.items.len();
    let report = MissionReport {
        items_in: plan.items.len(),
        positioned: points.iter().flatten().count(),
        legs: chain.len().saturating_sub(1),
        replanned,
        added,
        items_out: items.len(),
        min_clearance: f64::INFINITY,
        out: String::new(),
    };
    Ok((
        PlanFile {
            items,
            ..plan.clone()
        },
        report,
    ))
}
