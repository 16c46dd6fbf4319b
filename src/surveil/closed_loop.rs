//! The offline closed loop of the fleet: the exact kinematics stepped at the record rate, the
//! guidance called at its own period (its wall time measured on a clock the caller passes),
//! and the result judged with the exact camera: coverage by at least one UAV, its 30 s moving
//! average, no-fly-zone entries, separation. [`fly_compared`] also times a second planner
//! (the exact-model optimiser) on the same replans, so a speed-up is read from one run.

use std::time::Duration;

use serde::Serialize;
use skylane_model::fixed_wing::{FwControl, FwState};

use super::{Guidance, Scenario};

/// Seconds between recorded samples.
pub const RECORD_DT: f64 = 0.1;
/// Width of the moving-average coverage window, seconds.
pub const WINDOW_S: f64 = 30.0;

/// One UAV at one instant.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct VehicleSample {
    /// Position (north, east, up), metres.
    pub pos: [f64; 3],
    /// Velocity (north, east, up), m/s.
    pub vel: [f64; 3],
    /// Heading, radians from north toward east.
    pub heading: f64,
    /// Bank, radians, right wing down positive.
    pub bank: f64,
    /// Airspeed, m/s.
    pub speed: f64,
    /// Commanded longitudinal acceleration, m/s².
    pub accel_cmd: f64,
    /// Commanded bank, radians.
    pub bank_cmd: f64,
    /// The exact camera sees the target.
    pub in_view: bool,
}

/// The fleet at one instant.
#[derive(Debug, Clone, Serialize)]
pub struct Step {
    /// Time, seconds.
    pub t: f64,
    /// Target position (north, east, up), metres.
    pub target: [f64; 3],
    /// Every UAV, in fleet order.
    pub vehicles: Vec<VehicleSample>,
}

/// Minimum and mean of a series.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct MinMean {
    /// Smallest value.
    pub min: f64,
    /// Mean value.
    pub mean: f64,
}

/// Guidance wall time per call.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct PlanTime {
    /// Mean, milliseconds.
    pub mean: f64,
    /// 99th percentile, milliseconds.
    pub p99: f64,
    /// Maximum, milliseconds.
    pub max: f64,
    /// Number of calls.
    pub calls: usize,
}

/// Judgement of a run.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Fraction of samples with the target in view of at least one UAV.
    pub coverage: f64,
    /// Trailing 30 s moving average of the coverage (full windows only).
    pub coverage_30s: MinMean,
    /// Each UAV's own fraction of samples with the target in view.
    pub coverage_by_vehicle: Vec<f64>,
    /// Guidance wall time.
    pub plan_time_ms: PlanTime,
    /// The exact-model optimiser's wall time on the same replans (fleet states and times),
    /// its plans discarded: only with `--compare-exact` ([`fly_compared`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plan_time_exact_ms: Option<PlanTime>,
    /// Samples with a UAV inside a no-fly zone.
    pub no_fly_violations: usize,
    /// Smallest distance between two UAVs, metres (infinite with one UAV).
    pub min_separation: f64,
    /// Slowest and fastest airspeed flown, m/s.
    pub speed_range: [f64; 2],
    /// Largest bank magnitude flown, radians.
    pub max_bank: f64,
    /// Simulated seconds.
    pub duration: f64,
}

/// A finished run.
#[derive(Debug, Clone, Serialize)]
pub struct Run {
    /// Every recorded sample.
    pub trajectory: Vec<Step>,
    /// The judgement.
    pub summary: Summary,
}

/// A monotonic clock: the time since some fixed instant (the CLI passes the wall clock,
/// tests [`no_clock`]).
pub type Stopwatch<'a> = &'a dyn Fn() -> Duration;

/// A clock that never moves: replan times are all zero.
pub fn no_clock() -> Duration {
    Duration::ZERO
}

/// Fly `scenario` for `duration` seconds under `guidance`; replans are timed on `clock`.
pub fn fly(
    scenario: &Scenario,
    guidance: &mut dyn Guidance,
    duration: f64,
    clock: Stopwatch<'_>,
) -> Run {
    fly_inner(scenario, guidance, None, duration, clock)
}

