//! A specialised primal-dual interior-point solver for the tick's [`Program`]: dense,
//! fixed-size, allocation-free, Nesterov-Todd scaling and Mehrotra's predictor-corrector,
//! following the cone QP method of CVXOPT (Vandenberghe, 2010). It solves exactly the
//! program Clarabel solves (tests compare the two); the controller runs it first and hands
//! the tick to Clarabel only if it fails. Each solve starts from the last one's solution
//! shifted a step and pushed inside the cone (a warm start; cold after a failure or
//! [`Ipm::forget`]).
//!
//! Two exact shortcuts come first: the unconstrained optimum when it meets every constraint,
//! and the last solution's active set settled by Newton's method ([`active`]), taken only
//! when it passes this solver's own stopping test. Most ticks need no iteration.
//!
//! The Newton directions are kept in the scaled space of λ = W z = W⁻¹ s: the predictor's
//! right-hand side is then `-λ` itself, and both step lengths are measured from λ, so only
//! the final step is mapped back to s and z.
//!
//! May import: `mpc`'s `program` and `condensed` only.

mod active;
mod cone;
mod normal;
mod warm;

use nalgebra::SMatrix;

use super::condensed::{Increments, NDU};
use super::program::{M, NL, NSOC, Program};
use cone::{Rows, Scaling, StepBase, add_identity, jdiv, jprod, min_eig, push_inside, sum_rows};
use normal::{Factor, assemble};
use warm::{WARM_HIGH, WARM_LOW, WARM_MU, shift, shift_duals};

/// Why the solver gave up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IpmFailure {
    /// Not converged within the iteration limit.
    MaxIterations,
    /// A scaling or factorisation broke down.
    Numerical,
}

/// The solver: keeps the last solution, shifted one step, as the next solve's start.
#[derive(Debug)]
pub struct Ipm {
    /// Iterations of the last solve (0 when the unconstrained optimum was taken).
    pub last_iterations: u32,
    /// Whether the last solve took the unconstrained optimum (no constraint active).
    pub last_unconstrained: bool,
    /// Whether the last solve was settled on the last one's active set ([`active`]).
    pub last_active_set: bool,
    max_iter: u32,
    tol: f64,
    /// One axis' Hessian, when the cost's is `H̄ ⊗ I₃` (the active-set shortcut needs it).
    axis: Option<active::AxisMatrix>,
    warm: Option<(Increments, Rows)>,
    work: Work,
}

/// A solve's work space, kept between solves so that none is zeroed per tick (each is written
/// in full before it is read).
#[derive(Debug)]
struct Work {
    rz: Rows,
    a: Rows,
    lambda: Rows,
    t: Rows,
    rc: Rows,
    kk: Factor,
    sc: Scaling,
    d: Direction,
}

impl Default for Work {
    fn default() -> Self {
        Work {
            rz: Rows::zeros(),
            a: Rows::zeros(),
            lambda: Rows::zeros(),
            t: Rows::zeros(),
            rc: Rows::zeros(),
            kk: Factor::default(),
            sc: Scaling::identity(),
            d: Direction::new(),
        }
    }
}

/// Whether every entry of `v` is at most `bound` in magnitude (false on a NaN); stops at the
/// first that is not.
fn within(v: &[f64], bound: f64) -> bool {
    v.iter().all(|x| x.abs() <= bound)
}

/// Where a solve starts: a point to iterate from, or a solution already settled.
#[allow(
    clippy::large_enum_variant,
    reason = "built once per tick on the stack; boxing it would allocate in the fast loop"
)]
enum Start {
    Point(Increments, Rows, Rows),
    Solved(Increments, Rows),
}

/// The work vectors of one Newton direction, reused across iterations.
#[derive(Debug)]
struct Direction {
    dx: Increments,
    /// Scaled ds̃ and dz̃ (`ds = W ds̃`, `dz = W⁻¹ dz̃`).
    ds: Rows,
    dz: Rows,
    tmp: Rows,
    gdx: Rows,
}

impl Direction {
    fn new() -> Self {
        Direction {
            dx: Increments::zeros(),
            ds: Rows::zeros(),
            dz: Rows::zeros(),
            tmp: Rows::zeros(),
            gdx: Rows::zeros(),
        }
    }

