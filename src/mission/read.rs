//! [`read`]: the items to steps, each point placed through the [`Frames`] and checked against
//! the [`Checks`] (the planner's own point rule: finite, above the ground, below the ceiling,
//! outside every buffered building and no-fly box; the profile's goal rule; the fence's
//! breach test), in one pass that stops at the first refusal.

use skylane_model::geo::GeoPoint;

use super::commands::{self, Kind};
use super::{
    Action, Frames, ItemZero, MAX_ITEMS, Mission, MissionError, NotPerformed, RTL_ALT_M,
    RawMissionItem, Step,
};
use crate::flight::check_goal;
use crate::geometry::Vec3;
use crate::planner::{Planner, PlannerConfig};
use crate::vehicle::Profile;
use crate::world::World;

/// Longest hold or loiter time taken, seconds (an hour; more is a typo or a number misread).
pub const MAX_HOLD_S: f64 = 3600.0;
/// Slowest cruise speed taken from DO_CHANGE_SPEED for a multicopter, m/s.
const MIN_SPEED_M_S: f64 = 0.5;

/// What a mission's points are checked against.
pub struct Checks<'a> {
    /// The world flown: its buildings (grown by its buffer), no-fly boxes (the daemon's
    /// flown world holds the autopilot's fence exclusions) and ceiling.
    pub world: &'a World,
    /// The vehicle's limits (speeds; a fixed wing's ground clearance).
    pub profile: &'a Profile,
    /// The fence's own test of a point (inclusion zones too): why the point breaches it, or
    /// `None` (offline: no fence beyond the world's boxes).
    pub breach: Option<Breach<'a>>,
}

/// A fence's test of a point: why it breaches, or `None`.
pub type Breach<'a> = &'a dyn Fn(&Vec3) -> Option<String>;

// MAV_FRAME numbers (common.xml).
const GLOBAL: u8 = 0;
const LOCAL_NED: u8 = 1;
const MISSION: u8 = 2;
const GLOBAL_RELATIVE_ALT: u8 = 3;
const GLOBAL_INT: u8 = 5;
const GLOBAL_RELATIVE_ALT_INT: u8 = 6;
const GLOBAL_TERRAIN_ALT: u8 = 10;
const GLOBAL_TERRAIN_ALT_INT: u8 = 11;

/// The mission `items` hold (`zero`: whether item 0 is home), placed by `frames`, checked by
/// `checks`; or the first item that refuses the whole mission and why.
pub fn read(
    items: &[RawMissionItem],
    zero: ItemZero,
    frames: &dyn Frames,
    checks: &Checks<'_>,
) -> Result<Mission, MissionError> {
    let items = match (zero, items.split_first()) {
        (ItemZero::Home, Some((_, rest))) => rest,
        _ => items,
    };
    if items.len() > MAX_ITEMS {
        return Err(MissionError::TooMany(items.len()));
    }
    let planner = Planner::new(checks.world.clone(), PlannerConfig::default());
    let mut r = Reader {
        frames,
        checks,
        planner,
        last_z: None,
    };
    let mut mission = Mission {
        items: items.len(),
        steps: Vec::new(),
        not_performed: Vec::new(),
    };
    for it in items {
        match commands::kind(it.command) {
            Kind::Refused => {
                return Err(MissionError::NotFlown {
                    seq: it.seq,
                    name: commands::name(it.command),
                });
            }
            Kind::Harmless => mission.not_performed.push(NotPerformed {
                seq: it.seq,
                name: commands::name(it.command),
            }),
            Kind::Flown => match r.action(it)? {
                Some(action) => mission.steps.push(Step {
                    seq: it.seq,
                    action,
                }),
                None => mission.not_performed.push(NotPerformed {
                    seq: it.seq,
                    name: format!("{} (no change)", commands::name(it.command)),
                }),
            },
        }
    }
    Ok(mission)
}

struct Reader<'a> {
    frames: &'a dyn Frames,
    checks: &'a Checks<'a>,
    planner: Planner,
    /// The height of the last point flown to, world z (RTL and LAND approach at it).
    last_z: Option<f64>,
}

