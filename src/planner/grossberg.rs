//! The Grossberg shunting network of the paper (eq. 2–3), one neuron per roadmap vertex:
//!
//! `dx_i/dt = -A x_i + (B - x_i) (E_i + Σ_j w_ij x_j)`, `w_ij = mu / d_ij` over visibility
//! edges, `E_i = D / max(d_per,i, eps)` plus `E2` at the goal, where `d_per,i` is the distance
//! of vertex i from the line through start and goal.
//!
//! The steady state solves `x_i = B S_i / (A + S_i)` with `S_i = E_i + Σ_j w_ij x_j`; it is
//! reached by Gauss–Seidel sweeps of that fixed point (a contraction while Σ_j w_ij < A/B).
//! The start is where the vehicle is, not a candidate: it has no neuron (activity 0).
//! With `D > 0` every activity is at least `B E_min / (A + E_min)`, far above f64's range
//! limits, so nothing underflows however many hops the goal is away.

use std::ops::Range;

use super::visibility::{GOAL, Roadmap, START};
use crate::geometry::Vec3;

/// Network parameters; the defaults are the paper's.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NetworkParams {
    /// Passive decay rate A.
    pub a: f64,
    /// Upper bound of activity B.
    pub b: f64,
    /// Gain D of the closeness-to-line excitation E1.
    pub d: f64,
    /// Lateral weight scale mu (w_ij = mu / d_ij).
    pub mu: f64,
    /// Goal excitation E2.
    pub e2: f64,
    /// Floor on d_per in E1 (metres).
    pub d_per_min: f64,
    /// Relative change per sweep at which the network counts as settled.
    pub tolerance: f64,
    /// Sweep limit.
    pub max_iterations: usize,
}

impl Default for NetworkParams {
    fn default() -> Self {
        NetworkParams {
            a: 10.0,
            b: 1.0,
            d: 0.05,
            mu: 0.1,
            e2: 100.0,
            d_per_min: 1.0,
            tolerance: 1e-12,
            max_iterations: 500,
        }
    }
}

/// A network parameter out of its range; the message starts with the key (`network.mu is ...`).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum NetworkParamsError {
    /// A parameter that must be finite and above 0.
    #[error("network.{name} is {}; it must be a finite number > 0", skylane_model::show::num(*.value))]
    NotPositive {
        /// The parameter, e.g. `mu`.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// `max_iterations` outside 1..=100000.
    #[error("network.max_iterations must be in 1..=100000")]
    MaxIterations,
}

impl NetworkParams {
    /// Checks that every parameter is finite and in its range; names the first that is not.
    pub fn validate(&self) -> Result<(), NetworkParamsError> {
        let positive = [
            ("a", self.a),
            ("b", self.b),
            ("d", self.d),
            ("mu", self.mu),
            ("e2", self.e2),
            ("d_per_min", self.d_per_min),
            ("tolerance", self.tolerance),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(NetworkParamsError::NotPositive { name, value: v });
            }
        }
        if self.max_iterations == 0 || self.max_iterations > 100_000 {
            return Err(NetworkParamsError::MaxIterations);
        }
        Ok(())
    }
}

/// Settled activities.
#[derive(Debug, Clone)]
pub struct Activity {
    /// Activity per roadmap node (0 for the start and for dead nodes).
    pub x: Vec<f64>,
    /// Sweeps done.
    pub iterations: usize,
    /// Largest relative change in the last sweep.
    pub residual: f64,
}

/// External input E_i of every node, with `d_per` measured from the line through the UAV's
/// position `uav` and the goal.
pub fn excitation(map: &Roadmap, p: &NetworkParams, uav: &Vec3) -> Vec<f64> {
    let pts = map.points();
    let t = pts[GOAL];
    (0..pts.len())
        .map(|i| {
            if i == START || !map.is_alive(i) {
                return 0.0;
            }
            let e1 = p.d / distance_to_line(&pts[i], uav, &t).max(p.d_per_min);
            if i == GOAL { e1 + p.e2 } else { e1 }
        })
        .collect()
}

