//! `skylane plan --mission IN --out OUT`: a ground station's mission made building-safe. The
//! items are read by the daemon's own mission model ([`crate::mission::read`]: the commands
//! it knows, the frames, every point checked against the buildings' buffer, the ground and the
//! plan's geofence), so a mission `plan --mission` accepts is one `skylane run --mission
//! autopilot` would fly, with one addition: a DO_JUMP, performed by the autopilot, is kept and
//! its straight leg back to its target judged. Each leg between consecutive points flown to
//! (waypoints, loiters, a take-off's climb above home, RTL's point above home, a landing's
//! approach) is judged as the autopilot flies it, straight; a leg that does not clear every
//! building and the plan's geofence by the buffer is planned through the city and its path's
//! corners are written as NAV_WAYPOINTs (GLOBAL_RELATIVE_ALT) just before the leg's end item,
//! after the non-navigation items that follow its start (those run when the start is reached,
//! as before). Every operator item is kept, in order, with its numbers; DO_JUMP targets are
//! renumbered. Refused whole, with the item's number (1-based, home is 0, as QGroundControl
//! and Mission Planner number them) and why. The plan's geofence (polygons and circles,
//! inclusion and exclusion) is read as the daemon reads the autopilot's
//! ([`crate::daemon::fence::Fence`]) and planned around. GLOBAL_RELATIVE_ALT heights are above
//! the planned home's position on the ground (z = 0, the origin's altitude), as in a flat city;
//! local frames are refused (the autopilot's local origin is not known offline).

use std::fmt;
use std::path::Path;

use serde_json::json;
use skylane_model::geo::{GeoFrame, GeoPoint};
use skylane_model::plan_file::{self, DO_JUMP, MissionFileItem, PlanFile};

use super::clearance::{self, leg_clearance};
use super::path_mission::waypoint;
use super::{ExportError, ExportFormat};
use crate::daemon::anchor::Anchor;
use crate::daemon::fence::{Fence, FenceError, FenceItem};
use crate::geometry::Vec3;
use crate::mission::{Action, Checks, ItemZero, WorldFrames};
use crate::planner::{PlanError, Planner, PlannerConfig};
use crate::vehicle::Profile;
use crate::world::World;

/// The local MAV_FRAMEs: LOCAL_NED, LOCAL_ENU, LOCAL_OFFSET_NED, BODY_NED, BODY_OFFSET_NED,
/// BODY_FRD and LOCAL_FRD/FLU.
const LOCAL_FRAMES: [u8; 9] = [1, 4, 7, 8, 9, 12, 20, 21, 22];

/// Why a mission was not made building-safe.
#[derive(Debug, thiserror::Error)]
pub enum MakeSafeError {
    /// `--out` is not a mission file.
    #[error("--out '{0}': plan --mission writes a mission, .plan or .waypoints")]
    OutFormat(String),
    /// The input could not be read.
    #[error(transparent)]
    File(#[from] plan_file::PlanFileError),
    /// An item the mission model refuses (its number and why).
    #[error("mission '{file}': {refusal}; nothing written")]
    Refused {
        /// The mission file.
        file: String,
        /// The model's refusal.
        refusal: crate::mission::MissionError,
    },
    /// A local-frame item: the autopilot's local origin is not known offline.
    #[error(
        "mission '{file}': item {item} uses a local frame ({frame}); plan --mission writes for the autopilot, whose local origin is not known offline; nothing written"
    )]
    LocalFrame {
        /// The mission file.
        file: String,
        /// The item's number.
        item: usize,
        /// Its MAV_FRAME.
        frame: u8,
    },
    /// One leg is refused.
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
    #[error("mission '{file}': its geofence: {why}")]
    Fence {
        /// The mission file.
        file: String,
        /// Why.
        why: FenceError,
    },
    /// The plan's numbers do not fit MISSION_ITEM_INT.
    #[error("mission '{file}': {why}")]
    Raw {
        /// The mission file.
        file: String,
        /// Why.
        why: plan_file::raw::ToRawError,
    },
    /// Writing or the written check failed.
    #[error(transparent)]
    Export(#[from] ExportError),
}

