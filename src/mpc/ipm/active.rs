//! An exact shortcut for a tick whose active set is the last one's: Newton's method on the
//! optimality conditions of that active set alone (its nonnegative rows as equalities, its
//! second-order cones on their boundary), from the last solution shifted a step. The answer
//! is taken only when it passes the interior-point method's own stopping test on the whole
//! program (every constraint met, every multiplier in its cone, gap and residuals within the
//! tolerance), so it is a solution of the same quality; otherwise the interior-point method
//! runs as before.
//!
//! With `z_k = ν_k (h₀, -s̃_k)` on an active cone (`s̃` its tail of `s = h - G x`), the
//! conditions are `H x + q + Gᵀz = 0`, `s_i = 0` on the active rows and `|s̃_k| = h₀` on the
//! active cones. Their Newton matrix is `[W A; Aᵀ 0]` with `W = H + Σ ν_k (c_k c_kᵀ ⊗ I₃)`:
//! the cost treats the three axes alike (`H = H̄ ⊗ I₃`), so `W = W̄ ⊗ I₃` with `W̄` of one
//! axis, HU x HU, and the system is solved through the Schur complement `Aᵀ W⁻¹ A` with
//! `W⁻¹` applied to each axis as HU x HU triangular solves.

// Row, step and axis indices are the program's own; iterators over them would hide it.
#![allow(clippy::needless_range_loop)]

use nalgebra::SMatrix;

use super::super::condensed::{HU, Increments, NDU};
use super::super::program::{M, NL, NSOC, Program};
use super::cone::{Rows, cone_eig, min_eig, soc0, tail_norm};

/// The most active constraints the shortcut handles (more go to the interior-point method).
pub const MAX_ACTIVE: usize = 8;
/// Newton steps in all before giving up.
const MAX_STEPS: usize = 10;
/// Changes of the active set before giving up.
const MAX_CHANGES: usize = 3;

/// One axis' Hessian (HU x HU).
pub type AxisMatrix = SMatrix<f64, HU, HU>;
/// Increments by step (rows) and axis (columns): `v[3j + d]` at `(j, d)`.
type Steps = SMatrix<f64, HU, 3>;

/// `H̄` when `hess = H̄ ⊗ I₃` (exactly: no coupling between axes, the same on each), else
/// `None` (then the shortcut is off).
pub fn axis_hessian(hess: &SMatrix<f64, NDU, NDU>) -> Option<AxisMatrix> {
    let bar = AxisMatrix::from_fn(|j, l| hess[(3 * j, 3 * l)]);
    let kron = (0..NDU).all(|i| {
        (0..NDU).all(|k| {
            let want = if i % 3 == k % 3 {
                bar[(i / 3, k / 3)]
            } else {
                0.0
            };
            hess[(i, k)] == want
        })
    });
    kron.then_some(bar)
}

fn steps(v: &Increments) -> Steps {
    Steps::from_fn(|j, d| v[3 * j + d])
}

fn increments(m: &Steps) -> Increments {
    Increments::from_fn(|i, _| m[(i / 3, i % 3)])
}

/// The lower Cholesky factor of the leading `n` x `n` block of `a` (`n` <= N); `None` unless
/// it is numerically positive definite.
fn cholesky<const N: usize>(a: &SMatrix<f64, N, N>, n: usize) -> Option<SMatrix<f64, N, N>> {
    let mut l = SMatrix::<f64, N, N>::zeros();
    for j in 0..n {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= l[(j, k)] * l[(j, k)];
        }
        if !(d > 0.0 && d.is_finite()) {
            return None;
        }
        let d = d.sqrt();
        l[(j, j)] = d;
        for i in j + 1..n {
            let mut v = a[(i, j)];
            for k in 0..j {
                v -= l[(i, k)] * l[(j, k)];
            }
            l[(i, j)] = v / d;
        }
    }
    Some(l)
}

/// `(L Lᵀ)⁻¹ b` in place, on the leading `n` rows of each column of `b`.
fn chol_solve<const N: usize, const C: usize>(
    l: &SMatrix<f64, N, N>,
    n: usize,
    b: &mut SMatrix<f64, N, C>,
) {
    for c in 0..C {
        for i in 0..n {
            let mut v = b[(i, c)];
            for k in 0..i {
                v -= l[(i, k)] * b[(k, c)];
            }
            b[(i, c)] = v / l[(i, i)];
        }
        for i in (0..n).rev() {
            let mut v = b[(i, c)];
            for k in i + 1..n {
                v -= l[(k, i)] * b[(k, c)];
            }
            b[(i, c)] = v / l[(i, i)];
        }
    }
}

