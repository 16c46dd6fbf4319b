//! The points a mission file's items fly to, in order, read by the daemon's own mission model
//! ([`crate::mission::read`]) so that `plan --mission`'s planning and the final check of the
//! written file judge the same flight: waypoints and loiters at their points, a take-off's
//! climb above home, RTL's point above home, a landing's approach level over its spot (the
//! stack then descends), camera, servo and ROI items (NAV_ROI too) not flown to; DO_JUMP's
//! straight leg from the last point before it back to its target.
//!
//! Home: GLOBAL_RELATIVE_ALT heights are above the autopilot's home, where it arms, on the
//! ground of a flat city, the world's z = 0 at the origin's altitude. A plan whose home
//! altitude is more than [`HOME_ALT_TOLERANCE_M`] from the origin's is refused (which one is
//! wrong cannot be known offline, and the two readings differ by that much in height); a home
//! altitude of exactly 0 is QGroundControl's "unknown" (an offline plan without terrain data)
//! and is taken as the ground, with a note. Without a NAV_TAKEOFF the first point is reached
//! as PX4 does (`Mission` climbs over home to the first item's height first; ArduCopter
//! refuses AUTO on the ground without one): the climb's top is checked as a point and the
//! level leg from it judged, never replanned. Local frames are refused before any conversion:
//! the plan-file converter scales local x/y by 1e7 (QGroundControl, MAVSDK) where the mission
//! model reads the MAVLink spec's 1e4, and PX4 and ArduPilot refuse local frames in a mission.

use skylane_model::geo::{GeoFrame, GeoPoint};
use skylane_model::plan_file::{self, DO_JUMP, PlanFile};

use crate::geometry::Vec3;
use crate::mission::{Action, Checks, ItemZero, MissionError, WorldFrames};
use crate::vehicle::Profile;

/// Metres the plan's home altitude may differ from the world origin's before it is refused.
pub const HOME_ALT_TOLERANCE_M: f64 = 1.0;

/// The local MAV_FRAMEs: LOCAL_NED, LOCAL_ENU, LOCAL_OFFSET_NED, BODY_NED, BODY_OFFSET_NED,
/// BODY_FRD and LOCAL_FRD/FLU.
pub const LOCAL_FRAMES: [u8; 9] = [1, 4, 7, 8, 9, 12, 20, 21, 22];

/// Why a mission file's flight cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum FlownError {
    /// An item the mission model refuses (its number and why).
    #[error("mission '{file}': {refusal}; nothing written")]
    Refused {
        /// The mission file.
        file: String,
        /// The model's refusal.
        refusal: MissionError,
    },
    /// A local-frame item.
    #[error(
        "mission '{file}': item {item} uses a local frame ({frame}); plan --mission writes for the autopilot, whose local origin is not known offline (and PX4 and ArduPilot refuse local frames in a mission); nothing written"
    )]
    LocalFrame {
        /// The mission file.
        file: String,
        /// The item's number.
        item: usize,
        /// Its MAV_FRAME.
        frame: u8,
    },
    /// The plan's numbers do not fit MISSION_ITEM_INT.
    #[error("mission '{file}': {why}")]
    Raw {
        /// The mission file.
        file: String,
        /// Why.
        why: plan_file::raw::ToRawError,
    },
    /// The planned home's altitude is not the world's ground.
    #[error(
        "mission '{file}': its planned home is at {home:.1} m AMSL but the world's origin (its ground) at {origin:.1} m: relative altitudes are above the home the autopilot arms at, and which of the two is right cannot be known offline; set the plan's home altitude to the ground's (or 0 for unknown) or the world's origin; nothing written"
    )]
    HomeAltitude {
        /// The mission file.
        file: String,
        /// The plan's home altitude, metres AMSL.
        home: f64,
        /// The world origin's altitude, metres AMSL.
        origin: f64,
    },
    /// The climb from home cannot be placed or judged.
    #[error("mission '{file}': item {item}: {why}; nothing written")]
    Climb {
        /// The mission file.
        file: String,
        /// The item's number.
        item: usize,
        /// Why.
        why: String,
    },
    /// A rally point in a building's buffer, below ground or in a no-fly volume.
    #[error("mission '{file}': rally point {point}: {why}; nothing written")]
    Rally {
        /// The mission file.
        file: String,
        /// Its number (1-based).
        point: usize,
        /// Why.
        why: String,
    },
}

