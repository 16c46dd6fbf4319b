//! The daemon's surveil cores in closed loop with the SITL's fixed-wing airframe, no sockets:
//! telemetry → model states → guidance rollout → the vehicle-control core per vehicle (MPC,
//! airframe limit, last check) → acceleration setpoint → the SITL's own setpoint law and
//! physics.

use skylane_model::fixed_wing::FwLimits;
use skylane_sitl::fixed_wing::{FixedWing, FwStart};
use skylane_sitl::vehicle::Setpoint;

use super::{GuidanceKind, fleet_settings, guidance};
use crate::control::{Guide, Observation, VehicleControl};
use crate::geometry::Vec3;
use crate::mpc::MpcConfig;
use crate::surveil::{MIN_SEPARATION, Reference, Scenario, fw_state, rollout};
use crate::world::World;

struct Flown {
    coverage: f64,
    min_separation: f64,
    max_accel: f64,
    fallbacks: u64,
}

/// Flies the default two-UAV start for `duration` s against `target`, moved to `moved.1` at
/// `moved.0` s; coverage is counted from `approach` s after the start and after the move.
fn fly(
    kind: GuidanceKind,
    target: [f64; 2],
    moved: (f64, [f64; 2]),
    duration: f64,
    approach: f64,
) -> Flown {
    let lim = FwLimits::default();
    let world = World::from_boxes(0.0, []);
    let mut sc = Scenario::new(2, target, [0.0, 0.0], &world);
    let mut planes: Vec<FixedWing> = sc
        .starts
        .iter()
        .map(|s| FixedWing::new(Vec3::new(s.x, s.y, 100.0), FwStart::default()))
        .collect();
    let cfg = MpcConfig::default();
    let mut cores: Vec<VehicleControl> = (0..2)
        .map(|_| VehicleControl::new(fleet_settings(&cfg, 0.5, false)).unwrap())
        .collect();
    sc.starts = planes.iter().map(|p| p.state).collect();
    let mut g = guidance(kind, &sc);
    let (h, per_control, per_plan) = (0.005, 10, 20);
    let mut refs: Vec<Option<Reference>> = vec![None, None];
    let mut acc = [Vec3::zeros(); 2];
    let (mut seen, mut counted, mut min_sep, mut max_acc) = (0usize, 0usize, f64::INFINITY, 0.0f64);
    let steps = (duration / h) as usize;
    for k in 0..steps {
        let t = k as f64 * h;
        if (t - moved.0).abs() < 0.5 * h {
            // The target moves: a new scenario from the present states, a new guidance.
            sc = Scenario::new(2, moved.1, [0.0, 0.0], &world);
            sc.starts = planes.iter().map(|p| p.state).collect();
            g = guidance(kind, &sc);
        }
        let since = if t >= moved.0 { t - moved.0 } else { t };
        if k % per_plan == 0 {
            let states: Vec<_> = planes
                .iter()
                .map(|p| {
                    let k = p.kinematics();
                    fw_state(&k, Some(p.state.phi), Some(p.state.psi), 0.0, &lim).unwrap()
                })
                .collect();
            let (samples, _) = rollout(
                g.as_mut(),
                &sc,
                since,
                &states,
                &[100.0, 100.0],
                12.0,
                cfg.dt,
            );
            for (r, s) in refs.iter_mut().zip(samples) {
                *r = Some(Reference {
                    t0: t,
                    dt: cfg.dt,
                    samples: s,
                });
            }
        }
        if k % per_control == 0 {
            for i in 0..2 {
                let state = planes[i].kinematics();
                let Some(r) = &refs[i] else { continue };
                let obs = Observation {
                    state,
                    at: Some(t),
                    heading: planes[i].state.psi,
                    ..Observation::default()
                };
                let decided = cores[i].tick(t, &obs, Guide::Rollout(r));
                let a = decided
                    .setpoint
                    .expect("a fresh vehicle with a reference is flown");
                assert!(a.iter().all(|c| c.is_finite()));
                max_acc = max_acc.max(a.norm());
                acc[i] = a;
            }
        }
        for (p, a) in planes.iter_mut().zip(&acc) {
            let c = p.control(Setpoint::Accel(*a));
            p.step(c, h);
        }
        let (a, b) = (planes[0].state, planes[1].state);
        min_sep = min_sep.min((a.x - b.x).hypot(a.y - b.y));
        if since >= approach {
            counted += 1;
            if planes.iter().any(|p| sc.sees(&p.state, since)) {
                seen += 1;
            }
        }
    }
    Flown {
        coverage: seen as f64 / counted.max(1) as f64,
        min_separation: min_sep,
        max_accel: max_acc,
        fallbacks: cores.iter().map(|c| c.mpc_stats().fallbacks).sum::<u64>(),
    }
}

fn check(name: &str, f: &Flown) {
    eprintln!(
        "{name}: coverage {:.3} min separation {:.1} max |a| {:.2} fallbacks {}",
        f.coverage, f.min_separation, f.max_accel, f.fallbacks
    );
    assert!(f.coverage > 0.85, "{name}: {:.3}", f.coverage);
    assert!(
        f.min_separation >= MIN_SEPARATION,
        "{name}: {:.1}",
        f.min_separation
    );
    assert_eq!(f.fallbacks, 0);
}

#[test]
fn tracking_the_planned_rollout_keeps_the_target_in_view_on_the_sitl_airframe() {
    for kind in [GuidanceKind::Orbit, GuidanceKind::Optimizer] {
        let f = fly(kind, [0.0, 0.0], (f64::INFINITY, [0.0, 0.0]), 200.0, 60.0);
        check(&format!("{kind:?}"), &f);
    }
}

#[test]
fn the_fleet_follows_a_moved_target() {
    for kind in [GuidanceKind::Optimizer, GuidanceKind::Orbit] {
        let f = fly(kind, [0.0, 0.0], (90.0, [400.0, 300.0]), 200.0, 45.0);
        check(&format!("moved, {kind:?}"), &f);
    }
}
