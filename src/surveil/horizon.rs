//! The receding-horizon objective of the fleet and its gradient. The decision vector holds,
//! per UAV and segment, `(u_a / u_a_max, phi_u / phi_max)` in `[-1, 1]`. The UAV states at
//! the sub-samples come from a segment model, the in-view scores from a view model; the
//! gradient is carried forward by the chain rule through both models' Jacobians (forward
//! sensitivities: each UAV's sample states with respect to its own controls).
//!
//! Cost (minimised): minus the seconds of coverage by at least one UAV (`1 - prod(1 - s_i)`,
//! no credit for two at once), minus a small wide-score term that gives a slope when nobody
//! sees the target, plus penalties for no-fly-zone margins, separation and control effort.
//!
//! An [`Objective`] binds a problem to its models and a [`Workspace`] for the optimiser's many
//! evaluations: the fixed UAVs' view of the target (independent of the decision vector) is
//! computed once, the view model runs once per evaluation over every sample (a batch), and
//! every buffer lives in the workspace, so after the first evaluation of a problem's shape
//! an evaluation allocates nothing.

use nalgebra::SMatrix;
use skylane_model::fixed_wing::{FwLimits, FwState};

use super::Zone;
use super::models::{SUBSAMPLES, SegIn, SegmentModel, ViewEval, ViewIn, ViewModel, ViewOut};
use super::weights::Weights;

/// One horizon problem: the fleet now, the target track, the zones.
#[derive(Debug, Clone)]
pub struct Problem<'a> {
    /// Every UAV's state at the first node.
    pub fleet: &'a [FwState],
    /// Target position at the first node (north, east).
    pub target: [f64; 2],
    /// Target velocity, assumed constant over the horizon.
    pub target_velocity: [f64; 2],
    /// No-fly zones, where they are at the first node.
    pub zones: &'a [Zone],
    /// Their velocity (north, east), m/s: minus the wind when planning in the air mass.
    pub zone_drift: [f64; 2],
    /// Segments in the horizon (nodes - 1).
    pub segments: usize,
    /// Extra segments after the horizon that hold the last segment's controls (a steady
    /// turn), so the plan values ending where it can keep the target in view.
    pub tail: usize,
    /// Segment length, seconds.
    pub segment_s: f64,
    /// Airframe limits (scale of the decision variables).
    pub limits: FwLimits,
    /// Term weights.
    pub weights: Weights,
    /// Sample states `(x, y, psi, phi)` of UAVs that are not optimised (they fly the orbit
    /// law): their view counts in the coverage and the optimised UAVs keep clear of them.
    pub fixed: &'a [Vec<[f64; 4]>],
}

impl Problem<'_> {
    /// Number of decision variables.
    pub fn dim(&self) -> usize {
        2 * self.segments * self.fleet.len()
    }

    /// Sub-samples over the horizon and its tail.
    fn samples(&self) -> usize {
        (self.segments + self.tail) * SUBSAMPLES
    }

    /// Seconds between sub-samples.
    fn sample_dt(&self) -> f64 {
        self.segment_s / SUBSAMPLES as f64
    }

    /// Target position at sub-sample `j` (time `(j + 1) dt`).
    fn target_at(&self, j: usize) -> [f64; 2] {
        let t = self.sample_dt() * (j + 1) as f64;
        [
            self.target[0] + self.target_velocity[0] * t,
            self.target[1] + self.target_velocity[1] * t,
        ]
    }
}

/// One optimised UAV's predicted samples and their sensitivities to its controls.
#[derive(Debug, Clone, Default)]
struct Samples {
    /// `(x, y, psi, phi)` per sub-sample.
    state: Vec<[f64; 4]>,
    /// Row-major, `4 x samples` rows of `2 x segments`: row `4 j + c` is the derivative of
    /// component `c` of sample `j` with respect to the UAV's controls (zero beyond the
    /// controls flown so far).
    sens: Vec<f64>,
}

