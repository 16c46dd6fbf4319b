//! Where the SITL's world is on the Earth, and where its autopilot thinks it is. The truth
//! (buildings, vehicles) is in world coordinates around the world's origin (`--origin`, the
//! world file's plane). The autopilot's `LOCAL_POSITION_NED` is around its EKF origin
//! (`--ekf-origin`), projected as its stack projects (PX4's `MapProjection`, ArduPilot's
//! `Location` offsets). Without an EKF origin of its own the two frames are one, exactly, as
//! before: the world is the autopilot's local frame. An EKF origin can be set late
//! (`--ekf-origin-after`): until then there is no local position (ArduPilot sends none
//! without an origin) and a request for GPS_GLOBAL_ORIGIN gets nothing. Without GPS
//! (`--no-gps`: motion capture, optical flow) the local frame exists but is on no place on the
//! Earth: [`Earth::has_global_origin`] stays false.
//!
//! A leaf: it imports nothing of the crate (the stack's projection comes in as a [`Plane`]).

use skylane_model::geo::{GeoFrame, GeoPoint, Plane};
use skylane_model::geometry::Vec3;

/// The two frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Earth {
    world: Option<GeoFrame>,
    /// The EKF's frame, if it differs from the world's.
    ekf: Option<GeoFrame>,
    /// Simulated second the EKF origin is set.
    pub origin_after: f64,
    /// The autopilot has a global position (GPS); without, its origin is never global.
    gps: bool,
}

impl Earth {
    /// The world around `origin`, the autopilot's frame around `ekf_origin` (`None`: the
    /// world's) projected on the stack's `plane`. An origin off the globe (which the config's
    /// validation refuses) leaves that frame out: the world is then the local frame.
    pub fn new(
        origin: GeoPoint,
        ekf_origin: Option<GeoPoint>,
        plane: Plane,
        origin_after: f64,
    ) -> Earth {
        Earth {
            world: GeoFrame::new(origin, Plane::World),
            ekf: ekf_origin.and_then(|o| GeoFrame::new(o, plane)),
            origin_after,
            gps: true,
        }
    }

    /// The same frames for an autopilot without GPS: a local frame only.
    pub fn without_gps(self) -> Earth {
        Earth { gps: false, ..self }
    }

    /// Whether the autopilot has a global position (GPS).
    pub fn gps(&self) -> bool {
        self.gps
    }

    /// Whether the EKF's origin is a place on the Earth at `t` (a GPS_GLOBAL_ORIGIN to send).
    pub fn has_global_origin(&self, t: f64) -> bool {
        self.gps && self.has_origin(t)
    }

    /// The EKF origin on the Earth (`None` only for an origin off the globe).
    pub fn ekf_origin(&self) -> Option<GeoPoint> {
        self.ekf.or(self.world).map(|f| f.origin())
    }

    /// Whether the EKF has its origin at simulated time `t` (local positions flow).
    pub fn has_origin(&self, t: f64) -> bool {
        t >= self.origin_after
    }

    /// The autopilot's local point (north, east, up) of world point `p`.
    pub fn to_local(&self, p: &Vec3) -> Vec3 {
        match (self.world, self.ekf) {
            (Some(w), Some(e)) => w.to_global(p).and_then(|g| e.to_local(&g)).unwrap_or(*p),
            _ => *p,
        }
    }

    /// The world point of the autopilot's local point `p`.
    pub fn to_world(&self, p: &Vec3) -> Vec3 {
        match (self.world, self.ekf) {
            (Some(w), Some(e)) => e.to_global(p).and_then(|g| w.to_local(&g)).unwrap_or(*p),
            _ => *p,
        }
    }

    /// The world point of a position on the Earth (`None`: off the globe).
    pub fn world_of(&self, g: &GeoPoint) -> Option<Vec3> {
        self.world?.to_local(g)
    }

    /// The position on the Earth of world point `p`.
    pub fn global_of(&self, p: &Vec3) -> Option<GeoPoint> {
        self.world?.to_global(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ZURICH: GeoPoint = GeoPoint {
        lat: 47.397742,
        lon: 8.545594,
        alt: 488.0,
    };

    #[test]
    fn without_an_ekf_origin_the_world_is_the_local_frame() {
        let e = Earth::new(ZURICH, None, Plane::Px4, 0.0);
        let p = Vec3::new(1234.0, -567.0, 89.0);
        assert_eq!((e.to_local(&p), e.to_world(&p)), (p, p));
        assert_eq!(e.ekf_origin(), Some(ZURICH));
    }

    #[test]
    fn an_ekf_origin_50_m_north_moves_the_local_frame_50_m() {
        let w = GeoFrame::new(ZURICH, Plane::World).unwrap();
        let ekf = w.to_global(&Vec3::new(50.0, 0.0, 0.0)).unwrap();
        for stack in [Plane::Px4, Plane::ArduPilot] {
            let e = Earth::new(ZURICH, Some(ekf), stack, 0.0);
            let l = e.to_local(&Vec3::new(300.0, 20.0, 30.0));
            assert!(
                (l - Vec3::new(250.0, 20.0, 30.0)).norm() < 0.5,
                "{stack:?} {l:?}"
            );
            let back = e.to_world(&l);
            assert!((back - Vec3::new(300.0, 20.0, 30.0)).norm() < 1e-6);
        }
    }
}
