//! The visibility graph ("roadmap"): start, goal and the candidate vertices, joined where the
//! straight segment between them is free. Node 0 is the start, node 1 the goal.
//!
//! A roadmap may be limited to an ellipsoid `|S-v| + |v-T| <= bound`: a path of length L only
//! visits vertices inside the ellipsoid of size L, so shortest paths shorter than the bound are
//! exactly those of the unlimited graph. Adding a building later updates only what it touches:
//! its own vertices, the vertices it swallows and the edges it cuts.

use std::ops::Range;

use super::corridor::{Axis, Corridor};
use super::index::{Blocker, BoxIndex, NO_BOX};
use super::vertices::{PUSH_OUT, SectionPlanes, VertexMode, box_vertices};
use crate::geometry::{Aabb, Segment, Vec3, segment_hits_box};

/// Node index of the start.
pub const START: usize = 0;
/// Node index of the goal.
pub const GOAL: usize = 1;

/// One directed half of an undirected visibility edge.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Edge {
    /// The node it leads to.
    pub to: u32,
    /// Euclidean length (metres).
    pub len: f64,
}

/// How the roadmap's vertices are made.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VertexSpec {
    /// Sections (the paper) or corners.
    pub mode: VertexMode,
    /// Edge-point spacing for `corners` (metres; 0 = corners only).
    pub spacing: f64,
    /// Ellipsoid bound on `|S-v| + |v-T|` (metres; infinity = none).
    pub bound: f64,
    /// Only vertices in this corridor, with bounded edges between them (`None`: everywhere).
    pub corridor: Option<Corridor>,
}

/// The visibility graph for one start and goal.
#[derive(Debug, Clone)]
pub struct Roadmap {
    points: Vec<Vec3>,
    alive: Vec<bool>,
    adj: Vec<Vec<Edge>>,
    /// Per node, the box that blocked its last blocked segment: tried first, since the
    /// segments from one node are mostly blocked by the same few boxes near it.
    blocker: Vec<[u32; 2]>,
    spec: VertexSpec,
    planes: SectionPlanes,
    axis: Axis,
    /// In a corridor's roadmap, each building vertex's distance along the axis, ascending
    /// (the vertices are sorted so); empty otherwise or once a box was added.
    along: Vec<f64>,
    /// Vertices (and boxes) that the bounds left out (0 means the roadmap is complete).
    pub excluded: usize,
}

impl Roadmap {
    /// Builds the roadmap for `start` and `goal` among the boxes of `index`.
    pub fn build(index: &BoxIndex, start: Vec3, goal: Vec3, spec: VertexSpec) -> Self {
        let mut r = Roadmap {
            points: vec![start, goal],
            alive: vec![true, true],
            adj: vec![Vec::new(), Vec::new()],
            blocker: vec![[NO_BOX; 2]; 2],
            spec,
            planes: SectionPlanes::new(&start, &goal),
            axis: Axis::new(&start, &goal),
            along: Vec::new(),
            excluded: 0,
        };
        // Only the boxes near the region the bounds leave (every vertex of the others is left
        // out; they count as left out too, so a bounded roadmap is never taken as complete).
        let boxes = index.boxes();
        let near = region(&start, &goal, &spec).map(|(lo, hi)| index.ids_near(lo, hi));
        let ids: Box<dyn Iterator<Item = usize>> = match &near {
            Some(ids) => Box::new(ids.iter().map(|&k| k as usize)),
            None => Box::new(0..boxes.len()),
        };
        for k in ids {
            let b = &boxes[k];
            // A box beyond the half-width (and the vertices' push-out) has no vertex in it.
            let far = |c: Corridor| r.axis.box_distance(b) > c.half_width + 2.0 * PUSH_OUT;
            if spec.corridor.is_some_and(far) {
                r.excluded += 1;
            } else {
                r.add_vertices_of(index, b);
            }
        }
        r.excluded += near.map_or(0, |ids| boxes.len() - ids.len());
        let free = match spec.corridor {
            None => r.free_pairs(index),
            Some(c) => {
                let axis = r.axis;
                r.points[2..].sort_by(|a, b| axis.along(a).total_cmp(&axis.along(b)));
                r.along = r.points[2..].iter().map(|p| axis.along(p)).collect();
                r.free_pairs_within(index, c.max_edge)
            }
        };
        // The free pairs come in order (each node's list ascending in `to`); each node's list
        // is made at its final size, without regrowing.
        let mut degree = vec![0usize; r.points.len()];
        for &(i, j, _) in &free {
            degree[i as usize] += 1;
            degree[j as usize] += 1;
        }
        r.adj = degree.into_iter().map(Vec::with_capacity).collect();
        for (i, j, len) in free {
            r.link(i as usize, j as usize, len);
        }
        r
    }

