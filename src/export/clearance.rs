//! The straight legs of a written mission, judged as the autopilot will fly them: the file is
//! read back from its text, converted to MISSION_ITEM_INT (1e-7 degrees, f32 altitudes), its
//! points read by the mission model ([`flown`]), and each leg between consecutive points (and
//! each DO_JUMP's) measured against every raw building and fence box, and tested against the
//! fence along it. The distance from a
//! segment to a box is convex along the segment, so a golden-section search finds its
//! minimum; this judge shares no code with the planner's visibility test.

use skylane_model::geo::GeoFrame;
use skylane_model::plan_file::{self, Format, PlanFile};

use super::{ExportError, ExportFormat, flown};
use crate::daemon::fence::Fence;
use crate::geometry::{Aabb, Vec3};
use crate::mission::Checks;
use crate::world::World;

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

/// Why a leg is not clear.
#[derive(Debug, Clone, PartialEq)]
pub enum LegFault {
    /// Closer to building (or fence box) `building` than the buffer: its clearance, metres.
    Close(f64, usize),
    /// A point along it breaches the fence: why.
    Fence(String),
}

/// Metres between the fence tests along a leg (at most [`MAX_FENCE_SAMPLES`] of them).
const FENCE_STEP_M: f64 = 1.0;
/// Most fence tests along one leg.
const MAX_FENCE_SAMPLES: usize = 100_000;

/// Judges the straight leg `a`–`b` in `world` (raw buildings and fence boxes, at its buffer)
/// and, point by point at [`FENCE_STEP_M`], against `fence`'s own test (inclusion zones too):
/// its clearance, or why not.
pub fn judge_leg(
    world: &World,
    fence: Option<&Fence>,
    a: &Vec3,
    b: &Vec3,
) -> Result<f64, LegFault> {
    let (d, nearest) = leg_clearance(world, a, b);
    if let Some(k) = nearest {
        if d < world.buffer {
            return Err(LegFault::Close(d, k));
        }
    }
    if let Some(f) = fence {
        let n = ((b - a).norm() / FENCE_STEP_M)
            .ceil()
            .clamp(1.0, MAX_FENCE_SAMPLES as f64) as usize;
        for k in 0..=n {
            let p = a + (b - a) * (k as f64 / n as f64);
            if let Some(why) = f.breach(&p) {
                return Err(LegFault::Fence(why));
            }
        }
    }
    Ok(d)
}

/// Checks every straight leg of `plan` as `format` writes it (see the module comment): the
/// text read back, its flight read by the mission model ([`flown::flight`], the one reading
/// of what is flown), each leg between consecutive points and each DO_JUMP leg judged by
/// [`judge_leg`]. The smallest clearance, metres.
pub fn check_written(
    world: &World,
    frame: &GeoFrame,
    plan: &PlanFile,
    format: ExportFormat,
    fence: Option<&Fence>,
) -> Result<f64, ExportError> {
    let f = match format {
        ExportFormat::Plan => Format::Qgc,
        _ => Format::Wpl,
    };
    let back = plan_file::parse(&plan_file::to_text(plan, f), f, "the written mission")?;
    let profile = flown::profile(&back);
    let breach = |p: &Vec3| fence.and_then(|f| f.breach(p));
    let checks = Checks {
        world,
        profile: &profile,
        breach: Some(&breach),
    };
    let flight = flown::flight(&back, frame, &checks, "the written mission")?;
    let legs = flight
        .chain
        .windows(2)
        .map(|w| {
            let leg = if w[0].climb {
                format!(
                    "the level leg from over home to item {} (no NAV_TAKEOFF)",
                    w[1].item + 1
                )
            } else {
                format!(
                    "the leg from item {} to item {}",
                    w[0].item + 1,
                    w[1].item + 1
                )
            };
            (leg, w[0].point, w[1].point)
        })
        .chain(flight.jumps.iter().map(|j| {
            (
                format!(
                    "the DO_JUMP leg (item {}) from item {} to item {}",
                    j.jump + 1,
                    j.from + 1,
                    j.target
                ),
                j.a,
                j.b,
            )
        }));
    let mut least = f64::INFINITY;
    for (leg, a, b) in legs {
        match judge_leg(world, fence, &a, &b) {
            Ok(d) => least = least.min(d),
            Err(LegFault::Close(clearance, k)) => {
                return Err(ExportError::LegTooClose {
                    leg,
                    clearance,
                    building: world.label(k),
                    buffer: world.buffer,
                });
            }
            Err(LegFault::Fence(why)) => return Err(ExportError::LegInFence { leg, why }),
        }
    }
    Ok(least)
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