/// Reusable buffers of the horizon evaluation, owned by the optimiser: sized on first use,
/// after which evaluating a problem of the same shape allocates nothing.
#[derive(Debug, Default)]
pub struct Workspace {
    uavs: Vec<Samples>,
    /// Node-state sensitivities of the UAV being predicted: `(x, y, psi, v, phi)` rows.
    node: Vec<f64>,
    /// View-model inputs and results, sample-major (`j * m + i`), and the heading's
    /// `(sin, cos)` of the optimised samples.
    view_in: Vec<ViewIn>,
    trig: Vec<[f64; 2]>,
    view_out: Vec<ViewEval>,
    /// Per sample: the chance that no fixed UAV sees the target.
    fixed_miss: Vec<f64>,
    /// Per optimised UAV at the current sample: clamped score, its state gradient, and
    /// d cost / d state.
    score: Vec<f64>,
    dscore: Vec<[f64; 4]>,
    dstate: Vec<[f64; 4]>,
}

impl Workspace {
    /// UAV `i`'s sample states `(x, y, psi, phi)` from the last evaluation.
    pub fn samples(&self, i: usize) -> &[[f64; 4]] {
        self.uavs.get(i).map_or(&[], |u| &u.state)
    }
}

/// A horizon problem bound to its models and buffers for the optimiser's repeated
/// evaluations; what does not depend on the decision vector (the fixed UAVs' view of the
/// target) is computed once, by [`Objective::new`].
pub struct Objective<'p, 'w> {
    p: &'w Problem<'p>,
    seg: &'w dyn SegmentModel,
    view: &'w dyn ViewModel,
    ws: &'w mut Workspace,
}

/// The view model's input for a UAV sample `(x, y, psi, phi)` and the target position: the
/// target in the UAV's heading frame (forward, right) and the bank; with `(sin, cos)` of the
/// heading, which the chain rule needs again.
fn view_input(target: [f64; 2], s: [f64; 4]) -> (ViewIn, [f64; 2]) {
    let [x, y, psi, phi] = s;
    let (sn, cs) = psi.sin_cos();
    let (dx, dy) = (target[0] - x, target[1] - y);
    (
        ViewIn::new(cs * dx + sn * dy, -sn * dx + cs * dy, phi),
        [sn, cs],
    )
}

fn no_view() -> ViewEval {
    (ViewOut::zeros(), SMatrix::zeros())
}

impl<'p, 'w> Objective<'p, 'w> {
    /// Binds `p` to its models and `ws`, and scores the fixed UAVs' samples (one batch).
    pub fn new(
        p: &'w Problem<'p>,
        seg: &'w dyn SegmentModel,
        view: &'w dyn ViewModel,
        ws: &'w mut Workspace,
    ) -> Self {
        let samples = p.samples();
        ws.view_in.clear();
        for f in p.fixed {
            for (j, s) in f.iter().take(samples).enumerate() {
                ws.view_in.push(view_input(p.target_at(j), *s).0);
            }
        }
        ws.view_out.resize_with(ws.view_in.len(), no_view);
        view.view_batch(&ws.view_in, &mut ws.view_out);
        ws.fixed_miss.clear();
        ws.fixed_miss.resize(samples, 1.0);
        let mut scored = ws.view_out.iter();
        for f in p.fixed {
            for (miss, (v, _)) in ws.fixed_miss.iter_mut().zip(scored.by_ref().take(f.len())) {
                *miss *= 1.0 - v[0].clamp(0.0, 1.0);
            }
        }
        Objective { p, seg, view, ws }
    }

    /// The buffers, holding the samples of the last evaluation.
    pub fn workspace(&self) -> &Workspace {
        self.ws
    }

