//! The world on the autopilot's local frame. A world file with an `origin` is drawn on the
//! Earth; the autopilot's `LOCAL_POSITION_NED` is metres from its EKF origin, wherever its
//! estimator first had a fix. [`Anchor`] joins the two through latitude and longitude, point
//! by point (the world's plane to the Earth, the Earth to the stack's own plane: PX4's
//! azimuthal equidistant or ArduPilot's `Location` offsets), so the daemon plans and flies in
//! world coordinates while the autopilot hears its own. A world without an origin is taken to
//! be in the local frame, as it is. [`OriginRequests`] asks for the EKF origin and home until
//! they are known (and now and then after, to hear a reset) and says so while it waits.

use skylane_model::geo::{GeoFrame, GeoPoint, Plane};

use crate::geometry::Vec3;

/// Ask for the EKF origin and home this often while unknown, seconds.
pub const ASK_EVERY_S: f64 = 2.0;
/// Once known, ask again this often (an origin reset, a new home at arming), seconds.
pub const REASK_EVERY_S: f64 = 10.0;
/// While waiting for the origin, say so this often, seconds.
pub const SAY_EVERY_S: f64 = 10.0;

/// The world's frame and the autopilot's.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Anchor {
    world: Option<GeoFrame>,
    ekf: Option<GeoFrame>,
    epoch: u32,
}

/// What a new EKF origin changed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Anchored {
    /// The same origin again.
    Same,
    /// The first origin: where the world origin is in the local frame (`None`: the world has
    /// no origin).
    First(Option<Vec3>),
    /// A different origin (an EKF reset): how far the world moved in the local frame.
    Moved(f64),
}

impl Anchor {
    /// For a world with `origin` (`None`: the world is the local frame). An origin off the
    /// globe was refused when the world was loaded; here it would count as none.
    pub fn new(origin: Option<GeoPoint>) -> Self {
        Anchor {
            world: origin.and_then(|o| GeoFrame::new(o, Plane::World)),
            ..Anchor::default()
        }
    }

    /// The world has an origin and the autopilot's is not known yet: nothing can be flown.
    pub fn waiting(&self) -> bool {
        self.world.is_some() && self.ekf.is_none()
    }

    /// The EKF origin is known.
    pub fn has_origin(&self) -> bool {
        self.ekf.is_some()
    }

    /// A latitude and longitude can be placed (the world's or the EKF origin is known).
    pub fn can_place(&self) -> bool {
        self.world.or(self.ekf).is_some()
    }

    /// The EKF origin, if known.
    pub fn ekf_origin(&self) -> Option<GeoPoint> {
        self.ekf.map(|e| e.origin())
    }

    /// Bumped at every new EKF origin (a reason to plan again).
    pub fn epoch(&self) -> u32 {
        self.epoch
    }

    /// Takes the autopilot's EKF origin, projected as `plane` (its stack's). `None` for an
    /// origin off the globe (ignored).
    pub fn set_origin(&mut self, origin: GeoPoint, plane: Plane) -> Option<Anchored> {
        let new = GeoFrame::new(origin, plane)?;
        if self.ekf == Some(new) {
            return Some(Anchored::Same);
        }
        let before = self.to_local(&Vec3::zeros());
        let first = self.ekf.is_none();
        self.ekf = Some(new);
        self.epoch = self.epoch.wrapping_add(1);
        let after = self.to_local(&Vec3::zeros());
        Some(match (first, before, after) {
            (true, _, _) => Anchored::First(self.world.and(after)),
            (false, Some(b), Some(a)) => Anchored::Moved((a - b).norm()),
            (false, _, _) => Anchored::Moved(0.0),
        })
    }

    /// The world point of local point `p` (both north, east, up); `None` while waiting.
    pub fn to_world(&self, p: &Vec3) -> Option<Vec3> {
        match (self.world, self.ekf) {
            (None, _) => Some(*p),
            (Some(w), Some(e)) => w.to_local(&e.to_global(p)?),
            (Some(_), None) => None,
        }
    }

    /// The local point of world point `p`; `None` while waiting.
    pub fn to_local(&self, p: &Vec3) -> Option<Vec3> {
        match (self.world, self.ekf) {
            (None, _) => Some(*p),
            (Some(w), Some(e)) => e.to_local(&w.to_global(p)?),
            (Some(_), None) => None,
        }
    }

    /// The world point of a position on the Earth: through the world's origin, or without one
    /// through the EKF origin; `None` if neither is known or the point is off the globe.
    pub fn global_to_world(&self, g: &GeoPoint) -> Option<Vec3> {
        self.world.or(self.ekf)?.to_local(g)
    }

    /// The position on the Earth of world point `p` (as [`Anchor::global_to_world`]).
    pub fn world_to_global(&self, p: &Vec3) -> Option<GeoPoint> {
        self.world.or(self.ekf)?.to_global(p)
    }
}

/// When to ask for `GPS_GLOBAL_ORIGIN` and `HOME_POSITION`, and when to say we wait.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct OriginRequests {
    next_ask: f64,
    next_say: f64,
}

