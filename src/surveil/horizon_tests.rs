//! Tests of the horizon objective: gradients against finite differences (exact models and
//! the networks with a fixed UAV) and the workspace's reuse.

use super::*;
use crate::surveil::models::{ExactSegment, ExactView, Networks};
use skylane_model::fixed_wing::Camera;

fn problem<'a>(fleet: &'a [FwState], zones: &'a [Zone]) -> Problem<'a> {
    Problem {
        fleet,
        target: [600.0, 250.0],
        target_velocity: [4.6, 0.0],
        zones,
        zone_drift: [0.0; 2],
        segments: 3,
        tail: 2,
        segment_s: 2.0,
        limits: FwLimits::default(),
        weights: Weights::default(),
        fixed: &[],
    }
}

#[test]
fn gradient_matches_finite_differences_of_the_cost() {
    let fleet = [
        FwState {
            x: 0.0,
            y: 0.0,
            v: 22.0,
            psi: 0.3,
            phi: 0.1,
        },
        FwState {
            x: 30.0,
            y: 40.0,
            v: 20.0,
            psi: 0.5,
            phi: -0.2,
        },
    ];
    let zones = [Zone {
        min: [60.0, 0.0],
        max: [200.0, 100.0],
    }];
    let p = problem(&fleet, &zones);
    let seg = ExactSegment {
        segment_s: 2.0,
        limits: p.limits,
    };
    let view = ExactView {
        camera: Camera::default(),
        height: 100.0,
    };
    let z: Vec<f64> = (0..p.dim())
        .map(|k| ((k * 37 % 11) as f64 / 11.0 - 0.5) * 1.2)
        .collect();
    let mut ws = Workspace::default();
    let mut g = vec![0.0; p.dim()];
    let c = evaluate(&p, &seg, &view, &z, Some(&mut g), &mut ws);
    assert!(c.is_finite());
    for k in 0..p.dim() {
        let mut zp = z.clone();
        zp[k] += 1e-5;
        let mut zm = z.clone();
        zm[k] -= 1e-5;
        let d = (evaluate(&p, &seg, &view, &zp, None, &mut ws)
            - evaluate(&p, &seg, &view, &zm, None, &mut ws))
            / 2e-5;
        assert!(
            (d - g[k]).abs() < 1e-3 * (1.0 + d.abs()),
            "var {k}: fd {d} vs {}",
            g[k]
        );
    }
}

/// A fixed (orbiting) UAV's samples around the target, 60 m apart.
fn orbiter(samples: usize) -> Vec<[f64; 4]> {
    (0..samples)
        .map(|j| {
            let a = 0.1 * j as f64;
            [600.0 - 300.0 * a.cos(), 250.0 + 300.0 * a.sin(), a, 0.3]
        })
        .collect()
}

#[test]
fn network_gradient_with_a_fixed_uav_matches_finite_differences() {
    let fleet = [FwState {
        x: 250.0,
        y: 100.0,
        v: 21.0,
        psi: 0.8,
        phi: 0.2,
    }];
    let zones = [Zone {
        min: [300.0, 150.0],
        max: [420.0, 260.0],
    }];
    let fixed = [orbiter(20)];
    let mut p = problem(&fleet, &zones);
    p.fixed = &fixed;
    let nets = Networks::shipped().unwrap();
    let z: Vec<f64> = (0..p.dim())
        .map(|k| ((k * 29 % 13) as f64 / 13.0 - 0.5) * 1.4)
        .collect();
    let mut ws = Workspace::default();
    let mut obj = Objective::new(&p, &nets.segment, &nets.view, &mut ws);
    let mut g = vec![0.0; p.dim()];
    let c = obj.evaluate(&z, Some(&mut g));
    assert!(c.is_finite());
    assert_eq!(c, obj.evaluate(&z, None));
    for k in 0..p.dim() {
        let (mut zp, mut zm) = (z.clone(), z.clone());
        zp[k] += 1e-6;
        zm[k] -= 1e-6;
        let d = (obj.evaluate(&zp, None) - obj.evaluate(&zm, None)) / 2e-6;
        assert!(
            (d - g[k]).abs() < 1e-4 * (1.0 + d.abs()),
            "var {k}: fd {d} vs {}",
            g[k]
        );
    }
}

#[test]
fn repeated_evaluations_reuse_the_workspace_buffers() {
    // After the first evaluation no workspace buffer grows or moves. (This pins the
    // buffers; that nothing else allocates either needs a counting global allocator,
    // which belongs in tests/alloc_free.rs: the library denies unsafe code.)
    let fleet = [FwState {
        x: 0.0,
        y: 0.0,
        v: 22.0,
        psi: 0.3,
        phi: 0.1,
    }];
    let fixed = [orbiter(20)];
    let mut p = problem(&fleet, &[]);
    p.fixed = &fixed;
    let nets = Networks::shipped().unwrap();
    let mut ws = Workspace::default();
    let mut g = vec![0.0; p.dim()];
    let fingerprint = |ws: &Workspace| {
        let mut v = vec![
            (ws.uavs.as_ptr() as usize, ws.uavs.capacity()),
            (ws.node.as_ptr() as usize, ws.node.capacity()),
            (ws.view_in.as_ptr() as usize, ws.view_in.capacity()),
            (ws.trig.as_ptr() as usize, ws.trig.capacity()),
            (ws.view_out.as_ptr() as usize, ws.view_out.capacity()),
            (ws.fixed_miss.as_ptr() as usize, ws.fixed_miss.capacity()),
            (ws.score.as_ptr() as usize, ws.score.capacity()),
            (ws.dscore.as_ptr() as usize, ws.dscore.capacity()),
            (ws.dstate.as_ptr() as usize, ws.dstate.capacity()),
        ];
        for u in &ws.uavs {
            v.push((u.state.as_ptr() as usize, u.state.capacity()));
            v.push((u.sens.as_ptr() as usize, u.sens.capacity()));
        }
        v
    };
    let mut obj = Objective::new(&p, &nets.segment, &nets.view, &mut ws);
    obj.evaluate(&vec![0.5; p.dim()], Some(&mut g));
    let before = fingerprint(obj.workspace());
    for k in 0..5 {
        let z = vec![0.2 * k as f64 - 0.4; p.dim()];
        obj.evaluate(&z, Some(&mut g));
        obj.evaluate(&z, None);
    }
    assert_eq!(fingerprint(obj.workspace()), before);
    // A new objective on the same workspace (the next replan) reuses them too.
    let mut obj = Objective::new(&p, &nets.segment, &nets.view, &mut ws);
    obj.evaluate(&vec![-0.5; p.dim()], Some(&mut g));
    assert_eq!(fingerprint(obj.workspace()), before);
}
