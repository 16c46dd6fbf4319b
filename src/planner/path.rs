//! Turning activities into a path: the greedy walk of the paper (move to the unvisited visible
//! vertex of highest activity until the goal) and the shortcut pass.

use super::grossberg::{NetworkParams, Weights};
use super::index::BoxIndex;
use super::visibility::{GOAL, Roadmap, START};
use crate::geometry::Vec3;

/// In a corridor's roadmap, the receding settles run on the neurons within this many metres
/// along the corridor of the vehicle's vertex (see [`Roadmap::window`]); the others keep
/// their last activities. A neuron's input from one a hop away is scaled by about
/// `B Σ w / A` (some 1e-3 in a city), so a few hops out their change is far below what the
/// walk's comparisons can see.
pub const SETTLE_WINDOW_M: f64 = 1500.0;

/// Result of the network's walk.
#[derive(Debug, Clone)]
pub struct Walk {
    /// Node sequence from start to goal; `None` when the walk got stuck.
    pub seq: Option<Vec<usize>>,
    /// Network sweeps, summed over every settle.
    pub iterations: usize,
    /// Largest final residual of any settle.
    pub residual: f64,
}

/// The paper's walk: settle the network, move to the unvisited visible vertex of highest
/// activity, and repeat until the goal. With `receding`, the activities are regenerated at each
/// vertex with E1 measured from the line through the UAV's new position and the goal (the
/// paper: "activities are generated every instant"), warm-started from the previous state;
/// without it the network settles once, for the start. A vertex that sees the goal, where every
/// other neighbour's activity is below the goal's however the network settles, moves to the
/// goal whatever the new activities: it skips the settle.
pub fn network_walk(map: &Roadmap, p: &NetworkParams, receding: bool, progress: bool) -> Walk {
    let mut x = vec![0.0; map.points().len()];
    let weights = Weights::new(map, p);
    let (mut iterations, mut residual) = weights.settle_into(map, p, &map.points()[START], &mut x);
    let goal_next = |at: usize| {
        map.has_edge(at, GOAL)
            && map
                .neighbours(at)
                .iter()
                .all(|e| e.to as usize == GOAL || weights.below_goal(e.to as usize))
    };
    let seq = greedy_walk(map, &x, progress, |at, x| {
        if receding && !goal_next(at) {
            let window = map.window(at, SETTLE_WINDOW_M);
            let (it, r) = weights.settle_window(map, p, &map.points()[at], x, window);
            iterations += it;
            residual = residual.max(r);
        }
    });
    Walk {
        seq,
        iterations,
        residual,
    }
}

/// Walks from the start to the most active unvisited neighbour until the goal; `moved` may
/// update the activities after each move. With `progress`, the candidates are first the
/// neighbours closer to the goal than the current vertex (the places "where the UAV can be at
/// next step"), and only if there are none every unvisited neighbour. `None` when the walk
/// gets stuck (every visible vertex already visited).
pub fn greedy_walk(
    map: &Roadmap,
    activity: &[f64],
    progress: bool,
    mut moved: impl FnMut(usize, &mut Vec<f64>),
) -> Option<Vec<usize>> {
    let n = map.points().len();
    let mut visited = vec![false; n];
    let mut seq = vec![START];
    let mut activity = activity.to_vec();
    visited[START] = true;
    let mut at = START;
    while at != GOAL {
        let pts = map.points();
        let goal = pts[GOAL];
        let here = (pts[at] - goal).norm();
        let best = |forward: bool| {
            map.neighbours(at)
                .iter()
                .filter(|e| !visited[e.to as usize])
                .filter(|e| !forward || (pts[e.to as usize] - goal).norm() < here)
                .max_by(|a, b| {
                    activity[a.to as usize]
                        .total_cmp(&activity[b.to as usize])
                        .then(b.len.total_cmp(&a.len))
                })
        };
        let next = if progress {
            best(true).or_else(|| best(false))?
        } else {
            best(false)?
        };
        at = next.to as usize;
        visited[at] = true;
        seq.push(at);
        if at != GOAL {
            moved(at, &mut activity);
        }
    }
    Some(seq)
}