    /// With Y = W⁻¹G and `a = W⁻¹ rz`: dx from (H + YᵀY) dx = -rx - Yᵀ(a + t), then the
    /// scaled dz̃ = Y dx + a + t and ds̃ = t - dz̃ (so that λ ∘ (ds̃ + dz̃) = λ ∘ t).
    fn solve(
        &mut self,
        prog: &Program,
        sc: &Scaling,
        kk: &Factor,
        rx: &Increments,
        a: &Rows,
        t: &Rows,
    ) {
        // ds holds a + t until the end.
        for i in 0..M {
            self.ds[i] = a[i] + t[i];
        }
        sc.apply_inv(&self.ds, &mut self.tmp);
        self.dx = kk.solve(&(-rx - prog.gt_mul(&self.tmp)));
        prog.g_mul_into(&self.dx, &mut self.gdx);
        sc.apply_inv(&self.gdx, &mut self.tmp);
        for i in 0..M {
            self.dz[i] = self.tmp[i] + self.ds[i];
            self.ds[i] = t[i] - self.dz[i];
        }
    }

    /// The largest step from λ along both scaled directions that stays in the cone.
    fn max_step(&self, lambda: &StepBase, cap: f64) -> f64 {
        lambda
            .max_step(&self.ds, cap)
            .min(lambda.max_step(&self.dz, cap))
    }
}

impl Ipm {
    /// A solver for programs with cost Hessian `hess` that stops after `max_iter`
    /// iterations, or when the duality gap and both residuals are within `tol` (relative to
    /// the cost and the data).
    pub fn new(hess: &SMatrix<f64, NDU, NDU>, max_iter: u32, tol: f64) -> Self {
        Ipm {
            axis: active::axis_hessian(hess),
            last_iterations: 0,
            last_unconstrained: false,
            last_active_set: false,
            max_iter,
            tol,
            warm: None,
            work: Work::default(),
        }
    }

    /// Forgets the last solution (the next solve starts cold).
    pub fn forget(&mut self) {
        self.warm = None;
    }

    /// Takes `x`, the cost's unconstrained minimiser, as the solution when it satisfies every
    /// constraint: the program is convex, so with no constraint active it is the exact
    /// optimum (every multiplier zero), found without a Newton step. It is then the next
    /// solve's warm start; false (and nothing kept) when some constraint is violated.
    fn accept_unconstrained(
        &mut self,
        hess: &SMatrix<f64, NDU, NDU>,
        prog: &Program,
        lin: &Increments,
        x: &Increments,
    ) -> bool {
        let s = &mut self.work.rz;
        prog.g_mul_into(x, s);
        for i in 0..M {
            s[i] = prog.h[i] - s[i];
        }
        // In the cone (false on a NaN), and stationary as the stopping test asks.
        let qn = lin.amax().max(1.0);
        if !(min_eig(s) >= 0.0 && within((hess * x + lin).as_slice(), self.tol * qn)) {
            return false;
        }
        self.warm = Some((*x, Rows::zeros()));
        true
    }

    /// The starting point: warm from the last solution, else cold. A warm start is first
    /// tried on the last solution's active set ([`active`]); what that settles is the answer.
    fn start(
        &mut self,
        hess: &SMatrix<f64, NDU, NDU>,
        prog: &Program,
        lin: &Increments,
    ) -> Result<Start, IpmFailure> {
        let h = &prog.h;
        let mut gx = Rows::zeros();
        Ok(match self.warm.take() {
            // Warm: the last solution shifted a step, pushed inside the cone.
            Some((x0, z0)) => {
                let x = shift(&x0);
                prog.g_mul_into(&x, &mut gx);
                let mut s = h - gx;
                let mut z = shift_duals(&z0);
                if let Some(axis) = &self.axis {
                    let cost = active::Cost {
                        hess,
                        axis,
                        lin,
                        tol: self.tol,
                    };
                    if let Some((xa, za)) = active::solve(&cost, prog, (&x, &s, &z)) {
                        return Ok(Start::Solved(xa, za));
                    }
                }
                push_inside(&mut s, &mut z, WARM_MU, WARM_LOW, WARM_HIGH);
                Start::Point(x, s, z)
            }
            // Cold: the least-squares point of [H Gᵀ; G -I], pushed into the cone.
            None => {
                let mut k0 = Factor::default();
                assemble(hess, prog, &Scaling::identity(), &mut k0.u);
                if !k0.factor() {
                    return Err(IpmFailure::Numerical);
                }
                let x = k0.solve(&(prog.gt_mul(h) - lin));
                prog.g_mul_into(&x, &mut gx);
                let mut s = h - gx;
                let mut z = -s;
                for v in [&mut s, &mut z] {
                    let a = -min_eig(v);
                    if a >= -1e-8 {
                        add_identity(v, 1.0 + a);
                    }
                }
                Start::Point(x, s, z)
            }
        })
    }