    /// Cost at `z` (length [`Problem::dim`]); writes the gradient into `grad` when given.
    pub fn evaluate(&mut self, z: &[f64], mut grad: Option<&mut [f64]>) -> f64 {
        let (p, ws) = (self.p, &mut *self.ws);
        let (m, s_n) = (p.fleet.len(), p.segments);
        let nv = 2 * s_n;
        let samples = p.samples();
        ws.uavs.resize_with(m, Samples::default);
        for (i, s0) in p.fleet.iter().enumerate() {
            predict(
                p,
                self.seg,
                s0,
                &z[i * nv..(i + 1) * nv],
                &mut ws.uavs[i],
                &mut ws.node,
            );
        }
        // Every optimised sample through the view model at once.
        ws.view_in.clear();
        ws.trig.clear();
        for j in 0..samples {
            let target = p.target_at(j);
            for u in &ws.uavs {
                let (input, trig) = view_input(target, u.state[j]);
                ws.view_in.push(input);
                ws.trig.push(trig);
            }
        }
        ws.view_out.resize_with(ws.view_in.len(), no_view);
        self.view.view_batch(&ws.view_in, &mut ws.view_out);
        if let Some(g) = grad.as_deref_mut() {
            g.fill(0.0);
        }
        let dt = p.sample_dt();
        let w = p.weights;
        let mut cost = 0.0;
        ws.score.clear();
        ws.score.resize(m, 0.0);
        ws.dscore.clear();
        ws.dscore.resize(m, [0.0; 4]);
        ws.dstate.clear();
        ws.dstate.resize(m, [0.0; 4]);
        for j in 0..samples {
            let [tx, ty] = p.target_at(j);
            for i in 0..m {
                let [x, y, _, _] = ws.uavs[i].state[j];
                let [sn, cs] = ws.trig[j * m + i];
                let (dx, dy) = (tx - x, ty - y);
                let (rf, rr) = (ws.view_in[j * m + i][0], ws.view_in[j * m + i][1]);
                let (v, jac) = &ws.view_out[j * m + i];
                // Derivatives of (rf, rr) with respect to (x, y, psi); phi passes through.
                let chain = |r: usize| {
                    [
                        jac[(r, 0)] * -cs + jac[(r, 1)] * sn,
                        jac[(r, 0)] * -sn + jac[(r, 1)] * -cs,
                        jac[(r, 0)] * rr + jac[(r, 1)] * -rf,
                        jac[(r, 2)],
                    ]
                };
                let clamped = v[0].clamp(0.0, 1.0);
                ws.score[i] = clamped;
                ws.dscore[i] = if clamped == v[0] { chain(0) } else { [0.0; 4] };
                cost -= dt * w.wide * v[1] / m as f64;
                let dw = chain(1);
                let ds = &mut ws.dstate[i];
                for c in 0..4 {
                    ds[c] = -dt * w.wide * dw[c] / m as f64;
                }
                // sqrt, not hypot: metres never overflow, and libm's hypot is slow.
                let far = (dx * dx + dy * dy).sqrt();
                if far > w.leash_m {
                    let depth = (far - w.leash_m) / w.leash_m;
                    cost += dt * w.leash * depth * depth;
                    // d far / d (x, y) = -(dx, dy) / far.
                    let k = -2.0 * dt * w.leash * depth / w.leash_m / far;
                    ds[0] += k * dx;
                    ds[1] += k * dy;
                }
                // The zones at this sample: a shift, whose derivative is nil.
                let t_j = dt * (j + 1) as f64;
                let (zx, zy) = (x - p.zone_drift[0] * t_j, y - p.zone_drift[1] * t_j);
                for zone in p.zones {
                    let (d, gz) = zone.signed_distance(zx, zy);
                    if d < w.zone_margin {
                        let depth = (w.zone_margin - d) / w.zone_margin;
                        cost += dt * w.zone * depth * depth;
                        let k = -2.0 * dt * w.zone * depth / w.zone_margin;
                        ds[0] += k * gz[0];
                        ds[1] += k * gz[1];
                    }
                }
            }
            for f in p.fixed.iter().filter_map(|f| f.get(j)) {
                let (x, y) = (f[0], f[1]);
                for (uav, ds) in ws.uavs.iter().zip(ws.dstate.iter_mut()) {
                    let a = uav.state[j];
                    let (ex, ey) = (a[0] - x, a[1] - y);
                    let d = (ex * ex + ey * ey).sqrt().max(1e-6);
                    if d < w.separation_goal {
                        let depth = (w.separation_goal - d) / w.separation_goal;
                        cost += dt * w.separation * depth * depth;
                        let kk = -2.0 * dt * w.separation * depth / w.separation_goal / d;
                        ds[0] += kk * ex;
                        ds[1] += kk * ey;
                    }
                }
            }
            let fixed_miss = ws.fixed_miss[j];
            let miss: f64 = fixed_miss * ws.score.iter().map(|s| 1.0 - s).product::<f64>();
            cost -= dt * (1.0 - miss);
            for i in 0..m {
                let others: f64 = fixed_miss
                    * (0..m)
                        .filter(|&k| k != i)
                        .map(|k| 1.0 - ws.score[k])
                        .product::<f64>();
                for c in 0..4 {
                    ws.dstate[i][c] -= dt * others * ws.dscore[i][c];
                }
                for k in i + 1..m {
                    let (a, b) = (ws.uavs[i].state[j], ws.uavs[k].state[j]);
                    let (ex, ey) = (a[0] - b[0], a[1] - b[1]);
                    let d = (ex * ex + ey * ey).sqrt().max(1e-6);
                    if d < w.separation_goal {
                        let depth = (w.separation_goal - d) / w.separation_goal;
                        cost += dt * w.separation * depth * depth;
                        let kk = -2.0 * dt * w.separation * depth / w.separation_goal / d;
                        ws.dstate[i][0] += kk * ex;
                        ws.dstate[i][1] += kk * ey;
                        ws.dstate[k][0] -= kk * ex;
                        ws.dstate[k][1] -= kk * ey;
                    }
                }
            }
            if let Some(g) = grad.as_deref_mut() {
                // Sample j depends on the controls of its segment and the ones before.
                let width = 2 * (j / SUBSAMPLES).min(s_n - 1) + 2;
                for (i, ds) in ws.dstate.iter().enumerate() {
                    let sens = &ws.uavs[i].sens;
                    let block = &mut g[i * nv..i * nv + width];
                    for (c, dsc) in ds.iter().enumerate() {
                        if *dsc != 0.0 {
                            let row = &sens[(4 * j + c) * nv..][..width];
                            for (gv, r) in block.iter_mut().zip(row) {
                                *gv += dsc * r;
                            }
                        }
                    }
                }
            }
        }
        // Effort: acceleration, and bank changes between segments.
        for i in 0..m {
            let zi = &z[i * nv..(i + 1) * nv];
            for n in 0..s_n {
                let a = zi[2 * n];
                cost += w.effort * a * a;
                if let Some(g) = grad.as_deref_mut() {
                    g[i * nv + 2 * n] += 2.0 * w.effort * a;
                }
                if n > 0 {
                    let db = zi[2 * n + 1] - zi[2 * n - 1];
                    cost += w.effort * db * db;
                    if let Some(g) = grad.as_deref_mut() {
                        g[i * nv + 2 * n + 1] += 2.0 * w.effort * db;
                        g[i * nv + 2 * n - 1] -= 2.0 * w.effort * db;
                    }
                }
            }
        }
        cost
    }
}

