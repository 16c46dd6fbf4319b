//! The conic program of one MPC tick, in dense form shared by both solvers.
//!
//! Decision variable ΔU (NDU). Cost `½ ΔUᵀ H ΔU + qᵀ ΔU` (eq. 8/10). Constraints
//! `G ΔU + s = h`, `s` in the cone, rows in cone order:
//! 1. box `|Δu_i| <= du_max` (nonnegative, 2·NDU rows);
//! 2. minimum speed `d · v_k >= min(v_min, reachable_k)` (nonnegative, NV rows), `d` the
//!    current direction of flight; its G entries change every tick. `reachable_k` is a speed
//!    the airframe can surely reach along `d` by step k from its speed now (see
//!    [`Program::update`]), so a fixed-wing below its minimum speed (at rest before take-off,
//!    or slowed by its autopilot's hold) gets a feasible program that climbs back to `v_min`
//!    at full acceleration instead of an infeasible one. Without a minimum speed these rows
//!    read `0 <= 1` (kept so that the program has one fixed shape);
//! 3. `‖a_m - push‖ <= a_max`, m = 0..HU-1 (second-order cones of 4; later steps hold
//!    `a_{HU-1}`; `push` is the air's, zero unless estimated);
//! 4. `‖v_k - wind‖ <= v_max` (second-order cones of 4), or, for a vehicle above `v_max`
//!    now, what it surely slows to by step k (see [`Program::update`]).
//!
//! Rows 2 and 4 are imposed at the steps [`VEL_STEPS`] = 1..=HU and HZ only, which is exact:
//! after the control horizon the acceleration is constant, so v_k is affine in k on HU..=HZ,
//! and a convex constraint (a ball, a halfspace) that holds at both ends of a segment holds
//! along it. The program has 80 rows instead of 150 at no loss.

use nalgebra::{SMatrix, SVector};

use super::condensed::{Condensed, HU, HZ, NDU, Stacked};
use crate::geometry::Vec3;

/// Horizon steps (1-based) at which speed limits are imposed: 1..=HU and HZ.
pub const VEL_STEPS: [usize; NV] = {
    let mut s = [HZ; NV];
    let mut i = 0;
    while i < HU {
        s[i] = i + 1;
        i += 1;
    }
    s
};
/// Number of speed-limited steps.
pub const NV: usize = HU + 1;
/// Rows in the nonnegative cone.
pub const NL: usize = 2 * NDU + NV;
/// Number of second-order cones (each of dimension 4).
pub const NSOC: usize = HU + NV;
/// Rows in all.
pub const M: usize = NL + 4 * NSOC;

/// First row of the minimum-speed block.
const MIN0: usize = 2 * NDU;
/// First row of the acceleration cones.
const ACC0: usize = NL;
/// First row of the speed cones.
const VEL0: usize = NL + 4 * HU;

/// Limits the program enforces.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Largest acceleration magnitude, m/s².
    pub a_max: f64,
    /// Largest speed, m/s.
    pub v_max: f64,
    /// Smallest speed along the current direction, m/s (0 = none).
    pub v_min: f64,
    /// Largest control increment per component per step, m/s².
    pub du_max: f64,
}

/// G, h and the structural pattern of G (entries that may ever be non-zero).
#[derive(Debug, Clone)]
pub struct Program {
    /// Constraint matrix.
    pub g: Box<SMatrix<f64, M, NDU>>,
    /// Right-hand side.
    pub h: SVector<f64, M>,
    /// Structural non-zeros of `g`.
    pub pattern: Box<SMatrix<bool, M, NDU>>,
    /// Per second-order cone k: coefficients c with rows 1..=3 of its block equal to
    /// `-(cᵀ ⊗ I₃)` (row 0 is zero). The solver uses this Kronecker structure.
    pub soc_coeff: [[f64; HU]; NSOC],
    /// Per second-order cone: how many leading coefficients of `soc_coeff` may be non-zero
    /// (the rest are zero).
    pub soc_len: [usize; NSOC],
    /// Per second-order cone: whether its leading coefficients are all exactly one.
    pub soc_unit: [bool; NSOC],
    theta_v: Box<SMatrix<f64, NV, NDU>>,
    /// Per minimum-speed row: Θ_v's value on each control step's three columns (the same
    /// on every axis).
    theta_blocks: [[f64; HU]; NV],
    /// The unit direction of flight of the minimum-speed rows (set by `update`).
    dir: Vec3,
    limits: Limits,
    dt: f64,
    turn_steps: f64,
}