    /// Every free pair `(i, j, length)`, `i < j`, in order.
    fn free_pairs(&mut self, index: &BoxIndex) -> Vec<(u32, u32, f64)> {
        let mut free = Vec::new();
        for (i, a) in self.points.iter().enumerate() {
            // Node i's cache and those after it, borrowed apart: the inner loop walks slices
            // without an index check per pair.
            let (head, tail) = self.blocker.split_at_mut(i + 1);
            let cache_a = &mut head[i];
            for ((b, cache_b), j) in self.points[i + 1..].iter().zip(tail).zip(i + 1..) {
                if let Some(len) = edge_between(index, a, b, cache_a, cache_b) {
                    free.push((i as u32, j as u32, len));
                }
            }
        }
        free
    }

    /// The free pairs in order, as [`Roadmap::free_pairs`], but between two building vertices
    /// only those at most `max_edge` apart. The building vertices were sorted along the
    /// corridor's axis, so each one's partners are the next ones until `max_edge` along it.
    fn free_pairs_within(&mut self, index: &BoxIndex, max_edge: f64) -> Vec<(u32, u32, f64)> {
        let along: Vec<f64> = self.points.iter().map(|p| self.axis.along(p)).collect();
        let n = self.points.len();
        let mut free = Vec::new();
        for i in 0..n {
            let a = self.points[i];
            let ends = i < 2;
            for j in i + 1..n {
                if !ends && j >= 2 && along[j] - along[i] > max_edge {
                    break;
                }
                let b = self.points[j];
                if !ends && (a - b).norm_squared() > max_edge * max_edge {
                    continue;
                }
                let [mut ca, mut cb] = [self.blocker[i], self.blocker[j]];
                let len = edge_between(index, &a, &b, &mut ca, &mut cb);
                (self.blocker[i], self.blocker[j]) = (ca, cb);
                if let Some(len) = len {
                    free.push((i as u32, j as u32, len));
                }
            }
        }
        free
    }

    /// Adds building `b` (buffered) to `index` and updates the roadmap in place: vertices it
    /// swallows die, edges through it go, its own vertices join with their edges.
    pub fn add_box(&mut self, index: &mut BoxIndex, b: Aabb) {
        index.insert(b);
        self.along.clear();
        for i in 2..self.points.len() {
            if self.alive[i] && b.contains_interior(&self.points[i]) {
                self.kill(i);
            }
        }
        let points = &self.points;
        for (i, edges) in self.adj.iter_mut().enumerate() {
            edges.retain(|e| !segment_hits_box(&points[i], &points[e.to as usize], &b));
        }
        let first_new = self.points.len();
        self.add_vertices_of(index, &b);
        let max_edge = self.spec.corridor.map_or(f64::INFINITY, |c| c.max_edge);
        for i in first_new..self.points.len() {
            for j in 0..i {
                let far = j >= 2 && (self.points[i] - self.points[j]).norm() > max_edge;
                if self.alive[j] && !far {
                    if let Some(len) = self.try_edge(index, j, i) {
                        self.link(j, i, len);
                    }
                }
            }
        }
    }

    /// The nodes on whose neurons (and the goal's) a settle for the vehicle at node `at` runs:
    /// in a corridor's roadmap the building vertices within `half` metres along the axis of
    /// `at` (a contiguous range: they are sorted along it), else every node.
    pub fn window(&self, at: usize, half: f64) -> Range<usize> {
        let n = self.points.len();
        let (Some(_), Some(p)) = (self.spec.corridor, self.points.get(at)) else {
            return 0..n;
        };
        if self.along.len() + 2 != n {
            return 0..n;
        }
        let centre = self.axis.along(p);
        let lo = self.along.partition_point(|&a| a < centre - half);
        let hi = self.along.partition_point(|&a| a <= centre + half);
        lo + 2..hi + 2
    }

    /// All node positions (dead ones included; see [`Roadmap::is_alive`]).
    pub fn points(&self) -> &[Vec3] {
        &self.points
    }

    /// Whether node `i` is part of the graph.
    pub fn is_alive(&self, i: usize) -> bool {
        self.alive[i]
    }

    /// The edges leaving node `i`.
    pub fn neighbours(&self, i: usize) -> &[Edge] {
        &self.adj[i]
    }