/// One point flown to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Flown {
    /// The item's index in the plan (0-based; its number is one more).
    pub item: usize,
    /// The world point.
    pub point: Vec3,
    /// The top of the climb over home before the first item (no NAV_TAKEOFF): judged, never
    /// replanned.
    pub climb: bool,
}

/// A DO_JUMP's straight leg back to its target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JumpLeg {
    /// The DO_JUMP's index.
    pub jump: usize,
    /// The index of the last point flown before it.
    pub from: usize,
    /// The jump's target as written (1-based item number).
    pub target: usize,
    /// The leg.
    pub a: Vec3,
    /// Its end.
    pub b: Vec3,
}

/// A mission file's flight (see the module comment).
#[derive(Debug, Clone, PartialEq)]
pub struct Flight {
    /// The points flown to, in order.
    pub chain: Vec<Flown>,
    /// The DO_JUMP legs.
    pub jumps: Vec<JumpLeg>,
    /// The planned home as flown (altitude: the ground's), if any.
    pub home: Option<GeoPoint>,
    /// What was assumed (an unknown home altitude).
    pub notes: Vec<String>,
}

/// The plan's home on the world's ground (see the module comment).
pub fn home_on_ground(
    plan: &PlanFile,
    frame: &GeoFrame,
    file: &str,
) -> Result<(Option<GeoPoint>, Option<String>), FlownError> {
    let origin = frame.origin().alt;
    let Some(h) = plan.home else {
        return Ok((None, None));
    };
    let ground = GeoPoint { alt: origin, ..h };
    if (h.alt - origin).abs() <= HOME_ALT_TOLERANCE_M {
        return Ok((Some(ground), None));
    }
    if h.alt == 0.0 {
        let note = format!(
            "the plan's home altitude is 0 (unknown, as QGroundControl saves a plan made without terrain data): taken as the world's ground, {origin:.1} m AMSL"
        );
        return Ok((Some(ground), Some(note)));
    }
    Err(FlownError::HomeAltitude {
        file: file.to_string(),
        home: h.alt,
        origin,
    })
}

/// The profile a plan's vehicle type flies with.
pub fn profile(plan: &PlanFile) -> Profile {
    if plan.vehicle_type == 1 {
        Profile::fixed_wing()
    } else {
        Profile::multicopter()
    }
}