/// The share of `a_max` the minimum-speed floor assumes when the vehicle is below `v_min`.
const REACH: f64 = 0.9;

impl Program {
    /// The program's fixed parts for prediction `c`.
    pub fn new(c: &Condensed, limits: Limits) -> Self {
        let mut g = Box::new(SMatrix::<f64, M, NDU>::zeros());
        let mut pattern = Box::new(SMatrix::<bool, M, NDU>::from_element(false));
        let mut h = SVector::<f64, M>::zeros();
        let mut set = |g: &mut SMatrix<f64, M, NDU>, r: usize, col: usize, v: f64| {
            g[(r, col)] = v;
            pattern[(r, col)] = true;
        };
        for i in 0..NDU {
            set(&mut g, i, i, 1.0);
            set(&mut g, NDU + i, i, -1.0);
            h[i] = limits.du_max;
            h[NDU + i] = limits.du_max;
        }
        // Θ_v: the (scalar, same on every axis) effect of Δu_m on v_k.
        let mut theta_v = Box::new(SMatrix::<f64, NV, NDU>::zeros());
        for (row, &k) in VEL_STEPS.iter().enumerate() {
            for col in 0..NDU {
                theta_v[(row, col)] = c.theta[(6 * (k - 1) + 3 + col % 3, col)];
            }
        }
        for (row, &k) in VEL_STEPS.iter().enumerate() {
            h[MIN0 + row] = 1.0;
            if limits.v_min > 0.0 {
                for col in 0..3 * k.min(HU) {
                    set(&mut g, MIN0 + row, col, 0.0);
                }
            }
            h[VEL0 + 4 * row] = limits.v_max;
            for col in 0..NDU {
                if theta_v[(row, col)] != 0.0 {
                    set(
                        &mut g,
                        VEL0 + 4 * row + 1 + col % 3,
                        col,
                        -theta_v[(row, col)],
                    );
                }
            }
        }
        for m in 0..HU {
            h[ACC0 + 4 * m] = limits.a_max;
            for axis in 0..3 {
                for j in 0..=m {
                    set(&mut g, ACC0 + 4 * m + 1 + axis, 3 * j + axis, -1.0);
                }
            }
        }
        let mut soc_coeff = [[0.0; HU]; NSOC];
        for (k, c) in soc_coeff.iter_mut().enumerate() {
            for (j, cj) in c.iter_mut().enumerate() {
                *cj = -g[(NL + 4 * k + 1, 3 * j)];
            }
        }
        let soc_len = soc_coeff.map(|c| c.iter().rposition(|&v| v != 0.0).map_or(0, |i| i + 1));
        let theta_blocks =
            std::array::from_fn(|row| std::array::from_fn(|a| theta_v[(row, 3 * a)]));
        let soc_unit =
            std::array::from_fn(|k| soc_coeff[k][..soc_len[k]].iter().all(|&v| v == 1.0));
        // Steps to turn any acceleration round to `a_max` along `d` at `du_max` per step.
        let turn_steps = if limits.du_max > 0.0 {
            (2.0 * limits.a_max / limits.du_max).ceil()
        } else {
            f64::INFINITY
        };
        Program {
            g,
            h,
            pattern,
            soc_coeff,
            soc_len,
            soc_unit,
            theta_v,
            theta_blocks,
            dir: Vec3::zeros(),
            limits,
            dt: c.dt,
            turn_steps,
        }
    }

