//! The upper layer: obstacle-free 3-D paths through a city of buffered boxes, by the
//! Grossberg network on a visibility graph (the paper's section II.A), with A*/Dijkstra on the
//! same graph as the reference and fallback; at city scale in a corridor around the straight
//! line ([`corridor`]), the walk there pulled taut and held near the shortest path
//! ([`detour`]). Pure: no I/O, no clock.
//!
//! May import: the model crate (geometry, world) only.

pub mod corridor;
pub mod detour;
pub mod grossberg;
pub use crate::geometry::index;
pub mod path;
pub mod search;
pub mod vertices;
pub mod visibility;

pub use grossberg::NetworkParams;
pub use index::BoxIndex;
pub use vertices::VertexMode;

use serde::{Deserialize, Serialize};

use crate::geometry::Vec3;
use crate::world::World;
use visibility::{Roadmap, VertexSpec};

/// After this many bounded roadmaps the next one is built without a bound.
const MAX_BOUNDED_ROADMAPS: usize = 4;

/// Which algorithm picks the path on the roadmap.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Algorithm {
    /// The paper's network and greedy walk.
    Grossberg,
    /// Shortest path on the same graph (A*, equal to Dijkstra).
    Dijkstra,
}

impl Algorithm {
    /// The name as the config and the command line spell it.
    pub fn name(self) -> &'static str {
        match self {
            Algorithm::Grossberg => "grossberg",
            Algorithm::Dijkstra => "dijkstra",
        }
    }
}

/// Planner settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlannerConfig {
    /// Path algorithm.
    pub algorithm: Algorithm,
    /// Vertex mode.
    pub vertices: VertexMode,
    /// Spacing of edge points in `corners` mode (metres; 0 = corners only).
    pub corner_spacing: f64,
    /// Apply the shortcut (string-pulling) pass.
    pub shortcut: bool,
    /// Regenerate the activities at every vertex of the walk (E1 from the line through the
    /// vehicle's new position and the goal); off = settle once, for the start.
    pub receding: bool,
    /// Prefer neighbours closer to the goal than the current vertex in the walk (see
    /// [`path::greedy_walk`]); off = the bare highest-activity rule.
    pub progress: bool,
    /// At city scale, build the roadmap in a corridor around the straight line that widens
    /// until a path is found, instead of over the whole ellipsoid (see [`Planner::plan`]).
    pub corridor: bool,
    /// Network parameters.
    pub network: NetworkParams,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        PlannerConfig {
            algorithm: Algorithm::Grossberg,
            vertices: VertexMode::Sections,
            corner_spacing: 50.0,
            shortcut: true,
            receding: true,
            progress: true,
            corridor: true,
            network: NetworkParams::default(),
        }
    }
}

impl PlannerConfig {
    /// Checks the ranges; the message starts with the key (within the `planner` section).
    pub fn validate(&self) -> Result<(), PlannerConfigError> {
        let s = self.corner_spacing;
        if !s.is_finite() || !(s == 0.0 || (1.0..=10_000.0).contains(&s)) {
            return Err(PlannerConfigError::CornerSpacing { value: s });
        }
        Ok(self.network.validate()?)
    }
}

/// A planner setting out of its range; the message starts with the key within the `planner`
/// section (`corner_spacing is 0.5; ...`, `network.mu is -1; ...`).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum PlannerConfigError {
    /// `corner_spacing` neither 0 nor in 1..=10000 m.
    #[error(
        "corner_spacing is {}; it must be 0 or in 1..=10000 m",
        skylane_model::show::num(*.value)
    )]
    CornerSpacing {
        /// The value.
        value: f64,
    },
    /// A network parameter.
    #[error(transparent)]
    Network(#[from] grossberg::NetworkParamsError),
}

/// Why no plan was made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// A coordinate is NaN or infinite, or absurdly large.
    #[error(
        "{what} {} is not a finite position within ±1e6 m",
        skylane_model::show::nums(p)
    )]
    NotFinite {
        /// "start" or "goal".
        what: &'static str,
        /// The value.
        p: [f64; 3],
    },
    /// Below z = 0.
    #[error("{what} [{}, {}, {}] is below the ground (z must be >= 0)", p[0], p[1], p[2])]
    BelowGround {
        /// "start" or "goal".
        what: &'static str,
        /// The value.
        p: [f64; 3],
    },
    /// Inside the buffer zone of a building.
    #[error("{what} [{}, {}, {}] is inside the buffer zone of {building}", p[0], p[1], p[2])]
    InsideBuilding {
        /// "start" or "goal".
        what: &'static str,
        /// The value.
        p: [f64; 3],
        /// Which building.
        building: String,
    },
    /// Above the ceiling (the autopilot's fence altitude limit, less the buffer).
    #[error("{what} [{}, {}, {}] is above the geofence's ceiling (z {ceiling} with the buffer)", p[0], p[1], p[2])]
    AboveCeiling {
        /// "start" or "goal".
        what: &'static str,
        /// The value.
        p: [f64; 3],
        /// The highest z planned through.
        ceiling: f64,
    },
    /// No path exists on the full roadmap.
    #[error("no obstacle-free path from the start to the goal [{}, {}, {}]", goal[0], goal[1], goal[2])]
    Unreachable {
        /// The goal.
        goal: [f64; 3],
    },
}