/// One active constraint: a nonnegative row or a second-order cone.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Active {
    Row(usize),
    Cone(usize),
}

/// The constraints active at `(s, z)`: a block whose multiplier is larger than its slack
/// (none after an unconstrained tick: then the constraints join one by one). `None` if more
/// than [`MAX_ACTIVE`] are.
fn active_set(s: &Rows, z: &Rows) -> Option<([Active; MAX_ACTIVE], usize)> {
    let mut set = [Active::Row(0); MAX_ACTIVE];
    let mut n = 0;
    let mut add = |a: Active| {
        if n < MAX_ACTIVE {
            set[n] = a;
        }
        n += 1;
    };
    for i in 0..NL {
        if z[i] > s[i] {
            add(Active::Row(i));
        }
    }
    for k in 0..NSOC {
        if z[soc0(k)] > cone_eig(s, k) {
            add(Active::Cone(k));
        }
    }
    (n <= MAX_ACTIVE).then_some((set, n))
}

/// The conic multipliers of the active set: `z_i = μ` on a row, `(max(ν h₀, |ν s̃|), -ν s̃)` on
/// a cone: in the dual cone even where `s̃` is a rounding outside `h₀` (row 0 of a cone's G is
/// zero, so `z₀` does not enter `Gᵀz`).
fn duals(set: &[Active], mult: &[f64], s: &Rows, out: &mut Rows) {
    out.fill(0.0);
    for (a, &m) in set.iter().zip(mult) {
        match *a {
            Active::Row(i) => out[i] = m,
            Active::Cone(k) => {
                let r = soc0(k);
                for j in 1..4 {
                    out[r + j] = -m * s[r + j];
                }
                out[r] = (m * s[r]).max(tail_norm(out, k));
            }
        }
    }
}

/// The cost and the tolerance a solve is held to.
pub struct Cost<'a> {
    /// `H`.
    pub hess: &'a SMatrix<f64, NDU, NDU>,
    /// `H̄` with `H = H̄ ⊗ I₃`.
    pub axis: &'a AxisMatrix,
    /// `q`.
    pub lin: &'a Increments,
    /// The stopping tolerance.
    pub tol: f64,
}

/// Solves the tick from the active set of the warm start `(x, s, z)` (`s = h - G x` before
/// any push inside). When the settled point fails the stopping test on a constraint's
/// account, the set changes (up to [`MAX_CHANGES`] times): the most negative multiplier's
/// constraint leaves it, else the most violated constraint joins it. Returns the solution and
/// its multipliers when they pass the stopping test.
pub fn solve(
    cost: &Cost,
    prog: &Program,
    start: (&Increments, &Rows, &Rows),
) -> Option<(Increments, Rows)> {
    let (x0, s0, z0) = start;
    let (mut set, mut n) = active_set(s0, z0)?;
    let h = &prog.h;
    let mut x = *x0;
    let mut mult = [0.0; MAX_ACTIVE];
    for (a, m) in set[..n].iter().zip(mult.iter_mut()) {
        *m = match *a {
            Active::Row(i) => z0[i],
            // A cone of radius 0 has no boundary to settle on.
            Active::Cone(k) if h[soc0(k)] > 0.0 => z0[soc0(k)] / h[soc0(k)],
            Active::Cone(_) => return None,
        };
    }
    let mut budget = MAX_STEPS;
    for _ in 0..=MAX_CHANGES {
        let at = settle(cost, prog, &set[..n], &mut x, &mut mult[..n], &mut budget)?;
        if certified(cost, prog, &x, &at, &mult[..n]) {
            return Some((x, at.z));
        }
        let s = at.s;
        let (p, least) = (0..n)
            .map(|p| (p, mult[p]))
            .fold((0, 0.0), |b, c| if c.1 < b.1 { c } else { b });
        if least < 0.0 {
            for q in p..n - 1 {
                (set[q], mult[q]) = (set[q + 1], mult[q + 1]);
            }
            n -= 1;
            if n == 0 {
                return None;
            }
        } else {
            let worst = most_violated(&s, &set[..n], cost.tol * h.amax().max(1.0))?;
            if n == MAX_ACTIVE {
                return None;
            }
            (set[n], mult[n]) = (worst, 0.0);
            n += 1;
        }
    }
    None
}

