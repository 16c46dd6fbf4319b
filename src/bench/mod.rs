//! Benchmarks behind `skylane bench`: planning time and path quality on seeded random cities
//! (`planner`), MPC tick times in a closed-loop flight (`mpc`), street-grid cities of up to
//! 32,000 buildings (`city`, `--city-scale`, with its tables in `city_table` and the heap
//! meter the binary's allocator feeds in `meter`). Wall-clock measurement lives here, at the
//! edge, never in the pure cores or in tests.
//!
//! May import: `config`, `daemon`, `mpc`, `planner`, `sim` and the model crate (it measures
//! them); only the CLI imports it.

mod city;
mod city_table;
mod daemon;
mod meter;
mod mpc;
mod planner;

pub use city::{
    CITY_SIZES, CityRun, Flight, FlightKind, KindFigures, LoadFigures, NOT_AFFORDABLE,
    REFERENCE_LIMIT, Reference, SizeFigures, flights, size_figures,
};
pub use city_table::{RandomFigure, city_table};
pub use daemon::daemon_figures;
pub use meter::{HEAP, HeapMeter, meter_cost_ns};
pub use mpc::mpc_ticks;
pub use planner::{Case, cases, plan_times, quality};

use serde::Serialize;

/// Median and 99th percentile of a sample (microseconds or a ratio).
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct Summary {
    /// 50th percentile.
    pub median: f64,
    /// 99th percentile (nearest rank).
    pub p99: f64,
    /// Largest value.
    pub max: f64,
    /// Sample size.
    pub n: usize,
}

/// Summarises `v` (sorted in place); all zeros for an empty sample.
pub fn summarize(v: &mut [f64]) -> Summary {
    if v.is_empty() {
        return Summary {
            median: 0.0,
            p99: 0.0,
            max: 0.0,
            n: 0,
        };
    }
    v.sort_by(f64::total_cmp);
    let rank = |q: f64| v[((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1];
    Summary {
        median: rank(0.5),
        p99: rank(0.99),
        max: v[v.len() - 1],
        n: v.len(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_uses_nearest_rank() {
        let mut v: Vec<f64> = (1..=100).rev().map(f64::from).collect();
        let s = summarize(&mut v);
        assert_eq!((s.median, s.p99, s.max, s.n), (50.0, 99.0, 100.0, 100));
        assert_eq!(summarize(&mut []).n, 0);
    }
}