/// Counters of one planning run.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct PlanStats {
    /// Live roadmap nodes (start and goal included) of the final roadmap.
    pub vertices: usize,
    /// Undirected visibility edges of the final roadmap.
    pub edges: usize,
    /// Network sweeps to steady state (0 for Dijkstra).
    pub iterations: usize,
    /// Largest relative change in the network's last sweep.
    pub residual: f64,
    /// The greedy walk got stuck and Dijkstra finished the plan.
    pub fallback: bool,
    /// `sections` vertices could not connect start and goal; `corners` were used.
    pub vertex_fallback: bool,
    /// Roadmaps built (the ellipsoid bound or the corridor grows until a path fits).
    pub roadmaps: usize,
    /// Half-width of the corridor the final roadmap was built in (metres; 0: none).
    pub corridor: f64,
    /// In a corridor: the network's walk, pulled taut and through the shortcut pass, over the
    /// shortest path on the same roadmap (0: not measured: no corridor, Dijkstra, or a stuck
    /// walk).
    pub walk_detour: f64,
    /// In a corridor, the taut walk was more than [`detour::CORRIDOR_DETOUR_LIMIT`] longer
    /// than the corridor's shortest path, and that path is the plan.
    pub detour_fallback: bool,
}

impl PlanStats {
    /// What chose the path, for logs: the network's walk, or the shortest path and why.
    pub fn chosen_by(&self) -> String {
        if self.fallback {
            "the shortest path (the network's walk got stuck)".into()
        } else if self.detour_fallback {
            format!(
                "the corridor's shortest path (the network's walk was {:.1} % longer)",
                100.0 * (self.walk_detour - 1.0)
            )
        } else if self.iterations > 0 {
            "the network's walk".into()
        } else if (self.vertices, self.edges) == (2, 1) {
            "the free straight line".into()
        } else {
            "the shortest path".into()
        }
    }
}

/// A planned path.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Waypoints, first = start, last = goal (after the shortcut pass if enabled).
    pub path: Vec<Vec3>,
    /// The algorithm's own path before the shortcut pass (in a corridor, the walk pulled taut
    /// or the shortest path: [`detour`]).
    pub raw_path: Vec<Vec3>,
    /// Length of `path` (metres).
    pub length: f64,
    /// The final roadmap's vertices (start and goal excluded), for figures.
    pub roadmap_vertices: Vec<Vec3>,
    /// Counters.
    pub stats: PlanStats,
}

/// A world prepared for planning: buffered boxes in a spatial index.
#[derive(Debug, Clone)]
pub struct Planner {
    index: BoxIndex,
    world: World,
    config: PlannerConfig,
}

impl Planner {
    /// Prepares `world` for planning with `config` (validated by the caller).
    pub fn new(world: World, config: PlannerConfig) -> Self {
        let ceiling = world.ceiling.map_or(f64::INFINITY, |c| c - world.buffer);
        Planner {
            index: BoxIndex::new(world.buffered()).with_ceiling(ceiling),
            world,
            config,
        }
    }

    /// The world planned in.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The spatial index of buffered boxes.
    pub fn index(&self) -> &BoxIndex {
        &self.index
    }

    /// The settings.
    pub fn config(&self) -> &PlannerConfig {
        &self.config
    }

    /// Checks that `p` is a place the vehicle may be: finite, above ground, outside buffers.
    pub fn check_point(&self, what: &'static str, p: &Vec3) -> Result<(), PlanError> {
        let a = [p.x, p.y, p.z];
        if !a
            .iter()
            .all(|c| c.is_finite() && c.abs() <= crate::world::MAX_COORD)
        {
            return Err(PlanError::NotFinite { what, p: a });
        }
        if p.z < 0.0 {
            return Err(PlanError::BelowGround { what, p: a });
        }
        if self.index.above_ceiling(p) {
            let ceiling = self.world.ceiling.unwrap_or(f64::INFINITY) - self.world.buffer;
            return Err(PlanError::AboveCeiling {
                what,
                p: a,
                ceiling,
            });
        }
        if let Some(i) = self.index.box_containing(p) {
            let building = self.world.label(i);
            return Err(PlanError::InsideBuilding {
                what,
                p: a,
                building,
            });
        }
        Ok(())
    }

    /// True when the segment is above ground and clear of every buffered building.
    pub fn segment_free(&self, a: &Vec3, b: &Vec3) -> bool {
        self.index.segment_free(a, b)
    }