    /// `out = G x` from G's structure (the same as the dense product, in a fraction of the
    /// work): the box rows' signed units, the minimum-speed rows' Kronecker form, and each
    /// cone's `-(cᵀ ⊗ I₃)` block.
    pub fn g_mul_into(&self, x: &SVector<f64, NDU>, out: &mut SVector<f64, M>) {
        for i in 0..NDU {
            out[i] = x[i];
            out[NDU + i] = -x[i];
        }
        let part = |j: usize| Vec3::new(x[3 * j], x[3 * j + 1], x[3 * j + 2]);
        // Minimum-speed row r: -Σ θ_rj (d · x_j).
        let along: [f64; HU] = std::array::from_fn(|j| self.dir.dot(&part(j)));
        for row in 0..NV {
            let (theta, n) = self.min_speed_blocks(row);
            out[MIN0 + row] = -(0..n).map(|j| theta[j] * along[j]).sum::<f64>();
        }
        // A cone whose coefficients are ones takes minus the sum of its leading blocks.
        let mut prefix = [Vec3::zeros(); HU + 1];
        for j in 0..HU {
            prefix[j + 1] = prefix[j] + part(j);
        }
        for (k, c) in self.soc_coeff.iter().enumerate() {
            let n = self.soc_len[k];
            let acc = if self.soc_unit[k] {
                prefix[n]
            } else {
                (0..n).fold(Vec3::zeros(), |acc, j| acc + part(j) * c[j])
            };
            out[NL + 4 * k] = 0.0;
            for a in 0..3 {
                out[NL + 4 * k + 1 + a] = -acc[a];
            }
        }
    }

    /// `Gᵀ v` from G's structure (see [`Program::g_mul_into`]).
    pub fn gt_mul(&self, v: &SVector<f64, M>) -> SVector<f64, NDU> {
        let mut out = SVector::<f64, NDU>::zeros();
        for i in 0..NDU {
            out[i] = v[i] - v[NDU + i];
        }
        let mut blocks = [Vec3::zeros(); HU];
        let mut along = [0.0; HU];
        for row in 0..NV {
            let (theta, n) = self.min_speed_blocks(row);
            for j in 0..n {
                along[j] -= theta[j] * v[MIN0 + row];
            }
        }
        // The ones-cones add to every block up to their length: summed by length, from the
        // longest down.
        let mut by_len = [Vec3::zeros(); HU + 1];
        for (k, c) in self.soc_coeff.iter().enumerate() {
            let r = NL + 4 * k + 1;
            let vk = Vec3::new(v[r], v[r + 1], v[r + 2]);
            let n = self.soc_len[k];
            if self.soc_unit[k] {
                by_len[n] += vk;
            } else {
                for (b, &cj) in blocks.iter_mut().zip(c).take(n) {
                    *b += vk * cj;
                }
            }
        }
        let mut suffix = Vec3::zeros();
        for j in (0..HU).rev() {
            suffix += by_len[j + 1];
            let b = self.dir * along[j] - blocks[j] - suffix;
            for a in 0..3 {
                out[3 * j + a] += b[a];
            }
        }
        out
    }

    /// Minimum-speed row `row` of G as `-θ_j d` on control step j's columns: the θ_j and
    /// the number of steps with them (none without a minimum speed).
    pub fn min_speed_blocks(&self, row: usize) -> ([f64; HU], usize) {
        let n = if self.has_min_speed() {
            VEL_STEPS[row].min(HU)
        } else {
            0
        };
        (self.theta_blocks[row], n)
    }

    /// The unit direction of flight the minimum-speed rows are along.
    pub fn direction(&self) -> Vec3 {
        self.dir
    }

    /// True when the minimum-speed rows are live (a fixed-wing).
    pub fn has_min_speed(&self) -> bool {
        self.limits.v_min > 0.0
    }

