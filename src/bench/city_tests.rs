use super::*;
use crate::bench::city_table::city_table;

fn tiny_planner(seed: u64) -> Planner {
    let world = street_grid(seed, &StreetGrid::with_buildings(60));
    Planner::new(world, PlannerConfig::default())
}

#[test]
fn city_flights_are_valid_seeded_and_of_their_kind() {
    let planner = tiny_planner(3);
    let (xr, yr) = footprint(planner.world());
    let diagonal = (xr[1] - xr[0]).hypot(yr[1] - yr[0]);
    let outside = |p: &Vec3| p.x < xr[0] || p.x > xr[1] || p.y < yr[0] || p.y > yr[1];
    for kind in FlightKind::ALL {
        let list = flights(&planner, 9, kind, 12);
        assert_eq!(list.len(), 12, "{kind:?}");
        assert_eq!(list, flights(&planner, 9, kind, 12), "{kind:?} seeded");
        assert_ne!(list, flights(&planner, 10, kind, 12), "{kind:?} by seed");
        for f in &list {
            assert!(planner.check_point("start", &f.start).is_ok(), "{f:?}");
            assert!(planner.check_point("goal", &f.goal).is_ok(), "{f:?}");
            let flat = (f.goal - f.start).xy().norm();
            match kind {
                FlightKind::Corner30m => {
                    assert!(f.start.z == 30.0 && f.goal.z == 30.0, "{f:?}");
                    assert!(outside(&f.start) && outside(&f.goal), "{f:?}");
                    assert!(flat > diagonal, "corner to corner: {flat} of {diagonal}");
                }
                FlightKind::Across60m => {
                    assert!(f.start.z == 60.0 && f.goal.z == 60.0, "{f:?}");
                    assert!(outside(&f.start) && outside(&f.goal), "{f:?}");
                    let side = (xr[1] - xr[0]).min(yr[1] - yr[0]);
                    assert!(flat > side, "side to side: {flat} of {side}");
                }
                FlightKind::Hop => {
                    assert!((200.0..=500.0).contains(&flat), "{f:?}");
                    for z in [f.start.z, f.goal.z] {
                        assert!((20.0..=60.0).contains(&z), "{f:?}");
                    }
                }
            }
        }
    }
    // Both diagonals, both ways.
    let corners = flights(&planner, 9, FlightKind::Corner30m, 4);
    let signs: Vec<(bool, bool)> = corners
        .iter()
        .map(|f| (f.goal.x > f.start.x, f.goal.y > f.start.y))
        .collect();
    assert_eq!(
        signs,
        [(true, true), (false, false), (false, true), (true, false)]
    );
}

fn tiny_run(reference_limit: usize) -> CityRun {
    CityRun {
        seed: 2,
        flights: [3, 3, 4],
        reference: [1, 1, 4],
        reference_limit,
        budget_s: 60.0,
        loads: 1,
        every_reference: false,
    }
}

#[test]
fn every_flight_up_to_the_limit_gets_the_reference_when_asked() {
    let mut run = CityRun::new(1, false);
    let counts = |run: &CityRun, n| [0, 1, 2].map(|k| run.reference_count(k, n));
    assert_eq!(counts(&run, 8_000), [4, 8, 300]);
    assert_eq!(counts(&run, 2_000), [20, 40, 300]);
    run.reference_every_flight();
    assert_eq!(counts(&run, 8_000), [100, 100, 300]);
    assert_eq!(counts(&run, 2_000), [100, 100, 300]);
    assert_eq!(counts(&run, 32_000), [0, 0, 0]);
    assert!(run.budget_s.is_infinite());
}

#[test]
fn a_tiny_city_is_measured_against_the_full_roadmap() {
    let size = size_figures(&tiny_run(1000), 60);
    assert!(size.buildings > 50 && size.diagonal_m > 300.0, "{size:?}");
    assert!(
        size.world_load.yaml_bytes > 60 * 20,
        "{:?}",
        size.world_load
    );
    assert_eq!(size.kinds.len(), 3);
    for (k, want) in size.kinds.iter().zip([3, 3, 4]) {
        assert_eq!(k.flights + k.failed, want, "{k:?}");
        assert!(k.flights > 0 && !k.budget_stopped, "{k:?}");
        assert_eq!(k.plan_ms.n, k.flights);
        assert!(k.roadmap_vertices.median >= 2.0, "{k:?}");
        // The lib's test binary has no counting allocator: no heap figure, not a zero.
        assert!(k.peak_heap_bytes.is_none());
        match &k.full_roadmap {
            // 60 buildings: every flight gets the reference.
            Reference::Measured {
                flights,
                length_ratio,
                ..
            } => {
                assert_eq!(*flights, k.flights, "{k:?}");
                assert!(length_ratio.max.is_finite() && length_ratio.median > 0.5);
            }
            Reference::Skipped(_) => panic!("{k:?}"),
        }
    }
    let max = size.length_ratio_max.unwrap_or(f64::NAN);
    assert!(max.is_finite() && max > 0.5, "{max}");
    let table = city_table(std::slice::from_ref(&size), &[]);
    assert!(
        table.contains("| corner_30m |") && table.contains("| hop |"),
        "{table}"
    );
    assert!(table.contains("not counted"), "{table}");
}

#[test]
fn above_the_reference_limit_the_full_roadmap_is_not_affordable() {
    let size = size_figures(&tiny_run(10), 60);
    assert_eq!(size.length_ratio_max, None);
    for k in &size.kinds {
        assert!(
            matches!(k.full_roadmap, Reference::Skipped(NOT_AFFORDABLE)),
            "{k:?}"
        );
    }
    let json = serde_json::to_value(&size).unwrap_or_default();
    assert_eq!(json["kinds"][0]["full_roadmap"], NOT_AFFORDABLE);
    for (i, kind) in FlightKind::ALL.iter().enumerate() {
        assert_eq!(json["kinds"][i]["kind"], kind.name());
    }
    assert!(city_table(&[size], &[]).contains(NOT_AFFORDABLE));
}
