//! The planner's own tests: ceilings and walls, and what a plan says of itself.

use super::*;
use crate::geometry::Aabb;

/// A wall 400 m wide and 22 m tall across the way from (0,0,10) to (200,0,10).
fn wall(ceiling: Option<f64>) -> Planner {
    let mut world = World::from_boxes(5.0, [Aabb::from_row([90., -200., 0., 110., 200., 22.])]);
    world.ceiling = ceiling;
    Planner::new(world, PlannerConfig::default())
}

#[test]
fn without_a_ceiling_the_plan_goes_over_the_wall() {
    let plan = wall(None)
        .plan(Vec3::new(0., 0., 10.), Vec3::new(200., 0., 10.))
        .unwrap();
    let top = plan.path.iter().map(|p| p.z).fold(0.0, f64::max);
    assert!(top >= 27.0 - 1e-6, "over the 27 m buffered top: {top}");
}

#[test]
fn under_a_ceiling_the_plan_goes_around_and_stays_a_buffer_below() {
    let plan = wall(Some(25.0))
        .plan(Vec3::new(0., 0., 10.), Vec3::new(200., 0., 10.))
        .unwrap();
    let top = plan.path.iter().map(|p| p.z).fold(0.0, f64::max);
    assert!(top <= 20.0 + 1e-6, "at most 25 - 5 m: {top}");
    let wide = plan.path.iter().map(|p| p.y.abs()).fold(0.0, f64::max);
    assert!(wide >= 205.0 - 1e-6, "around the wall's end: {wide}");
}

#[test]
fn a_goal_above_the_ceiling_less_the_buffer_is_refused() {
    let p = wall(Some(25.0));
    let e = p.check_point("goal", &Vec3::new(0., 50., 21.)).unwrap_err();
    assert!(matches!(e, PlanError::AboveCeiling { .. }), "{e}");
    assert!(e.to_string().contains("ceiling"), "{e}");
    assert!(p.check_point("goal", &Vec3::new(0., 50., 19.)).is_ok());
}

#[test]
fn a_plan_says_what_chose_it() {
    let over = wall(None)
        .plan(Vec3::new(0., 0., 10.), Vec3::new(200., 0., 10.))
        .unwrap();
    assert_eq!(over.stats.chosen_by(), "the network's walk");
    let straight = PlanStats {
        vertices: 2,
        edges: 1,
        ..PlanStats::default()
    };
    assert_eq!(straight.chosen_by(), "the free straight line");
    let stuck = PlanStats {
        fallback: true,
        ..over.stats.clone()
    };
    assert!(stuck.chosen_by().contains("stuck"), "{}", stuck.chosen_by());
    let detour = PlanStats {
        detour_fallback: true,
        walk_detour: 1.034,
        ..PlanStats::default()
    };
    assert!(
        detour.chosen_by().contains("3.4 % longer"),
        "{}",
        detour.chosen_by()
    );
}