/// As [`fly`], and after every replan of `guidance` (outside its timing) `exact` is called on
/// the same fleet state and time; its replans are timed into
/// [`Summary::plan_time_exact_ms`] and its controls discarded, so the flight is the one
/// `guidance` alone flies (`exact` does warm-start from its own previous plans, as it would
/// flying alone).
pub fn fly_compared(
    scenario: &Scenario,
    guidance: &mut dyn Guidance,
    exact: &mut dyn Guidance,
    duration: f64,
    clock: Stopwatch<'_>,
) -> Run {
    fly_inner(scenario, guidance, Some(exact), duration, clock)
}

fn fly_inner(
    scenario: &Scenario,
    guidance: &mut dyn Guidance,
    mut exact: Option<&mut dyn Guidance>,
    duration: f64,
    clock: Stopwatch<'_>,
) -> Run {
    let steps = (duration / RECORD_DT).round().max(0.0) as usize;
    let per_call = ((guidance.period() / RECORD_DT).round() as usize).max(1);
    let mut fleet: Vec<FwState> = scenario.starts.clone();
    let mut controls = vec![FwControl::default(); fleet.len()];
    let mut times = Vec::new();
    let mut exact_times = Vec::new();
    let mut trajectory = Vec::with_capacity(steps + 1);
    for k in 0..=steps {
        let t = k as f64 * RECORD_DT;
        if k < steps && k % per_call == 0 {
            // Planned in the air mass (in still air, the ground itself).
            let air = scenario.seen_from_the_air(t);
            let started = clock();
            let c = guidance.controls(t, &fleet, &air);
            if guidance.replanned() {
                times.push(clock().saturating_sub(started).as_secs_f64() * 1e3);
                if let Some(e) = exact.as_deref_mut() {
                    let started = clock();
                    e.controls(t, &fleet, &air);
                    if e.replanned() {
                        exact_times.push(clock().saturating_sub(started).as_secs_f64() * 1e3);
                    }
                }
            }
            controls = c.into_iter().map(|c| scenario.limits.clamp(c)).collect();
            controls.resize(fleet.len(), FwControl::default());
        }
        trajectory.push(record(scenario, t, &fleet, &controls));
        if k < steps {
            let [wn, we] = scenario.wind;
            for (s, c) in fleet.iter_mut().zip(&controls) {
                *s = s.step(*c, &scenario.limits, RECORD_DT);
                // The ground track: the air's motion on top of the airspeed's.
                s.x += wn * RECORD_DT;
                s.y += we * RECORD_DT;
            }
        }
    }
    let mut summary = judge(scenario, &trajectory, &times, duration);
    if exact.is_some() {
        summary.plan_time_exact_ms = Some(plan_time(&exact_times));
    }
    Run {
        trajectory,
        summary,
    }
}

fn record(scenario: &Scenario, t: f64, fleet: &[FwState], controls: &[FwControl]) -> Step {
    let [tx, ty] = scenario.target_at(t);
    let vehicles = fleet
        .iter()
        .zip(controls)
        .map(|(s, c)| {
            let (vn, ve) = s.velocity();
            VehicleSample {
                pos: [s.x, s.y, scenario.altitude],
                vel: [vn, ve, 0.0],
                heading: s.psi,
                bank: s.phi,
                speed: s.v,
                accel_cmd: c.accel,
                bank_cmd: c.bank,
                in_view: scenario.sees(s, t),
            }
        })
        .collect();
    Step {
        t,
        target: [tx, ty, 0.0],
        vehicles,
    }
}