/// Why one leg is refused.
#[derive(Debug, thiserror::Error)]
pub enum ItemFault {
    /// The leg to it cannot be planned.
    #[error("cannot be reached from the point before it: {0}")]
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
pub fn plan_fence(world: &World, plan: &PlanFile, file: &str) -> Result<Fence, MakeSafeError> {
    let raw = plan.fence_raw().map_err(|_| MakeSafeError::Fence {
        file: file.to_string(),
        why: FenceError::Unplaced,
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
    Fence::from_items(&items, &Anchor::new(world.origin), None).map_err(|why| {
        MakeSafeError::Fence {
            file: file.to_string(),
            why,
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
) -> Result<MissionReport, MakeSafeError> {
    if !matches!(format, ExportFormat::Plan | ExportFormat::Waypoints) {
        return Err(MakeSafeError::OutFormat(out.display().to_string()));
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
) -> Result<(PlanFile, MissionReport), MakeSafeError> {
    let refuse = |i: usize, why: ItemFault| MakeSafeError::Item {
        file: file.to_string(),
        item: i + 1,
        command: plan.items[i].command,
        why,
    };
    // Item k of the plan is seq k + 1 (home is 0), as QGroundControl and ArduPilot number it.
    if let Some((i, it)) = plan
        .items
        .iter()
        .enumerate()
        .find(|(_, it)| LOCAL_FRAMES.contains(&it.frame))
    {
        return Err(MakeSafeError::LocalFrame {
            file: file.to_string(),
            item: i + 1,
            frame: it.frame,
        });
    }
    let raw = plan.mission_raw(true).map_err(|why| MakeSafeError::Raw {
        file: file.to_string(),
        why,
    })?;
    // The autopilot performs DO_JUMP; the model (which flies without jumps) does not see it.
    let read_items: Vec<_> = raw
        .iter()
        .filter(|r| r.command != DO_JUMP)
        .copied()
        .collect();
    let home = plan.home.map(|h| GeoPoint {
        alt: frame.origin().alt,
        ..h
    });
    let frames = WorldFrames::new(Some(frame.origin()), home);
    let profile = if plan.vehicle_type == 1 {
        Profile::fixed_wing()
    } else {
        Profile::multicopter()
    };
    let breach = |p: &Vec3| fence.breach(p);
    let checks = Checks {
        world: checker.world(),
        profile: &profile,
        breach: Some(&breach),
    };
    let mission =
        crate::mission::read(&read_items, ItemZero::Home, &frames, &checks).map_err(|refusal| {
            MakeSafeError::Refused {
                file: file.to_string(),
                refusal,
            }
        })?;
    // The points flown to, in order: (item index, point). A take-off climbs above home.
    let home_w = home.and_then(|h| frame.to_local(&h));
    let mut chain: Vec<(usize, Vec3)> = Vec::new();
    for s in &mission.steps {
        let i = usize::from(s.seq).saturating_sub(1);
        match (s.action, s.action.point()) {
            (_, Some(p)) => chain.push((i, p)),
            (Action::TakeOff { z }, None) => {
                if let Some(h) = home_w {
                    chain.push((i, Vec3::new(h.x, h.y, z)));
                }
            }
            _ => {}
        }
    }
    let mut points: Vec<Option<Vec3>> = vec![None; plan.items.len()];
    for &(i, p) in &chain {
        if let Some(slot) = points.get_mut(i) {
            *slot = Some(p);
        }
    }
    // Waypoints to insert before item j.
    let mut before: Vec<Vec<MissionFileItem>> = vec![Vec::new(); plan.items.len()];
    let mut replanned = 0;
    for w in chain.windows(2) {
        let ((_, a), (j, b)) = (w[0], w[1]);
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
        positioned: chain.len(),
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