/// What is due this tick.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct OriginDue {
    /// Send `MAV_CMD_REQUEST_MESSAGE` for the origin and home.
    pub ask: bool,
    /// Say (STATUSTEXT, journal) that nothing is flown until the origin is known.
    pub say_waiting: bool,
}

impl OriginRequests {
    /// What is due at `now` for a vehicle heard (`heard`: a heartbeat) with `anchor`.
    pub fn due(&mut self, now: f64, heard: bool, anchor: &Anchor) -> OriginDue {
        if !heard {
            return OriginDue::default();
        }
        let mut due = OriginDue::default();
        if now >= self.next_ask {
            due.ask = true;
            let every = if anchor.has_origin() {
                REASK_EVERY_S
            } else {
                ASK_EVERY_S
            };
            self.next_ask = now + every;
        }
        if anchor.waiting() && now >= self.next_say {
            due.say_waiting = true;
            self.next_say = now + SAY_EVERY_S;
        }
        due
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const WORLD: GeoPoint = GeoPoint {
        lat: 47.397742,
        lon: 8.545594,
        alt: 488.0,
    };

    /// 50 m north of the world origin and 3 m higher.
    fn ekf() -> GeoPoint {
        let f = GeoFrame::new(WORLD, Plane::World).unwrap();
        f.to_global(&Vec3::new(50.0, 0.0, 3.0)).unwrap()
    }

    #[test]
    fn a_world_without_origin_is_the_local_frame() {
        let a = Anchor::new(None);
        assert!(!a.waiting());
        let p = Vec3::new(1.0, 2.0, 3.0);
        assert_eq!(a.to_world(&p), Some(p));
        assert_eq!(a.to_local(&p), Some(p));
        assert_eq!(a.global_to_world(&WORLD), None, "no origin known at all");
    }

    #[test]
    fn an_origin_50_m_off_shifts_the_world_50_m() {
        let mut a = Anchor::new(Some(WORLD));
        assert!(a.waiting());
        assert_eq!(
            a.to_world(&Vec3::zeros()),
            None,
            "nothing flown while waiting"
        );
        for plane in [Plane::Px4, Plane::ArduPilot] {
            let mut a = a;
            let Some(Anchored::First(Some(w))) = a.set_origin(ekf(), plane) else {
                panic!("first origin");
            };
            // The world origin is 50 m south of the EKF origin and 3 m below it.
            assert!(
                (w - Vec3::new(-50.0, 0.0, -3.0)).norm() < 0.1,
                "{plane:?} {w:?}"
            );
            // The vehicle at the EKF origin is at world (50, 0, 3).
            let v = a.to_world(&Vec3::zeros()).unwrap();
            assert!((v - Vec3::new(50.0, 0.0, 3.0)).norm() < 0.1, "{v:?}");
            let p = Vec3::new(320.0, -140.0, 30.0);
            let back = a.to_world(&a.to_local(&p).unwrap()).unwrap();
            assert!((back - p).norm() < 1e-6);
            assert_eq!(a.set_origin(ekf(), plane), Some(Anchored::Same));
            assert_eq!(a.epoch(), 1);
        }
        let _ = a.set_origin(ekf(), Plane::Px4);
        let moved = a.set_origin(WORLD, Plane::Px4);
        let Some(Anchored::Moved(d)) = moved else {
            panic!("{moved:?}")
        };
        assert!((d - 50.09).abs() < 0.1, "{d}");
        assert_eq!(a.epoch(), 2);
        let off = GeoPoint { lat: 95.0, ..WORLD };
        assert_eq!(a.set_origin(off, Plane::Px4), None);
    }

    #[test]
    fn global_points_go_through_the_world_origin() {
        let mut a = Anchor::new(Some(WORLD));
        let g = GeoFrame::new(WORLD, Plane::World)
            .unwrap()
            .to_global(&Vec3::new(200.0, 100.0, 20.0))
            .unwrap();
        let w = a.global_to_world(&g).unwrap();
        assert!((w - Vec3::new(200.0, 100.0, 20.0)).norm() < 1e-6);
        let _ = a.set_origin(ekf(), Plane::ArduPilot);
        assert_eq!(
            a.global_to_world(&g),
            Some(w),
            "the EKF origin does not matter"
        );
        let back = a.world_to_global(&w).unwrap();
        assert!((back.lat - g.lat).abs() < 1e-9 && (back.alt - g.alt).abs() < 1e-9);
    }

    #[test]
    fn asks_until_known_then_now_and_then_and_says_it_waits() {
        let mut r = OriginRequests::default();
        let mut a = Anchor::new(Some(WORLD));
        assert_eq!(r.due(0.0, false, &a), OriginDue::default(), "nobody heard");
        assert_eq!(
            r.due(0.0, true, &a),
            OriginDue {
                ask: true,
                say_waiting: true
            }
        );
        assert_eq!(r.due(1.0, true, &a), OriginDue::default());
        assert!(r.due(2.0, true, &a).ask);
        let _ = a.set_origin(ekf(), Plane::Px4);
        assert!(r.due(4.0, true, &a).ask);
        assert!(!r.due(10.0, true, &a).ask, "known: every 10 s");
        assert!(r.due(14.0, true, &a).ask);
        assert!(!r.due(30.0, true, &a).say_waiting);
    }
}