/// The constraint outside the active set that `s` violates most (beyond `slack`), if any.
fn most_violated(s: &Rows, set: &[Active], slack: f64) -> Option<Active> {
    let mut worst = None;
    let mut least = -slack;
    let mut consider = |a: Active, eig: f64| {
        if eig < least && !set.contains(&a) {
            (worst, least) = (Some(a), eig);
        }
    };
    for i in 0..NL {
        consider(Active::Row(i), s[i]);
    }
    for k in 0..NSOC {
        consider(Active::Cone(k), cone_eig(s, k));
    }
    worst
}

/// A settled point's slacks, multipliers, cost gradient `Hx + q + Gᵀz` and cost.
struct Settled {
    s: Rows,
    z: Rows,
    grad: Increments,
    pcost: f64,
}

/// Newton's method on the conditions of `set` from `(x, mult)`, at most `budget` steps (what
/// is left is written back). Returns the settled point; `None` if it does not settle or a
/// factorisation breaks down.
fn settle(
    cost: &Cost,
    prog: &Program,
    set: &[Active],
    x: &mut Increments,
    mult: &mut [f64],
    budget: &mut usize,
) -> Option<Settled> {
    let (h, tol, n) = (&prog.h, cost.tol, set.len());
    let (hn, qn) = (h.amax().max(1.0), cost.lin.amax().max(1.0));
    let (mut s, mut z) = (Rows::zeros(), Rows::zeros());
    loop {
        prog.g_mul_into(x, &mut s);
        s = h - s;
        duals(set, mult, &s, &mut z);
        let hx = cost.hess * *x;
        let grad = hx + cost.lin + prog.gt_mul(&z);
        let pcost = 0.5 * x.dot(&hx) + cost.lin.dot(x);
        // The active constraints' values (zero at the solution): each within its bound in its
        // own units (a row's slack; a cone's is h₀ times its distance to the boundary), and
        // their share of the duality gap within a tenth of the stopping test's.
        let mut c = [0.0; MAX_ACTIVE];
        let mut gap = 0.0;
        let mut settled = grad.iter().all(|g| g.abs() <= 0.1 * tol * qn);
        for (col, act) in set.iter().enumerate() {
            let (v, bound, share) = match *act {
                Active::Row(i) => (s[i], 0.1 * tol * hn, 1.0),
                Active::Cone(k) => {
                    let r = soc0(k);
                    let t2 = s[r + 1] * s[r + 1] + s[r + 2] * s[r + 2] + s[r + 3] * s[r + 3];
                    (0.5 * (s[r] * s[r] - t2), 0.1 * tol * hn * s[r], 2.0)
                }
            };
            c[col] = v;
            gap += share * (mult[col] * v).abs();
            settled &= v.abs() <= bound;
        }
        if settled && gap <= 0.1 * tol * pcost.abs().max(1.0) {
            return Some(Settled { s, z, grad, pcost });
        }
        if *budget == 0 {
            return None;
        }
        *budget -= 1;
        // W̄ = H̄ + Σ ν c cᵀ, and A's columns by step and axis.
        let mut w = *cost.axis;
        let mut a = [Steps::zeros(); MAX_ACTIVE];
        for (col, act) in set.iter().enumerate() {
            match *act {
                Active::Row(i) => a[col] = steps(&prog.g.row(i).transpose()),
                Active::Cone(k) => {
                    let r = soc0(k);
                    let coeff = &prog.soc_coeff[k];
                    for j in 0..prog.soc_len[k] {
                        for d in 0..3 {
                            a[col][(j, d)] = coeff[j] * s[r + 1 + d];
                        }
                        for l in 0..prog.soc_len[k] {
                            w[(j, l)] += mult[col] * coeff[j] * coeff[l];
                        }
                    }
                }
            }
        }
        let l = cholesky(&w, HU)?;
        let mut y = a;
        for col in 0..n {
            chol_solve(&l, HU, &mut y[col]);
        }
        let mut wg = steps(&grad);
        chol_solve(&l, HU, &mut wg);
        // The Schur complement S = Aᵀ W⁻¹ A in the leading n x n block (the rest unread).
        let mut schur = SMatrix::<f64, MAX_ACTIVE, MAX_ACTIVE>::zeros();
        let mut rhs = SMatrix::<f64, MAX_ACTIVE, 1>::zeros();
        for p in 0..n {
            for q in 0..n {
                schur[(p, q)] = a[p].dot(&y[q]);
            }
            rhs[p] = -a[p].dot(&wg) - c[p];
        }
        let ls = cholesky(&schur, n)?;
        chol_solve(&ls, n, &mut rhs);
        let mut step = wg;
        for p in 0..n {
            step += y[p] * rhs[p];
            mult[p] += rhs[p];
        }
        *x -= increments(&step);
        if !x.iter().all(|v| v.is_finite()) {
            return None;
        }
    }
}

