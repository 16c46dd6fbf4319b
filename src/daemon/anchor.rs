//! The world on the autopilot's local frame. A world file with an `origin` is drawn on the
//! Earth; the autopilot's `LOCAL_POSITION_NED` is metres from its EKF origin, wherever its
//! estimator first had a fix. [`Anchor`] joins the two through latitude and longitude, point
//! by point (the world's plane to the Earth, the Earth to the stack's own plane: PX4's
//! azimuthal equidistant or ArduPilot's `Location` offsets), so the daemon plans and flies in
//! world coordinates while the autopilot hears its own. A world without an origin is taken to
//! be in the local frame, as it is. [`OriginRequests`] asks for the EKF origin and home until
//! they are known (and now and then after, to hear a reset) and counts the requests left
//! unanswered (the wait reporter says them, `super::waits`). [`OriginWait`] bounds the wait of
//! a world without origin: a vehicle without GPS never reports an EKF origin, and after
//! `mavlink.origin_wait_s` its local frame is flown as it is.

use skylane_model::geo::{GeoFrame, GeoPoint, Plane};

use crate::geometry::Vec3;

/// Ask for the EKF origin and home this often while unknown, seconds.
pub const ASK_EVERY_S: f64 = 2.0;
/// Once known, ask again this often (an origin reset, a new home at arming), seconds.
pub const REASK_EVERY_S: f64 = 10.0;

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

/// When to ask for `GPS_GLOBAL_ORIGIN` and `HOME_POSITION`, and how many asks went unanswered.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct OriginRequests {
    next_ask: f64,
    unanswered: u32,
}

/// What is due this tick.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct OriginDue {
    /// Send `MAV_CMD_REQUEST_MESSAGE` for the origin and home.
    pub ask: bool,
}

impl OriginRequests {
    /// What is due at `now` for a vehicle heard (`heard`: a heartbeat) with `anchor`.
    pub fn due(&mut self, now: f64, heard: bool, anchor: &Anchor) -> OriginDue {
        if anchor.has_origin() {
            self.unanswered = 0;
        }
        if !heard {
            return OriginDue::default();
        }
        let mut due = OriginDue::default();
        if now >= self.next_ask {
            due.ask = true;
            let every = if anchor.has_origin() {
                REASK_EVERY_S
            } else {
                self.unanswered = self.unanswered.saturating_add(1);
                ASK_EVERY_S
            };
            self.next_ask = now + every;
        }
        due
    }

    /// Requests for the EKF origin sent since it was last known, none answered.
    pub fn unanswered(&self) -> u32 {
        self.unanswered
    }
}

/// Where the bounded wait of a world without origin stands ([`OriginWait::at`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LocalFrame {
    /// Nothing to wait for: the EKF origin is known, the world has an origin (it waits for
    /// as long as it takes), or the vehicle is not heard yet.
    NotWaiting,
    /// Waiting for the EKF origin; the local frame is flown in this many seconds.
    In(f64),
    /// No EKF origin came in time: the local frame is flown, without the autopilot's
    /// geofence (its latitudes and longitudes cannot be placed).
    Flown,
}

/// The bounded wait for the EKF origin of a world without origin (`mavlink.origin_wait_s`),
/// from the first time the vehicle is heard. Once flown, the local frame stays flown until
/// an EKF origin arrives (which places everything as usual).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OriginWait {
    wait_s: f64,
    heard_at: Option<f64>,
}

impl OriginWait {
    /// A wait of `wait_s` seconds.
    pub fn new(wait_s: f64) -> Self {
        OriginWait {
            wait_s,
            heard_at: None,
        }
    }

    /// Where it stands at `now` for a vehicle `heard` (a heartbeat) with `anchor`.
    pub fn at(&mut self, now: f64, heard: bool, anchor: &Anchor) -> LocalFrame {
        if !heard || anchor.world.is_some() || anchor.has_origin() {
            return LocalFrame::NotWaiting;
        }
        let since = *self.heard_at.get_or_insert(now);
        let left = since + self.wait_s - now;
        if left > 0.0 {
            LocalFrame::In(left)
        } else {
            LocalFrame::Flown
        }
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
    fn asks_until_known_then_now_and_then_and_counts_the_unanswered() {
        let mut r = OriginRequests::default();
        let mut a = Anchor::new(Some(WORLD));
        assert_eq!(r.due(0.0, false, &a), OriginDue::default(), "nobody heard");
        assert_eq!(r.due(0.0, true, &a), OriginDue { ask: true });
        assert_eq!(r.due(1.0, true, &a), OriginDue::default());
        assert!(r.due(2.0, true, &a).ask);
        assert_eq!(r.unanswered(), 2);
        let _ = a.set_origin(ekf(), Plane::Px4);
        assert!(r.due(4.0, true, &a).ask);
        assert_eq!(r.unanswered(), 0, "answered");
        assert!(!r.due(10.0, true, &a).ask, "known: every 10 s");
        assert!(r.due(14.0, true, &a).ask);
        assert_eq!(r.unanswered(), 0);
    }

    #[test]
    fn a_world_without_origin_flies_the_local_frame_after_the_bounded_wait() {
        let mut w = OriginWait::new(10.0);
        let mut a = Anchor::new(None);
        assert_eq!(w.at(0.0, false, &a), LocalFrame::NotWaiting, "not heard");
        assert_eq!(w.at(3.0, true, &a), LocalFrame::In(10.0));
        assert_eq!(w.at(8.0, true, &a), LocalFrame::In(5.0));
        assert_eq!(w.at(13.0, true, &a), LocalFrame::Flown);
        assert_eq!(w.at(60.0, true, &a), LocalFrame::Flown);
        // An EKF origin that comes later is taken: nothing is waited for any more.
        let _ = a.set_origin(WORLD, Plane::ArduPilot);
        assert_eq!(w.at(61.0, true, &a), LocalFrame::NotWaiting);
        assert!(a.can_place());
    }

    #[test]
    fn a_world_with_an_origin_keeps_waiting_for_the_ekf_origin() {
        let mut w = OriginWait::new(10.0);
        let a = Anchor::new(Some(WORLD));
        for t in [0.0, 10.0, 100.0, 10_000.0] {
            assert_eq!(
                w.at(t, true, &a),
                LocalFrame::NotWaiting,
                "never flown at {t}"
            );
        }
        assert!(a.waiting(), "still waiting");
    }
}
