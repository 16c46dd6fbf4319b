//! The network's walk in a corridor, pulled taut and held to the corridor's shortest path.
//!
//! On the corridor's cut graph (its vertices near the line, its edges capped) the walk wanders
//! more than on the full roadmap. Two steps keep it honest: the walk is pulled taut through the
//! roadmap's vertices near it (the network keeps the route, the streets it takes; the taut
//! path is the shortest one through that route's neighbourhood), and a taut walk more than
//! [`CORRIDOR_DETOUR_LIMIT`] longer than the corridor's shortest path (A*, about a millisecond)
//! gives way to that path, counted in [`PlanStats::detour_fallback`].

use super::visibility::Roadmap;
use super::{Algorithm, PlanStats, Planner, path, search};
use crate::geometry::{Vec3, point_segment_distance};

/// The walk is pulled taut through the roadmap's vertices within this distance (metres) of
/// its polyline: less than a city block (80-120 m in the bench's grid), so the taut path keeps
/// the walk's streets.
pub const CORRIDOR_TAUT_RADIUS_M: f64 = 80.0;

/// The taut walk (after the shortcut pass, as it would be flown) stands while it is at most
/// this much longer (relative) than the corridor's shortest path; then the plan is within that
/// much of the full roadmap's walk too, whenever that walk's route lies in the corridor.
pub const CORRIDOR_DETOUR_LIMIT: f64 = 0.02;

/// Which of `map`'s nodes lie within `radius` of the polyline through `walk`'s nodes.
fn near_walk(map: &Roadmap, walk: &[usize], radius: f64) -> Vec<bool> {
    let pts = map.points();
    let line: Vec<Vec3> = walk.iter().map(|&i| pts[i]).collect();
    pts.iter()
        .map(|p| {
            line.windows(2)
                .any(|w| point_segment_distance(p, &w[0], &w[1]) <= radius)
        })
        .collect()
}

impl Planner {
    /// The network's walk `seq` on the corridor's `map` pulled taut, or the corridor's shortest
    /// path when the taut walk is more than [`CORRIDOR_DETOUR_LIMIT`] longer; the ratio goes
    /// into `stats`. Dijkstra's paths and those of a stuck walk pass through.
    pub(super) fn bounded_detour(
        &self,
        map: &Roadmap,
        seq: Vec<usize>,
        stats: &mut PlanStats,
    ) -> Vec<usize> {
        if self.config.algorithm != Algorithm::Grossberg || stats.fallback {
            return seq;
        }
        let Some((shortest, best)) = search::shortest_path(map) else {
            return seq;
        };
        let near = near_walk(map, &seq, CORRIDOR_TAUT_RADIUS_M);
        // The walk's own nodes are near it, so the taut path is never longer than the walk.
        let taut = search::shortest_path_through(map, |i| near[i]).map_or(seq, |(s, _)| s);
        let points: Vec<Vec3> = taut.iter().map(|&i| map.points()[i]).collect();
        let flown = if self.config.shortcut {
            path::shortcut(&points, &self.index)
        } else {
            points
        };
        let len = path::polyline_length(&flown);
        stats.walk_detour = if best > 0.0 { len / best } else { 1.0 };
        if len > best * (1.0 + CORRIDOR_DETOUR_LIMIT) {
            stats.detour_fallback = true;
            shortest
        } else {
            taut
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Aabb;
    use crate::planner::index::BoxIndex;
    use crate::planner::vertices::VertexMode;
    use crate::planner::visibility::{GOAL, START, VertexSpec};

    #[test]
    fn the_taut_path_through_a_walks_neighbourhood_keeps_its_side_of_a_wall() {
        // A wall across the line, shorter round its -y end: a walk round the +y end pulled
        // taut stays on the +y side, and the nodes of the -y side are not near it.
        let wall = Aabb::from_row([50.0, -60.0, 0.0, 60.0, 80.0, 500.0]);
        let index = BoxIndex::new(vec![wall]);
        let spec = VertexSpec {
            mode: VertexMode::Corners,
            spacing: 0.0,
            bound: f64::INFINITY,
            corridor: None,
        };
        let (s, t) = (Vec3::new(0., 0., 10.), Vec3::new(110., 0., 10.));
        let map = Roadmap::build(&index, s, t, spec);
        let pts = map.points();
        let plus: Vec<usize> = (2..pts.len()).filter(|&i| pts[i].y > 70.0).collect();
        let walk = [START, plus[0], GOAL];
        let near = near_walk(&map, &walk, 20.0);
        assert!(near[START] && near[GOAL] && near[plus[0]]);
        assert!((2..pts.len()).filter(|&i| pts[i].y < 0.0).all(|i| !near[i]));
        let (taut, _) = search::shortest_path_through(&map, |i| near[i]).unwrap();
        assert!(
            taut[1..taut.len() - 1].iter().all(|&i| pts[i].y > 70.0),
            "{taut:?}"
        );
        let (best, _) = search::shortest_path(&map).unwrap();
        assert!(pts[best[1]].y < 0.0, "{best:?}");
    }
}