    /// Minimises `½ xᵀ H x + lin·x` subject to `prog`; writes x to `out`. `hess` is the
    /// Hessian given to [`Ipm::new`]; `unconstrained` is the cost's minimiser `-H⁻¹ lin`, the
    /// answer whenever it meets every constraint.
    pub fn solve(
        &mut self,
        hess: &SMatrix<f64, NDU, NDU>,
        prog: &Program,
        lin: &Increments,
        unconstrained: &Increments,
        out: &mut Increments,
    ) -> Result<(), IpmFailure> {
        self.last_iterations = 0;
        self.last_active_set = false;
        debug_assert!(
            self.axis.is_none() || active::axis_hessian(hess) == self.axis,
            "solve's Hessian is the one the solver was built for"
        );
        self.last_unconstrained = self.accept_unconstrained(hess, prog, lin, unconstrained);
        if self.last_unconstrained {
            *out = *unconstrained;
            return Ok(());
        }
        let (max_iter, tol) = (self.max_iter, self.tol);
        let h = &prog.h;
        let (mut x, mut s, mut z) = match self.start(hess, prog, lin)? {
            Start::Point(x, s, z) => (x, s, z),
            Start::Solved(x, z) => {
                self.last_active_set = true;
                *out = x;
                self.warm = Some((x, z));
                return Ok(());
            }
        };
        let degree = (NL + NSOC) as f64;
        let (hn, qn) = (h.amax().max(1.0), lin.amax().max(1.0));
        let Work {
            rz,
            a,
            lambda,
            t,
            rc,
            kk,
            sc,
            d,
        } = &mut self.work;
        for it in 0..max_iter {
            self.last_iterations = it;
            let hx = hess * x;
            let rx = hx + lin + prog.gt_mul(&z);
            prog.g_mul_into(&x, rz);
            for i in 0..M {
                rz[i] += s[i] - h[i];
            }
            let gap = sum_rows(|i| s[i] * z[i]);
            let pcost = 0.5 * x.dot(&hx) + lin.dot(&x);
            if gap <= tol * pcost.abs().max(1.0)
                && within(rz.as_slice(), tol * hn)
                && within(rx.as_slice(), tol * qn)
            {
                if !x.iter().all(|v| v.is_finite()) {
                    return Err(IpmFailure::Numerical);
                }
                *out = x;
                self.warm = Some((x, z));
                return Ok(());
            }
            if !sc.update(&s, &z, lambda) {
                return Err(IpmFailure::Numerical);
            }
            assemble(hess, prog, sc, &mut kk.u);
            if !kk.factor() {
                return Err(IpmFailure::Numerical);
            }
            sc.apply_inv(rz, a);
            // Predictor: λ ∘ (ds̃ + dz̃) = -λ ∘ λ, i.e. t = -λ.
            for i in 0..M {
                t[i] = -lambda[i];
            }
            d.solve(prog, sc, kk, &rx, a, t);
            let base = StepBase::new(lambda);
            let alpha_a = d.max_step(&base, 1.0);
            let after =
                sum_rows(|i| (lambda[i] + alpha_a * d.ds[i]) * (lambda[i] + alpha_a * d.dz[i]));
            let sigma = (after / gap).clamp(0.0, 1.0).powi(3);
            // Corrector: λ ∘ (ds̃ + dz̃) = -λ ∘ λ - ds̃ₐ ∘ dz̃ₐ + σμe, i.e.
            // t = -λ + λ \ (σμe - ds̃ₐ ∘ dz̃ₐ).
            jprod(&d.ds, &d.dz, rc);
            for i in 0..M {
                rc[i] = -rc[i];
            }
            add_identity(rc, sigma * gap / degree);
            jdiv(lambda, rc, t);
            for i in 0..M {
                t[i] -= lambda[i];
            }
            d.solve(prog, sc, kk, &rx, a, t);
            // Nearer the boundary when the predictor went almost all the way (the direction is
            // good); 0.99 otherwise. Measured on the city flight: mean iterations 4.16 -> 3.2,
            // p99 6 either way; 0.999 always gives a p99 of 9.
            let keep = if alpha_a >= 0.95 { 0.999 } else { 0.99 };
            let alpha = (keep * d.max_step(&base, f64::INFINITY)).min(1.0);
            x += d.dx * alpha;
            sc.apply(&d.ds, rc);
            s.axpy(alpha, rc, 1.0);
            sc.apply_inv(&d.dz, rc);
            z.axpy(alpha, rc, 1.0);
        }
        Err(IpmFailure::MaxIterations)
    }
}

#[cfg(test)]
mod tests;