/// Runs the network to steady state for the UAV at the start, from rest.
pub fn settle(map: &Roadmap, p: &NetworkParams) -> Activity {
    let mut x = vec![0.0; map.points().len()];
    let (iterations, residual) = settle_into(map, p, &map.points()[START], &mut x);
    Activity {
        x,
        iterations,
        residual,
    }
}

/// Runs the network to steady state for the UAV at `uav`, starting from the activities in `x`
/// (a warm start after a move); returns the sweeps done and the last relative change. The
/// start has no neuron: its activity comes back 0.
pub fn settle_into(map: &Roadmap, p: &NetworkParams, uav: &Vec3, x: &mut [f64]) -> (usize, f64) {
    Weights::new(map, p).settle_into(map, p, uav, x)
}

/// The lateral weights `w_ij = mu / max(d_ij, d_per_min)` of one roadmap in flat arrays, in
/// the roadmap's edge order, computed once for all the settles of a walk. Each node's list is
/// padded with zero weights on the start (whose activity is 0) to a whole number of
/// [`LANES`], so that a sweep's sums run in lanes without a remainder loop.
#[derive(Debug, Clone)]
pub struct Weights {
    /// Node i's edges are `first[i]..first[i + 1]`.
    first: Vec<usize>,
    to: Vec<u32>,
    w: Vec<f64>,
    /// Per node, whether its activity stays below the goal's whatever the other activities
    /// (see [`Weights::below_goal`]).
    below_goal: Vec<bool>,
}

/// Terms summed side by side in a node's lateral input (see [`lateral`]).
const LANES: usize = 4;

impl Weights {
    /// The weights of `map` under `p`.
    pub fn new(map: &Roadmap, p: &NetworkParams) -> Self {
        let n = map.points().len();
        let mut first = Vec::with_capacity(n + 1);
        let m = (0..n)
            .map(|i| map.neighbours(i).len().next_multiple_of(LANES))
            .sum();
        let (mut to, mut w) = (Vec::with_capacity(m), Vec::with_capacity(m));
        first.push(0);
        for i in 0..n {
            for edge in map.neighbours(i) {
                to.push(edge.to);
                w.push(p.mu / edge.len.max(p.d_per_min));
            }
            while to.len() % LANES != 0 {
                to.push(START as u32);
                w.push(0.0);
            }
            first.push(to.len());
        }
        // x_i = B S_i / (A + S_i) grows with S_i, and S_i = E_i + Σ w_ij x_j is at most
        // D / d_per_min + B Σ w_ij (every x_j < B), while the goal's S is at least E2. The
        // margin is on the activities, which the walk compares: with A far below E2 both
        // round to B, and no node counts as below (the rounding of S and of x is some
        // 1e-14 at most, far inside the margin).
        let activity = |s: f64| p.b * s / (p.a + s);
        let goal_least = activity(p.e2) * (1.0 - 1e-9);
        let e1_max = p.d / p.d_per_min;
        let below_goal = (0..n)
            .map(|i| {
                let sum: f64 = w[first[i]..first[i + 1]].iter().sum();
                i != GOAL && activity(e1_max + p.b * sum) < goal_least
            })
            .collect();
        Weights {
            first,
            to,
            w,
            below_goal,
        }
    }

    /// Whether node `i`'s settled activity is below the goal's however the network settles:
    /// the activity of its largest possible input is below that of the goal's smallest, by a
    /// relative margin of 1e-9 (far above the rounding of either).
    pub fn below_goal(&self, i: usize) -> bool {
        self.below_goal.get(i).copied().unwrap_or(false)
    }

    /// [`settle_into`] with these weights (made from `map` and `p`).
    pub fn settle_into(
        &self,
        map: &Roadmap,
        p: &NetworkParams,
        uav: &Vec3,
        x: &mut [f64],
    ) -> (usize, f64) {
        self.settle_window(map, p, uav, x, 0..map.points().len())
    }