    /// Writes this tick's data: the free response (Ψx + Γu_prev, positions relative to the
    /// vehicle), the previous control, the unit direction of flight through the air `dir`,
    /// the airspeed along it now, and the wind `air` (the air's velocity, held over the
    /// horizon; zero: the speeds are ground speeds). The speed limits bound `v_k - air`. The
    /// ceiling at step k is `v_max`, or, above it now, what it surely slows to:
    /// `along - 0.9 a_max (k - turn) dt`. The minimum-speed floor at step k is `v_min`, or, when
    /// the vehicle is too slow to reach that, what it surely reaches: `along + 0.9 a_max (k -
    /// turn) dt`, where `turn` steps of
    /// `du_max` suffice to swing any acceleration round to `a_max` along `dir`. The air's
    /// `push` (m/s², added to whatever is sent) centres the acceleration cones: the command
    /// sent, `a_m - push`, is what `a_max` bounds, and the speeds' reach assumes only
    /// `a_max - |push|`.
    pub fn update(
        &mut self,
        free: &Stacked,
        u_prev: &Vec3,
        dir: &Vec3,
        along: f64,
        air: &Vec3,
        push: &Vec3,
    ) {
        let reach_acc = REACH * (self.limits.a_max - push.norm()).max(0.0);
        self.dir = *dir;
        let vel = |k: usize, axis: usize| free[6 * (k - 1) + 3 + axis] - air[axis];
        for (row, &k) in VEL_STEPS.iter().enumerate() {
            if self.limits.v_min > 0.0 {
                let dv = dir.x * vel(k, 0) + dir.y * vel(k, 1) + dir.z * vel(k, 2);
                let reachable = along + reach_acc * (k as f64 - self.turn_steps) * self.dt;
                let floor = if reachable.is_finite() {
                    self.limits.v_min.min(reachable)
                } else {
                    self.limits.v_min
                };
                self.h[MIN0 + row] = dv - floor;
                for col in 0..3 * k.min(HU) {
                    self.g[(MIN0 + row, col)] = -dir[col % 3] * self.theta_v[(row, col)];
                }
            }
            // Above v_max now (a gust, a wind estimate that just changed): the ceiling is
            // what it surely slows to by step k, so the program stays feasible.
            let slowed = along - reach_acc * (k as f64 - self.turn_steps) * self.dt;
            self.h[VEL0 + 4 * row] = if slowed.is_finite() {
                self.limits.v_max.max(slowed)
            } else {
                self.limits.v_max
            };
            for axis in 0..3 {
                self.h[VEL0 + 4 * row + 1 + axis] = vel(k, axis);
            }
        }
        for m in 0..HU {
            for axis in 0..3 {
                self.h[ACC0 + 4 * m + 1 + axis] = u_prev[axis] - push[axis];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cone_blocks_have_the_kronecker_structure() {
        let c = Condensed::new(0.1);
        let p = Program::new(
            &c,
            Limits {
                a_max: 5.0,
                v_max: 15.0,
                v_min: 17.0,
                du_max: 5.0,
            },
        );
        for k in 0..NSOC {
            let r = NL + 4 * k;
            for col in 0..NDU {
                assert_eq!(p.g[(r, col)], 0.0);
                for axis in 0..3 {
                    let want = if col % 3 == axis {
                        -p.soc_coeff[k][col / 3]
                    } else {
                        0.0
                    };
                    assert_eq!(
                        p.g[(r + 1 + axis, col)],
                        want,
                        "cone {k} axis {axis} col {col}"
                    );
                }
            }
        }
    }

    #[test]
    fn structured_products_equal_the_dense_ones() {
        let c = Condensed::new(0.1);
        for v_min in [0.0, 17.8] {
            let mut p = Program::new(
                &c,
                Limits {
                    a_max: 4.9,
                    v_max: 35.7,
                    v_min,
                    du_max: 4.9,
                },
            );
            let free = Stacked::from_fn(|i, _| (i as f64 * 0.37).cos() * 20.0);
            p.update(
                &free,
                &Vec3::new(1.0, -0.5, 0.2),
                &Vec3::new(0.6, 0.8, 0.0),
                20.0,
                &Vec3::zeros(),
                &Vec3::new(0.5, 0.0, 0.0),
            );
            let x = SVector::<f64, NDU>::from_fn(|i, _| (i as f64 * 1.3).sin());
            let v = SVector::<f64, M>::from_fn(|i, _| (i as f64 * 0.7).cos());
            let mut gx = SVector::<f64, M>::zeros();
            p.g_mul_into(&x, &mut gx);
            assert!((gx - *p.g * x).amax() < 1e-12);
            assert!((p.gt_mul(&v) - p.g.tr_mul(&v)).amax() < 1e-12);
        }
    }

    #[test]
    fn box_rows_are_signed_unit_rows() {
        let p = Program::new(
            &Condensed::new(0.1),
            Limits {
                a_max: 5.0,
                v_max: 15.0,
                v_min: 0.0,
                du_max: 5.0,
            },
        );
        for r in 0..2 * NDU {
            for col in 0..NDU {
                let want = if col == r % NDU {
                    if r < NDU { 1.0 } else { -1.0 }
                } else {
                    0.0
                };
                assert_eq!(p.g[(r, col)], want);
            }
        }
    }
}
