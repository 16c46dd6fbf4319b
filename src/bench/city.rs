//! The city-scale planner bench (`skylane bench --city-scale`): street-grid cities of 500 to
//! 32,000 buildings (`skylane_model::world::street_grid`), seeded flights of three kinds
//! (corner to corner below the roofs, across above most of them, short hops), and per size and
//! kind the plan time, the roadmap's size, the heap the plan peaks at and the path length
//! against the full-roadmap plan of the same flight; and the world's load time from its YAML.
//!
//! Invariants: every flight's start and goal pass [`Planner::check_point`]; the same seed
//! gives the same cities and flights; a plan is timed with its planner (the index) built
//! once, as the daemon replans; the full-roadmap reference runs only where it is affordable.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::meter::HEAP;
use super::{Summary, summarize};
use crate::geometry::Vec3;
use crate::planner::{Planner, PlannerConfig};
use crate::world::{StreetGrid, World, street_grid};

/// The sizes measured when none are given.
pub const CITY_SIZES: [usize; 4] = [500, 2_000, 8_000, 32_000];

/// Above this many buildings the full-roadmap reference is not run (a 32,000-building full
/// roadmap takes tens of seconds and hundreds of MB per plan).
pub const REFERENCE_LIMIT: usize = 8_000;

/// What the JSON says where the reference is not run.
pub const NOT_AFFORDABLE: &str = "not affordable (over 8,000 buildings)";

/// The kinds of flight, each seeded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum FlightKind {
    /// From just outside one corner of the grid to just outside the opposite one at 30 m,
    /// below many roofs; both diagonals, both ways.
    #[serde(rename = "corner_30m")]
    Corner30m,
    /// Side to side through the middle (offsets within a tenth of the side) at 60 m, above
    /// most roofs; both axes, both ways.
    #[serde(rename = "across_60m")]
    Across60m,
    /// 200-500 m (horizontal) anywhere in the city, start and goal at 20-60 m.
    #[serde(rename = "hop")]
    Hop,
}

impl FlightKind {
    /// All kinds, in table order.
    pub const ALL: [FlightKind; 3] = [
        FlightKind::Corner30m,
        FlightKind::Across60m,
        FlightKind::Hop,
    ];

    /// The name in the table and the JSON.
    pub fn name(self) -> &'static str {
        match self {
            FlightKind::Corner30m => "corner_30m",
            FlightKind::Across60m => "across_60m",
            FlightKind::Hop => "hop",
        }
    }
}

/// How much to measure.
#[derive(Debug, Clone, PartialEq)]
pub struct CityRun {
    /// Seed of the cities and flights.
    pub seed: u64,
    /// Flights per kind (corner, across, hop).
    pub flights: [usize; 3],
    /// Of those, how many also get the full-roadmap reference (corner, across, hop), at
    /// sizes up to `reference_limit`.
    pub reference: [usize; 3],
    /// Largest city that gets the reference.
    pub reference_limit: usize,
    /// Wall seconds one size's one kind may take; the flights stop there (at least one is
    /// flown) and the figures say how many were.
    pub budget_s: f64,
    /// World loads timed (the median is reported).
    pub loads: usize,
    /// Every flight gets the reference (`reference` is then `flights`).
    pub every_reference: bool,
}

impl CityRun {
    /// The full run (`quick`: a smoke run) from `seed`.
    pub fn new(seed: u64, quick: bool) -> Self {
        if quick {
            CityRun {
                seed,
                flights: [8, 8, 20],
                reference: [2, 2, 20],
                reference_limit: REFERENCE_LIMIT,
                budget_s: 10.0,
                loads: 1,
                every_reference: false,
            }
        } else {
            CityRun {
                seed,
                flights: [100, 100, 300],
                reference: [4, 8, 300],
                reference_limit: REFERENCE_LIMIT,
                budget_s: 60.0,
                loads: 3,
                every_reference: false,
            }
        }
    }

    /// Every flight gets the full-roadmap reference, at every size up to `reference_limit`.
    pub fn reference_every_flight(&mut self) {
        self.reference = self.flights;
        self.every_reference = true;
        self.budget_s = f64::INFINITY;
    }