    /// [`Weights::settle_into`] over the goal's neuron and those of `nodes` only: the others
    /// keep their activities in `x` (their input to the window's neurons is read as it is).
    /// Over every node it is the whole network's settle.
    pub fn settle_window(
        &self,
        map: &Roadmap,
        p: &NetworkParams,
        uav: &Vec3,
        x: &mut [f64],
        nodes: Range<usize>,
    ) -> (usize, f64) {
        let pts = map.points();
        let t = pts[GOAL];
        let n = pts
            .len()
            .min(x.len())
            .min(self.first.len().saturating_sub(1));
        // The goal first, then the window in order (the whole network's order: start, goal,
        // the rest), each with its external input.
        let lo = nodes.start.max(GOAL + 1);
        let hi = nodes.end.min(n);
        let live: Vec<(usize, f64)> = std::iter::once(GOAL)
            .filter(|&g| g < n)
            .chain(lo..hi.max(lo))
            .filter(|&i| map.is_alive(i))
            .map(|i| {
                let e1 = p.d / distance_to_line(&pts[i], uav, &t).max(p.d_per_min);
                (i, if i == GOAL { e1 + p.e2 } else { e1 })
            })
            .collect();
        let mut residual = f64::INFINITY;
        let mut iterations = 0;
        // The activities in a power-of-two array, read at `to & mask`: an index that is
        // provably in bounds, so the sweep's reads need no bounds check (a quarter of its
        // instructions). The array covers every roadmap node (a `to` is below the roadmap's
        // size), so the mask changes no index; nodes past a shorter `x` read 0.
        let mask = pts.len().max(n).next_power_of_two().max(1) - 1;
        let mut act = vec![0.0; mask + 1];
        act[..n].copy_from_slice(&x[..n]);
        act[START] = 0.0; // no neuron; the padding's terms read it
        let act = &mut act[..=mask];
        while iterations < p.max_iterations && residual > p.tolerance {
            iterations += 1;
            residual = 0.0;
            for &(i, e) in &live {
                let span = self.first[i]..self.first[i + 1];
                let s = e + lateral(&self.w[span.clone()], &self.to[span], act, mask);
                let new = p.b * s / (p.a + s);
                let change = (new - act[i]).abs() / new.max(f64::MIN_POSITIVE);
                // `residual.max(change)`: `residual` is never NaN and a NaN `change` leaves
                // it, as `max` would, with one comparison instead of a NaN-aware sequence.
                if change > residual {
                    residual = change;
                }
                act[i] = new;
            }
        }
        x[..n].copy_from_slice(&act[..n]);
        (iterations, residual)
    }
}

/// `Σ_k w[k] x[to[k]]` over whole [`LANES`] (the lists are padded), in four running sums
/// added at the end: one sum would chain every addition on the one before (four cycles
/// each, most of a sweep's time). The order differs from [`total_input`]'s left-to-right
/// sum only by rounding, a few units in the last place.
#[inline(always)]
fn lateral(w: &[f64], to: &[u32], x: &[f64], mask: usize) -> f64 {
    let x = &x[..=mask];
    let mut sum = [0.0f64; LANES];
    for (w, t) in w.chunks_exact(LANES).zip(to.chunks_exact(LANES)) {
        for k in 0..LANES {
            sum[k] += w[k] * x[t[k] as usize & mask];
        }
    }
    (sum[0] + sum[1]) + (sum[2] + sum[3])
}

/// `S_i = E_i + Σ_j w_ij x_j`.
fn total_input(map: &Roadmap, p: &NetworkParams, e: &[f64], x: &[f64], i: usize) -> f64 {
    let lateral: f64 = map
        .neighbours(i)
        .iter()
        .map(|edge| p.mu / edge.len.max(p.d_per_min) * x[edge.to as usize])
        .sum();
    e[i] + lateral
}

/// Right-hand side of eq. 2 at `x` for node `i` (0 at steady state).
pub fn rate(map: &Roadmap, p: &NetworkParams, uav: &Vec3, x: &[f64], i: usize) -> f64 {
    let e = excitation(map, p, uav);
    let s = total_input(map, p, &e, x, i);
    -p.a * x[i] + (p.b - x[i]) * s
}

