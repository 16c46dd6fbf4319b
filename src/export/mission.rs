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
use skylane_model::geo::GeoFrame;
use skylane_model::plan_file::{self, DO_JUMP, MissionFileItem, PlanFile};

use super::clearance::{self, LegFault};
use super::flown::{self, FlownError};
use super::path_mission::waypoint;
use super::{ExportError, ExportFormat};
use crate::daemon::anchor::Anchor;
use crate::daemon::fence::{Fence, FenceError, FenceItem};
use crate::geometry::Vec3;
use crate::mission::Checks;
use crate::planner::{PlanError, Planner, PlannerConfig};
use crate::world::World;

/// Why a mission was not made building-safe.
#[derive(Debug, thiserror::Error)]
pub enum MakeSafeError {
    /// `--out` is not a mission file.
    #[error("--out '{0}': plan --mission writes a mission, .plan or .waypoints")]
    OutFormat(String),
    /// The input could not be read.
    #[error(transparent)]
    File(#[from] plan_file::PlanFileError),
    /// The items' flight cannot be read (the mission model's refusal, a local frame, the
    /// home's altitude, a rally point).
    #[error(transparent)]
    Flown(#[from] FlownError),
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
    /// A DO_JUMP whose straight leg back to its target does not clear the buildings and the
    /// geofence.
    #[error(
        "jumps to item {target}: the straight leg from item {from} to it {why} (add waypoints before the jump target)"
    )]
    JumpLeg {
        /// The target's number.
        target: usize,
        /// The positioned item flown from.
        from: usize,
        /// How it fails.
        why: LegWhy,
    },
    /// The level leg from the climb over home (no NAV_TAKEOFF) to the first point.
    #[error(
        "the first point, flown to without a NAV_TAKEOFF (PX4 climbs over home to its height, then flies to it level): that leg {0}; add a NAV_TAKEOFF and a waypoint clear of the buildings"
    )]
    Climb(LegWhy),
    /// An item that refers to the next waypoint before a replanned leg's added waypoints.
    #[error(
        "refers to the next waypoint ({name}), and the leg after it is planned through the city: the next waypoint would be an added one; move it after the leg or split the leg yourself"
    )]
    NextWaypoint {
        /// The command's name.
        name: &'static str,
    },
}

/// How a straight leg fails the judge.
#[derive(Debug, Clone, PartialEq)]
pub enum LegWhy {
    /// Passes this close (metres) to a building or fence box.
    Close(f64),
    /// Leaves the geofence: the fence's words.
    Fence(String),
}

impl fmt::Display for LegWhy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LegWhy::Close(d) => write!(
                f,
                "passes {d:.1} m from a building or the geofence, less than the buffer"
            ),
            LegWhy::Fence(why) => write!(f, "breaches the geofence: {why}"),
        }
    }
}

impl From<LegFault> for LegWhy {
    fn from(f: LegFault) -> Self {
        match f {
            LegFault::Close(d, _) => LegWhy::Close(d),
            LegFault::Fence(why) => LegWhy::Fence(why),
        }
    }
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
    /// What was assumed or is not judged (an unknown home altitude; rally points' paths).
    pub notes: Vec<String>,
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
            "notes": self.notes,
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
        )?;
        for n in &self.notes {
            write!(f, "\nnote: {n}")?;
        }
        Ok(())
    }
}

/// The name of an item that refers to the next waypoint: MAV_CMD 114 CONDITION_DISTANCE
/// (the distance to the next waypoint), 196 DO_SET_ROI_WPNEXT_OFFSET (an ROI offset from it),
/// and NAV_ROI (80) or DO_SET_ROI (201) in mode MAV_ROI_WPNEXT (param1 1).
fn next_waypoint(it: &MissionFileItem) -> Option<&'static str> {
    match it.command {
        114 => Some("CONDITION_DISTANCE"),
        196 => Some("DO_SET_ROI_WPNEXT_OFFSET"),
        80 if it.params[0] == 1.0 => Some("NAV_ROI, MAV_ROI_WPNEXT"),
        201 if it.params[0] == 1.0 => Some("DO_SET_ROI, MAV_ROI_WPNEXT"),
        _ => None,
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
    let min_clearance = clearance::check_written(&judged, frame, &written, format, Some(&fence))?;
    plan_file::write(out, &written).map_err(ExportError::from)?;
    Ok(MissionReport {
        out: out.display().to_string(),
        min_clearance,
        ..report
    })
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
    let profile = flown::profile(plan);
    let breach = |p: &Vec3| fence.breach(p);
    let checks = Checks {
        world: checker.world(),
        profile: &profile,
        breach: Some(&breach),
    };
    let flight = flown::flight(plan, frame, &checks, file)?;
    flown::check_rally(plan, frame, &checks, file)?;
    let judge = |a: &Vec3, b: &Vec3| {
        clearance::judge_leg(checker.world(), Some(fence), a, b).and_then(|d| {
            if checker.segment_free(a, b) {
                Ok(d)
            } else {
                Err(LegFault::Close(
                    d.min(checker.world().buffer - f64::EPSILON),
                    0,
                ))
            }
        })
    };
    // Waypoints to insert before item j.
    let mut before: Vec<Vec<MissionFileItem>> = vec![Vec::new(); plan.items.len()];
    let mut replanned = 0;
    for w in flight.chain.windows(2) {
        let (s, e) = (w[0], w[1]);
        let Err(fault) = judge(&s.point, &e.point) else {
            continue;
        };
        if s.climb {
            return Err(refuse(e.item, ItemFault::Climb(fault.into())));
        }
        // Items between the leg's ends that refer to the next waypoint would get an added one.
        let next = (s.item + 1..e.item).find_map(|k| next_waypoint(&plan.items[k]).map(|n| (k, n)));
        if let Some((k, name)) = next {
            return Err(refuse(k, ItemFault::NextWaypoint { name }));
        }
        let j = e.item;
        let path = planner
            .plan(s.point, e.point)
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
    // A DO_JUMP flies straight from the last point before it to its target.
    for j in &flight.jumps {
        if let Err(fault) = judge(&j.a, &j.b) {
            let why = ItemFault::JumpLeg {
                target: j.target,
                from: j.from + 1,
                why: fault.into(),
            };
            return Err(refuse(j.jump, why));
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
    let flown = flight.chain.iter().filter(|f| !f.climb).count();
    let report = MissionReport {
        items_in: plan.items.len(),
        positioned: flown,
        legs: flown.saturating_sub(1),
        notes: flight.notes.clone(),
        replanned,
        added,
        items_out: items.len(),
        min_clearance: f64::INFINITY,
        out: String::new(),
    };
    let mut report = report;
    if !plan.rally_points.is_empty() {
        report.notes.push(format!(
            "{} rally point(s) kept and checked as points (outside the buildings' buffer and the no-fly volumes); the autopilot's own RTL path to a rally point is not judged",
            plan.rally_points.len()
        ));
    }
    Ok((
        PlanFile {
            items,
            ..plan.clone()
        },
        report,
    ))
}
