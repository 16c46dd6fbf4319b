//! The autopilot's geofence as skylane flies it, pure: fence items (the mission encoding,
//! latitude and longitude) turned into shapes on the world plane, and the shapes into
//! obstacles for the planner. Volumes go through the same buffer and visibility code as
//! buildings, so each becomes boxes: an exclusion polygon or circle its bounding box from the
//! ground to [`FENCE_TOP_M`] (conservative: the corners outside a polygon are lost, never
//! flown into); an inclusion polygon or circle four walls around its bounding box (the
//! vehicle stays inside the box, less the buffer; for a polygon that is not a rectangle the
//! box is larger than the fence, said in ARCHITECTURE.md). Goals are judged exactly (point in
//! polygon, distance to the centre) by [`Fence::breach`]. The stacks' altitude and distance
//! limits are parameters ([`super::limits`]), placed by [`Fence::with_limits`]: a ceiling the
//! planner keeps the buffer below (the world's `ceiling`, not a box) and a circle around home
//! walled in like an inclusion circle.
//!
//! Several inclusion zones: each stack's rule. ArduPilot: inside **every** one by default, inside
//! **any** one with `FENCE_OPTIONS` bit 1 (`AC_PolyFence_loader::breached`, ArduPilot
//! `libraries/AC_Fence/AC_PolyFence_loader.cpp`: `num_inclusion_outside > 0` is a breach, or
//! with `AC_Fence::option_enabled(OPTIONS::INCLUSION_UNION)` only
//! `num_inclusion == num_inclusion_outside`; the bit from PR #24379, 2023, read by
//! [`super::limits`]). PX4: inside **every** one (`Geofence::isInsidePolygonOrCircle` ANDs
//! `checkPointAgainstPolygonCircle` over the zones, `src/modules/navigator/geofence.cpp`, since
//! PR #22394, Nov 2023); older PX4 took the union ("inside any inclusion and outside every
//! exclusion", PR #7238), and skylane applies the intersection to every PX4: it may DENY a goal
//! an older PX4 would allow, never the reverse (the release that first shipped #22394 is not
//! established, `docs/research-issue-25.md` Q3). Under the union the goals are judged by it;
//! the planner still walls each inclusion zone's box, so a path from one zone into another
//! may not be found (the plan fails and the vehicle holds), which is the safe side.

use skylane_model::geo::GeoPoint;

use super::download::FenceItem;
use super::limits::Limits;
use crate::daemon::anchor::Anchor;
use crate::geometry::{Aabb, Vec3};
use crate::world::Obstacle;

mod breach;
pub use breach::Breach;

/// Top of a fence volume, metres (the fences are from the ground up).
pub const FENCE_TOP_M: f64 = 10_000.0;
/// Thickness of an inclusion fence's walls, metres.
pub const WALL_M: f64 = 20.0;

const RETURN_POINT: u16 = 5000;
const POLYGON_INCLUSION: u16 = 5001;
const POLYGON_EXCLUSION: u16 = 5002;
const CIRCLE_INCLUSION: u16 = 5003;
const CIRCLE_EXCLUSION: u16 = 5004;
/// ArduPilot's `MAV_CMD_NAV_FENCE_HOME_CIRCLE_INCLUSION`: an inclusion circle of radius param1
/// around the autopilot's home, wherever home is (`AC_PolyFence_loader`; x, y, z unused).
const HOME_CIRCLE_INCLUSION: u16 = 5005;

/// A fence shape on the world plane (x north, y east, metres).
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// A polygon's vertices.
    Polygon(Vec<[f64; 2]>),
    /// A circle's centre and radius.
    Circle([f64; 2], f64),
}