    /// Number of live nodes, start and goal included.
    pub fn node_count(&self) -> usize {
        self.alive.iter().filter(|&&a| a).count()
    }

    /// Number of undirected edges.
    pub fn edge_count(&self) -> usize {
        self.adj.iter().map(Vec::len).sum::<usize>() / 2
    }

    /// Whether nodes `i` and `j` see each other.
    pub fn has_edge(&self, i: usize, j: usize) -> bool {
        self.adj[i].iter().any(|e| e.to as usize == j)
    }

    fn add_vertices_of(&mut self, index: &BoxIndex, b: &Aabb) {
        let (s, t) = (self.points[START], self.points[GOAL]);
        for v in box_vertices(b, self.spec.mode, &self.planes, self.spec.spacing) {
            if index.point_blocked(&v) {
                continue;
            }
            let outside = self
                .spec
                .corridor
                .is_some_and(|c| self.axis.distance(&v) > c.half_width);
            if outside || (s - v).norm() + (v - t).norm() > self.spec.bound {
                self.excluded += 1;
                continue;
            }
            self.points.push(v);
            self.alive.push(true);
            self.adj.push(Vec::new());
            self.blocker.push([NO_BOX; 2]);
        }
    }

    /// The length of the edge `i`–`j` when its segment is free (see [`edge_between`]; the
    /// caller adds it with [`Roadmap::link`]).
    fn try_edge(&mut self, index: &BoxIndex, i: usize, j: usize) -> Option<f64> {
        let (a, b) = (self.points[i], self.points[j]);
        let [mut cache_a, mut cache_b] = [self.blocker[i], self.blocker[j]];
        let len = edge_between(index, &a, &b, &mut cache_a, &mut cache_b);
        (self.blocker[i], self.blocker[j]) = (cache_a, cache_b);
        len
    }

    /// Adds the edge `i`–`j` of length `len` to both nodes' lists.
    fn link(&mut self, i: usize, j: usize, len: f64) {
        self.adj[i].push(Edge { to: j as u32, len });
        self.adj[j].push(Edge { to: i as u32, len });
    }

    fn kill(&mut self, i: usize) {
        self.alive[i] = false;
        for e in std::mem::take(&mut self.adj[i]) {
            self.adj[e.to as usize].retain(|x| x.to as usize != i);
        }
    }
}

/// The footprint rectangle (with a 1 m margin over the vertices' push-out) outside which no
/// vertex meets the bounds of `spec` for `s` and `t`; `None` when nothing bounds it. A vertex
/// within the ellipsoid bound `L` is within `L / 2` of the midpoint; one in the corridor within
/// its half-width of the segment's footprint.
fn region(s: &Vec3, t: &Vec3, spec: &VertexSpec) -> Option<((f64, f64), (f64, f64))> {
    let mut out: Option<((f64, f64), (f64, f64))> = None;
    let mut meet = |lo: (f64, f64), hi: (f64, f64)| {
        out = Some(match out {
            None => (lo, hi),
            Some((a, b)) => (
                (a.0.max(lo.0), a.1.max(lo.1)),
                (b.0.min(hi.0), b.1.min(hi.1)),
            ),
        });
    };
    if spec.bound.is_finite() {
        let (mid, r) = ((s + t) * 0.5, spec.bound * 0.5 + 1.0);
        meet((mid.x - r, mid.y - r), (mid.x + r, mid.y + r));
    }
    if let Some(c) = spec.corridor {
        let r = c.half_width + 1.0;
        meet(
            (s.x.min(t.x) - r, s.y.min(t.y) - r),
            (s.x.max(t.x) + r, s.y.max(t.y) + r),
        );
    }
    // Coordinates planned through are within ±1e6 m; an empty rectangle is one cell.
    out.map(|(lo, hi)| (lo, (hi.0.max(lo.0), hi.1.max(lo.1))))
}