fn judge(scenario: &Scenario, traj: &[Step], times: &[f64], duration: f64) -> Summary {
    let n = traj.len().max(1) as f64;
    let seen: Vec<bool> = traj
        .iter()
        .map(|s| s.vehicles.iter().any(|v| v.in_view))
        .collect();
    let coverage = seen.iter().filter(|&&b| b).count() as f64 / n;
    let m = traj.first().map_or(0, |s| s.vehicles.len());
    let coverage_by_vehicle = (0..m)
        .map(|i| traj.iter().filter(|s| s.vehicles[i].in_view).count() as f64 / n)
        .collect();
    let mut no_fly_violations = 0;
    let mut min_separation = f64::INFINITY;
    let (mut v_lo, mut v_hi, mut max_bank) = (f64::INFINITY, 0.0f64, 0.0f64);
    for s in traj {
        for (i, a) in s.vehicles.iter().enumerate() {
            if scenario
                .zones
                .iter()
                .any(|z| z.contains(a.pos[0], a.pos[1]))
            {
                no_fly_violations += 1;
            }
            v_lo = v_lo.min(a.speed);
            v_hi = v_hi.max(a.speed);
            max_bank = max_bank.max(a.bank.abs());
            for b in &s.vehicles[i + 1..] {
                let d = (a.pos[0] - b.pos[0]).hypot(a.pos[1] - b.pos[1]);
                min_separation = min_separation.min(d);
            }
        }
    }
    Summary {
        coverage,
        coverage_30s: moving_average(&seen),
        coverage_by_vehicle,
        plan_time_ms: plan_time(times),
        plan_time_exact_ms: None,
        no_fly_violations,
        min_separation,
        speed_range: [v_lo, v_hi],
        max_bank,
        duration,
    }
}

/// Trailing moving average of a boolean series over [`WINDOW_S`], full windows only.
fn moving_average(seen: &[bool]) -> MinMean {
    let w = (WINDOW_S / RECORD_DT).round() as usize;
    if seen.len() < w {
        let c = seen.iter().filter(|&&b| b).count() as f64 / seen.len().max(1) as f64;
        return MinMean { min: c, mean: c };
    }
    let mut inside = seen[..w].iter().filter(|&&b| b).count();
    let (mut min, mut sum, mut count) = (inside, inside, 1usize);
    for k in w..seen.len() {
        inside = inside + seen[k] as usize - seen[k - w] as usize;
        min = min.min(inside);
        sum += inside;
        count += 1;
    }
    MinMean {
        min: min as f64 / w as f64,
        mean: sum as f64 / (count * w) as f64,
    }
}

