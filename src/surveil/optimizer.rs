//! The receding-horizon fleet planner: every segment it optimises every UAV's controls over
//! the horizon (see [`super::horizon`]) from a handful of starts (the previous plan shifted by
//! one segment, the orbit baseline's rollout, constant turns) and flies the first segment.

use skylane_model::fixed_wing::{FwControl, FwState};

use super::baseline::OrbitBaseline;
use super::descent::descend;
use super::horizon::{Objective, Problem, Workspace};
use super::models::{ExactSegment, ExactView, Networks, SUBSAMPLES, SegmentModel, ViewModel};
use super::weights::Weights;
use super::{Guidance, Scenario};

/// Which models the planner differentiates.
#[derive(Debug, Clone)]
pub enum Backend {
    /// The trained networks (the paper's method).
    Networks(Box<Networks>),
    /// The exact kinematics and camera, differentiated by finite differences.
    Exact,
}

/// Planner settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannerConfig {
    /// Nodes of the horizon (segments + 1), 2..=33.
    pub nodes: usize,
    /// Horizon length, seconds.
    pub horizon_s: f64,
    /// Segments after the horizon that hold its last controls (see [`Problem::tail`]).
    pub tail: usize,
    /// Starts that are optimised (the best by cost among the candidates).
    pub starts: usize,
    /// Projected-gradient iterations per start.
    pub iterations: usize,
    /// Objective weights.
    pub weights: Weights,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        PlannerConfig {
            nodes: 9,
            horizon_s: 16.0,
            tail: 0,
            starts: 3,
            iterations: 40,
            weights: Weights::default(),
        }
    }
}

/// Why a planner cannot be built.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PlannerError {
    /// Nodes out of range.
    #[error("--nodes {0} must be 2..=33")]
    Nodes(usize),
    /// Horizon out of range.
    #[error("--horizon {} s must be finite and in 1..=120 s", skylane_model::show::num(*.0))]
    Horizon(f64),
    /// The segment the networks were trained for differs from horizon / (nodes - 1).
    #[error(
        "the segment of {nodes} nodes over {horizon} s is {segment:.3} s but the networks were \
         trained for {trained:.3} s segments: choose --horizon {suggest} or retrain with \
         `skylane train --segment {segment:.3}`"
    )]
    Segment {
        /// Nodes asked for.
        nodes: usize,
        /// Horizon asked for.
        horizon: f64,
        /// The resulting segment.
        segment: f64,
        /// The networks' segment.
        trained: f64,
        /// A horizon that matches.
        suggest: f64,
    },
    /// The camera height differs from the view network's.
    #[error(
        "the view network was trained for a camera {trained} m above the target, the scenario \
         flies at {altitude} m: retrain with `skylane train --height {altitude}`"
    )]
    Height {
        /// Scenario altitude.
        altitude: f64,
        /// The network's height.
        trained: f64,
    },
}

/// The optimising fleet guidance: the first UAV keeps the orbit law (a feedback law holds a
/// settled orbit better than open-loop segments do), and every segment the others' controls
/// over the horizon are optimised to fill the orbiter's gaps (taking turns), around its
/// predicted track. A single UAV is optimised alone.
#[derive(Debug)]
pub struct FleetPlanner {
    cfg: PlannerConfig,
    backend: Backend,
    segment_s: f64,
    plan: Vec<f64>,
    ws: Workspace,
    orbit: Option<OrbitBaseline>,
    plan_t: f64,
    next_replan: f64,
    replanned: bool,
}

/// A rollout of the orbit law: segment-averaged controls and sample states per UAV.
struct Rollout {
    z: Vec<Vec<f64>>,
    samples: Vec<Vec<[f64; 4]>>,
}

impl FleetPlanner {
    /// A planner for `scenario`; checks that the networks fit the horizon and the altitude.
    pub fn new(
        cfg: PlannerConfig,
        backend: Backend,
        scenario: &Scenario,
    ) -> Result<Self, PlannerError> {
        if !(2..=33).contains(&cfg.nodes) {
            return Err(PlannerError::Nodes(cfg.nodes));
        }
        if !(cfg.horizon_s.is_finite() && (1.0..=120.0).contains(&cfg.horizon_s)) {
            return Err(PlannerError::Horizon(cfg.horizon_s));
        }
        let segment_s = cfg.horizon_s / (cfg.nodes - 1) as f64;
        if let Backend::Networks(n) = &backend {
            if (n.segment_s - segment_s).abs() > 1e-6 {
                return Err(PlannerError::Segment {
                    nodes: cfg.nodes,
                    horizon: cfg.horizon_s,
                    segment: segment_s,
                    trained: n.segment_s,
                    suggest: n.segment_s * (cfg.nodes - 1) as f64,
                });
            }
            if (n.height - scenario.altitude).abs() > 1e-6 {
                return Err(PlannerError::Height {
                    altitude: scenario.altitude,
                    trained: n.height,
                });
            }
        }
        Ok(FleetPlanner {
            cfg,
            backend,
            segment_s,
            plan: Vec::new(),
            ws: Workspace::default(),
            orbit: Some(OrbitBaseline::new(scenario)),
            plan_t: 0.0,
            next_replan: f64::NEG_INFINITY,
            replanned: false,
        })
    }