/// The interior-point method's stopping test on the whole program, plus what it takes for
/// granted inside the cone: `s` in its cone (within the tolerance), `z` in its cone and every
/// multiplier nonnegative. False on a NaN anywhere.
fn certified(cost: &Cost, prog: &Program, x: &Increments, at: &Settled, mult: &[f64]) -> bool {
    let tol = cost.tol;
    let (hn, qn) = (prog.h.amax().max(1.0), cost.lin.amax().max(1.0));
    let (s, z) = (&at.s, &at.z);
    let gap: f64 = (0..M).map(|i| s[i] * z[i]).sum();
    mult.iter().all(|&m| m >= 0.0)
        && min_eig(s) >= -tol * hn
        && min_eig(z) >= 0.0
        && gap.abs() <= tol * at.pcost.abs().max(1.0)
        && at.grad.iter().all(|v| v.abs() <= tol * qn)
        && x.iter().all(|v| v.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_active_set_is_where_the_multiplier_outweighs_the_slack() {
        let (mut s, mut z) = (Rows::from_element(1.0), Rows::from_element(1e-9));
        for k in 0..NSOC {
            s[NL + 4 * k] = 5.0;
        }
        assert_eq!(active_set(&s, &z).map(|a| a.1), Some(0), "nothing active");
        (s[3], z[3]) = (1e-9, 2.0);
        let r = NL + 4 * (HU - 1);
        (s[r], s[r + 1], s[r + 2], s[r + 3]) = (4.9, 4.9, 0.0, 0.0);
        z[r] = 3.0;
        let (set, n) = active_set(&s, &z).unwrap_or_else(|| panic!("two active"));
        assert_eq!(&set[..n], &[Active::Row(3), Active::Cone(HU - 1)]);
        for i in 0..NL {
            z[i] = 2.0 * s[i];
        }
        assert!(active_set(&s, &z).is_none(), "more than MAX_ACTIVE");
    }

    #[test]
    fn the_small_cholesky_solves_and_refuses_an_indefinite_matrix() {
        let b = SMatrix::<f64, 4, 4>::from_fn(|i, j| ((i * 3 + j) as f64 * 0.7).sin());
        let a = b * b.transpose() + SMatrix::<f64, 4, 4>::identity();
        let l = cholesky(&a, 4).unwrap_or_else(|| panic!("positive definite"));
        let rhs = SMatrix::<f64, 4, 2>::from_fn(|i, j| (i + 2 * j) as f64);
        let mut x = rhs;
        chol_solve(&l, 4, &mut x);
        assert!((a * x - rhs).amax() < 1e-12);
        let mut bad = a;
        bad[(2, 2)] = -1.0;
        assert!(cholesky(&bad, 4).is_none());
        // Only the leading block is factored: the rest of the matrix is not read.
        assert!(cholesky(&bad, 2).is_some());
    }

    #[test]
    fn the_axis_hessian_needs_axes_alike_and_uncoupled() {
        let bar = AxisMatrix::from_fn(|j, l| if j == l { 2.0 } else { 0.1 });
        let kron = SMatrix::<f64, NDU, NDU>::from_fn(|i, k| {
            if i % 3 == k % 3 {
                bar[(i / 3, k / 3)]
            } else {
                0.0
            }
        });
        assert_eq!(axis_hessian(&kron), Some(bar));
        let mut coupled = kron;
        coupled[(0, 1)] = 1e-3;
        assert_eq!(axis_hessian(&coupled), None);
    }
}