    /// Reference flights of `kind` for a city of `buildings` (asked for): all up to 600
    /// buildings, five times the configured number up to 2,500, else the configured number
    /// (the reference is the yardstick, not the measured figure).
    fn reference_count(&self, kind: usize, buildings: usize) -> usize {
        if buildings > self.reference_limit {
            0
        } else if buildings <= 600 || self.every_reference {
            self.flights[kind]
        } else if buildings <= 2_500 {
            (self.reference[kind] * 5).min(self.flights[kind])
        } else {
            self.reference[kind].min(self.flights[kind])
        }
    }
}

/// One flight: start and goal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Flight {
    /// Start.
    pub start: Vec3,
    /// Goal.
    pub goal: Vec3,
}

/// The grid's footprint: the raw buildings' x and y ranges.
fn footprint(world: &World) -> ([f64; 2], [f64; 2]) {
    let mut x = [f64::INFINITY, f64::NEG_INFINITY];
    let mut y = x;
    for o in &world.obstacles {
        x = [x[0].min(o.bounds.min.x), x[1].max(o.bounds.max.x)];
        y = [y[0].min(o.bounds.min.y), y[1].max(o.bounds.max.y)];
    }
    if world.obstacles.is_empty() {
        return ([0.0, 0.0], [0.0, 0.0]);
    }
    (x, y)
}

/// `count` seeded flights of `kind` in the planner's city; each start and goal passes
/// [`Planner::check_point`] (candidates that do not are drawn again, a bounded number of
/// times, so fewer may come back in a city with no room).
pub fn flights(planner: &Planner, seed: u64, kind: FlightKind, count: usize) -> Vec<Flight> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ (kind as u64 + 1).wrapping_mul(0x9e37_79b9));
    let (xr, yr) = footprint(planner.world());
    let out_by = planner.world().buffer + 10.0;
    let mut out = Vec::with_capacity(count);
    let mut tries = 0;
    while out.len() < count && tries < 100 * count.max(1) {
        let k = tries;
        tries += 1;
        let outside = |rng: &mut ChaCha8Rng| out_by + rng.gen_range(0.0..20.0);
        let f = match kind {
            FlightKind::Corner30m => {
                // Corners in order SW, NE, SE, NW: flights SW-NE, NE-SW, SE-NW, NW-SE.
                let corner = |c: usize, rng: &mut ChaCha8Rng| {
                    let (sx, sy) = [(-1.0, -1.0), (1.0, 1.0), (1.0, -1.0), (-1.0, 1.0)][c];
                    let x = if sx < 0.0 { xr[0] } else { xr[1] };
                    let y = if sy < 0.0 { yr[0] } else { yr[1] };
                    Vec3::new(x + sx * outside(rng), y + sy * outside(rng), 30.0)
                };
                let from = [0, 1, 2, 3][k % 4];
                let to = [1, 0, 3, 2][k % 4];
                Flight {
                    start: corner(from, &mut rng),
                    goal: corner(to, &mut rng),
                }
            }
            FlightKind::Across60m => {
                // Along x or y, either way, through the middle.
                let along_x = k % 4 < 2;
                let (a, b) = if along_x { (xr, yr) } else { (yr, xr) };
                let mid = 0.5 * (b[0] + b[1]);
                let side = 0.1 * (b[1] - b[0]);
                let end = |lo: bool, rng: &mut ChaCha8Rng| {
                    let u = if lo {
                        a[0] - outside(rng)
                    } else {
                        a[1] + outside(rng)
                    };
                    let v = mid + rng.gen_range(-1.0..=1.0) * side;
                    if along_x {
                        Vec3::new(u, v, 60.0)
                    } else {
                        Vec3::new(v, u, 60.0)
                    }
                };
                let forward = k % 2 == 0;
                Flight {
                    start: end(forward, &mut rng),
                    goal: end(!forward, &mut rng),
                }
            }
            FlightKind::Hop => {
                let start = Vec3::new(
                    rng.gen_range(xr[0]..=xr[1].max(xr[0])),
                    rng.gen_range(yr[0]..=yr[1].max(yr[0])),
                    rng.gen_range(20.0..=60.0),
                );
                let heading: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
                let len = rng.gen_range(200.0..=500.0);
                let goal = Vec3::new(
                    start.x + len * heading.cos(),
                    start.y + len * heading.sin(),
                    rng.gen_range(20.0..=60.0),
                );
                Flight { start, goal }
            }
        };
        let ok = planner.check_point("start", &f.start).is_ok()
            && planner.check_point("goal", &f.goal).is_ok();
        if ok {
            out.push(f);
        }
    }
    out
}

