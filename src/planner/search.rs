//! Shortest paths on the roadmap: A* with the straight-line distance to the goal (consistent,
//! so the result is the Dijkstra optimum). The reference algorithm and the network's fallback.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use super::visibility::{GOAL, Roadmap, START};

#[derive(PartialEq)]
struct Entry {
    f: f64,
    node: usize,
}

impl Eq for Entry {}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .f
            .total_cmp(&self.f)
            .then_with(|| other.node.cmp(&self.node))
    }
}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// The shortest start-to-goal node sequence and its length, or `None` when the goal is not
/// reachable on this roadmap.
pub fn shortest_path(map: &Roadmap) -> Option<(Vec<usize>, f64)> {
    shortest_path_through(map, |_| true)
}

/// The shortest start-to-goal node sequence through only the nodes `allowed` says yes to
/// (the start and the goal always), and its length.
pub fn shortest_path_through(
    map: &Roadmap,
    allowed: impl Fn(usize) -> bool,
) -> Option<(Vec<usize>, f64)> {
    let pts = map.points();
    let goal = pts[GOAL];
    let h = |i: usize| (pts[i] - goal).norm();
    let n = pts.len();
    let mut dist = vec![f64::INFINITY; n];
    let mut prev = vec![usize::MAX; n];
    let mut heap = BinaryHeap::new();
    dist[START] = 0.0;
    heap.push(Entry {
        f: h(START),
        node: START,
    });
    while let Some(Entry { f, node }) = heap.pop() {
        if node == GOAL {
            break;
        }
        if f > dist[node] + h(node) + 1e-9 {
            continue;
        }
        for e in map.neighbours(node) {
            let to = e.to as usize;
            if to != GOAL && !allowed(to) {
                continue;
            }
            let nd = dist[node] + e.len;
            if nd < dist[to] {
                dist[to] = nd;
                prev[to] = node;
                heap.push(Entry {
                    f: nd + h(to),
                    node: to,
                });
            }
        }
    }
    if !dist[GOAL].is_finite() {
        return None;
    }
    let mut seq = vec![GOAL];
    while let Some(&last) = seq.last() {
        if last == START {
            break;
        }
        seq.push(prev[last]);
    }
    seq.reverse();
    Some((seq, dist[GOAL]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{Aabb, Vec3};
    use crate::planner::index::BoxIndex;
    use crate::planner::vertices::VertexMode;
    use crate::planner::visibility::VertexSpec;

    fn spec() -> VertexSpec {
        VertexSpec {
            mode: VertexMode::Corners,
            spacing: 0.0,
            bound: f64::INFINITY,
            corridor: None,
        }
    }

    #[test]
    fn goes_straight_when_nothing_is_in_the_way() {
        let idx = BoxIndex::new(Vec::new());
        let map = Roadmap::build(
            &idx,
            Vec3::new(0., 0., 10.),
            Vec3::new(30., 40., 10.),
            spec(),
        );
        let (seq, len) = shortest_path(&map).unwrap();
        assert_eq!(seq, vec![START, GOAL]);
        assert!((len - 50.0).abs() < 1e-12);
    }

    #[test]
    fn goes_around_a_wall_by_the_shorter_side() {
        // A tall wall across the line, longer on the +y side.
        let wall = Aabb::from_row([50.0, -30.0, 0.0, 60.0, 200.0, 500.0]);
        let idx = BoxIndex::new(vec![wall]);
        let map = Roadmap::build(
            &idx,
            Vec3::new(0., 0., 10.),
            Vec3::new(110., 0., 10.),
            spec(),
        );
        let (seq, len) = shortest_path(&map).unwrap();
        assert!(seq.len() >= 3);
        for w in seq.windows(2) {
            assert!(map.has_edge(w[0], w[1]));
        }
        assert!(map.points()[seq[1]].y < 0.0, "should pass on the -y side");
        assert!(len > 110.0 && len < 130.0, "{len}");
    }

    #[test]
    fn reports_an_unreachable_goal() {
        // The goal is sealed in a gap between boxes that touch each other on every side.
        let shell = [
            [90., 90., 0., 110., 95., 50.],
            [90., 105., 0., 110., 110., 50.],
            [90., 95., 0., 95., 105., 50.],
            [105., 95., 0., 110., 105., 50.],
            [90., 90., 30., 110., 110., 50.],
        ];
        let idx = BoxIndex::new(shell.iter().map(|r| Aabb::from_row(*r)).collect());
        let map = Roadmap::build(
            &idx,
            Vec3::new(0., 0., 10.),
            Vec3::new(100., 100., 10.),
            spec(),
        );
        assert!(shortest_path(&map).is_none());
    }
}