/// The fence: what must not be entered and what must not be left.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Fence {
    /// Exclusion shapes.
    pub exclusions: Vec<Shape>,
    /// Inclusion shapes (inside every one, or any one under [`Fence::inclusion_union`]).
    pub inclusions: Vec<Shape>,
    /// Highest world z (the altitude limit above home).
    pub ceiling: Option<f64>,
    /// The circle around home not to be left (the distance limit), on the world plane.
    pub home_circle: Option<Shape>,
    /// Inside any one inclusion shape is enough (ArduPilot's `FENCE_OPTIONS` bit 1), not
    /// every one.
    pub inclusion_union: bool,
    /// Items skylane cannot interpret (their index and command), left out of the shapes:
    /// a fence with any is not understood, and the daemon holds on it
    /// (`mavlink.fence: ignore_unknown` flies the shapes it read).
    pub unread: Vec<Unread>,
}

/// A fence item skylane cannot interpret.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Unread {
    /// Its index in the fence (the mission protocol's `seq`).
    pub item: usize,
    /// Its MAV_CMD, as a number.
    pub command: u16,
}

impl Shape {
    fn contains(&self, p: [f64; 2]) -> bool {
        match self {
            Shape::Circle(c, r) => (p[0] - c[0]).hypot(p[1] - c[1]) <= *r,
            Shape::Polygon(v) => {
                // Even-odd rule.
                let mut inside = false;
                for (a, b) in v.iter().zip(v.iter().cycle().skip(1)) {
                    if (a[1] > p[1]) != (b[1] > p[1]) {
                        let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
                        if p[0] < x {
                            inside = !inside;
                        }
                    }
                }
                inside
            }
        }
    }

    /// (min, max) corners on the plane.
    fn bounds(&self) -> ([f64; 2], [f64; 2]) {
        match self {
            Shape::Circle(c, r) => ([c[0] - r, c[1] - r], [c[0] + r, c[1] + r]),
            Shape::Polygon(v) => v.iter().fold(
                ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]),
                |(lo, hi), p| {
                    (
                        [lo[0].min(p[0]), lo[1].min(p[1])],
                        [hi[0].max(p[0]), hi[1].max(p[1])],
                    )
                },
            ),
        }
    }
}

/// Why a list of fence items is not a fence (`item` is its index in the list).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum FenceError {
    /// A point that cannot be put on the world plane.
    #[error("a fence point cannot be placed (no origin known, or off the Earth)")]
    Unplaced,
    /// A polygon whose vertex count is not a whole number of at least 3.
    #[error("fence item {item}: a polygon of {vertices} vertices")]
    BadVertexCount {
        /// The polygon's first item.
        item: usize,
        /// Its `param1`.
        vertices: f32,
    },
    /// A polygon with more vertices than items remain.
    #[error("fence item {item}: a polygon of {vertices} vertices with {left} left")]
    ShortPolygon {
        /// The polygon's first item.
        item: usize,
        /// Its vertex count.
        vertices: usize,
        /// The items from it to the end.
        left: usize,
    },
    /// A polygon whose vertices are not all of its command.
    #[error("fence item {item}: a polygon's vertices disagree")]
    MixedPolygon {
        /// The polygon's first item.
        item: usize,
    },
    /// A circle whose radius is not in (0, 10 × [`FENCE_TOP_M`]] m.
    #[error("fence item {item}: a circle of radius {} m", skylane_model::show::num(*.radius))]
    BadRadius {
        /// The circle's item.
        item: usize,
        /// Its radius, metres.
        radius: f64,
    },
    /// A circle around home (5005) while the autopilot's home is not known yet.
    #[error("fence item {item}: a circle around home, and the autopilot's home is not known yet")]
    NoHome {
        /// The item.
        item: usize,
    },
}

