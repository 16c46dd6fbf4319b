//! The local tangent-plane projection: WGS84 longitude/latitude (degrees) to the world frame
//! (x north, y east, metres) around an origin, equirectangular on a sphere of radius
//! [`EARTH_RADIUS_M`]: `x = (lat - lat0) R`, `y = (lon - lon0) R cos(lat0)`.
//!
//! Error: against the azimuthal-equidistant projection on the same sphere (what PX4's
//! `MapProjection` uses for its local frame) the difference is second order in the distance
//! from the origin, about `|x| |y| tan(lat0) / R` east and `y² tan(lat0) / (2R)` north: 0.7 m
//! at 2 km and 48° latitude, 17 m at 10 km. [`Equirect::error_m`] measures it exactly for a
//! given point. The sphere itself differs from the WGS84 ellipsoid's local radii by up to
//! 0.6 % (north, at the equator), the same for every consumer of a spherical local frame.

/// Mean Earth radius (IUGG R1), metres.
pub const EARTH_RADIUS_M: f64 = 6_371_008.8;

/// Largest |latitude| accepted for an origin: the east scale `cos(lat0)` vanishes at the poles.
pub const MAX_ORIGIN_LAT: f64 = 85.0;

/// A checked origin and its projection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Equirect {
    lat0: f64,
    lon0: f64,
    cos_lat0: f64,
}

impl Equirect {
    /// The projection around `lat0`, `lon0` (degrees); `None` unless both are finite, |lat0| is
    /// at most [`MAX_ORIGIN_LAT`] and |lon0| at most 180.
    pub fn new(lat0: f64, lon0: f64) -> Option<Equirect> {
        let ok = lat0.is_finite()
            && lon0.is_finite()
            && lat0.abs() <= MAX_ORIGIN_LAT
            && lon0.abs() <= 180.0;
        ok.then(|| Equirect {
            lat0,
            lon0,
            cos_lat0: lat0.to_radians().cos(),
        })
    }

    /// The origin as (lat, lon) degrees.
    pub fn origin(&self) -> (f64, f64) {
        (self.lat0, self.lon0)
    }

    /// (x north, y east) in metres of a WGS84 position (degrees), or `None` for a position that
    /// is not finite or not on the globe (|lat| > 90, |lon| > 180). Longitudes are taken the
    /// short way round, so a city across the antimeridian stays in one piece.
    pub fn project(&self, lon: f64, lat: f64) -> Option<(f64, f64)> {
        if !lon.is_finite() || !lat.is_finite() || lat.abs() > 90.0 || lon.abs() > 180.0 {
            return None;
        }
        let x = (lat - self.lat0).to_radians() * EARTH_RADIUS_M;
        let y = wrap_degrees(lon - self.lon0).to_radians() * EARTH_RADIUS_M * self.cos_lat0;
        Some((x, y))
    }

    /// The WGS84 position (lat, lon degrees, longitude in [-180, 180)) of the point `x` north,
    /// `y` east: the inverse of [`Equirect::project`]; `None` unless finite and on the globe.
    pub fn reproject(&self, x: f64, y: f64) -> Option<(f64, f64)> {
        let lat = self.lat0 + (x / EARTH_RADIUS_M).to_degrees();
        let lon = wrap_degrees(self.lon0 + (y / (EARTH_RADIUS_M * self.cos_lat0)).to_degrees());
        (lat.is_finite() && lon.is_finite() && lat.abs() <= 90.0).then_some((lat, lon))
    }

    /// Distance in metres between this projection's point for (lon, lat) and the
    /// azimuthal-equidistant one (exact great-circle distance and initial bearing from the
    /// origin on the same sphere): the projection error at that point.
    pub fn error_m(&self, lon: f64, lat: f64) -> Option<f64> {
        let (x, y) = self.project(lon, lat)?;
        let (p0, p1) = (self.lat0.to_radians(), lat.to_radians());
        let dl = wrap_degrees(lon - self.lon0).to_radians();
        let h = ((p1 - p0) / 2.0).sin().powi(2) + p0.cos() * p1.cos() * (dl / 2.0).sin().powi(2);
        let d = 2.0 * EARTH_RADIUS_M * h.sqrt().min(1.0).asin();
        let bearing =
            (dl.sin() * p1.cos()).atan2(p0.cos() * p1.sin() - p0.sin() * p1.cos() * dl.cos());
        let (xa, ya) = (d * bearing.cos(), d * bearing.sin());
        Some(((x - xa).powi(2) + (y - ya).powi(2)).sqrt())
    }
}

/// `d` degrees folded into [-180, 180).
pub fn wrap_degrees(d: f64) -> f64 {
    (d + 180.0).rem_euclid(360.0) - 180.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_degree_north_is_the_meridian_arc() {
        let p = Equirect::new(48.0, 11.0).unwrap();
        let (x, y) = p.project(11.0, 49.0).unwrap();
        assert!((x - 111_195.08).abs() < 0.01, "{x}");
        assert!(y.abs() < 1e-9);
        let (x, y) = p.project(12.0, 48.0).unwrap();
        assert!(x.abs() < 1e-9);
        assert!(
            (y - 111_195.08 * 48f64.to_radians().cos()).abs() < 0.01,
            "{y}"
        );
    }

    #[test]
    fn rejects_positions_off_the_globe_and_bad_origins() {
        let p = Equirect::new(0.0, 0.0).unwrap();
        assert!(p.project(0.0, 90.5).is_none());
        assert!(p.project(181.0, 0.0).is_none());
        assert!(p.project(f64::NAN, 0.0).is_none());
        assert!(Equirect::new(89.0, 0.0).is_none());
        assert!(Equirect::new(0.0, f64::INFINITY).is_none());
    }

    #[test]
    fn reproject_inverts_project() {
        let p = Equirect::new(47.397742, 8.545594).unwrap();
        for (x, y) in [(0.0, 0.0), (1234.5, -987.25), (-50.0, 50.0)] {
            let (lat, lon) = p.reproject(x, y).unwrap();
            let (x2, y2) = p.project(lon, lat).unwrap();
            assert!((x - x2).abs() < 1e-6 && (y - y2).abs() < 1e-6, "{x},{y}");
        }
        assert!(p.reproject(f64::NAN, 0.0).is_none());
        assert!(p.reproject(1e9, 0.0).is_none());
    }

    #[test]
    fn crosses_the_antimeridian_the_short_way() {
        let p = Equirect::new(-17.0, 179.999).unwrap();
        let (_, y) = p.project(-179.999, -17.0).unwrap();
        assert!(y > 0.0 && y < 250.0, "{y}");
    }

    #[test]
    fn error_is_second_order_and_matches_the_bound() {
        let p = Equirect::new(48.0, 11.0).unwrap();
        // 2 km north-east: the documented bound is about |x||y| tan(lat0) / R.
        let (dlat, dlon) = (
            1414.0 / 111_195.08,
            1414.0 / (111_195.08 * 48f64.to_radians().cos()),
        );
        let e = p.error_m(11.0 + dlon, 48.0 + dlat).unwrap();
        let bound = 1414.0 * 1414.0 * 48f64.to_radians().tan() / EARTH_RADIUS_M;
        assert!(e > 0.1 && e < 1.5 * bound, "error {e}, bound {bound}");
        // On the meridian and on the origin there is none.
        assert!(p.error_m(11.0, 48.1).unwrap() < 1e-6);
        assert!(p.error_m(11.0, 48.0).unwrap() < 1e-9);
    }
}