/// String pulling: from each kept point jump to the farthest later point it can see. Keeps the
/// first and last point; never lengthens the path; every new segment is checked free.
pub fn shortcut(path: &[Vec3], index: &BoxIndex) -> Vec<Vec3> {
    let Some(&first) = path.first() else {
        return Vec::new();
    };
    let mut out = vec![first];
    let mut i = 0;
    while i + 1 < path.len() {
        let j = ((i + 1)..path.len())
            .rev()
            .find(|&j| j == i + 1 || index.segment_free(&path[i], &path[j]))
            .unwrap_or(i + 1);
        out.push(path[j]);
        i = j;
    }
    out
}

/// Total length of a polyline.
pub fn polyline_length(path: &[Vec3]) -> f64 {
    path.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Aabb;

    #[test]
    fn shortcut_drops_vertices_whose_neighbours_see_each_other() {
        let idx = BoxIndex::new(vec![Aabb::from_row([40., -10., 0., 60., 10., 50.])]);
        let p = [
            Vec3::new(0., 0., 10.),
            Vec3::new(10., 30., 10.),
            Vec3::new(30., 20., 10.),
            Vec3::new(70., 20., 10.),
            Vec3::new(100., 0., 10.),
        ];
        let s = shortcut(&p, &idx);
        assert_eq!(s.first(), p.first());
        assert_eq!(s.last(), p.last());
        assert!(s.len() < p.len());
        assert!(polyline_length(&s) <= polyline_length(&p));
        assert!(s.windows(2).all(|w| idx.segment_free(&w[0], &w[1])));
    }

    #[test]
    fn shortcut_keeps_a_path_with_no_shortcut() {
        let idx = BoxIndex::new(vec![Aabb::from_row([40., -10., 0., 60., 10., 50.])]);
        let p = [
            Vec3::new(0., 0., 10.),
            Vec3::new(39.999, -10.001, 10.),
            Vec3::new(60.001, -10.001, 10.),
            Vec3::new(100., 0., 10.),
        ];
        assert_eq!(shortcut(&p, &idx), p.to_vec());
    }

    #[test]
    fn skipping_the_settle_before_the_goal_walks_as_settling_always_does() {
        use crate::planner::VertexMode;
        use crate::planner::visibility::VertexSpec;
        use crate::world::{RandomCity, random_city};
        let p = NetworkParams::default();
        let spec = VertexSpec {
            mode: VertexMode::Sections,
            spacing: 0.0,
            bound: f64::INFINITY,
            corridor: None,
        };
        let (mut skipped, mut moves) = (0, 0);
        // The paper's parameters on six cities, and a decay so small that the goal's and
        // other activities round to the same B (the skip must then not happen).
        let tiny = NetworkParams {
            a: 1.778279410038923e-18,
            ..p
        };
        for (seed, p) in (0..6).map(|s| (s, p)).chain([(1, tiny)]) {
            let w = random_city(seed, &RandomCity::with_density(60));
            let idx = BoxIndex::new(w.buffered());
            let (s, t) = (
                Vec3::new(-30.0, -30.0, 20.0),
                Vec3::new(1250.0, 1200.0, 25.0),
            );
            let map = Roadmap::build(&idx, s, t, spec);
            // The walk with a settle after every move.
            let weights = Weights::new(&map, &p);
            let mut x = vec![0.0; map.points().len()];
            let mut sweeps = weights.settle_into(&map, &p, &s, &mut x).0;
            let always = greedy_walk(&map, &x, true, |at, x| {
                sweeps += weights.settle_into(&map, &p, &map.points()[at], x).0;
            });
            let walk = network_walk(&map, &p, true, true);
            assert_eq!(walk.seq, always, "seed {seed}");
            assert!(walk.iterations <= sweeps);
            skipped += usize::from(walk.iterations < sweeps);
            moves += always.map_or(0, |q| q.len());
        }
        assert!(
            moves > 12 && skipped > 0,
            "{skipped} skipped in {moves} moves"
        );
    }
}