    /// Segment length, seconds.
    pub fn segment_s(&self) -> f64 {
        self.segment_s
    }

    /// The current plan: per UAV, one control per segment of the horizon.
    pub fn planned_controls(&self, scenario: &Scenario) -> Vec<Vec<FwControl>> {
        let segments = self.cfg.nodes - 1;
        self.plan
            .chunks(2 * segments)
            .map(|z| z.chunks(2).map(|u| to_control(u, scenario)).collect())
            .collect()
    }

    /// UAVs that keep an orbit (the first one when the fleet has two or more); the others are
    /// optimised around them.
    pub fn orbiters(&self, fleet: usize) -> usize {
        usize::from(fleet > 1)
    }

    /// Optimise the horizon of the free UAVs from `fleet` at time `t`, around the orbiters'
    /// rollout; returns the plan's cost.
    pub fn replan(&mut self, t: f64, fleet: &[FwState], scenario: &Scenario) -> f64 {
        let k = self.orbiters(fleet.len());
        let orbit = self.orbit_rollout(t, fleet, scenario);
        let problem = Problem {
            fleet: &fleet[k..],
            target: scenario.target_at(t),
            target_velocity: scenario.target_velocity,
            zones: &scenario.zones,
            zone_drift: scenario.zone_drift,
            segments: self.cfg.nodes - 1,
            tail: self.cfg.tail,
            segment_s: self.segment_s,
            limits: scenario.limits,
            weights: self.weights(k),
            fixed: &orbit.samples[..k],
        };
        let exact_seg = ExactSegment {
            segment_s: self.segment_s,
            limits: scenario.limits,
        };
        let exact_view = ExactView {
            camera: scenario.camera,
            height: scenario.altitude,
        };
        let (seg, view): (&dyn SegmentModel, &dyn ViewModel) = match &self.backend {
            Backend::Networks(n) => (&n.segment, &n.view),
            Backend::Exact => (&exact_seg, &exact_view),
        };
        let candidates = self.candidates(&orbit.z[k..]);
        let mut objective = Objective::new(&problem, seg, view, &mut self.ws);
        let mut scored: Vec<(f64, Vec<f64>)> = candidates
            .into_iter()
            .map(|z| (objective.evaluate(&z, None), z))
            .collect();
        scored.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut best = (f64::INFINITY, Vec::new());
        for (_, z0) in scored.into_iter().take(self.cfg.starts.max(1)) {
            let solved = descend(z0, self.cfg.iterations, |z, g| objective.evaluate(z, g));
            if solved.0 < best.0 {
                best = solved;
            }
        }
        self.plan = best.1;
        best.0
    }

    /// The objective's weights with `k` orbiters: the approach's leash until every orbiter
    /// has had the target in view (until then only the free UAVs can see it), the settled
    /// one after and for a lone UAV.
    fn weights(&self, k: usize) -> Weights {
        let on_station = self
            .orbit
            .as_ref()
            .is_some_and(|o| o.acquired.len() >= k && o.acquired[..k].iter().all(|&a| a));
        if k > 0 && !on_station {
            self.cfg.weights.approaching()
        } else {
            self.cfg.weights
        }
    }

    /// Starting points: the previous plan shifted by a segment, the orbit law's rollout, and
    /// per UAV constant hard/no turns at full speed, mixed across the fleet.
    fn candidates(&self, orbit: &[Vec<f64>]) -> Vec<Vec<f64>> {
        let segments = self.cfg.nodes - 1;
        let nv = 2 * segments;
        let m = orbit.len();
        let mut per_uav: Vec<Vec<Vec<f64>>> = orbit.iter().map(|z| vec![z.clone()]).collect();
        if self.plan.len() == m * nv {
            for (i, z) in self.plan.chunks(nv).enumerate() {
                let mut s = z[2..].to_vec();
                s.extend_from_slice(&z[nv - 2..]);
                per_uav[i].push(s);
            }
        }
        for options in &mut per_uav {
            for bank in [-1.0, 0.0, 1.0] {
                options.push([1.0, bank].repeat(segments));
            }
        }
        // Every combination across the fleet, capped so large fleets stay cheap.
        let mut out: Vec<Vec<f64>> = vec![Vec::new()];
        for options in &per_uav {
            let mut next = Vec::new();
            for head in &out {
                for o in options {
                    let mut z = head.clone();
                    z.extend_from_slice(o);
                    next.push(z);
                }
            }
            next.truncate(64);
            out = next;
        }
        out
    }