/// The world load: the city written as world YAML, then parsed, validated and indexed.
#[derive(Debug, Clone, Serialize)]
pub struct LoadFigures {
    /// Size of the YAML.
    pub yaml_bytes: usize,
    /// `World::from_yaml` (parse and validate), median of the timed loads, ms.
    pub parse_validate_ms: f64,
    /// `Planner::new` (the spatial index), median, ms.
    pub index_ms: f64,
    /// The two together, median, ms.
    pub total_ms: f64,
    /// Heap the loaded planner (world and index) holds, bytes (`null` without the meter).
    pub planner_heap_bytes: Option<usize>,
}

/// The full-roadmap reference of one kind, or why there is none.
#[derive(Debug, Clone, Serialize)]
#[serde(untagged)]
pub enum Reference {
    /// Measured.
    Measured {
        /// Flights that got a reference plan (the first ones of the kind).
        flights: usize,
        /// Corridor plan length / full-roadmap plan length.
        length_ratio: Summary,
        /// The full-roadmap plan's time, ms.
        full_plan_ms: Summary,
        /// The full roadmap's edges.
        full_edges: Summary,
    },
    /// Not run; the reason.
    Skipped(&'static str),
}

/// One size's figures for one kind of flight.
#[derive(Debug, Clone, Serialize)]
pub struct KindFigures {
    /// The kind.
    pub kind: FlightKind,
    /// Flights planned.
    pub flights: usize,
    /// Flights with no plan (not counted in the figures).
    pub failed: usize,
    /// The time budget ran out before every flight was planned.
    pub budget_stopped: bool,
    /// Plan time, index built beforehand, ms.
    pub plan_ms: Summary,
    /// Flights flown on the network's own walk: neither stuck (`PlanStats::fallback`) nor
    /// given way to the corridor's shortest path (`PlanStats::detour_fallback`).
    pub walk_flown: usize,
    /// Final roadmap vertices (`PlanStats::vertices`).
    pub roadmap_vertices: Summary,
    /// Final roadmap edges (`PlanStats::edges`).
    pub roadmap_edges: Summary,
    /// Heap bytes allocated at the plan's peak above what was live before it (`null`
    /// without the `skylane` binary's counting allocator).
    pub peak_heap_bytes: Option<Summary>,
    /// Against the full roadmap.
    pub full_roadmap: Reference,
}

/// One city's figures.
#[derive(Debug, Clone, Serialize)]
pub struct SizeFigures {
    /// Buildings asked for.
    pub buildings_asked: usize,
    /// Buildings drawn.
    pub buildings: usize,
    /// The grid's diagonal, metres.
    pub diagonal_m: f64,
    /// World load.
    pub world_load: LoadFigures,
    /// Per kind of flight.
    pub kinds: Vec<KindFigures>,
    /// Largest corridor / full length ratio over every reference flight (`null`: none run).
    pub length_ratio_max: Option<f64>,
}

fn ms(started: Instant) -> f64 {
    started.elapsed().as_secs_f64() * 1e3
}

fn median(mut v: Vec<f64>) -> f64 {
    summarize(&mut v).median
}

/// Times the world load of `world` `loads` times.
fn load_figures(world: &World, config: &PlannerConfig, loads: usize) -> LoadFigures {
    let yaml = world.to_yaml();
    let (mut parse, mut index, mut total) = (Vec::new(), Vec::new(), Vec::new());
    let mut held = None;
    for _ in 0..loads.max(1) {
        let before = HEAP.current();
        let t = Instant::now();
        let Ok(w) = World::from_yaml(&yaml, "street grid") else {
            break;
        };
        let p = ms(t);
        let t2 = Instant::now();
        let planner = Planner::new(w, config.clone());
        let i = ms(t2);
        held = HEAP.is_fed().then(|| HEAP.current().saturating_sub(before));
        std::hint::black_box(&planner);
        parse.push(p);
        index.push(i);
        total.push(p + i);
    }
    LoadFigures {
        yaml_bytes: yaml.len(),
        parse_validate_ms: median(parse),
        index_ms: median(index),
        total_ms: median(total),
        planner_heap_bytes: held,
    }
}

/// Measures one size and kind: the flights on `planner`, then the reference on the first
/// `reference` of them with `full` (when given).
fn kind_figures(
    planner: &Planner,
    full: Option<&Planner>,
    kind: FlightKind,
    flights: &[Flight],
    reference: usize,
    budget_s: f64,
) -> KindFigures {
    let started = Instant::now();
    let (mut t, mut v, mut e, mut peak) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut lengths = Vec::new();
    let (mut failed, mut walk_flown) = (0, 0);
    let mut budget_stopped = false;
    for (k, f) in flights.iter().enumerate() {
        if k > 0 && started.elapsed().as_secs_f64() > budget_s {
            budget_stopped = true;
            break;
        }
        let (bytes, (elapsed, plan)) = HEAP.peak_during(|| {
            let t0 = Instant::now();
            let plan = planner.plan(f.start, f.goal);
            (ms(t0), plan)
        });
        match plan {
            Ok(p) => {
                t.push(elapsed);
                v.push(p.stats.vertices as f64);
                e.push(p.stats.edges as f64);
                peak.push(bytes as f64);
                lengths.push(Some(p.length));
                walk_flown += usize::from(!p.stats.fallback && !p.stats.detour_fallback);
            }
            Err(_) => {
                failed += 1;
                lengths.push(None);
            }
        }
    }
    let full_roadmap = match full {
        None => Reference::Skipped(NOT_AFFORDABLE),
        Some(full) => {
            let (mut ratio, mut ft, mut fe) = (Vec::new(), Vec::new(), Vec::new());
            for (f, len) in flights.iter().zip(&lengths).take(reference) {
                let Some(len) = len else { continue };
                let t0 = Instant::now();
                if let Ok(p) = full.plan(f.start, f.goal) {
                    ft.push(ms(t0));
                    fe.push(p.stats.edges as f64);
                    ratio.push(len / p.length);
                }
            }
            Reference::Measured {
                flights: ratio.len(),
                length_ratio: summarize(&mut ratio),
                full_plan_ms: summarize(&mut ft),
                full_edges: summarize(&mut fe),
            }
        }
    };
    KindFigures {
        kind,
        flights: t.len(),
        failed,
        budget_stopped,
        plan_ms: summarize(&mut t),
        walk_flown,
        roadmap_vertices: summarize(&mut v),
        roadmap_edges: summarize(&mut e),
        peak_heap_bytes: HEAP.is_fed().then(|| summarize(&mut peak)),
        full_roadmap,
    }
}

/// Measures the city of about `buildings` buildings.
pub fn size_figures(run: &CityRun, buildings: usize) -> SizeFigures {
    let seed = run
        .seed
        .wrapping_mul(1_000_003)
        .wrapping_add(buildings as u64);
    let world = street_grid(seed, &StreetGrid::with_buildings(buildings));
    let config = PlannerConfig::default();
    let world_load = load_figures(&world, &config, run.loads);
    let (xr, yr) = footprint(&world);
    let diagonal_m = (xr[1] - xr[0]).hypot(yr[1] - yr[0]);
    let drawn = world.obstacles.len();
    let full = (buildings <= run.reference_limit).then(|| {
        let cfg = PlannerConfig {
            corridor: false,
            ..PlannerConfig::default()
        };
        Planner::new(world.clone(), cfg)
    });
    let planner = Planner::new(world, config);
    let kinds: Vec<KindFigures> = FlightKind::ALL
        .iter()
        .enumerate()
        .map(|(i, &kind)| {
            let list = flights(&planner, seed, kind, run.flights[i]);
            let reference = run.reference_count(i, buildings);
            kind_figures(
                &planner,
                full.as_ref(),
                kind,
                &list,
                reference,
                run.budget_s,
            )
        })
        .collect();
    let length_ratio_max = kinds
        .iter()
        .filter_map(|k| match &k.full_roadmap {
            Reference::Measured {
                flights,
                length_ratio,
                ..
            } if *flights > 0 => Some(length_ratio.max),
            _ => None,
        })
        .reduce(f64::max);
    SizeFigures {
        buildings_asked: buildings,
        buildings: drawn,
        diagonal_m,
        world_load,
        kinds,
        length_ratio_max,
    }
}

#[cfg(test)]
#[path = "city_tests.rs"]
mod tests;