/// Cost at `z`; writes the gradient into `grad` when given. Builds an [`Objective`] for the
/// one call (the optimiser builds one per replan instead).
pub fn evaluate(
    p: &Problem,
    seg: &dyn SegmentModel,
    view: &dyn ViewModel,
    z: &[f64],
    grad: Option<&mut [f64]>,
    ws: &mut Workspace,
) -> f64 {
    Objective::new(p, seg, view, ws).evaluate(z, grad)
}

/// One UAV's sample states and their sensitivities to its controls `z` (length 2 x segments),
/// forward through the segment model's Jacobians; `node` is scratch for the node-state rows.
fn predict(
    p: &Problem,
    seg: &dyn SegmentModel,
    s0: &FwState,
    z: &[f64],
    out: &mut Samples,
    node: &mut Vec<f64>,
) {
    let nv = z.len();
    let (amax, bmax) = (p.limits.accel_max, p.limits.bank_max);
    out.state.clear();
    out.sens.clear();
    out.sens.resize(4 * p.samples() * nv, 0.0);
    node.clear();
    node.resize(5 * nv, 0.0);
    // Node state (x, y, psi, v, phi); its sensitivity rows are `node`, in that order.
    let mut at = [s0.x, s0.y, s0.psi, s0.v, s0.phi];
    for n in 0..p.segments + p.tail {
        let u = n.min(p.segments - 1);
        // Only the controls of segments 0..=u have moved the UAV so far.
        let width = 2 * u + 2;
        let (y, jac) = seg.segment(&SegIn::new(
            at[3],
            at[4],
            z[2 * u] * amax,
            z[2 * u + 1] * bmax,
        ));
        let (sn, cs) = at[2].sin_cos();
        let (nx, rest) = node.split_at_mut(nv);
        let (ny, rest) = rest.split_at_mut(nv);
        let (npsi, rest) = rest.split_at_mut(nv);
        let (nvel, nphi) = rest.split_at_mut(nv);
        let mut last = 0;
        for k in 0..SUBSAMPLES {
            let (f, r) = (y[4 * k], y[4 * k + 1]);
            out.state.push([
                at[0] + cs * f - sn * r,
                at[1] + sn * f + cs * r,
                at[2] + y[4 * k + 2],
                y[4 * k + 3],
            ]);
            // d (x, y) / d psi at the node.
            let (gx, gy) = (-sn * f - cs * r, cs * f - sn * r);
            let jr = |q: usize| (jac[(4 * k + q, 0)], jac[(4 * k + q, 1)]);
            let ((f0, f1), (r0, r1), (p0, p1), (q0, q1)) = (jr(0), jr(1), jr(2), jr(3));
            last = 4 * (n * SUBSAMPLES + k) * nv;
            let rows = &mut out.sens[last..last + 4 * nv];
            let (rx, rest) = rows.split_at_mut(nv);
            let (ry, rest) = rest.split_at_mut(nv);
            let (rpsi, rphi) = rest.split_at_mut(nv);
            // Through the model's inputs V and phi0 (the node's sensitivities) ...
            for c in 0..width {
                let (dv, dp) = (nvel[c], nphi[c]);
                let (df, dr) = (f0 * dv + f1 * dp, r0 * dv + r1 * dp);
                rx[c] = nx[c] + npsi[c] * gx + df * cs - dr * sn;
                ry[c] = ny[c] + npsi[c] * gy + df * sn + dr * cs;
                rpsi[c] = npsi[c] + p0 * dv + p1 * dp;
                rphi[c] = q0 * dv + q1 * dp;
            }
            // ... and through its inputs u_a and phi_u (this segment's controls).
            for (c, input, scale) in [(2 * u, 2, amax), (2 * u + 1, 3, bmax)] {
                let df = jac[(4 * k, input)] * scale;
                let dr = jac[(4 * k + 1, input)] * scale;
                rx[c] += df * cs - dr * sn;
                ry[c] += df * sn + dr * cs;
                rpsi[c] += jac[(4 * k + 2, input)] * scale;
                rphi[c] += jac[(4 * k + 3, input)] * scale;
            }
        }
        // The next node: the last sample, and the airspeed at the segment's end.
        let v_row = 4 * SUBSAMPLES;
        let (v0, v1) = (jac[(v_row, 0)], jac[(v_row, 1)]);
        for c in 0..width {
            nvel[c] = v0 * nvel[c] + v1 * nphi[c];
        }
        nvel[2 * u] += jac[(v_row, 2)] * amax;
        nvel[2 * u + 1] += jac[(v_row, 3)] * bmax;
        let rows = &out.sens[last..last + 4 * nv];
        nx.copy_from_slice(&rows[..nv]);
        ny.copy_from_slice(&rows[nv..2 * nv]);
        npsi.copy_from_slice(&rows[2 * nv..3 * nv]);
        nphi.copy_from_slice(&rows[3 * nv..]);
        if let Some(s) = out.state.last() {
            at = [s[0], s[1], s[2], y[v_row], s[3]];
        }
    }
}

#[cfg(test)]
#[path = "horizon_tests.rs"]
mod tests;
