//! Places on the Earth and the flat frames around them. A [`GeoFrame`] turns latitude,
//! longitude and altitude into (north, east, up) metres around its origin and back, with one
//! of three plane projections: the world file's ([`equirect`], what `import-geojson` draws
//! with), PX4's local frame ([`px4`], azimuthal equidistant) and ArduPilot's ([`ardupilot`],
//! `Location` offsets). Heights are metres above the origin's altitude (AMSL) in all three.
//!
//! May import: `geometry` and `show` only.

pub mod ardupilot;
pub mod equirect;
pub mod origin;
pub mod px4;

use crate::geometry::Vec3;
use equirect::Equirect;
use px4::MapProjection;

/// A WGS84 position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeoPoint {
    /// Latitude, degrees in [-90, 90].
    pub lat: f64,
    /// Longitude, degrees in [-180, 180].
    pub lon: f64,
    /// Metres above mean sea level.
    pub alt: f64,
}

impl GeoPoint {
    /// True if every number is finite and on the globe (|lat| ≤ 90, |lon| ≤ 180).
    pub fn is_valid(&self) -> bool {
        self.lat.is_finite()
            && self.lon.is_finite()
            && self.alt.is_finite()
            && self.lat.abs() <= 90.0
            && self.lon.abs() <= 180.0
    }
}

/// Whose plane projection a frame uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Plane {
    /// The world file's (equirectangular, as `import-geojson` projects).
    World,
    /// PX4's `MapProjection` (azimuthal equidistant).
    Px4,
    /// ArduPilot's `Location::get_distance_NE` / `offset`.
    ArduPilot,
}

/// A local (north, east, up) frame around an origin on the Earth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeoFrame {
    origin: GeoPoint,
    plane: Projector,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Projector {
    World(Equirect),
    Px4(MapProjection),
    ArduPilot,
}

impl GeoFrame {
    /// The frame around `origin` projected as `plane`; `None` for an origin off the globe or
    /// within 5° of a pole (where an east scale vanishes).
    pub fn new(origin: GeoPoint, plane: Plane) -> Option<GeoFrame> {
        if !origin.is_valid() || origin.lat.abs() > equirect::MAX_ORIGIN_LAT {
            return None;
        }
        let plane = match plane {
            Plane::World => Projector::World(Equirect::new(origin.lat, origin.lon)?),
            Plane::Px4 => Projector::Px4(MapProjection::new(origin.lat, origin.lon)),
            Plane::ArduPilot => Projector::ArduPilot,
        };
        Some(GeoFrame { origin, plane })
    }

    /// The origin.
    pub fn origin(&self) -> GeoPoint {
        self.origin
    }

    /// (north, east, up) metres of `p`; `None` for a point off the globe.
    pub fn to_local(&self, p: &GeoPoint) -> Option<Vec3> {
        if !p.is_valid() {
            return None;
        }
        let o = self.origin;
        let (n, e) = match self.plane {
            Projector::World(w) => w.project(p.lon, p.lat)?,
            Projector::Px4(m) => m.project(p.lat, p.lon),
            Projector::ArduPilot => ardupilot::distance_ne((o.lat, o.lon), p.lat, p.lon),
        };
        let v = Vec3::new(n, e, p.alt - o.alt);
        (v.iter().all(|c| c.is_finite())).then_some(v)
    }

    /// The position of local point `v` (north, east, up metres); `None` unless finite and on
    /// the globe.
    pub fn to_global(&self, v: &Vec3) -> Option<GeoPoint> {
        if !v.iter().all(|c| c.is_finite()) {
            return None;
        }
        let o = self.origin;
        let (lat, lon) = match self.plane {
            Projector::World(w) => w.reproject(v.x, v.y)?,
            Projector::Px4(m) => m.reproject(v.x, v.y),
            Projector::ArduPilot => ardupilot::offset((o.lat, o.lon), v.x, v.y),
        };
        let lon = equirect::wrap_degrees(lon);
        let p = GeoPoint {
            lat,
            lon,
            alt: o.alt + v.z,
        };
        p.is_valid().then_some(p)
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
    fn every_plane_agrees_near_its_origin_and_round_trips() {
        for plane in [Plane::World, Plane::Px4, Plane::ArduPilot] {
            let f = GeoFrame::new(ZURICH, plane).unwrap();
            let v = Vec3::new(300.0, -200.0, 45.0);
            let g = f.to_global(&v).unwrap();
            assert!((g.alt - 533.0).abs() < 1e-9);
            let back = f.to_local(&g).unwrap();
            assert!((back - v).norm() < 1e-6, "{plane:?}: {back:?}");
            // Against PX4's frame the others differ by their radius (ArduPilot's 6,378.1 km:
            // 0.11 %, 0.4 m at 360 m) and second-order terms: what using the stack's own is for.
            let px4 = GeoFrame::new(ZURICH, Plane::Px4)
                .unwrap()
                .to_local(&g)
                .unwrap();
            assert!((px4 - v).norm() < 0.5, "{plane:?}: {px4:?}");
        }
    }

    #[test]
    fn refuses_origins_and_points_off_the_globe() {
        let bad = GeoPoint {
            lat: 91.0,
            ..ZURICH
        };
        assert!(GeoFrame::new(bad, Plane::Px4).is_none());
        let polar = GeoPoint {
            lat: 88.0,
            ..ZURICH
        };
        assert!(GeoFrame::new(polar, Plane::World).is_none());
        let f = GeoFrame::new(ZURICH, Plane::ArduPilot).unwrap();
        assert!(
            f.to_local(&GeoPoint {
                lon: f64::NAN,
                ..ZURICH
            })
            .is_none()
        );
        assert!(f.to_global(&Vec3::new(f64::INFINITY, 0.0, 0.0)).is_none());
    }
}