fn plan_time(times: &[f64]) -> PlanTime {
    if times.is_empty() {
        return PlanTime {
            mean: 0.0,
            p99: 0.0,
            max: 0.0,
            calls: 0,
        };
    }
    let mut sorted = times.to_vec();
    sorted.sort_by(f64::total_cmp);
    let p99 = sorted[((sorted.len() - 1) as f64 * 0.99).round() as usize];
    PlanTime {
        mean: times.iter().sum::<f64>() / times.len() as f64,
        p99,
        max: sorted[sorted.len() - 1],
        calls: times.len(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use skylane_model::world::World;

    struct Hold(FwControl);
    impl Guidance for Hold {
        fn period(&self) -> f64 {
            1.0
        }
        fn controls(&mut self, _: f64, f: &[FwState], _: &Scenario) -> Vec<FwControl> {
            vec![self.0; f.len()]
        }
    }

    /// Wind is a change of frame: a stationary target in a wind `w` is, to the fleet, a calm
    /// target moving at `-w`. The same law flown both ways keeps the same track relative to
    /// the target, the same headings and the same view.
    #[test]
    fn a_fleet_in_wind_flies_as_it_would_round_a_target_moving_against_the_wind() {
        let world = World::from_boxes(0.0, []);
        let mut windy = Scenario::new(2, [0.0, 0.0], [0.0, 0.0], &world);
        windy.wind = [8.0, -3.0];
        let moving = Scenario::new(2, [0.0, 0.0], [-8.0, 3.0], &world);
        // The law tuned for the frame it flies in (the air mass: a moving target).
        let fly_law = |sc: &Scenario| {
            let mut law = crate::surveil::baseline::OrbitBaseline::new(&sc.seen_from_the_air(0.0));
            fly(sc, &mut law, 20.0, &no_clock)
        };
        let (a, b) = (fly_law(&windy), fly_law(&moving));
        let mut worst = 0.0f64;
        for (sa, sb) in a.trajectory.iter().zip(&b.trajectory) {
            for (va, vb) in sa.vehicles.iter().zip(&sb.vehicles) {
                for c in 0..2 {
                    let ra = va.pos[c] - sa.target[c];
                    let rb = vb.pos[c] - sb.target[c];
                    worst = worst.max((ra - rb).abs());
                }
                assert!(
                    (va.heading - vb.heading).abs() < 1e-6,
                    "at {} s: {} {} {:?} {:?}",
                    sa.t,
                    va.heading,
                    vb.heading,
                    va.pos,
                    vb.pos
                );
                assert_eq!(va.in_view, vb.in_view, "at {} s", sa.t);
            }
        }
        assert!(worst < 1e-6, "{worst} m apart");
        // And the wind shows on the ground: the windy fleet drifted 8 m/s north of its air
        // track, the target stayed put.
        let last = a.trajectory.last().map(|s| s.target);
        assert_eq!(last, Some([0.0, 0.0, 0.0]));
    }

    #[test]
    fn a_steady_turn_around_the_target_keeps_it_in_view() {
        // A right turn whose centre is the target: the target sits out of the right wing, at
        // radius R and 100 m below: in view when atan(100/R) is within 20° of 30° + bank.
        let world = World::from_boxes(0.0, []);
        let bank = 25f64.to_radians();
        let v = 20.0;
        let r = v * v / (9.81 * bank.tan());
        let mut sc = Scenario::new(1, [0.0, 0.0], [0.0, 0.0], &world);
        sc.starts = vec![FwState {
            x: 0.0,
            y: -r,
            v,
            psi: 0.0,
            phi: bank,
        }];
        let run = fly(
            &sc,
            &mut Hold(FwControl { accel: 0.0, bank }),
            60.0,
            &no_clock,
        );
        assert!(run.summary.coverage > 0.99, "{:?}", run.summary);
        assert_eq!(run.trajectory.len(), 601);
        assert!(run.summary.min_separation.is_infinite());
    }

    /// Holds its controls and counts its calls; replans on every call.
    struct Counted(usize);
    impl Guidance for Counted {
        fn period(&self) -> f64 {
            1.0
        }
        fn controls(&mut self, _: f64, f: &[FwState], _: &Scenario) -> Vec<FwControl> {
            self.0 += 1;
            vec![FwControl::default(); f.len()]
        }
    }

    #[test]
    fn a_compared_run_times_the_second_planner_on_the_same_replans_and_flies_the_first() {
        let sc = Scenario::new(2, [0.0, 0.0], [0.0, 0.0], &World::from_boxes(0.0, []));
        let hold = FwControl {
            accel: 0.0,
            bank: 0.2,
        };
        let alone = fly(&sc, &mut Hold(hold), 20.0, &no_clock);
        let mut other = Counted(0);
        let run = fly_compared(&sc, &mut Hold(hold), &mut other, 20.0, &no_clock);
        assert_eq!(other.0, 20);
        let exact = run.summary.plan_time_exact_ms.unwrap();
        assert_eq!(exact.calls, run.summary.plan_time_ms.calls);
        assert_eq!(run.summary.coverage, alone.summary.coverage);
        let last = |r: &Run| r.trajectory.last().unwrap().vehicles[1].pos;
        assert_eq!(last(&run), last(&alone));
        assert!(alone.summary.plan_time_exact_ms.is_none());
        let json = serde_json::to_value(&alone.summary).unwrap();
        assert!(json.get("plan_time_exact_ms").is_none());
    }

    #[test]
    fn moving_average_uses_full_windows() {
        let w = (WINDOW_S / RECORD_DT) as usize;
        let mut seen = vec![true; 2 * w];
        seen[..w / 2].iter_mut().for_each(|b| *b = false);
        let m = moving_average(&seen);
        assert!((m.min - 0.5).abs() < 1e-12 && m.mean > 0.5);
    }
}