impl Fence {
    /// The shapes of `items`, placed by `anchor` (a home circle around `home`, world
    /// coordinates); or what is wrong with them. An item of a command skylane does not know
    /// is kept in [`Fence::unread`], every shape it knows still taken.
    pub fn from_items(
        items: &[FenceItem],
        anchor: &Anchor,
        home: Option<Vec3>,
    ) -> Result<Fence, FenceError> {
        let place = |it: &FenceItem| -> Result<[f64; 2], FenceError> {
            let g = GeoPoint {
                lat: f64::from(it.x) * 1e-7,
                lon: f64::from(it.y) * 1e-7,
                alt: 0.0,
            };
            let w = anchor.global_to_world(&g).ok_or(FenceError::Unplaced)?;
            Ok([w.x, w.y])
        };
        let mut fence = Fence::default();
        let mut i = 0;
        while i < items.len() {
            let it = &items[i];
            match it.command {
                POLYGON_INCLUSION | POLYGON_EXCLUSION => {
                    let n = it.param1;
                    if !(n.is_finite() && n >= 3.0 && n.fract() == 0.0) {
                        return Err(FenceError::BadVertexCount {
                            item: i,
                            vertices: n,
                        });
                    }
                    let n = n as usize;
                    let run = i.checked_add(n).and_then(|end| items.get(i..end)).ok_or(
                        FenceError::ShortPolygon {
                            item: i,
                            vertices: n,
                            left: items.len() - i,
                        },
                    )?;
                    if run.iter().any(|v| v.command != it.command) {
                        return Err(FenceError::MixedPolygon { item: i });
                    }
                    let v = run.iter().map(place).collect::<Result<Vec<_>, _>>()?;
                    let shape = Shape::Polygon(v);
                    match it.command {
                        POLYGON_INCLUSION => fence.inclusions.push(shape),
                        _ => fence.exclusions.push(shape),
                    }
                    i += n;
                }
                CIRCLE_INCLUSION | CIRCLE_EXCLUSION => {
                    let r = f64::from(it.param1);
                    if !(r.is_finite() && r > 0.0 && r <= FENCE_TOP_M * 10.0) {
                        return Err(FenceError::BadRadius { item: i, radius: r });
                    }
                    let shape = Shape::Circle(place(it)?, r);
                    match it.command {
                        CIRCLE_INCLUSION => fence.inclusions.push(shape),
                        _ => fence.exclusions.push(shape),
                    }
                    i += 1;
                }
                HOME_CIRCLE_INCLUSION => {
                    let r = f64::from(it.param1);
                    if !(r.is_finite() && r > 0.0 && r <= FENCE_TOP_M * 10.0) {
                        return Err(FenceError::BadRadius { item: i, radius: r });
                    }
                    let home = home.ok_or(FenceError::NoHome { item: i })?;
                    fence.inclusions.push(Shape::Circle([home.x, home.y], r));
                    i += 1;
                }
                RETURN_POINT => i += 1,
                command => {
                    fence.unread.push(Unread { item: i, command });
                    i += 1;
                }
            }
        }
        Ok(fence)
    }

    /// This fence with the stack's limits placed around `home` (world coordinates).
    pub fn with_limits(mut self, limits: Limits, home: Vec3) -> Fence {
        self.ceiling = limits.ceiling.map(|c| home.z + c);
        self.home_circle = limits.radius.map(|r| Shape::Circle([home.x, home.y], r));
        self.inclusion_union = limits.inclusion_union;
        self
    }

    /// True without any shape or limit.
    pub fn is_empty(&self) -> bool {
        self.exclusions.is_empty()
            && self.inclusions.is_empty()
            && self.ceiling.is_none()
            && self.home_circle.is_none()
    }

    /// Why world point `p` breaks the fence (inside an exclusion, outside an inclusion), said
    /// (formatting allocates: the fast loop uses [`Fence::breach_at`]).
    pub fn breach(&self, p: &Vec3) -> Option<String> {
        self.breach_at(p).map(|b| b.to_string())
    }

