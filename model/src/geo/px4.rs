//! PX4's local-frame projection (`lib/geo/geo.cpp`, `MapProjection::project` and
//! `MapProjection::reproject`): azimuthal equidistant on a sphere of radius
//! [`CONSTANTS_RADIUS_OF_EARTH`] around the EKF origin. Distances and bearings from the origin
//! are exact on that sphere.

/// PX4's `CONSTANTS_RADIUS_OF_EARTH`, metres.
pub const CONSTANTS_RADIUS_OF_EARTH: f64 = 6_371_000.0;

/// The projection around one reference point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapProjection {
    lat_rad: f64,
    lon_rad: f64,
    sin_lat: f64,
    cos_lat: f64,
}

impl MapProjection {
    /// The projection around `lat`, `lon` (degrees).
    pub fn new(lat: f64, lon: f64) -> Self {
        let (lat_rad, lon_rad) = (lat.to_radians(), lon.to_radians());
        MapProjection {
            lat_rad,
            lon_rad,
            sin_lat: lat_rad.sin(),
            cos_lat: lat_rad.cos(),
        }
    }

    /// (north, east) metres of `lat`, `lon` (degrees).
    pub fn project(&self, lat: f64, lon: f64) -> (f64, f64) {
        let (lat_rad, lon_rad) = (lat.to_radians(), lon.to_radians());
        let (sin_lat, cos_lat) = lat_rad.sin_cos();
        let d_lon = lon_rad - self.lon_rad;
        let cos_d_lon = d_lon.cos();
        let arg = (self.sin_lat * sin_lat + self.cos_lat * cos_lat * cos_d_lon).clamp(-1.0, 1.0);
        let c = arg.acos();
        let k = if c.abs() > 0.0 { c / c.sin() } else { 1.0 };
        let x = k * (self.cos_lat * sin_lat - self.sin_lat * cos_lat * cos_d_lon);
        let y = k * cos_lat * d_lon.sin();
        (x * CONSTANTS_RADIUS_OF_EARTH, y * CONSTANTS_RADIUS_OF_EARTH)
    }

    /// (lat, lon) degrees of the point `north`, `east` metres from the reference.
    pub fn reproject(&self, north: f64, east: f64) -> (f64, f64) {
        let (x, y) = (
            north / CONSTANTS_RADIUS_OF_EARTH,
            east / CONSTANTS_RADIUS_OF_EARTH,
        );
        let c = x.hypot(y);
        if c.abs() > 0.0 {
            let (sin_c, cos_c) = c.sin_cos();
            let lat = (cos_c * self.sin_lat + x * sin_c * self.cos_lat / c).asin();
            let lon = self.lon_rad
                + (y * sin_c).atan2(c * self.cos_lat * cos_c - x * self.sin_lat * sin_c);
            (lat.to_degrees(), lon.to_degrees())
        } else {
            (self.lat_rad.to_degrees(), self.lon_rad.to_degrees())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distance_from_the_origin_is_the_great_circle_distance() {
        let p = MapProjection::new(47.397742, 8.545594);
        // One degree of latitude on PX4's sphere.
        let (n, e) = p.project(48.397742, 8.545594);
        let arc = CONSTANTS_RADIUS_OF_EARTH * 1f64.to_radians();
        assert!((n - arc).abs() < 1e-6 && e.abs() < 1e-6, "{n} {e}");
        let (n, e) = p.project(47.397742, 8.545594);
        assert!(n.abs() < 1e-9 && e.abs() < 1e-9);
    }

    #[test]
    fn reproject_inverts_project() {
        let p = MapProjection::new(-33.9, 151.2);
        for (n, e) in [
            (0.0, 0.0),
            (50.0, -50.0),
            (2500.0, 1800.0),
            (-9000.0, 12000.0),
        ] {
            let (lat, lon) = p.reproject(n, e);
            let (n2, e2) = p.project(lat, lon);
            assert!((n - n2).abs() < 1e-6 && (e - e2).abs() < 1e-6, "{n},{e}");
        }
    }
}
