//! The tick's cost terms one axis at a time. The model is three identical scalar double
//! integrators and the cost weighs the axes alike, so Ψ, Γ, the cost's `ΘᵀQ` and the
//! unconstrained gain `H⁻¹ΘᵀQ` act on each axis independently with the same coefficients:
//! the products of a tick are HU x HZ per axis instead of 15 x 120 (a ninth of the work).

use nalgebra::SMatrix;

use super::condensed::{Condensed, HU, HZ, Increments, NDU, NZ, Stacked};
use super::reference::Horizon;
use crate::geometry::Vec3;
use crate::vehicle::State;

/// One axis' matrices, taken from the stacked ones.
#[derive(Debug, Clone)]
pub struct PerAxis {
    /// Position at step i per m/s of velocity now, and per m/s² of the held control.
    pos_from_vel: [f64; HZ],
    pos_from_u: [f64; HZ],
    /// Velocity at step i per m/s² of the held control (per m/s of velocity now: 1).
    vel_from_u: [f64; HZ],
    /// `ΘᵀQ` on the position errors and on the velocity errors (HU x HZ each).
    cost_pos: SMatrix<f64, HU, HZ>,
    cost_vel: SMatrix<f64, HU, HZ>,
    /// `H⁻¹ΘᵀQ` likewise.
    gain_pos: SMatrix<f64, HU, HZ>,
    gain_vel: SMatrix<f64, HU, HZ>,
}

/// One tick's terms.
#[derive(Debug, Clone, Copy)]
pub struct Terms {
    /// The free response `Ψx + Γu_prev` (positions relative to the vehicle).
    pub free: Stacked,
    /// The cost's linear term `q = -ΘᵀQ (W - free)`.
    pub lin: Increments,
    /// The unconstrained optimum `H⁻¹ΘᵀQ (W - free)`.
    pub unconstrained: Increments,
}

impl PerAxis {
    /// The x-axis rows and columns of `cond`'s Ψ and Γ, of `cost` (`ΘᵀQ`) and of `gain`.
    pub fn new(
        cond: &Condensed,
        cost: &SMatrix<f64, NDU, NZ>,
        gain: &SMatrix<f64, NDU, NZ>,
    ) -> Self {
        let (psi, gamma) = (&cond.psi, &cond.gamma);
        PerAxis {
            pos_from_vel: std::array::from_fn(|i| psi[(6 * i, 3)]),
            pos_from_u: std::array::from_fn(|i| gamma[(6 * i, 0)]),
            vel_from_u: std::array::from_fn(|i| gamma[(6 * i + 3, 0)]),
            cost_pos: SMatrix::from_fn(|j, i| cost[(3 * j, 6 * i)]),
            cost_vel: SMatrix::from_fn(|j, i| cost[(3 * j, 6 * i + 3)]),
            gain_pos: SMatrix::from_fn(|j, i| gain[(3 * j, 6 * i)]),
            gain_vel: SMatrix::from_fn(|j, i| gain[(3 * j, 6 * i + 3)]),
        }
    }

    /// This tick's terms for the vehicle at `state`, the control `last` held, and the
    /// reference `horizon`.
    pub fn terms(&self, state: &State, last: &Vec3, horizon: &Horizon) -> Terms {
        let mut free = Stacked::zeros();
        let mut err_pos = SMatrix::<f64, HZ, 3>::zeros();
        let mut err_vel = SMatrix::<f64, HZ, 3>::zeros();
        for i in 0..HZ {
            for a in 0..3 {
                let p = self.pos_from_vel[i] * state.vel[a] + self.pos_from_u[i] * last[a];
                let v = state.vel[a] + self.vel_from_u[i] * last[a];
                free[6 * i + a] = p;
                free[6 * i + 3 + a] = v;
                err_pos[(i, a)] = horizon.pos[i][a] - state.pos[a] - p;
                err_vel[(i, a)] = horizon.vel[i][a] - v;
            }
        }
        let cost = self.cost_pos * err_pos + self.cost_vel * err_vel;
        let gain = self.gain_pos * err_pos + self.gain_vel * err_vel;
        Terms {
            free,
            lin: Increments::from_fn(|i, _| -cost[(i / 3, i % 3)]),
            unconstrained: Increments::from_fn(|i, _| gain[(i / 3, i % 3)]),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::SVector;

    #[test]
    fn the_per_axis_terms_equal_the_stacked_products() {
        let cond = Condensed::new(0.1);
        let q = Stacked::from_fn(|i, _| if i % 6 < 3 { 1.0 } else { 0.5 });
        let cost: SMatrix<f64, NDU, NZ> =
            cond.theta.transpose() * SMatrix::<f64, NZ, NZ>::from_diagonal(&q);
        let mut h: SMatrix<f64, NDU, NDU> = cost * *cond.theta;
        for i in 0..NDU {
            h[(i, i)] += 0.2;
        }
        let gain = h.cholesky().map(|c| c.solve(&cost));
        let gain = gain.unwrap_or_else(|| panic!("positive definite"));
        let axis = PerAxis::new(&cond, &cost, &gain);
        let state = State {
            pos: Vec3::new(10.0, -4.0, 30.0),
            vel: Vec3::new(12.0, 3.0, -1.5),
        };
        let last = Vec3::new(0.7, -1.2, 0.3);
        let mut horizon = Horizon::default();
        for i in 0..HZ {
            let t = i as f64 * 0.1;
            horizon.pos[i] = Vec3::new(10.0 + 12.5 * t, -4.0 + 2.0 * t, 30.0 + t * t);
            horizon.vel[i] = Vec3::new(12.5, 2.0, 2.0 * t);
        }
        let terms = axis.terms(&state, &last, &horizon);
        let mut x = SVector::<f64, 6>::zeros();
        x.fixed_rows_mut::<3>(3).copy_from(&state.vel);
        let free = *cond.psi * x + *cond.gamma * last;
        let mut e = Stacked::zeros();
        for i in 0..HZ {
            for a in 0..3 {
                e[6 * i + a] = horizon.pos[i][a] - state.pos[a] - free[6 * i + a];
                e[6 * i + 3 + a] = horizon.vel[i][a] - free[6 * i + 3 + a];
            }
        }
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-10 * (1.0 + b.abs());
        assert!(
            terms
                .free
                .iter()
                .zip(free.iter())
                .all(|(a, b)| close(*a, *b))
        );
        let lin = -(cost * e);
        assert!(terms.lin.iter().zip(lin.iter()).all(|(a, b)| close(*a, *b)));
        let best = gain * e;
        let got = terms.unconstrained;
        assert!(got.iter().zip(best.iter()).all(|(a, b)| close(*a, *b)));
    }
}