    /// Plans from `start` to `goal`. A flight across a big city (more than
    /// [`corridor::CORRIDOR_MIN_BOXES`] buildings in its first ellipsoid, with
    /// `corridor: true`) is planned in corridors around its straight line that widen until a
    /// path is found ([`corridor`]); any other, or one no corridor holds a path for, on the
    /// roadmap bounded by a growing ellipsoid.
    pub fn plan(&self, start: Vec3, goal: Vec3) -> Result<Plan, PlanError> {
        self.check_point("start", &start)?;
        self.check_point("goal", &goal)?;
        let mut stats = PlanStats::default();
        let modes: &[VertexMode] = match self.config.vertices {
            VertexMode::Sections => &[VertexMode::Sections, VertexMode::Corners],
            VertexMode::Corners => &[VertexMode::Corners],
        };
        // At city scale the corridors in every mode come before any full roadmap.
        let corridors = self.config.corridor
            && self.config.algorithm == Algorithm::Grossberg
            && self.city_scale(&start, &goal, self.first_bound(&start, &goal));
        let mut found = None;
        if corridors {
            found = self.straight_line(start, goal, &mut stats);
            for &mode in modes {
                if found.is_none() {
                    found = self.plan_in_corridors(mode, start, goal, &mut stats);
                    stats.vertex_fallback = mode != self.config.vertices;
                }
            }
        }
        // The corridors' roadmaps do not count towards the ellipsoid's bounded ones.
        let corridor_roadmaps = stats.roadmaps;
        for &mode in modes {
            if found.is_none() {
                found = self.plan_with(mode, start, goal, corridor_roadmaps, &mut stats);
                stats.vertex_fallback = mode != self.config.vertices;
            }
        }
        let Some((seq, roadmap_vertices)) = found else {
            return Err(PlanError::Unreachable {
                goal: [goal.x, goal.y, goal.z],
            });
        };
        let raw_path = seq;
        let path = if self.config.shortcut {
            path::shortcut(&raw_path, &self.index)
        } else {
            raw_path.clone()
        };
        Ok(Plan {
            length: path::polyline_length(&path),
            roadmap_vertices,
            path,
            raw_path,
            stats,
        })
    }

    /// The first roadmap's ellipsoid bound for a flight from `s` to `t`.
    fn first_bound(&self, s: &Vec3, t: &Vec3) -> f64 {
        let direct = (t - s).norm();
        direct + (0.1 * direct).max(4.0 * self.world.buffer + 100.0)
    }

    /// Plans on roadmaps of `mode` with a growing ellipsoid bound; `None` when even the full
    /// roadmap has no path. The `corridor_roadmaps` built before do not count towards
    /// [`MAX_BOUNDED_ROADMAPS`].
    fn plan_with(
        &self,
        mode: VertexMode,
        s: Vec3,
        t: Vec3,
        corridor_roadmaps: usize,
        stats: &mut PlanStats,
    ) -> Option<(Vec<Vec3>, Vec<Vec3>)> {
        let mut bound = self.first_bound(&s, &t);
        loop {
            let spec = VertexSpec {
                mode,
                spacing: self.config.corner_spacing,
                bound,
                corridor: None,
            };
            let map = Roadmap::build(&self.index, s, t, spec);
            stats.roadmaps += 1;
            // Dijkstra's answer is exact only if it fits the bound; the network's walk is a
            // heuristic either way, so its first path stands.
            let exact = self.config.algorithm == Algorithm::Dijkstra;
            match self.pick(&map, stats) {
                Some((seq, len)) if len <= bound || map.excluded == 0 || !exact => {
                    stats.corridor = 0.0;
                    return Some(Self::found(&map, &seq, stats));
                }
                // The path is longer than the bound: a better one may use left-out vertices,
                // and every vertex of a path of length L lies inside the bound L.
                Some((_, len)) => bound = len * (1.0 + 1e-9),
                None if map.excluded == 0 => return None,
                None => bound *= 2.0,
            }
            if stats.roadmaps - corridor_roadmaps >= MAX_BOUNDED_ROADMAPS {
                bound = f64::INFINITY;
            }
        }
    }

    /// The path of node sequence `seq` on `map` and the roadmap's live vertices; the map's
    /// size goes into `stats`.
    pub(super) fn found(
        map: &Roadmap,
        seq: &[usize],
        stats: &mut PlanStats,
    ) -> (Vec<Vec3>, Vec<Vec3>) {
        stats.vertices = map.node_count();
        stats.edges = map.edge_count();
        let pts = map.points();
        let vertices = (2..pts.len()).filter(|&i| map.is_alive(i)).map(|i| pts[i]);
        (seq.iter().map(|&i| pts[i]).collect(), vertices.collect())
    }

    /// Runs the configured algorithm on one roadmap: the node sequence and its length.
    pub(super) fn pick(&self, map: &Roadmap, stats: &mut PlanStats) -> Option<(Vec<usize>, f64)> {
        match self.config.algorithm {
            Algorithm::Dijkstra => search::shortest_path(map),
            Algorithm::Grossberg => {
                let cfg = &self.config;
                let walk = path::network_walk(map, &cfg.network, cfg.receding, cfg.progress);
                stats.iterations = walk.iterations;
                stats.residual = walk.residual;
                match walk.seq {
                    Some(seq) => {
                        let pts: Vec<Vec3> = seq.iter().map(|&i| map.points()[i]).collect();
                        Some((seq, path::polyline_length(&pts)))
                    }
                    None => {
                        let found = search::shortest_path(map);
                        stats.fallback = found.is_some();
                        found
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod corridor_tests;
#[cfg(test)]
mod tests;
