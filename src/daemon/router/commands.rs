//! Verdicts on what a ground station asks, pure: a goal (goto) or a target (surveil).

use mavlink::dialects::ardupilotmega::{MavCmd, MavResult};

use crate::config::MAX_TARGET;
use crate::geometry::Vec3;
use crate::planner::{Planner, PlannerConfig};
use crate::world::World;

/// A goal from a GCS: in the local frame and reachable in `world` (not inside a building,
/// not below ground), or the reason to refuse it.
pub fn goal_verdict(local: bool, p: Vec3, world: &World) -> Result<Vec3, String> {
    if !local {
        return Err("goal refused: only MAV_FRAME_LOCAL_NED is supported".into());
    }
    let planner = Planner::new(world.clone(), PlannerConfig::default());
    planner
        .check_point("goal", &p)
        .map(|()| p)
        .map_err(|e| format!("goal refused: {e}"))
}

/// True for the surveillance target commands.
pub fn is_roi(cmd: MavCmd) -> bool {
    matches!(
        cmd,
        MavCmd::MAV_CMD_DO_SET_ROI_LOCATION | MavCmd::MAV_CMD_DO_SET_ROI_NONE
    )
}

/// The verdict on a surveil command: the new target (`Some(None)` clears it) or the result
/// and the reason to refuse it.
pub fn target_verdict(
    command: MavCmd,
    local: Option<[f64; 2]>,
) -> Result<Option<[f64; 2]>, (MavResult, String)> {
    match command {
        MavCmd::MAV_CMD_DO_SET_ROI_NONE => Ok(None),
        MavCmd::MAV_CMD_DO_SET_ROI_LOCATION => {
            let Some(p) = local else {
                return Err((
                    MavResult::MAV_RESULT_UNSUPPORTED,
                    "target refused: only MAV_FRAME_LOCAL_NED is supported".into(),
                ));
            };
            if !p.iter().all(|c| c.is_finite() && c.abs() <= MAX_TARGET) {
                return Err((
                    MavResult::MAV_RESULT_DENIED,
                    format!("target refused: {:?} not within ±{MAX_TARGET} m", p),
                ));
            }
            Ok(Some(p))
        }
        MavCmd::MAV_CMD_NAV_WAYPOINT => Err((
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
    fn roi_in_the_local_frame_is_a_target_and_anything_else_is_refused() {
        let roi = MavCmd::MAV_CMD_DO_SET_ROI_LOCATION;
        assert_eq!(
            target_verdict(roi, Some([300.0, -20.5])),
            Ok(Some([300.0, -20.5]))
        );
        assert_eq!(
            target_verdict(MavCmd::MAV_CMD_DO_SET_ROI_NONE, None),
            Ok(None)
        );
        let (r, why) = target_verdict(roi, None).unwrap_err();
        assert_eq!(r, MavResult::MAV_RESULT_UNSUPPORTED);
        assert!(why.contains("MAV_FRAME_LOCAL_NED"), "{why}");
        for bad in [[f64::NAN, 0.0], [0.0, f64::INFINITY], [2e6, 0.0]] {
            let (r, _) = target_verdict(roi, Some(bad)).unwrap_err();
            assert_eq!(r, MavResult::MAV_RESULT_DENIED, "{bad:?}");
        }
        let (r, _) = target_verdict(MavCmd::MAV_CMD_NAV_WAYPOINT, Some([0.0, 0.0])).unwrap_err();
        assert_eq!(r, MavResult::MAV_RESULT_UNSUPPORTED);
    }

    #[test]
    fn a_goal_inside_a_building_or_in_another_frame_is_refused() {
        let w = World::from_boxes(
            0.0,
            [crate::geometry::Aabb::from_row([
                0.0, 0.0, 0.0, 10.0, 10.0, 10.0,
            ])],
        );
        assert!(goal_verdict(true, Vec3::new(50.0, 0.0, 5.0), &w).is_ok());
        let e = goal_verdict(true, Vec3::new(5.0, 5.0, 5.0), &w).unwrap_err();
        assert!(e.starts_with("goal refused"), "{e}");
        let e = goal_verdict(false, Vec3::new(50.0, 0.0, 5.0), &w).unwrap_err();
        assert!(e.contains("MAV_FRAME_LOCAL_NED"), "{e}");
    }
}