/// The flight of `plan` in the world of `frame`, its points checked by `checks`.
pub fn flight(
    plan: &PlanFile,
    frame: &GeoFrame,
    checks: &Checks<'_>,
    file: &str,
) -> Result<Flight, FlownError> {
    if let Some((i, it)) = plan
        .items
        .iter()
        .enumerate()
        .find(|(_, it)| LOCAL_FRAMES.contains(&it.frame))
    {
        return Err(FlownError::LocalFrame {
            file: file.to_string(),
            item: i + 1,
            frame: it.frame,
        });
    }
    let (home, note) = home_on_ground(plan, frame, file)?;
    let raw = plan.mission_raw(true).map_err(|why| FlownError::Raw {
        file: file.to_string(),
        why,
    })?;
    // The autopilot performs DO_JUMP; the model (which flies without jumps) does not see it.
    let read_items: Vec<_> = raw
        .iter()
        .filter(|r| r.command != DO_JUMP)
        .copied()
        .collect();
    let frames = WorldFrames::new(Some(frame.origin()), home);
    let mission =
        crate::mission::read(&read_items, ItemZero::Home, &frames, checks).map_err(|refusal| {
            FlownError::Refused {
                file: file.to_string(),
                refusal,
            }
        })?;
    let climb_err = |item: usize, why: String| FlownError::Climb {
        file: file.to_string(),
        item: item + 1,
        why,
    };
    let home_w = home.and_then(|h| frame.to_local(&h));
    let mut chain: Vec<Flown> = Vec::new();
    for s in &mission.steps {
        let item = usize::from(s.seq).saturating_sub(1);
        let at = |point| Flown {
            item,
            point,
            climb: false,
        };
        match (s.action, s.action.point()) {
            (_, Some(p)) => {
                if chain.is_empty() {
                    // No take-off before it: the climb over home to its height.
                    let h = home_w.ok_or_else(|| {
                        climb_err(item, "the first point is flown to from home without a NAV_TAKEOFF, and the plan's home cannot be placed, so the climb cannot be judged: give the plan a home or a NAV_TAKEOFF".into())
                    })?;
                    let top = Vec3::new(h.x, h.y, p.z);
                    crate::planner::Planner::new(checks.world.clone(), Default::default())
                        .check_point("climb over home (no NAV_TAKEOFF)", &top)
                        .map_err(|e| climb_err(item, e.to_string()))?;
                    if let Some(why) = checks.breach.and_then(|f| f(&top)) {
                        return Err(climb_err(item, format!("climb over home: {why}")));
                    }
                    chain.push(Flown {
                        item,
                        point: top,
                        climb: true,
                    });
                }
                chain.push(at(p));
            }
            (Action::TakeOff { z }, None) => {
                let h = home_w.ok_or_else(|| {
                    climb_err(
                        item,
                        "the take-off climbs above home, and the plan's home cannot be placed in the world".into(),
                    )
                })?;
                chain.push(at(Vec3::new(h.x, h.y, z)));
            }
            _ => {}
        }
    }
    let jumps = jump_legs(plan, &chain);
    Ok(Flight {
        chain,
        jumps,
        home,
        notes: note.into_iter().collect(),
    })
}

/// Each DO_JUMP's leg from the last point flown before it to the first point at or after its
/// target (1-based item number, param1).
fn jump_legs(plan: &PlanFile, chain: &[Flown]) -> Vec<JumpLeg> {
    let mut out = Vec::new();
    for (d, it) in plan.items.iter().enumerate() {
        if it.command != DO_JUMP || !it.params[0].is_finite() || it.params[0] < 1.0 {
            continue;
        }
        let target = it.params[0] as usize;
        let from = chain.iter().rev().find(|f| f.item < d && !f.climb);
        let to = chain.iter().find(|f| f.item + 1 >= target && !f.climb);
        if let (Some(f), Some(t)) = (from, to) {
            out.push(JumpLeg {
                jump: d,
                from: f.item,
                target,
                a: f.point,
                b: t.point,
            });
        }
    }
    out
}

/// Checks each rally point (latitude, longitude, metres above home) as a point: PX4 and
/// ArduPilot may return to one. The autopilot's own path to it is not judged.
pub fn check_rally(
    plan: &PlanFile,
    frame: &GeoFrame,
    checks: &Checks<'_>,
    file: &str,
) -> Result<(), FlownError> {
    let planner = crate::planner::Planner::new(checks.world.clone(), Default::default());
    for (k, r) in plan.rally_points.iter().enumerate() {
        let refuse = |why: String| FlownError::Rally {
            file: file.to_string(),
            point: k + 1,
            why,
        };
        let g = GeoPoint {
            lat: r[0],
            lon: r[1],
            alt: frame.origin().alt + r[2],
        };
        let p = frame
            .to_local(&g)
            .ok_or_else(|| refuse("cannot be placed from the world's origin".into()))?;
        planner
            .check_point("rally point", &p)
            .map_err(|e| refuse(e.to_string()))?;
        if let Some(why) = checks.breach.and_then(|f| f(&p)) {
            return Err(refuse(why));
        }
    }
    Ok(())
}
