//! The fleet's reference: the guidance law flown forward on the airframe model from the
//! fleet's present states, and the MPC horizon read off it. Pure (no clock, no I/O): the
//! planner thread calls [`rollout`], the control loop calls [`Reference::horizon`], which is
//! allocation-free.
//!
//! The guidance is called every [`Guidance::period`] of the rolled-out time (at most once per
//! sample step) on the rolled-out states (first [`Guidance::controls`] at the present, which
//! may replan, then [`Guidance::predict`]), its controls held in between and clamped to the
//! limits, exactly as the offline closed loop (`surveil::fly`) flies it; so a reference is a
//! trajectory the airframe can fly, starting where the vehicle is.

use skylane_model::fixed_wing::{FwControl, FwState};

use crate::geometry::Vec3;
use crate::mpc::Horizon;
use crate::surveil::{Guidance, Scenario};
use crate::vehicle::State;

/// One vehicle's reference: states (z up) every `dt` seconds from simulated time `t0`.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    /// Simulated time of the first sample, seconds.
    pub t0: f64,
    /// Seconds between samples.
    pub dt: f64,
    /// Samples, at `t0 + j dt`; never empty.
    pub samples: Vec<State>,
}

impl Reference {
    /// Simulated time of the last sample.
    pub fn end(&self) -> f64 {
        self.t0 + self.dt * (self.samples.len().saturating_sub(1)) as f64
    }

    /// The state at simulated time `t`: linear between samples, held at the first before
    /// `t0`, and flown straight on at the last velocity after the end.
    pub fn at(&self, t: f64) -> State {
        let Some(last) = self.samples.last() else {
            return State::default();
        };
        let f = ((t - self.t0) / self.dt).max(0.0);
        let n = self.samples.len() - 1;
        if f.is_nan() || f >= n as f64 {
            let extra = (t - self.end()).max(0.0);
            return State {
                pos: last.pos + last.vel * extra,
                vel: last.vel,
            };
        }
        let j = f.floor() as usize;
        let w = f - j as f64;
        let (a, b) = (&self.samples[j], &self.samples[j + 1]);
        State {
            pos: a.pos * (1.0 - w) + b.pos * w,
            vel: a.vel * (1.0 - w) + b.vel * w,
        }
    }

    /// The MPC horizon from simulated time `now`: steps `k = 1..=HZ` at `now + k step`.
    pub fn horizon(&self, now: f64, step: f64, out: &mut Horizon) {
        for k in 0..out.pos.len() {
            let s = self.at(now + (k + 1) as f64 * step);
            out.pos[k] = s.pos;
            out.vel[k] = s.vel;
        }
    }

    /// True when every sample is finite.
    pub fn is_finite(&self) -> bool {
        self.samples.iter().all(State::is_finite)
    }
}

/// Flies `guidance` forward from `start` (one state per UAV, fleet order) for `duration`
/// seconds of scenario time starting at `t`, sampled every `dt`; UAV i flies at height
/// `heights[i]`. Returns one list of `round(duration / dt) + 1` states per UAV (the first is
/// the start), and the controls of the first call.
pub fn rollout(
    guidance: &mut dyn Guidance,
    scenario: &Scenario,
    t: f64,
    start: &[FwState],
    heights: &[f64],
    duration: f64,
    dt: f64,
) -> (Vec<Vec<State>>, Vec<FwControl>) {
    let steps = (duration / dt).round().max(1.0) as usize;
    let period = guidance.period();
    let period = if period.is_finite() && period > 0.0 {
        period
    } else {
        dt
    };
    let lim = &scenario.limits;
    let mut fleet = start.to_vec();
    let mut out: Vec<Vec<State>> = fleet
        .iter()
        .zip(heights)
        .map(|(s, &h)| {
            let mut v = Vec::with_capacity(steps + 1);
            v.push(as_state(s, h));
            v
        })
        .collect();
    let mut controls = vec![FwControl::default(); fleet.len()];
    let mut first = Vec::new();
    let mut next_call = 0.0;
    for k in 0..steps {
        let tk = k as f64 * dt;
        if tk >= next_call - 1e-9 {
            let c = if k == 0 {
                guidance.controls(t + tk, &fleet, scenario)
            } else {
                guidance.predict(t + tk, &fleet, scenario)
            };
            controls = c.into_iter().map(|c| lim.clamp(c)).collect();
            controls.resize(fleet.len(), FwControl::default());
            if k == 0 {
                first = controls.clone();
            }
            while next_call <= tk + 1e-9 {
                next_call += period;
            }
        }
        for ((s, c), (o, &h)) in fleet
            .iter_mut()
            .zip(&controls)
            .zip(out.iter_mut().zip(heights))
        {
            *s = s.step(*c, lim, dt);
            o.push(as_state(s, h));
        }
    }
    (out, first)
}