    /// The boxes the planner avoids.
    pub fn obstacles(&self) -> Vec<Obstacle> {
        let boxed = |name: String, lo: [f64; 2], hi: [f64; 2]| Obstacle {
            name: Some(name),
            bounds: Aabb::from_row([lo[0], lo[1], 0.0, hi[0], hi[1], FENCE_TOP_M]),
        };
        let mut out = Vec::new();
        for (k, s) in self.exclusions.iter().enumerate() {
            let (lo, hi) = s.bounds();
            out.push(boxed(format!("fence exclusion {}", k + 1), lo, hi));
        }
        let named = self.inclusions.iter().enumerate();
        let inclusions = named.map(|(k, s)| (format!("fence inclusion {} wall", k + 1), s));
        let home = self.home_circle.iter();
        for (name, s) in inclusions.chain(home.map(|s| ("fence home circle wall".into(), s))) {
            let (lo, hi) = s.bounds();
            let w = WALL_M;
            out.push(boxed(
                name.clone(),
                [lo[0] - w, lo[1] - w],
                [lo[0], hi[1] + w],
            ));
            out.push(boxed(
                name.clone(),
                [hi[0], lo[1] - w],
                [hi[0] + w, hi[1] + w],
            ));
            out.push(boxed(name.clone(), [lo[0], lo[1] - w], [hi[0], lo[1]]));
            out.push(boxed(name, [lo[0], hi[1]], [hi[0], hi[1] + w]));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use skylane_model::geo::{GeoFrame, Plane};

    /// Issue 25, item 9: a circle's radius printed as `{}` of a float (309 digits for 1e308).
    #[test]
    fn a_bad_circle_radius_prints_a_bounded_readable_number() {
        let e = FenceError::BadRadius {
            item: 3,
            radius: 1e308,
        };
        assert_eq!(e.to_string(), "fence item 3: a circle of radius 1e308 m");
    }

    const ORIGIN: GeoPoint = GeoPoint {
        lat: 47.397742,
        lon: 8.545594,
        alt: 488.0,
    };

    fn at(command: u16, param1: f32, north: f64, east: f64) -> FenceItem {
        let g = GeoFrame::new(ORIGIN, Plane::World)
            .unwrap()
            .to_global(&Vec3::new(north, east, 0.0))
            .unwrap();
        FenceItem {
            command,
            frame: 0,
            param1,
            x: (g.lat * 1e7).round() as i32,
            y: (g.lon * 1e7).round() as i32,
            z: 0.0,
        }
    }

    #[test]
    fn an_exclusion_polygon_is_a_box_from_the_ground_and_an_exact_test() {
        let items = [
            at(POLYGON_EXCLUSION, 3.0, 100.0, -50.0),
            at(POLYGON_EXCLUSION, 3.0, 200.0, -50.0),
            at(POLYGON_EXCLUSION, 3.0, 150.0, 60.0),
            at(RETURN_POINT, 0.0, 0.0, 0.0),
        ];
        let f = Fence::from_items(&items, &Anchor::new(Some(ORIGIN)), None).unwrap();
        assert_eq!(f.exclusions.len(), 1);
        let b = f.obstacles()[0].bounds;
        assert!(
            (b.min.x - 100.0).abs() < 0.05 && (b.max.y - 60.0).abs() < 0.05,
            "{b:?}"
        );
        assert_eq!((b.min.z, b.max.z), (0.0, FENCE_TOP_M));
        assert!(
            f.breach(&Vec3::new(150.0, 0.0, 500.0)).is_some(),
            "at any height"
        );
        // In the box but outside the triangle: not a breach, though the planner keeps out.
        assert!(f.breach(&Vec3::new(105.0, 55.0, 10.0)).is_none());
        assert!(f.breach(&Vec3::new(300.0, 0.0, 10.0)).is_none());
    }

    #[test]
    fn an_inclusion_circle_is_walled_in_and_leaving_it_is_a_breach() {
        let items = [at(CIRCLE_INCLUSION, 500.0, 0.0, 0.0)];
        let f = Fence::from_items(&items, &Anchor::new(Some(ORIGIN)), None).unwrap();
        assert_eq!(f.obstacles().len(), 4);
        assert!(f.breach(&Vec3::new(100.0, 100.0, 0.0)).is_none());
        let why = f.breach(&Vec3::new(600.0, 0.0, 0.0)).unwrap();
        assert!(why.contains("outside"), "{why}");
    }

    #[test]
    fn one_unknown_fence_item_no_longer_drops_the_whole_fence() {
        // Before: `NotAFence` refused the whole fence, which was then flown as none.
        let items = [
            at(POLYGON_EXCLUSION, 3.0, 100.0, -50.0),
            at(POLYGON_EXCLUSION, 3.0, 200.0, -50.0),
            at(POLYGON_EXCLUSION, 3.0, 150.0, 60.0),
            at(5999, 1.0, 0.0, 0.0),
            at(CIRCLE_INCLUSION, 500.0, 0.0, 0.0),
            at(16, 0.0, 0.0, 0.0),
        ];
        let f = Fence::from_items(&items, &Anchor::new(Some(ORIGIN)), None).unwrap();
        assert_eq!((f.exclusions.len(), f.inclusions.len()), (1, 1));
        let unread = [
            Unread {
                item: 3,
                command: 5999,
            },
            Unread {
                item: 5,
                command: 16,
            },
        ];
        assert_eq!(f.unread, unread);
    }

    #[test]
    fn a_home_circle_5005_is_an_inclusion_around_home_and_waits_for_home() {
        let items = [at(HOME_CIRCLE_INCLUSION, 300.0, 0.0, 0.0)];
        let anchor = Anchor::new(Some(ORIGIN));
        assert_eq!(
            Fence::from_items(&items, &anchor, None),
            Err(FenceError::NoHome { item: 0 })
        );
        let home = Vec3::new(1000.0, 500.0, 0.0);
        let f = Fence::from_items(&items, &anchor, Some(home)).unwrap();
        assert_eq!(f.inclusions, [Shape::Circle([1000.0, 500.0], 300.0)]);
        assert!(f.breach(&Vec3::new(1100.0, 500.0, 20.0)).is_none());
        assert!(f.breach(&Vec3::new(1400.0, 500.0, 20.0)).is_some());
        assert!(f.unread.is_empty());
    }

    #[test]
    fn malformed_fences_are_refused_with_the_item() {
        let anchor = Anchor::new(Some(ORIGIN));
        let short = [
            at(POLYGON_EXCLUSION, 3.0, 0.0, 0.0),
            at(POLYGON_EXCLUSION, 3.0, 1.0, 0.0),
        ];
        assert_eq!(
            Fence::from_items(&short, &anchor, None),
            Err(FenceError::ShortPolygon {
                item: 0,
                vertices: 3,
                left: 2
            })
        );
        let two = [
            at(POLYGON_EXCLUSION, 2.0, 0.0, 0.0),
            at(POLYGON_EXCLUSION, 2.0, 1.0, 0.0),
        ];
        assert!(Fence::from_items(&two, &anchor, None).is_err());
        let bad_r = [at(CIRCLE_EXCLUSION, f32::NAN, 0.0, 0.0)];
        assert!(Fence::from_items(&bad_r, &anchor, None).is_err());
        let unplaced = [at(CIRCLE_EXCLUSION, 5.0, 0.0, 0.0)];
        assert_eq!(
            Fence::from_items(&unplaced, &Anchor::new(None), None),
            Err(FenceError::Unplaced)
        );
    }

    #[test]
    fn the_stack_limits_are_a_ceiling_above_home_and_a_walled_circle_around_it() {
        let limits = Limits {
            ceiling: Some(30.0),
            radius: Some(400.0),
            inclusion_union: false,
        };
        let f = Fence::default().with_limits(limits, Vec3::new(10.0, 0.0, 3.0));
        assert_eq!(f.ceiling, Some(33.0));
        assert!(!f.is_empty());
        assert_eq!(
            f.obstacles().len(),
            4,
            "the circle's walls; the ceiling is no box"
        );
        assert!(f.breach(&Vec3::new(0.0, 0.0, 32.0)).is_none());
        let why = f.breach(&Vec3::new(0.0, 0.0, 34.0)).unwrap();
        assert!(why.contains("ceiling"), "{why}");
        let why = f.breach(&Vec3::new(420.0, 0.0, 10.0)).unwrap();
        assert!(why.contains("400 m from home"), "{why}");
    }
}