/// The length of the segment `a`–`b` when it is free. A box that blocked an earlier segment of
/// `a` or `b` (their caches, the last two each) is tried first: if it blocks this one too the
/// answer is the same as the index's (which tests every box that could), only sooner; a box
/// the index finds joins both caches.
#[inline(always)]
fn edge_between(
    index: &BoxIndex,
    a: &Vec3,
    b: &Vec3,
    cache_a: &mut [u32; 2],
    cache_b: &mut [u32; 2],
) -> Option<f64> {
    let seg = Segment::new(a, b);
    let ([a0, a1], [b0, b1]) = (*cache_a, *cache_b);
    let blocked = |k: u32| index.hits_box(&seg, k);
    if blocked(a0) || blocked(b0) || blocked(a1) || blocked(b1) {
        return None;
    }
    // The index tests the cached boxes again where the walk meets them: fewer instructions
    // and jumps than leaving them out by comparing ids.
    match index.blocker(a, b, &seg) {
        None => return Some((a - b).norm()),
        Some(Blocker::Box(k)) => {
            for slots in [cache_a, cache_b] {
                if slots[0] != k {
                    *slots = [k, slots[0]];
                }
            }
        }
        Some(Blocker::Bounds) => {}
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::{RandomCity, random_city};

    fn spec(mode: VertexMode) -> VertexSpec {
        VertexSpec {
            mode,
            spacing: 40.0,
            bound: f64::INFINITY,
            corridor: None,
        }
    }

    fn edge_set(r: &Roadmap) -> Vec<(String, String)> {
        let key = |p: &Vec3| format!("{:.6},{:.6},{:.6}", p.x, p.y, p.z);
        let mut v: Vec<_> = (0..r.points().len())
            .flat_map(|i| r.neighbours(i).iter().map(move |e| (i, e.to as usize)))
            .map(|(i, j)| (key(&r.points()[i]), key(&r.points()[j])))
            .collect();
        v.sort();
        v
    }

    #[test]
    fn adding_a_building_matches_a_full_rebuild() {
        for mode in [VertexMode::Sections, VertexMode::Corners] {
            let world = random_city(5, &RandomCity::with_density(30));
            let mut boxes = world.buffered();
            let extra = boxes.pop().unwrap();
            let (s, t) = (
                Vec3::new(-50.0, -50.0, 30.0),
                Vec3::new(1200.0, 1150.0, 40.0),
            );
            let mut index = BoxIndex::new(boxes.clone());
            let mut r = Roadmap::build(&index, s, t, spec(mode));
            r.add_box(&mut index, extra);
            boxes.push(extra);
            let full = Roadmap::build(&BoxIndex::new(boxes), s, t, spec(mode));
            assert_eq!(r.node_count(), full.node_count(), "{mode:?}");
            assert_eq!(edge_set(&r), edge_set(&full), "{mode:?}");
        }
    }

    #[test]
    fn the_edges_are_exactly_the_free_pairs() {
        // The remembered blockers only answer sooner; every pair is as the brute force says.
        let world = random_city(3, &RandomCity::with_density(40));
        let boxes = world.buffered();
        let index = BoxIndex::new(boxes.clone());
        let (s, t) = (
            Vec3::new(-30.0, 10.0, 25.0),
            Vec3::new(1150.0, 1200.0, 35.0),
        );
        for mode in [VertexMode::Sections, VertexMode::Corners] {
            let r = Roadmap::build(&index, s, t, spec(mode));
            let pts = r.points();
            for i in 0..pts.len() {
                for j in (i + 1)..pts.len() {
                    let free = pts[i].z >= 0.0
                        && pts[j].z >= 0.0
                        && !boxes.iter().any(|b| segment_hits_box(&pts[i], &pts[j], b));
                    assert_eq!(r.has_edge(i, j), free, "{mode:?} {i}-{j}");
                }
            }
        }
    }

    #[test]
    fn a_building_on_the_line_cuts_the_direct_edge() {
        let (s, t) = (Vec3::new(0.0, 0.0, 20.0), Vec3::new(1000.0, 0.0, 20.0));
        let mut index = BoxIndex::new(Vec::new());
        let mut r = Roadmap::build(&index, s, t, spec(VertexMode::Sections));
        assert!(r.has_edge(START, GOAL));
        r.add_box(
            &mut index,
            Aabb::from_row([400.0, -50.0, 0.0, 500.0, 50.0, 80.0]),
        );
        assert!(!r.has_edge(START, GOAL));
        assert_eq!(r.node_count(), 2 + 6);
    }

    #[test]
    fn the_bound_leaves_out_far_vertices() {
        let world = random_city(9, &RandomCity::with_density(60));
        let index = BoxIndex::new(world.buffered());
        let (s, t) = (Vec3::new(0.0, 0.0, 30.0), Vec3::new(500.0, 500.0, 30.0));
        let mut sp = spec(VertexMode::Corners);
        sp.bound = 900.0;
        let r = Roadmap::build(&index, s, t, sp);
        assert!(r.excluded > 0);
        for i in 2..r.points().len() {
            let p = r.points()[i];
            assert!((s - p).norm() + (p - t).norm() <= 900.0);
        }
    }
}