impl Reader<'_> {
    /// The action of a flown item (`None`: a DO_CHANGE_SPEED that changes nothing).
    fn action(&mut self, it: &RawMissionItem) -> Result<Option<Action>, MissionError> {
        let seq = it.seq;
        let a = match it.command {
            commands::NAV_WAYPOINT => {
                let to = self.point(it, "waypoint")?;
                let hold_s = seconds(seq, "hold time (param1)", it.params[0])?;
                let accept = it.params[1];
                if !accept.is_finite() || accept < 0.0 {
                    return Err(bad(seq, "acceptance radius (param2)", accept));
                }
                Action::Waypoint {
                    to,
                    hold_s,
                    accept_m: (accept > 0.0).then_some(f64::from(accept)),
                }
            }
            commands::NAV_LOITER_TIME => Action::Loiter {
                to: self.point(it, "loiter")?,
                seconds: Some(seconds(seq, "loiter time (param1)", it.params[0])?),
            },
            commands::NAV_LOITER_UNLIM => Action::Loiter {
                to: self.point(it, "loiter")?,
                seconds: None,
            },
            commands::NAV_TAKEOFF => Action::TakeOff {
                z: self.takeoff_z(it)?,
            },
            commands::DO_CHANGE_SPEED => return self.speed(it),
            commands::NAV_RETURN_TO_LAUNCH => Action::ReturnHome {
                to: self.home_point(it)?,
            },
            _ => Action::Land {
                over: self.landing(it)?,
            },
        };
        if let Some(p) = a.point() {
            self.last_z = Some(p.z);
        } else if let Action::TakeOff { z } = a {
            self.last_z = Some(z);
        }
        Ok(Some(a))
    }

    /// The world point of a position item, checked.
    fn point(&self, it: &RawMissionItem, what: &'static str) -> Result<Vec3, MissionError> {
        let global = matches!(
            it.frame,
            GLOBAL | GLOBAL_INT | GLOBAL_RELATIVE_ALT | GLOBAL_RELATIVE_ALT_INT
        );
        if global && it.x == 0 && it.y == 0 {
            return Err(MissionError::Unplaceable {
                seq: it.seq,
                why: "latitude and longitude 0, 0 (ArduPilot's 'where the vehicle is') are not \
                      flown: give the point"
                    .into(),
            });
        }
        let p = self.place(it, it.x, it.y)?;
        self.check(it.seq, what, p)?;
        Ok(p)
    }

    /// The world point of `it`'s frame and altitude at `x`, `y` (degrees × 1e7 or local
    /// metres × 1e4), unchecked.
    fn place(&self, it: &RawMissionItem, x: i32, y: i32) -> Result<Vec3, MissionError> {
        let seq = it.seq;
        if !it.z.is_finite() {
            return Err(bad(seq, "altitude (z)", it.z));
        }
        let z = f64::from(it.z);
        let deg = |v: i32| f64::from(v) * 1e-7;
        let unplaceable = |why: &str| MissionError::Unplaceable {
            seq,
            why: why.to_string(),
        };
        let placed = match it.frame {
            GLOBAL | GLOBAL_INT => self.frames.global(&GeoPoint {
                lat: deg(x),
                lon: deg(y),
                alt: z,
            }),
            GLOBAL_RELATIVE_ALT | GLOBAL_RELATIVE_ALT_INT => {
                let home = self.frames.home().ok_or_else(|| {
                    unplaceable("its height is above home, and home is not known yet")
                })?;
                self.frames.global(&GeoPoint {
                    lat: deg(x),
                    lon: deg(y),
                    alt: home.alt + z,
                })
            }
            LOCAL_NED => {
                self.frames
                    .local(&Vec3::new(f64::from(x) * 1e-4, f64::from(y) * 1e-4, -z))
            }
            GLOBAL_TERRAIN_ALT | GLOBAL_TERRAIN_ALT_INT => {
                return Err(MissionError::Terrain {
                    seq,
                    frame: it.frame,
                });
            }
            frame => return Err(MissionError::Frame { seq, frame }),
        };
        placed.ok_or_else(|| {
            unplaceable(match it.frame {
                LOCAL_NED => "the autopilot's EKF origin is not known yet",
                _ => {
                    "no origin to place a latitude and longitude (the world has none and the \
                      EKF origin is not known yet), or not a latitude and longitude"
                }
            })
        })
    }

    /// The point's verdict: the planner's rule, the profile's, the fence's.
    fn check(&self, seq: u16, what: &'static str, p: Vec3) -> Result<(), MissionError> {
        let blocked = |why: String| MissionError::Blocked { seq, why };
        self.planner
            .check_point(what, &p)
            .map_err(|e| blocked(e.to_string()))?;
        check_goal(self.checks.profile, self.checks.world.buffer, &p)
            .map_err(|e| blocked(format!("{what}: {e}")))?;
        if let Some(why) = self.checks.breach.and_then(|f| f(&p)) {
            return Err(blocked(format!("{what}: {why}")));
        }
        Ok(())
    }

    /// Home's world point, from the frames.
    fn home(&self, seq: u16) -> Result<(GeoPoint, Vec3), MissionError> {
        let unplaceable = |why: &str| MissionError::Unplaceable {
            seq,
            why: why.to_string(),
        };
        let home = self
            .frames
            .home()
            .ok_or_else(|| unplaceable("home is not known yet (no HOME_POSITION heard)"))?;
        let w = self
            .frames
            .global(&home)
            .ok_or_else(|| unplaceable("home cannot be placed in the world"))?;
        Ok((home, w))
    }

    /// NAV_TAKEOFF's world height: its altitude in its frame, over home (its latitude and
    /// longitude, usually home's or 0, are not flown: the stack takes off where it is).
    fn takeoff_z(&self, it: &RawMissionItem) -> Result<f64, MissionError> {
        let (home, _) = self.home(it.seq)?;
        let (x, y) = match it.frame {
            LOCAL_NED => (0, 0),
            _ => (
                (home.lat * 1e7).round() as i32,
                (home.lon * 1e7).round() as i32,
            ),
        };
        let p = self.place(it, x, y)?;
        self.check(it.seq, "take-off", p)?;
        Ok(p.z)
    }

    /// NAV_RETURN_TO_LAUNCH's point: above home at the item's altitude if it gives one, else
    /// at the height flown but at least [`RTL_ALT_M`] above home (ArduCopter's `RTL_ALT`).
    fn home_point(&self, it: &RawMissionItem) -> Result<Vec3, MissionError> {
        let (home, hw) = self.home(it.seq)?;
        let own = it.z.is_finite() && it.z > 0.0 && it.frame != MISSION;
        let z = if own {
            let (x, y) = (
                (home.lat * 1e7).round() as i32,
                (home.lon * 1e7).round() as i32,
            );
            self.place(it, x, y)?.z
        } else {
            self.last_z
                .unwrap_or(f64::NEG_INFINITY)
                .max(hw.z + RTL_ALT_M)
        };
        let p = Vec3::new(hw.x, hw.y, z);
        self.check(it.seq, "return to launch", p)?;
        Ok(p)
    }

    /// NAV_LAND's approach point: over its latitude and longitude at the height flown (0, 0:
    /// lands where the vehicle is).
    fn landing(&self, it: &RawMissionItem) -> Result<Option<Vec3>, MissionError> {
        if it.x == 0 && it.y == 0 {
            return Ok(None);
        }
        let spot = self.place(it, it.x, it.y)?;
        let z = self.last_z.unwrap_or(spot.z + RTL_ALT_M);
        let p = Vec3::new(spot.x, spot.y, z);
        self.check(it.seq, "landing approach", p)?;
        Ok(Some(p))
    }

    /// DO_CHANGE_SPEED's cruise (param2, m/s) within the profile's limits; `None` for "no
    /// change" (-1, or any value at or below 0).
    fn speed(&self, it: &RawMissionItem) -> Result<Option<Action>, MissionError> {
        let v = it.params[1];
        if !v.is_finite() {
            return Err(bad(it.seq, "speed (param2)", v));
        }
        if v <= 0.0 {
            return Ok(None);
        }
        let p = self.checks.profile;
        let lowest = (p.v_min + 0.1).max(MIN_SPEED_M_S);
        Ok(Some(Action::Speed {
            m_s: f64::from(v).clamp(lowest, p.v_max),
        }))
    }
}

/// A hold or loiter time in seconds, checked.
fn seconds(seq: u16, what: &str, v: f32) -> Result<f64, MissionError> {
    if !v.is_finite() || !(0.0..=MAX_HOLD_S as f32).contains(&v) {
        return Err(MissionError::BadNumber {
            seq,
            why: format!(
                "{what} is {}; allowed 0..={MAX_HOLD_S} s",
                skylane_model::show::num(f64::from(v))
            ),
        });
    }
    Ok(f64::from(v))
}

/// A number that is not one.
fn bad(seq: u16, what: &str, v: f32) -> MissionError {
    MissionError::BadNumber {
        seq,
        why: format!("{what} is {}", skylane_model::show::num(f64::from(v))),
    }
}
