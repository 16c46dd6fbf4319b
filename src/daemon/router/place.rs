//! Where a ground station's point is, pure: the frame and numbers of a COMMAND_INT,
//! MISSION_ITEM_INT or COMMAND_LONG decoded into a [`Place`], and a place turned into world
//! coordinates through the vehicle's [`Anchor`] and home. Frames: `MAV_FRAME_LOCAL_NED` (the
//! autopilot's local frame, x and y metres × 1e4 in the integer fields), `GLOBAL` / `GLOBAL_INT`
//! (altitude above mean sea level) and `GLOBAL_RELATIVE_ALT` / `_INT` (altitude above home).
//! COMMAND_LONG carries no frame: its params 5-7 are latitude, longitude and altitude AMSL,
//! as the command definitions give them and as PX4 reads them.

use mavlink::dialects::ardupilotmega::{MavFrame, MavResult};
use skylane_model::geo::GeoPoint;

use crate::daemon::anchor::Anchor;
use crate::geometry::Vec3;

/// A commanded point, as sent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Place {
    /// The autopilot's local frame, (north, east, up) metres.
    Local(Vec3),
    /// Latitude, longitude, altitude AMSL.
    Global(GeoPoint),
    /// Latitude, longitude (degrees) and metres above home.
    AboveHome {
        /// Latitude, degrees.
        lat: f64,
        /// Longitude, degrees.
        lon: f64,
        /// Metres above home.
        up: f64,
    },
}

/// A place that cannot be read: the result to answer and why.
pub type Unplaceable = (MavResult, String);

/// The place of a COMMAND_INT or MISSION_ITEM_INT's `frame`, `x`, `y`, `z`.
#[allow(deprecated)] // the _INT frames: superseded in 2024, still sent by ground stations
pub fn from_int(frame: MavFrame, x: i32, y: i32, z: f32) -> Result<Place, Unplaceable> {
    let z = f64::from(z);
    let degrees = |v: i32| f64::from(v) * 1e-7;
    let global = matches!(
        frame,
        MavFrame::MAV_FRAME_GLOBAL
            | MavFrame::MAV_FRAME_GLOBAL_INT
            | MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT
            | MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    );
    if global && (x == i32::MAX || y == i32::MAX) {
        return Err((
            MavResult::MAV_RESULT_DENIED,
            "a latitude and longitude are needed (INT32_MAX, 'stay here', is not taken)".into(),
        ));
    }
    match frame {
        MavFrame::MAV_FRAME_LOCAL_NED => Ok(Place::Local(Vec3::new(
            f64::from(x) * 1e-4,
            f64::from(y) * 1e-4,
            -z,
        ))),
        MavFrame::MAV_FRAME_GLOBAL | MavFrame::MAV_FRAME_GLOBAL_INT => {
            Ok(Place::Global(GeoPoint {
                lat: degrees(x),
                lon: degrees(y),
                alt: z,
            }))
        }
        MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT | MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT => {
            Ok(Place::AboveHome {
                lat: degrees(x),
                lon: degrees(y),
                up: z,
            })
        }
        other => Err((
            MavResult::MAV_RESULT_COMMAND_UNSUPPORTED_MAV_FRAME,
            format!(
                "frame {other:?} not supported (LOCAL_NED, GLOBAL, GLOBAL_RELATIVE_ALT and their _INT)"
            ),
        )),
    }
}

/// The place of a COMMAND_LONG's params 5-7: latitude, longitude, altitude AMSL.
pub fn from_long(param5: f32, param6: f32, param7: f32) -> Place {
    Place::Global(GeoPoint {
        lat: f64::from(param5),
        lon: f64::from(param6),
        alt: f64::from(param7),
    })
}

/// Why a place cannot be put in world coordinates.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum PlaceError {
    /// A local place while the world has an origin and the EKF's is not known.
    #[error("the autopilot's EKF origin is not known yet")]
    NoEkfOrigin,
    /// A height above home before any HOME_POSITION.
    #[error("home is not known yet (no HOME_POSITION heard)")]
    NoHome,
    /// Not a latitude and longitude (NaN, beyond ±90 or ±180).
    #[error(
        "{}, {} is not a latitude and longitude",
        skylane_model::show::num(*.lat),
        skylane_model::show::num(*.lon)
    )]
    NotLatLon {
        /// The latitude, degrees.
        lat: f64,
        /// The longitude, degrees.
        lon: f64,
    },
    /// A global place with neither a world origin nor an EKF origin.
    #[error(
        "no origin to place a latitude and longitude: the world has none and the EKF origin is \
         not known yet"
    )]
    NoOrigin,
}

