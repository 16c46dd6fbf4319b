//! Verdicts on what a ground station asks, pure: a goal (goto) or a target (surveil).

use std::sync::Arc;

use mavlink::dialects::ardupilotmega::{MavCmd, MavResult};

use crate::config::MAX_TARGET;
use crate::daemon::goal_index::GoalIndex;
use crate::flight::{FlightError, check_goal};
use crate::geometry::Vec3;
use crate::vehicle::Profile;
use crate::world::World;

/// A goal a GCS sent that cannot be flown to: `goal refused: ` and the reason (the planner's,
/// or the profile's: a fixed-wing goal below its ground clearance).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("goal refused: {0}")]
pub struct GoalRefused(pub FlightError);

/// A goal from a GCS, in world coordinates: reachable in `world` (not inside a building, not
/// below ground) and one `profile` can fly ([`check_goal`], the rule `simulate` and `run`
/// apply), or the reason to refuse it; the buildings are looked up in `index`.
pub fn goal_verdict(
    p: Vec3,
    world: &Arc<World>,
    index: &GoalIndex,
    profile: &Profile,
) -> Result<Vec3, GoalRefused> {
    index
        .planner(world)
        .check_point("goal", &p)
        .map_err(FlightError::from)
        .and_then(|()| check_goal(profile, world.buffer, &p))
        .map(|()| p)
        .map_err(GoalRefused)
}

/// True for the commands that give a goto mission its goal.
pub fn is_goal(cmd: MavCmd) -> bool {
    matches!(
        cmd,
        MavCmd::MAV_CMD_NAV_WAYPOINT | MavCmd::MAV_CMD_DO_REPOSITION
    )
}

/// True for the surveillance target commands.
pub fn is_roi(cmd: MavCmd) -> bool {
    matches!(
        cmd,
        MavCmd::MAV_CMD_DO_SET_ROI_LOCATION | MavCmd::MAV_CMD_DO_SET_ROI_NONE
    )
}

/// The verdict on a surveil command whose place is `xy` (world north, east): the new target
/// (`Some(None)` clears it) or the result and the reason to refuse it.
pub fn target_verdict(
    command: MavCmd,
    xy: Result<[f64; 2], (MavResult, String)>,
) -> Result<Option<[f64; 2]>, (MavResult, String)> {
    match command {
        MavCmd::MAV_CMD_DO_SET_ROI_NONE => Ok(None),
        MavCmd::MAV_CMD_DO_SET_ROI_LOCATION => {
            let p = xy?;
            if !p.iter().all(|c| c.is_finite() && c.abs() <= MAX_TARGET) {
                return Err((
                    MavResult::MAV_RESULT_DENIED,
                    format!(
                        "target refused: {} not within ±{MAX_TARGET} m",
                        skylane_model::show::nums(&p)
                    ),
                ));
            }
            Ok(Some(p))
        }
        MavCmd::MAV_CMD_NAV_WAYPOINT | MavCmd::MAV_CMD_DO_REPOSITION => Err((
            MavResult::MAV_RESULT_UNSUPPORTED,
            "goal refused: a surveil mission takes ROI targets".into(),
        )),
        _ => Err((MavResult::MAV_RESULT_UNSUPPORTED, String::new())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roi_placed_is_a_target_and_anything_else_is_refused() {
        let roi = MavCmd::MAV_CMD_DO_SET_ROI_LOCATION;
        assert_eq!(
            target_verdict(roi, Ok([300.0, -20.5])),
            Ok(Some([300.0, -20.5]))
        );
        let why = (MavResult::MAV_RESULT_DENIED, "no origin".to_string());
        assert_eq!(
            target_verdict(MavCmd::MAV_CMD_DO_SET_ROI_NONE, Err(why.clone())),
            Ok(None)
        );
        assert_eq!(target_verdict(roi, Err(why.clone())), Err(why));
        for bad in [[f64::NAN, 0.0], [0.0, f64::INFINITY], [2e6, 0.0]] {
            let (r, _) = target_verdict(roi, Ok(bad)).unwrap_err();
            assert_eq!(r, MavResult::MAV_RESULT_DENIED, "{bad:?}");
        }
        let (r, _) = target_verdict(MavCmd::MAV_CMD_NAV_WAYPOINT, Ok([0.0, 0.0])).unwrap_err();
        assert_eq!(r, MavResult::MAV_RESULT_UNSUPPORTED);
    }

    /// Issue 25, item 9: the refusal printed the target as Rust's `{:?}` of floats
    /// (`[2000000.0, inf]`, 309 digits for `1e308`).
    #[test]
    fn a_refused_target_prints_bounded_readable_numbers() {
        let roi = MavCmd::MAV_CMD_DO_SET_ROI_LOCATION;
        let (_, why) = target_verdict(roi, Ok([1e308, f64::INFINITY])).unwrap_err();
        assert!(why.contains("[1e308, infinity]"), "{why}");
        let (_, why) = target_verdict(roi, Ok([2e6, 0.1 + 0.2])).unwrap_err();
        assert!(why.contains("[2e6, 0.3]"), "{why}");
    }

    #[test]
    fn a_goal_inside_a_building_is_refused() {
        let w = World::from_boxes(
            0.0,
            [crate::geometry::Aabb::from_row([
                0.0, 0.0, 0.0, 10.0, 10.0, 10.0,
            ])],
        );
        let (w, index) = (Arc::new(w), GoalIndex::default());
        let mc = Profile::multicopter();
        assert!(goal_verdict(Vec3::new(50.0, 0.0, 5.0), &w, &index, &mc).is_ok());
        let e = goal_verdict(Vec3::new(5.0, 5.0, 5.0), &w, &index, &mc).unwrap_err();
        assert!(e.to_string().starts_with("goal refused: "), "{e}");
    }

    /// Issue 27: every goal command copied the world and indexed all of its buildings
    /// (`Planner::new` per command): in a 32,000-building city, milliseconds and megabytes
    /// per goal. Now the index is built once per world published, and answers as before.
    #[test]
    fn a_goal_command_does_not_index_the_whole_world_again() {
        use skylane_model::world::{StreetGrid, street_grid};
        let city = Arc::new(street_grid(1, &StreetGrid::with_buildings(500)));
        let (index, mc) = (GoalIndex::default(), Profile::multicopter());
        let inside = city.obstacles[7].bounds.center();
        let mut refused = 0;
        for k in 0..50 {
            let p = if k % 2 == 0 {
                inside
            } else {
                Vec3::new(-50.0, -50.0, 20.0)
            };
            refused += usize::from(goal_verdict(p, &city, &index, &mc).is_err());
        }
        assert_eq!((refused, index.builds()), (25, 1));
        // A new world published (the fence's volumes added, a reload): indexed again.
        let again = Arc::new((*city).clone());
        assert!(goal_verdict(inside, &again, &index, &mc).is_err());
        assert_eq!(index.builds(), 2);
    }
}