    /// The orbit law flown on the exact kinematics over the horizon and its tail: its controls
    /// averaged per segment (a start for the optimiser) and its states at the sub-samples.
    fn orbit_rollout(&self, t: f64, fleet: &[FwState], scenario: &Scenario) -> Rollout {
        let segments = self.cfg.nodes - 1;
        let mut law = match &self.orbit {
            Some(o) => o.clone(),
            None => OrbitBaseline::new(scenario),
        };
        let sample_dt = self.segment_s / SUBSAMPLES as f64;
        let steps = (sample_dt / law.period()).ceil().max(1.0) as usize;
        let dt = sample_dt / steps as f64;
        let mut states = fleet.to_vec();
        let m = fleet.len();
        let mut out = Rollout {
            z: vec![Vec::with_capacity(2 * segments); m],
            samples: vec![Vec::new(); m],
        };
        let mut sum = vec![(0.0, 0.0); m];
        for n in 0..(segments + self.cfg.tail) * SUBSAMPLES {
            for k in 0..steps {
                let tk = t + (n * steps + k) as f64 * dt;
                let controls = law.controls(tk, &states, scenario);
                for ((s, c), acc) in states.iter_mut().zip(&controls).zip(&mut sum) {
                    let c = scenario.limits.clamp(*c);
                    acc.0 += c.accel;
                    acc.1 += c.bank;
                    *s = s.step(c, &scenario.limits, dt);
                }
            }
            for (samples, s) in out.samples.iter_mut().zip(&states) {
                samples.push([s.x, s.y, s.psi, s.phi]);
            }
            if (n + 1) % SUBSAMPLES == 0 && (n + 1) / SUBSAMPLES <= segments {
                let k = (steps * SUBSAMPLES) as f64;
                for (zi, acc) in out.z.iter_mut().zip(&mut sum) {
                    zi.push((acc.0 / k / scenario.limits.accel_max).clamp(-1.0, 1.0));
                    zi.push((acc.1 / k / scenario.limits.bank_max).clamp(-1.0, 1.0));
                    *acc = (0.0, 0.0);
                }
            }
        }
        out
    }
}

fn to_control(u: &[f64], scenario: &Scenario) -> FwControl {
    scenario.limits.clamp(FwControl {
        accel: u[0] * scenario.limits.accel_max,
        bank: u[1] * scenario.limits.bank_max,
    })
}

impl Guidance for FleetPlanner {
    fn period(&self) -> f64 {
        OrbitBaseline::PERIOD
    }

    fn controls(&mut self, t: f64, fleet: &[FwState], scenario: &Scenario) -> Vec<FwControl> {
        let k = self.orbiters(fleet.len());
        let stale = self.plan.len() != 2 * (self.cfg.nodes - 1) * (fleet.len() - k);
        // Replan every segment, and at once if time ran backwards or the fleet changed.
        self.replanned = stale || t >= self.next_replan - 1e-9 || t < self.plan_t - 1e-9;
        if self.replanned {
            // Rebuilt for the scenario as it is now; which orbiters have had the target stays.
            let acquired = self.orbit.take().map(|o| o.acquired).unwrap_or_default();
            self.orbit = Some(OrbitBaseline {
                acquired,
                ..OrbitBaseline::new(scenario)
            });
            self.replan(t, fleet, scenario);
            self.plan_t = t;
            self.next_replan = t + self.segment_s;
        }
        let out = self.predict(t, fleet, scenario);
        if let Some(orbit) = self.orbit.as_mut() {
            orbit.latch(t, &fleet[..k], scenario);
        }
        out
    }

    fn predict(&mut self, t: f64, fleet: &[FwState], scenario: &Scenario) -> Vec<FwControl> {
        let k = self.orbiters(fleet.len());
        let mut out = match self.orbit.as_ref() {
            Some(orbit) => orbit.fleet_controls(t, &fleet[..k], scenario),
            None => vec![FwControl::default(); k],
        };
        let segments = self.cfg.nodes - 1;
        let n = (((t - self.plan_t) / self.segment_s).max(0.0) as usize).min(segments - 1);
        out.extend(
            self.plan
                .chunks(2 * segments)
                .map(|z| to_control(&z[2 * n..2 * n + 2], scenario)),
        );
        out.resize(fleet.len(), FwControl::default());
        out
    }

