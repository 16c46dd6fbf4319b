//! The one validity rule for an origin a local frame is drawn around, the world file's, the
//! SITL's `--origin` / `--ekf-origin` and `import-geojson --origin` alike: |latitude| at most
//! [`MAX_ORIGIN_LAT`] (the east scale `cos(lat0)` vanishes toward the poles), |longitude| at
//! most 180, altitude within [`MAX_ORIGIN_ALT`] of sea level. An origin that passes is used;
//! one that does not is refused at the door, naming the key it came from.
//!
//! May import: nothing else of the crate but [`crate::show`].

use crate::show::num;

pub use super::equirect::MAX_ORIGIN_LAT;

/// Largest |altitude| of an origin, metres AMSL (below the Dead Sea's 430 m and above every
/// summit by far).
pub const MAX_ORIGIN_ALT: f64 = 10_000.0;

/// Which number of an origin is out of range, and its value.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum OriginProblem {
    /// The latitude.
    #[error("{} is not a latitude within ±{MAX_ORIGIN_LAT} degrees (a local frame's east scale vanishes toward the poles)", num(*.0))]
    Lat(f64),
    /// The longitude.
    #[error("{} is not a longitude in [-180, 180] degrees", num(*.0))]
    Lon(f64),
    /// The altitude.
    #[error("{} is not an altitude within ±{MAX_ORIGIN_ALT} m AMSL", num(*.0))]
    Alt(f64),
}

impl OriginProblem {
    /// The key of the number (`lat`, `lon`, `alt`).
    pub fn key(&self) -> &'static str {
        match self {
            OriginProblem::Lat(_) => "lat",
            OriginProblem::Lon(_) => "lon",
            OriginProblem::Alt(_) => "alt",
        }
    }
}

/// `Ok` when `lat`, `lon` (degrees) and `alt` (metres AMSL) make an origin skylane can use.
pub fn check_origin(lat: f64, lon: f64, alt: f64) -> Result<(), OriginProblem> {
    if !(lat.is_finite() && lat.abs() <= MAX_ORIGIN_LAT) {
        return Err(OriginProblem::Lat(lat));
    }
    if !(lon.is_finite() && lon.abs() <= 180.0) {
        return Err(OriginProblem::Lon(lon));
    }
    if !(alt.is_finite() && alt.abs() <= MAX_ORIGIN_ALT) {
        return Err(OriginProblem::Alt(alt));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_origin_above_85_degrees_is_refused_everywhere_by_one_rule() {
        assert_eq!(check_origin(85.0, 180.0, -430.0), Ok(()));
        assert_eq!(
            check_origin(86.0, 8.5, 488.0),
            Err(OriginProblem::Lat(86.0))
        );
        assert_eq!(check_origin(-85.5, 8.5, 488.0).unwrap_err().key(), "lat");
        assert_eq!(
            check_origin(47.0, 181.0, 0.0),
            Err(OriginProblem::Lon(181.0))
        );
        assert_eq!(
            check_origin(47.0, 8.0, 1e308).unwrap_err().to_string(),
            "1e308 is not an altitude within ±10000 m AMSL"
        );
        assert!(check_origin(f64::NAN, 0.0, 0.0).is_err());
    }
}