/// Distance from `p` to the line through `s` and `t` (to `s` when they coincide).
pub fn distance_to_line(p: &Vec3, s: &Vec3, t: &Vec3) -> f64 {
    let d = t - s;
    let len = d.norm();
    if len < 1e-9 {
        return (p - s).norm();
    }
    (p - s).cross(&d).norm() / len
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::index::BoxIndex;
    use crate::planner::vertices::VertexMode;
    use crate::planner::visibility::VertexSpec;
    use crate::world::{RandomCity, random_city};

    fn city_map() -> Roadmap {
        let w = random_city(21, &RandomCity::with_density(40));
        let idx = BoxIndex::new(w.buffered());
        let spec = VertexSpec {
            mode: VertexMode::Corners,
            spacing: 0.0,
            bound: f64::INFINITY,
            corridor: None,
        };
        Roadmap::build(
            &idx,
            Vec3::new(-20.0, -20.0, 25.0),
            Vec3::new(1200.0, 1250.0, 20.0),
            spec,
        )
    }

    #[test]
    fn settled_activities_satisfy_the_fixed_point() {
        let map = city_map();
        let p = NetworkParams::default();
        let act = settle(&map, &p);
        assert!(act.residual <= p.tolerance, "residual {}", act.residual);
        assert!(act.iterations < p.max_iterations);
        for i in 1..map.points().len() {
            let r = rate(&map, &p, &map.points()[START], &act.x, i);
            // |dx/dt| relative to the size of the terms in eq. 2
            assert!(
                r.abs() <= 1e-9 * (p.a * act.x[i]).max(1e-12),
                "node {i}: rate {r}"
            );
            assert!(act.x[i] > 0.0 && act.x[i] < p.b);
        }
    }

    #[test]
    fn the_flat_weights_settle_like_the_plain_sweep() {
        let map = city_map();
        let p = NetworkParams::default();
        // The plain Gauss-Seidel sweep over the roadmap's own edge lists.
        let plain = |uav: &Vec3, x: &mut [f64]| {
            let e = excitation(&map, &p, uav);
            let (mut residual, mut iterations) = (f64::INFINITY, 0);
            while iterations < p.max_iterations && residual > p.tolerance {
                iterations += 1;
                residual = 0.0;
                for i in 1..e.len() {
                    let s = total_input(&map, &p, &e, x, i);
                    let new = p.b * s / (p.a + s);
                    residual = residual.max((new - x[i]).abs() / new.max(f64::MIN_POSITIVE));
                    x[i] = new;
                }
            }
            (iterations, residual)
        };
        let w = Weights::new(&map, &p);
        let (mut a, mut b) = (vec![0.0; map.points().len()], vec![0.0; map.points().len()]);
        // From rest, then warm-started from elsewhere, as the receding walk does.
        for uav in [map.points()[START], map.points()[map.points().len() / 2]] {
            let ((it_a, r_a), (it_b, r_b)) =
                (w.settle_into(&map, &p, &uav, &mut a), plain(&uav, &mut b));
            assert!(it_a.abs_diff(it_b) <= 1, "sweeps {it_a} vs {it_b}");
            assert!(r_a <= p.tolerance && r_b <= p.tolerance);
            for (xa, xb) in a.iter().zip(&b) {
                assert!((xa - xb).abs() <= 1e-11 * xb, "{xa} vs {xb}");
            }
        }
    }

    #[test]
    fn the_goal_is_the_most_active_neuron() {
        let map = city_map();
        let act = settle(&map, &NetworkParams::default());
        let best = (0..act.x.len())
            .max_by(|&a, &b| act.x[a].total_cmp(&act.x[b]))
            .unwrap();
        assert_eq!(best, GOAL);
        assert_eq!(act.x[START], 0.0);
    }

    #[test]
    fn validate_names_the_bad_parameter() {
        let p = NetworkParams {
            mu: f64::NAN,
            ..Default::default()
        };
        assert!(matches!(
            p.validate(),
            Err(NetworkParamsError::NotPositive { name: "mu", .. })
        ));
        assert!(NetworkParams::default().validate().is_ok());
    }

    #[test]
    fn line_distance() {
        let (s, t) = (Vec3::zeros(), Vec3::new(10.0, 0.0, 0.0));
        assert!((distance_to_line(&Vec3::new(3.0, 4.0, 0.0), &s, &t) - 4.0).abs() < 1e-12);
        assert!((distance_to_line(&Vec3::new(3.0, 4.0, 0.0), &s, &s) - 5.0).abs() < 1e-12);
    }
}
