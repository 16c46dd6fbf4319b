//! The path and the city as KML 2.2 for Google Earth: the path a LineString with its
//! altitude (`absolute`: metres above sea level, the origin's altitude plus z; or
//! `relativeToGround`: z, right over Google Earth's own terrain when the origin's altitude is
//! not known), each building an extruded Polygon at its roof height above the ground.

use std::fmt::Write;

use skylane_model::geo::GeoFrame;

use super::{ExportError, geojson::footprint_ring, to_global};
use crate::geometry::Vec3;
use crate::world::World;

/// How the path's altitudes are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum KmlAltitude {
    /// `relativeToGround`: the path's z over Google Earth's terrain.
    #[default]
    Relative,
    /// `absolute`: the origin's altitude plus z (metres above mean sea level).
    Absolute,
}

/// The KML document as text.
pub fn to_text(
    world: &World,
    frame: &GeoFrame,
    path: &[Vec3],
    altitude: KmlAltitude,
) -> Result<String, ExportError> {
    let mode = match altitude {
        KmlAltitude::Relative => "relativeToGround",
        KmlAltitude::Absolute => "absolute",
    };
    let mut coords = String::new();
    for (i, p) in path.iter().enumerate() {
        let g = to_global(frame, p, || format!("path point {i}"))?;
        let alt = match altitude {
            KmlAltitude::Relative => p.z,
            KmlAltitude::Absolute => g.alt,
        };
        let _ = write!(coords, "{:.8},{:.8},{:.2} ", g.lon, g.lat, alt);
    }
    let mut out = String::from(concat!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n",
        "<kml xmlns=\"http://www.opengis.net/kml/2.2\">\n<Document>\n<name>skylane plan</name>\n",
        "<Style id=\"path\"><LineStyle><color>ff00a5ff</color><width>4</width></LineStyle></Style>\n",
        "<Style id=\"building\"><LineStyle><color>ff555555</color></LineStyle>",
        "<PolyStyle><color>99aaaaaa</color></PolyStyle></Style>\n",
    ));
    // A LineString needs two coordinate tuples or more (KML 2.2, 10.7): one point is a Point.
    let shape = if path.len() == 1 {
        "Point"
    } else {
        "LineString"
    };
    if !path.is_empty() {
        let _ = writeln!(
            out,
            "<Placemark><name>skylane path</name><styleUrl>#path</styleUrl><{shape}><altitudeMode>{mode}</altitudeMode><coordinates>{}</coordinates></{shape}></Placemark>",
            coords.trim_end()
        );
    }
    for (i, o) in world.obstacles.iter().enumerate() {
        let name = world.label(i);
        let ring = footprint_ring(frame, &o.bounds, &name)?;
        let top = o.bounds.max.z;
        let ring: Vec<String> = ring
            .iter()
            .map(|[lon, lat]| format!("{lon:.8},{lat:.8},{top:.2}"))
            .collect();
        let _ = writeln!(
            out,
            "<Placemark><name>{}</name><styleUrl>#building</styleUrl><Polygon><extrude>1</extrude><altitudeMode>relativeToGround</altitudeMode><outerBoundaryIs><LinearRing><coordinates>{}</coordinates></LinearRing></outerBoundaryIs></Polygon></Placemark>",
            escape(&name),
            ring.join(" ")
        );
    }
    out.push_str("</Document>\n</kml>\n");
    Ok(out)
}

/// `s` with XML's five special characters escaped.
fn escape(s: &str) -> String {
    s.chars()
        .map(|c| match c {
            '&' => "&amp;".to_string(),
            '<' => "&lt;".to_string(),
            '>' => "&gt;".to_string(),
            '"' => "&quot;".to_string(),
            '\'' => "&apos;".to_string(),
            c => c.to_string(),
        })
        .collect()
}
