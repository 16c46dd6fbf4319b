//! The condensed prediction of eq. 7-9 for the double integrator: stacked future states
//! `Z = Ψ x + Γ u_prev + Θ ΔU` over the prediction horizon, with the control held after the
//! control horizon. Built once at start-up as fixed-size matrices; `dt` is runtime.
//!
//! The model is the exact zero-order-hold discretisation `A = [[I, dt I], [0, I]]`,
//! `B = [dt²/2 I; dt I]` (the paper's eq. 6 writes `B = [0; dt I]`, which drops the position
//! effect of the acceleration within a step; the exact form makes the model equal the plant).

use nalgebra::{SMatrix, SVector};

/// Prediction horizon (steps).
pub const HZ: usize = 20;
/// Control horizon (steps with a free control increment; chosen by measurement, see README).
pub const HU: usize = 5;
/// Rows of the stacked prediction (6 states per step).
pub const NZ: usize = 6 * HZ;
/// Decision variables (3 increments per control step).
pub const NDU: usize = 3 * HU;

/// One-step state transition.
pub type StateMatrix = SMatrix<f64, 6, 6>;
/// One-step input matrix.
pub type InputMatrix = SMatrix<f64, 6, 3>;
/// Ψ: stacked free response to the initial state.
pub type Psi = SMatrix<f64, NZ, 6>;
/// Γ: stacked response to the previous control held.
pub type Gamma = SMatrix<f64, NZ, 3>;
/// Θ: stacked response to the control increments.
pub type Theta = SMatrix<f64, NZ, NDU>;
/// A stacked prediction or reference.
pub type Stacked = SVector<f64, NZ>;
/// A vector of control increments.
pub type Increments = SVector<f64, NDU>;

/// The prediction matrices for one `dt`.
#[derive(Debug, Clone)]
pub struct Condensed {
    /// Sample time, seconds.
    pub dt: f64,
    /// Ψ.
    pub psi: Box<Psi>,
    /// Γ.
    pub gamma: Box<Gamma>,
    /// Θ.
    pub theta: Box<Theta>,
}

/// `A` and `B` of the discretised double integrator.
pub fn model(dt: f64) -> (StateMatrix, InputMatrix) {
    let mut a = StateMatrix::identity();
    let mut b = InputMatrix::zeros();
    for k in 0..3 {
        a[(k, k + 3)] = dt;
        b[(k, k)] = 0.5 * dt * dt;
        b[(k + 3, k)] = dt;
    }
    (a, b)
}

impl Condensed {
    /// Builds Ψ, Γ and Θ for sample time `dt`.
    pub fn new(dt: f64) -> Self {
        let (a, b) = model(dt);
        let mut psi = Box::new(Psi::zeros());
        let mut gamma = Box::new(Gamma::zeros());
        let mut theta = Box::new(Theta::zeros());
        // powers[n] = A^n B, n = 0..HZ-1
        let mut powers = [InputMatrix::zeros(); HZ];
        let mut an = StateMatrix::identity();
        for p in powers.iter_mut() {
            *p = an * b;
            an *= a;
        }
        let mut ai = StateMatrix::identity();
        for i in 1..=HZ {
            ai *= a;
            let row = 6 * (i - 1);
            psi.fixed_view_mut::<6, 6>(row, 0).copy_from(&ai);
            // x_i = A^i x + sum_{j<i} A^{i-1-j} B u_j, with u_j = u_prev + sum_{m<=min(j,HU-1)} du_m
            let mut g = InputMatrix::zeros();
            for j in 0..i {
                g += powers[i - 1 - j];
            }
            gamma.fixed_view_mut::<6, 3>(row, 0).copy_from(&g);
            for m in 0..HU.min(i) {
                let mut t = InputMatrix::zeros();
                for j in m..i {
                    t += powers[i - 1 - j];
                }
                theta.fixed_view_mut::<6, 3>(row, 3 * m).copy_from(&t);
            }
        }
        Condensed {
            dt,
            psi,
            gamma,
            theta,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Vec3;
    use crate::vehicle::State;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn matches_a_brute_force_rollout() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for dt in [0.05, 0.1, 0.2] {
            let c = Condensed::new(dt);
            for _ in 0..20 {
                let mut r = || rng.gen_range(-5.0..5.0);
                let x0 = State {
                    pos: Vec3::new(r(), r(), r()),
                    vel: Vec3::new(r(), r(), r()),
                };
                let u_prev = Vec3::new(r(), r(), r());
                let du = Increments::from_fn(|_, _| r());
                let mut xv = SVector::<f64, 6>::zeros();
                xv.fixed_rows_mut::<3>(0).copy_from(&x0.pos);
                xv.fixed_rows_mut::<3>(3).copy_from(&x0.vel);
                let z = *c.psi * xv + *c.gamma * u_prev + *c.theta * du;
                let (mut s, mut u) = (x0, u_prev);
                for i in 0..HZ {
                    if i < HU {
                        u += du.fixed_rows::<3>(3 * i);
                    }
                    s = s.step(&u, dt);
                    let zi = z.fixed_rows::<6>(6 * i);
                    assert!(
                        (zi.fixed_rows::<3>(0) - s.pos).norm() < 1e-9,
                        "pos step {i}"
                    );
                    assert!(
                        (zi.fixed_rows::<3>(3) - s.vel).norm() < 1e-9,
                        "vel step {i}"
                    );
                }
            }
        }
    }

    #[test]
    fn model_is_the_double_integrator() {
        let (a, b) = model(0.1);
        assert_eq!(a[(0, 3)], 0.1);
        assert!((b[(0, 0)] - 0.005).abs() < 1e-15 && b[(3, 0)] == 0.1);
    }
}