    fn replanned(&self) -> bool {
        self.replanned
    }

    fn acquired(&self) -> Vec<bool> {
        self.orbit
            .as_ref()
            .map(|o| o.acquired.clone())
            .unwrap_or_default()
    }

    fn keep_acquired(&mut self, acquired: &[bool]) {
        if let Some(orbit) = self.orbit.as_mut() {
            orbit.acquired = acquired.to_vec();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two UAVs at the default start, a stationary target at the origin, no zones, calm.
    fn two_uavs() -> Scenario {
        Scenario::new(
            2,
            [0.0; 2],
            [0.0; 2],
            &skylane_model::world::World::from_boxes(0.0, []),
        )
    }

    #[test]
    fn the_free_uavs_leash_is_slack_until_the_orbiter_has_the_target() {
        let sc = two_uavs();
        let cfg = PlannerConfig::default();
        let mut planner = FleetPlanner::new(cfg, Backend::Exact, &sc).unwrap();
        let approach = cfg.weights.approaching();
        assert!(approach.leash < cfg.weights.leash && approach.leash_m > cfg.weights.leash_m);
        assert_eq!(planner.weights(1), approach);
        assert_eq!(
            planner.weights(0),
            cfg.weights,
            "a lone UAV keeps the settled leash"
        );
        // A rollout's predicted sight is not the orbiter's real one.
        let seeing = FwState {
            x: 0.0,
            y: -150.0,
            v: 20.0,
            psi: 0.0,
            phi: 0.0,
        };
        assert!(sc.sees(&seeing, 0.0));
        let _ = planner.predict(0.0, &[seeing, sc.starts[1]], &sc);
        assert_eq!(planner.weights(1), approach, "predicted");
        planner.keep_acquired(&[true, false]);
        assert_eq!(planner.weights(1), cfg.weights);
        assert_eq!(planner.acquired(), vec![true, false], "kept");
    }

    #[test]
    fn in_a_headwind_the_free_uav_sees_the_target_long_before_the_orbiter_can() {
        // 8 m/s toward the south: the orbiter, flying into it from 850 m, is not on station
        // before about 40 s; the free UAV, no longer pulled in first, sees from about 8 s.
        use crate::surveil::{fly, no_clock};
        let mut sc = two_uavs();
        sc.wind = [-8.0, 0.0];
        let nets = Box::new(Networks::shipped().unwrap());
        let cfg = PlannerConfig::default();
        let mut planner =
            FleetPlanner::new(cfg, Backend::Networks(nets), &sc.seen_from_the_air(0.0)).unwrap();
        let run = fly(&sc, &mut planner, 14.0, &no_clock);
        assert!(run.summary.coverage > 0.0, "not in view in the first 14 s");
    }

    #[test]
    fn rejects_a_horizon_the_networks_were_not_trained_for() {
        let sc = two_uavs();
        let nets = Box::new(Networks::shipped().unwrap());
        let cfg = PlannerConfig {
            horizon_s: 12.0,
            ..Default::default()
        };
        let err = FleetPlanner::new(cfg, Backend::Networks(nets), &sc).unwrap_err();
        assert!(err.to_string().contains("--horizon 16"), "{err}");
        assert!(FleetPlanner::new(cfg, Backend::Exact, &sc).is_ok());
    }

    #[test]
    fn beats_the_orbit_baseline_over_a_no_fly_zone() {
        use crate::surveil::{OrbitBaseline, Zone, fly, no_clock};
        let mut sc = two_uavs();
        sc.zones = vec![Zone {
            min: [-100.0, -100.0],
            max: [100.0, 100.0],
        }];
        let nets = Box::new(Networks::shipped().unwrap());
        let mut planner =
            FleetPlanner::new(PlannerConfig::default(), Backend::Networks(nets), &sc).unwrap();
        let run = fly(&sc, &mut planner, 300.0, &no_clock);
        let base = fly(&sc, &mut OrbitBaseline::new(&sc), 300.0, &no_clock);
        let s = &run.summary;
        assert_eq!(s.no_fly_violations, 0);
        assert!(s.min_separation >= 30.0, "{}", s.min_separation);
        assert!(
            s.coverage > base.summary.coverage,
            "{} vs {}",
            s.coverage,
            base.summary.coverage
        );
        assert_eq!(s.plan_time_ms.calls, 150);
    }
}
