//! The conic program handed to Clarabel, built once and updated in place each tick.
//!
//! Decision variable ΔU (3 per control step). Cost `½ ΔUᵀ H ΔU + qᵀ ΔU` (eq. 8/10). Rows, in
//! Clarabel's cone order (`A ΔU + s = b`, `s` in the cone):
//! 1. box `|Δu_i| <= du_max` (nonnegative cone, 2·NDU rows);
//! 2. minimum speed `d · v_k >= v_min`, with `d` the current velocity direction (nonnegative
//!    cone; only when `v_min > 0`; its A entries change every tick);
//! 3. `‖a_m‖ <= a_max`, m = 0..HU-1 (second-order cones of 4; later steps hold `a_{HU-1}`);
//! 4. `‖v_k‖ <= v_max` (second-order cones of 4).
//!
//! Rows 2 and 4 are imposed at the steps [`VEL_STEPS`] = 1..=HU and HZ only, which is exact:
//! after the control horizon the acceleration is constant, so v_k is affine in k on
//! HU..=HZ, and a convex constraint (a norm ball, a halfspace) that holds at both ends of a
//! segment holds along it. The program shrinks from 150 rows to 80 at no loss.
//!
//! Matrices are assembled column by column from a structural pattern, so explicit zeros keep
//! their slots and `update_A` can write them later; presolve and zero-dropping are off.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

use super::condensed::{Condensed, HU, HZ, Increments, NDU, Stacked};

/// Horizon steps (1-based) at which speed limits are imposed: 1..=HU and HZ.
pub const VEL_STEPS: [usize; HU + 1] = {
    let mut s = [HZ; HU + 1];
    let mut i = 0;
    while i < HU {
        s[i] = i + 1;
        i += 1;
    }
    s
};
/// Number of speed-limited steps.
const NV: usize = HU + 1;
use crate::geometry::Vec3;

/// Limits and solver bounds the program is built with.
#[derive(Debug, Clone, Copy)]
pub struct QpLimits {
    /// Largest acceleration magnitude, m/s².
    pub a_max: f64,
    /// Largest speed, m/s.
    pub v_max: f64,
    /// Smallest speed along the current direction, m/s (0 = no such rows).
    pub v_min: f64,
    /// Largest control increment per component per step, m/s².
    pub du_max: f64,
    /// Clarabel iteration limit.
    pub max_iter: u32,
    /// Clarabel gap and feasibility tolerance.
    pub tolerance: f64,
    /// Clarabel time limit, seconds.
    pub time_limit: f64,
}

/// Why a solve did not give a usable answer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum QpFailure {
    /// Clarabel stopped with this status.
    Status(SolverStatus),
    /// It claimed success but returned a non-finite number.
    NotFinite,
}

/// The program and its in-place buffers.
pub struct ConicQp {
    solver: DefaultSolver<f64>,
    q: Vec<f64>,
    b: Vec<f64>,
    nzval: Vec<f64>,
    /// (nz index, horizon step k (1-based), axis) of every minimum-speed entry.
    min_speed_slots: Vec<(usize, usize, usize)>,
    /// (k, Θ_v value) per minimum-speed entry, in the same order.
    min_speed_theta: Vec<f64>,
    rows_box: usize,
    rows_min: usize,
    limits: QpLimits,
    /// Iterations of the last solve.
    pub last_iterations: u32,
}

