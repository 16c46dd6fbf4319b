//! The straight legs of a written mission, judged as the autopilot will fly them: the file is
//! read back from its text, every latitude and longitude rounded to MISSION_ITEM_INT's 1e-7
//! degrees and every altitude to its f32, placed in the world, and each leg between
//! consecutive positioned items measured against every raw building. The distance from a
//! segment to a box is convex along the segment, so a golden-section search finds its
//! minimum; this judge shares no code with the planner's visibility test.

use skylane_model::geo::{GeoFrame, GeoPoint};
use skylane_model::plan_file::{self, Format, MissionFileItem, PlanFile};

use super::{ExportError, ExportFormat};
use crate::geometry::{Aabb, Vec3};
use crate::world::World;

/// MAV_CMD_NAV_RETURN_TO_LAUNCH: a navigation command without a position of its own.
const NAV_RTL: u16 = 20;

/// The distance from segment `a`–`b` to box `bx` (0 when it touches or enters it).
pub fn segment_box_distance(a: &Vec3, b: &Vec3, bx: &Aabb) -> f64 {
    let at = |t: f64| bx.distance(&(a + (b - a) * t));
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    let g = (5.0_f64.sqrt() - 1.0) / 2.0;
    for _ in 0..80 {
        let m1 = hi - g * (hi - lo);
        let m2 = lo + g * (hi - lo);
        if at(m1) <= at(m2) {
            hi = m2;
        } else {
            lo = m1;
        }
    }
    at(0.0).min(at(1.0)).min(at((lo + hi) / 2.0))
}

/// The nearest raw building to the segment and its distance (`None` in an empty city).
pub fn leg_clearance(world: &World, a: &Vec3, b: &Vec3) -> (f64, Option<usize>) {
    let mut best = (f64::INFINITY, None);
    for (i, o) in world.obstacles.iter().enumerate() {
        let d = segment_box_distance(a, b, &o.bounds);
        if d < best.0 {
            best = (d, Some(i));
        }
    }
    best
}

/// True for an item the autopilot flies to: a navigation command (MAV_CMD 16 to 95) but RTL,
/// in a global frame, at a position (ArduPilot reads latitude and longitude 0 as "here").
pub fn has_position(it: &MissionFileItem) -> bool {
    (16..=95).contains(&it.command)
        && it.command != NAV_RTL
        && plan_file::is_global_frame(it.frame)
        && it.params[4].is_finite()
        && it.params[5].is_finite()
        && !(it.params[4] == 0.0 && it.params[5] == 0.0)
}

/// The world point of item `it` as MISSION_ITEM_INT carries it; relative altitudes are above
/// a home on the ground at the origin's altitude.
pub fn item_point(frame: &GeoFrame, it: &MissionFileItem) -> Option<Vec3> {
    let e7 = |v: f64| (v * 1e7).round() / 1e7;
    let z = f64::from(it.params[6] as f32);
    let alt = match it.frame {
        0 | 5 => z,
        3 | 6 => frame.origin().alt + z,
        _ => return None,
    };
    frame.to_local(&GeoPoint {
        lat: e7(it.params[4]),
        lon: e7(it.params[5]),
        alt,
    })
}

/// The positioned items of a plan with their world points, in order: (item index, point).
pub fn positioned(frame: &GeoFrame, plan: &PlanFile) -> Vec<(usize, Vec3)> {
    plan.items
        .iter()
        .enumerate()
        .filter(|(_, it)| has_position(it))
        .filter_map(|(i, it)| item_point(frame, it).map(|p| (i, p)))
        .collect()
}

/// Checks every straight leg of `plan` as `format` writes it (see the module comment).
pub fn check_written(
    world: &World,
    frame: &GeoFrame,
    plan: &PlanFile,
    format: ExportFormat,
) -> Result<(), ExportError> {
    let f = match format {
        ExportFormat::Plan => Format::Qgc,
        _ => Format::Wpl,
    };
    let back = plan_file::parse(&plan_file::to_text(plan, f), f, "the written mission")?;
    let points = positioned(frame, &back);
    for w in points.windows(2) {
        let ((i, a), (j, b)) = (w[0], w[1]);
        let (d, nearest) = leg_clearance(world, &a, &b);
        if let Some(k) = nearest {
            if d < world.buffer {
                return Err(ExportError::LegTooClose {
                    leg: format!("the leg from item {} to item {}", i + 1, j + 1),
                    clearance: d,
                    building: world.label(k),
                    buffer: world.buffer,
                });
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_judge_measures_a_segment_to_a_box() {
        let bx = Aabb::from_row([0.0, 0.0, 0.0, 10.0, 10.0, 10.0]);
        let d = |a: [f64; 3], b: [f64; 3]| {
            segment_box_distance(
                &Vec3::new(a[0], a[1], a[2]),
                &Vec3::new(b[0], b[1], b[2]),
                &bx,
            )
        };
        assert!(
            (d([-5.0, -3.0, 5.0], [15.0, -3.0, 5.0]) - 3.0).abs() < 1e-9,
            "along a face"
        );
        let through = d([-5.0, 5.0, 5.0], [15.0, 5.0, 5.0]);
        assert!(through < 1e-9, "through it: {through}");
        assert!(
            (d([-5.0, 15.0, 5.0], [15.0, -5.0, 5.0]) - 0.0).abs() < 1e-9,
            "across a corner"
        );
        let corner = d([-13.0, 10.0, 5.0], [10.0, -13.0, 5.0]);
        assert!((corner - 3.0 / 2.0_f64.sqrt()).abs() < 1e-6, "{corner}");
        assert!((d([12.0, 12.0, 12.0], [12.0, 12.0, 12.0]) - 12.0_f64.sqrt()).abs() < 1e-9);
    }
}