/// The model state as a local-frame state at height `h` (level flight: no vertical speed).
pub fn as_state(s: &FwState, h: f64) -> State {
    let (vn, ve) = s.velocity();
    State {
        pos: Vec3::new(s.x, s.y, h),
        vel: Vec3::new(vn, ve, 0.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surveil::OrbitBaseline;
    use crate::world::World;
    use skylane_model::fixed_wing::FwLimits;

    struct Count {
        calls: Vec<f64>,
        bank: f64,
    }
    impl Guidance for Count {
        fn period(&self) -> f64 {
            0.5
        }
        fn controls(&mut self, t: f64, f: &[FwState], _: &Scenario) -> Vec<FwControl> {
            self.calls.push(t);
            vec![
                FwControl {
                    accel: 9.0,
                    bank: self.bank,
                };
                f.len() + 1
            ]
        }
    }

    fn scenario(m: usize) -> Scenario {
        Scenario::new(m, [0.0, 0.0], [0.0, 0.0], &World::from_boxes(0.0, []))
    }

    #[test]
    fn rollout_calls_the_guidance_every_period_and_flies_the_model() {
        let sc = scenario(2);
        let mut g = Count {
            calls: vec![],
            bank: 0.3,
        };
        let (refs, first) = rollout(&mut g, &sc, 5.0, &sc.starts, &[100.0, 80.0], 3.0, 0.1);
        assert_eq!(g.calls.len(), 6);
        for (i, t) in g.calls.iter().enumerate() {
            assert!((t - (5.0 + 0.5 * i as f64)).abs() < 1e-9, "{:?}", g.calls);
        }
        // Clamped to the limits, one per UAV.
        let lim = FwLimits::default();
        assert_eq!(first.len(), 2);
        assert_eq!(first[0].accel, lim.accel_max);
        assert_eq!(refs.len(), 2);
        assert_eq!(refs[0].len(), 31);
        // The reference is the exact model stepped with the clamped controls.
        let mut s = sc.starts[1];
        for _ in 0..30 {
            s = s.step(first[1], &lim, 0.1);
        }
        let end = refs[1][30];
        assert!((end.pos - Vec3::new(s.x, s.y, 80.0)).norm() < 1e-9);
        let (vn, ve) = s.velocity();
        assert!((end.vel - Vec3::new(vn, ve, 0.0)).norm() < 1e-9);
        assert_eq!(refs[0][0].pos, Vec3::new(-800.0, -300.0, 100.0));
    }

    #[test]
    fn orbit_rollout_turns_toward_the_target_circle() {
        let mut sc = scenario(1);
        let mut g = OrbitBaseline::new(&sc);
        let (r0, v0) = (g.radii[0], g.speeds[0]);
        sc.starts[0] = FwState {
            x: 0.0,
            y: -r0,
            v: v0,
            psi: 0.0,
            phi: (v0 * v0 / (9.81 * r0)).atan(),
        };
        let (refs, _) = rollout(&mut g, &sc, 0.0, &sc.starts, &[100.0], 12.0, 0.1);
        // On its orbit it stays on it.
        for s in &refs[0] {
            let r = s.pos.x.hypot(s.pos.y);
            assert!((r - r0).abs() < 3.0, "{r} vs {r0}");
        }
    }

    #[test]
    fn horizon_interpolates_and_extrapolates_past_the_end() {
        let samples = (0..=10)
            .map(|j| State {
                pos: Vec3::new(2.0 * j as f64, 0.0, 50.0),
                vel: Vec3::new(20.0, 0.0, 0.0),
            })
            .collect();
        let r = Reference {
            t0: 100.0,
            dt: 0.1,
            samples,
        };
        assert!((r.at(100.25).pos.x - 5.0).abs() < 1e-9);
        assert_eq!(r.at(99.0).pos.x, 0.0);
        assert!((r.at(102.0).pos.x - 40.0).abs() < 1e-9, "{:?}", r.at(102.0));
        let mut h = Horizon::default();
        r.horizon(100.05, 0.1, &mut h);
        assert!((h.pos[0].x - 3.0).abs() < 1e-9 && (h.pos[19].x - 41.0).abs() < 1e-9);
        assert!(h.vel.iter().all(|v| (v.x - 20.0).abs() < 1e-12));
        assert!(r.is_finite() && (r.end() - 101.0).abs() < 1e-12);
    }
}
