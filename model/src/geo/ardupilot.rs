//! ArduPilot's local-frame offsets (`libraries/AP_Common/Location.cpp`,
//! `Location::get_distance_NE` and `Location::offset`): latitude and longitude differences
//! scaled by [`LATLON_TO_M`], the east one by `cos` of the mean latitude of the two points
//! (`Location::longitude_scale`, at least 0.01).

/// ArduPilot's `LATLON_TO_M` (`AP_Math/definitions.h`; `Location.h` takes it as
/// `LOCATION_SCALING_FACTOR`), metres per 1e-7 degree: the WGS84 equatorial radius. Older
/// releases used 0.011131884502145034 (6,378,100 m): 6 mm less per kilometre.
pub const LATLON_TO_M: f64 = 0.011_131_95;

/// [`LATLON_TO_M`] per degree.
const LATLON_TO_M_PER_DEG: f64 = LATLON_TO_M * 1e7;

/// `Location::longitude_scale` at latitude `lat` (degrees).
fn longitude_scale(lat: f64) -> f64 {
    lat.to_radians().cos().max(0.01)
}

/// `d` degrees folded into [-180, 180) (`Location::diff_longitude`, `wrap_longitude`).
fn wrap(d: f64) -> f64 {
    (d + 180.0).rem_euclid(360.0) - 180.0
}

/// (north, east) metres of `lat`, `lon` from `origin` (degrees), as `get_distance_NE`.
pub fn distance_ne(origin: (f64, f64), lat: f64, lon: f64) -> (f64, f64) {
    let scale = longitude_scale((origin.0 + lat) / 2.0);
    (
        (lat - origin.0) * LATLON_TO_M_PER_DEG,
        wrap(lon - origin.1) * LATLON_TO_M_PER_DEG * scale,
    )
}

/// (lat, lon) degrees of `origin` moved `north`, `east` metres, as `Location::offset`.
pub fn offset(origin: (f64, f64), north: f64, east: f64) -> (f64, f64) {
    let dlat = north / LATLON_TO_M_PER_DEG;
    let dlon = east / LATLON_TO_M_PER_DEG / longitude_scale(origin.0 + dlat / 2.0);
    (origin.0 + dlat, wrap(origin.1 + dlon))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_degree_north_is_ardupilots_meridian_degree() {
        let (n, e) = distance_ne((-35.363261, 149.165230), -34.363261, 149.165230);
        assert!((n - 111_319.5).abs() < 0.01 && e.abs() < 1e-9, "{n} {e}");
    }

    #[test]
    fn offset_inverts_distance_ne() {
        let o = (-35.363261, 149.165230);
        for (n, e) in [(0.0, 0.0), (50.0, -50.0), (2500.0, 1800.0)] {
            let (lat, lon) = offset(o, n, e);
            let (n2, e2) = distance_ne(o, lat, lon);
            assert!(
                (n - n2).abs() < 1e-6 && (e - e2).abs() < 1e-6,
                "{n},{e}: {n2},{e2}"
            );
        }
    }
}