/// `place` in world coordinates, through `anchor` and `home`; or why it cannot be placed.
pub fn to_world(place: Place, anchor: &Anchor, home: Option<GeoPoint>) -> Result<Vec3, PlaceError> {
    let global = match place {
        Place::Local(p) => {
            return anchor.to_world(&p).ok_or(PlaceError::NoEkfOrigin);
        }
        Place::Global(g) => g,
        Place::AboveHome { lat, lon, up } => {
            let home = home.ok_or(PlaceError::NoHome)?;
            GeoPoint {
                lat,
                lon,
                alt: home.alt + up,
            }
        }
    };
    if !global.is_valid() {
        return Err(PlaceError::NotLatLon {
            lat: global.lat,
            lon: global.lon,
        });
    }
    anchor.global_to_world(&global).ok_or(PlaceError::NoOrigin)
}

#[cfg(test)]
#[allow(deprecated)]
mod tests {
    use super::*;
    use skylane_model::geo::{GeoFrame, Plane};

    const ORIGIN: GeoPoint = GeoPoint {
        lat: 47.397742,
        lon: 8.545594,
        alt: 488.0,
    };

    fn int(lat: f64, lon: f64) -> (i32, i32) {
        ((lat * 1e7).round() as i32, (lon * 1e7).round() as i32)
    }

    #[test]
    fn global_frames_are_degrees_e7_and_altitude_amsl_or_above_home() {
        let world = GeoFrame::new(ORIGIN, Plane::World).unwrap();
        let g = world.to_global(&Vec3::new(250.0, -120.0, 30.0)).unwrap();
        let (x, y) = int(g.lat, g.lon);
        let anchor = Anchor::new(Some(ORIGIN));
        for frame in [MavFrame::MAV_FRAME_GLOBAL, MavFrame::MAV_FRAME_GLOBAL_INT] {
            let p = from_int(frame, x, y, 518.0).unwrap();
            let w = to_world(p, &anchor, None).unwrap();
            assert!((w - Vec3::new(250.0, -120.0, 30.0)).norm() < 0.02, "{w:?}");
        }
        let rel = from_int(MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, x, y, 25.0).unwrap();
        assert_eq!(to_world(rel, &anchor, None), Err(PlaceError::NoHome));
        let home = GeoPoint {
            alt: 493.0,
            ..ORIGIN
        };
        let w = to_world(rel, &anchor, Some(home)).unwrap();
        assert!(
            (w.z - 30.0).abs() < 1e-4,
            "25 m above a home 5 m above the origin: {w:?}"
        );
    }

    #[test]
    fn long_params_are_latitude_longitude_altitude() {
        // Issue 14's example: latitude 47.4 was once taken as x = 47.4 m.
        let p = from_long(47.4, 8.55, 500.0);
        let w = to_world(p, &Anchor::new(Some(ORIGIN)), None).unwrap();
        assert!(w.x > 200.0 && w.x < 300.0, "about 250 m north: {w:?}");
        assert!((w.z - 12.0).abs() < 1e-4);
    }

    #[test]
    fn local_needs_the_ekf_origin_once_the_world_has_one() {
        let p = from_int(MavFrame::MAV_FRAME_LOCAL_NED, 1_000_000, -50_000, -20.0).unwrap();
        assert_eq!(p, Place::Local(Vec3::new(100.0, -5.0, 20.0)));
        assert_eq!(
            to_world(p, &Anchor::new(None), None),
            Ok(Vec3::new(100.0, -5.0, 20.0))
        );
        assert_eq!(
            to_world(p, &Anchor::new(Some(ORIGIN)), None),
            Err(PlaceError::NoEkfOrigin)
        );
        assert_eq!(
            to_world(from_long(47.4, 8.5, 0.0), &Anchor::new(None), None),
            Err(PlaceError::NoOrigin)
        );
    }

    #[test]
    fn other_frames_and_bad_numbers_are_refused() {
        let (r, why) = from_int(MavFrame::MAV_FRAME_BODY_NED, 0, 0, 0.0).unwrap_err();
        assert_eq!(r, MavResult::MAV_RESULT_COMMAND_UNSUPPORTED_MAV_FRAME);
        assert!(why.contains("BODY_NED"), "{why}");
        let terrain = from_int(MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT_INT, 1, 1, 0.0);
        assert!(terrain.is_err());
        let (r, _) = from_int(MavFrame::MAV_FRAME_GLOBAL_INT, i32::MAX, 0, 0.0).unwrap_err();
        assert_eq!(r, MavResult::MAV_RESULT_DENIED);
        let anchor = Anchor::new(Some(ORIGIN));
        assert!(to_world(from_long(f32::NAN, 8.0, 0.0), &anchor, None).is_err());
        assert!(to_world(from_long(95.0, 8.0, 0.0), &anchor, None).is_err());
    }
}