impl ConicQp {
    /// Builds the program for the prediction `c` with Hessian `h` (upper triangle used).
    pub fn new(
        c: &Condensed,
        h: &nalgebra::SMatrix<f64, NDU, NDU>,
        limits: QpLimits,
    ) -> Result<Self, String> {
        let rows_box = 2 * NDU;
        let rows_min = if limits.v_min > 0.0 { NV } else { 0 };
        let rows_acc = 4 * HU;
        let rows_vel = 4 * NV;
        let m = rows_box + rows_min + rows_acc + rows_vel;
        // Dense A with a structural pattern (Some = slot kept, even if zero now).
        let mut dense: Vec<Option<f64>> = vec![None; m * NDU];
        let at = |r: usize, col: usize| r * NDU + col;
        for i in 0..NDU {
            dense[at(i, i)] = Some(1.0);
            dense[at(NDU + i, i)] = Some(-1.0);
        }
        let theta_v = |k: usize, axis: usize, col: usize| c.theta[(6 * (k - 1) + 3 + axis, col)];
        let mut min_slots_dense = Vec::new();
        for (row, &k) in VEL_STEPS.iter().enumerate().take(rows_min) {
            let r = rows_box + row;
            for col in 0..NDU {
                if col / 3 < k.min(HU) {
                    let axis = col % 3;
                    dense[at(r, col)] =
                        Some(-theta_v(k, axis, col) * if axis == 0 { 1.0 } else { 0.0 });
                    min_slots_dense.push((r, col, k, axis));
                }
            }
        }
        let acc0 = rows_box + rows_min;
        for mstep in 0..HU {
            for axis in 0..3 {
                let r = acc0 + 4 * mstep + 1 + axis;
                for j in 0..=mstep {
                    dense[at(r, 3 * j + axis)] = Some(-1.0);
                }
            }
        }
        let vel0 = acc0 + rows_acc;
        for (row, &k) in VEL_STEPS.iter().enumerate() {
            for axis in 0..3 {
                let r = vel0 + 4 * row + 1 + axis;
                for col in 0..NDU {
                    let v = theta_v(k, axis, col);
                    if v != 0.0 {
                        dense[at(r, col)] = Some(-v);
                    }
                }
            }
        }
        // Column-major CSC with sorted rows.
        let (mut colptr, mut rowval, mut nzval) = (vec![0usize], Vec::new(), Vec::new());
        let mut slot_of = vec![usize::MAX; m * NDU];
        for col in 0..NDU {
            for r in 0..m {
                if let Some(v) = dense[at(r, col)] {
                    slot_of[at(r, col)] = nzval.len();
                    rowval.push(r);
                    nzval.push(v);
                }
            }
            colptr.push(nzval.len());
        }
        let min_speed_slots: Vec<_> = min_slots_dense
            .iter()
            .map(|&(r, col, k, axis)| (slot_of[at(r, col)], k, axis))
            .collect();
        let min_speed_theta = min_slots_dense
            .iter()
            .map(|&(_, col, k, axis)| theta_v(k, axis, col))
            .collect();
        let a = CscMatrix::new(m, NDU, colptr, rowval, nzval.clone());
        // Upper triangle of H.
        let (mut pc, mut pr, mut pv) = (vec![0usize], Vec::new(), Vec::new());
        for col in 0..NDU {
            for r in 0..=col {
                pr.push(r);
                pv.push(h[(r, col)]);
            }
            pc.push(pv.len());
        }
        let p = CscMatrix::new(NDU, NDU, pc, pr, pv);
        let mut cones = vec![SupportedConeT::NonnegativeConeT(rows_box + rows_min)];
        cones.extend((0..HU + NV).map(|_| SupportedConeT::SecondOrderConeT(4)));
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .max_iter(limits.max_iter)
            .time_limit(limits.time_limit)
            .tol_gap_abs(limits.tolerance)
            .tol_gap_rel(limits.tolerance)
            .tol_feas(limits.tolerance)
            .build()
            .map_err(|e| format!("clarabel settings: {e}"))?;
        let q = vec![0.0; NDU];
        let mut b = vec![0.0; m];
        b[..rows_box].fill(limits.du_max);
        for mstep in 0..HU {
            b[acc0 + 4 * mstep] = limits.a_max;
        }
        for row in 0..NV {
            b[vel0 + 4 * row] = limits.v_max;
        }
        let solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings)
            .map_err(|e| format!("clarabel setup: {e}"))?;
        Ok(ConicQp {
            solver,
            q,
            b,
            nzval,
            min_speed_slots,
            min_speed_theta,
            rows_box,
            rows_min,
            limits,
            last_iterations: 0,
        })
    }

    /// Solves for the increments given the linear cost `lin` (= q), the free response `free`
    /// (Ψx + Γu_prev, positions relative to the vehicle), the previous control and the current
    /// direction of flight `dir` (unit; used only with a minimum speed). On success the
    /// optimal ΔU is written to `out`.
    pub fn solve(
        &mut self,
        lin: &Increments,
        free: &Stacked,
        u_prev: &Vec3,
        dir: &Vec3,
        out: &mut Increments,
    ) -> Result<(), QpFailure> {
        self.q.copy_from_slice(lin.as_slice());
        let vel = |k: usize, axis: usize| free[6 * (k - 1) + 3 + axis];
        if self.rows_min > 0 {
            for (row, &k) in VEL_STEPS.iter().enumerate() {
                let dv = dir.x * vel(k, 0) + dir.y * vel(k, 1) + dir.z * vel(k, 2);
                self.b[self.rows_box + row] = dv - self.limits.v_min;
            }
            for (s, &(nz, _k, axis)) in self.min_speed_slots.iter().enumerate() {
                self.nzval[nz] = -dir[axis] * self.min_speed_theta[s];
            }
        }
        let acc0 = self.rows_box + self.rows_min;
        for mstep in 0..HU {
            for axis in 0..3 {
                self.b[acc0 + 4 * mstep + 1 + axis] = u_prev[axis];
            }
        }
        let vel0 = acc0 + 4 * HU;
        for (row, &k) in VEL_STEPS.iter().enumerate() {
            for axis in 0..3 {
                self.b[vel0 + 4 * row + 1 + axis] = vel(k, axis);
            }
        }
        let updated = self
            .solver
            .update_q(&self.q)
            .and_then(|_| self.solver.update_b(&self.b))
            .and_then(|_| {
                if self.rows_min > 0 {
                    self.solver.update_A(&self.nzval)
                } else {
                    Ok(())
                }
            });
        if updated.is_err() {
            return Err(QpFailure::Status(SolverStatus::NumericalError));
        }
        self.solver.solve();
        let sol = &self.solver.solution;
        self.last_iterations = sol.iterations;
        match sol.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                if sol.x.iter().all(|v| v.is_finite()) && sol.x.len() == NDU {
                    out.as_mut_slice().copy_from_slice(&sol.x);
                    Ok(())
                } else {
                    Err(QpFailure::NotFinite)
                }
            }
            other => Err(QpFailure::Status(other)),
        }
    }
}
