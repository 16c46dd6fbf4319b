//! A specialised primal-dual interior-point solver for the tick's [`Program`]: dense,
//! fixed-size (nalgebra stack matrices), allocation-free, Nesterov-Todd scaling and Mehrotra's
//! predictor-corrector, following the cone QP method of CVXOPT (Vandenberghe, 2010). It solves
//! exactly the program Clarabel solves (tests compare the two); the controller runs it first
//! and hands the tick to Clarabel only if it fails. Each solve starts from the last one's
//! solution shifted a step and pushed inside the cone (a warm start; cold after a failure or
//! [`Ipm::forget`]).
//!
//! Cones: `NL` nonnegative rows, then `NSOC` second-order cones of dimension 4.

use nalgebra::{SMatrix, SVector};

use super::condensed::{HU, Increments, NDU};
use super::program::{M, NL, NSOC, Program};

type Rows = SVector<f64, M>;
type V4 = SVector<f64, 4>;

/// Why the solver gave up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IpmFailure {
    /// Not converged within the iteration limit.
    MaxIterations,
    /// A scaling or factorisation broke down.
    Numerical,
}

/// The solver: keeps the last solution, shifted one step, as the next solve's start.
#[derive(Debug, Default)]
pub struct Ipm {
    /// Iterations of the last solve.
    pub last_iterations: u32,
    warm: Option<(Increments, Rows)>,
}

/// How far inside the cone a warm start is pushed (its smallest eigenvalue). Measured on the
/// default city flight (`skylane bench --mpc-only`): 0.01 gives the fewest iterations on
/// average (3.5 against 7.1 cold) but the most at worst (12 against 10); 0.3 gives 4.4 and 9.
const WARM_MARGIN: f64 = 0.3;

/// `v` with its per-step blocks moved one step earlier (the last kept): the previous tick's
/// solution as a guess for this one, whose first step is the previous second.
fn shift(x: &Increments) -> Increments {
    let mut out = *x;
    for i in 0..NDU - 3 {
        out[i] = x[i + 3];
    }
    for i in NDU - 3..NDU {
        out[i] = 0.0;
    }
    out
}

/// The duals' blocks shifted like [`shift`]: box rows by an increment, the minimum-speed
/// rows and the speed cones of steps 1..HU by a step, the acceleration cones by a step.
fn shift_duals(z: &Rows) -> Rows {
    let mut out = *z;
    for i in 0..NDU - 3 {
        out[i] = z[i + 3];
        out[NDU + i] = z[NDU + i + 3];
    }
    for r in 0..HU - 1 {
        out[2 * NDU + r] = z[2 * NDU + r + 1];
    }
    for k in (0..HU - 1).chain(HU..2 * HU - 1) {
        let v = soc(z, k + 1);
        out.fixed_rows_mut::<4>(NL + 4 * k).copy_from(&v);
    }
    out
}

/// Nesterov-Todd scaling at one point.
struct Scaling {
    /// Nonnegative part: w_i = sqrt(s_i / z_i).
    w: SVector<f64, NL>,
    /// Per cone: β and v (W = β(2vvᵀ - J)).
    beta: [f64; NSOC],
    wbar: [V4; NSOC],
}

fn soc(v: &Rows, k: usize) -> V4 {
    v.fixed_rows::<4>(NL + 4 * k).into_owned()
}

fn det(v: &V4) -> f64 {
    v[0] * v[0] - v[1] * v[1] - v[2] * v[2] - v[3] * v[3]
}

fn jmul(v: &V4) -> V4 {
    V4::new(v[0], -v[1], -v[2], -v[3])
}

impl Scaling {
    /// W = I (w = 1, β = 1, v = e).
    fn identity() -> Self {
        Scaling {
            w: SVector::repeat(1.0),
            beta: [1.0; NSOC],
            wbar: [V4::x(); NSOC],
        }
    }

    fn new(s: &Rows, z: &Rows) -> Option<Self> {
        let mut w = SVector::<f64, NL>::zeros();
        for i in 0..NL {
            if !(s[i] > 0.0 && z[i] > 0.0) {
                return None;
            }
            w[i] = (s[i] / z[i]).sqrt();
        }
        let mut beta = [0.0; NSOC];
        let mut wbar = [V4::zeros(); NSOC];
        for k in 0..NSOC {
            let (sk, zk) = (soc(s, k), soc(z, k));
            let (ds, dz) = (det(&sk), det(&zk));
            if !(ds > 0.0 && dz > 0.0 && sk[0] > 0.0 && zk[0] > 0.0) {
                return None;
            }
            let (sb, zb) = (sk / ds.sqrt(), zk / dz.sqrt());
            // The normalised NT point w̄ (w̄ᵀJw̄ = 1) and W = β(2vvᵀ - J) with
            // v = (w̄ + e)/sqrt(2(w̄₀ + 1)), the square root of w̄'s quadratic representation.
            let gamma = ((1.0 + sb.dot(&zb)) * 0.5).sqrt();
            let w = (sb + jmul(&zb)) / (2.0 * gamma);
            wbar[k] = (w + V4::x()) / (2.0 * (w[0] + 1.0)).sqrt();
            beta[k] = (ds / dz).sqrt().sqrt();
        }
        Some(Scaling { w, beta, wbar })
    }

    /// `W v`.
    fn apply(&self, v: &Rows) -> Rows {
        let mut out = *v;
        for i in 0..NL {
            out[i] = v[i] * self.w[i];
        }
        for k in 0..NSOC {
            let x = soc(v, k);
            let wb = &self.wbar[k];
            let r = (wb * (2.0 * wb.dot(&x)) - jmul(&x)) * self.beta[k];
            out.fixed_rows_mut::<4>(NL + 4 * k).copy_from(&r);
        }
        out
    }

    /// `W⁻¹ v` for a 4-vector of cone `k`.
    fn inv4(&self, k: usize, x: &V4) -> V4 {
        let jw = jmul(&self.wbar[k]);
        (jw * (2.0 * jw.dot(x)) - jmul(x)) / self.beta[k]
    }

    /// `W⁻¹ v`.
    fn apply_inv(&self, v: &Rows) -> Rows {
        let mut out = *v;
        for i in 0..NL {
            out[i] = v[i] / self.w[i];
        }
        for k in 0..NSOC {
            let r = self.inv4(k, &soc(v, k));
            out.fixed_rows_mut::<4>(NL + 4 * k).copy_from(&r);
        }
        out
    }
}

/// Jordan product `x ∘ y`.
fn jprod(x: &Rows, y: &Rows) -> Rows {
    let mut out = Rows::zeros();
    for i in 0..NL {
        out[i] = x[i] * y[i];
    }
    for k in 0..NSOC {
        let (a, b) = (soc(x, k), soc(y, k));
        let r = V4::new(
            a.dot(&b),
            a[0] * b[1] + b[0] * a[1],
            a[0] * b[2] + b[0] * a[2],
            a[0] * b[3] + b[0] * a[3],
        );
        out.fixed_rows_mut::<4>(NL + 4 * k).copy_from(&r);
    }
    out
}

/// Solves `λ ∘ y = r` for y.
fn jdiv(l: &Rows, r: &Rows) -> Rows {
    let mut out = Rows::zeros();
    for i in 0..NL {
        out[i] = r[i] / l[i];
    }
    for k in 0..NSOC {
        let (a, b) = (soc(l, k), soc(r, k));
        let a1 = a.fixed_rows::<3>(1);
        let b1 = b.fixed_rows::<3>(1);
        let y0 = (a[0] * b[0] - a1.dot(&b1)) / det(&a);
        let y1 = (b1 - a1 * y0) / a[0];
        out[NL + 4 * k] = y0;
        out.fixed_rows_mut::<3>(NL + 4 * k + 1).copy_from(&y1);
    }
    out
}

/// The cone's identity element `e`.
fn identity() -> Rows {
    let mut e = Rows::zeros();
    for i in 0..NL {
        e[i] = 1.0;
    }
    for k in 0..NSOC {
        e[NL + 4 * k] = 1.0;
    }
    e
}

/// Smallest "eigenvalue" of v over all cones (v is inside iff it is > 0).
fn min_eig(v: &Rows) -> f64 {
    let mut m = f64::INFINITY;
    for i in 0..NL {
        m = m.min(v[i]);
    }
    for k in 0..NSOC {
        let x = soc(v, k);
        m = m.min(x[0] - x.fixed_rows::<3>(1).norm());
    }
    m
}

/// Largest α >= 0 (capped at `cap`) with `v + α d` in the cone, for v strictly inside.
fn max_step(v: &Rows, d: &Rows, cap: f64) -> f64 {
    let mut alpha = cap;
    for i in 0..NL {
        if d[i] < 0.0 {
            alpha = alpha.min(-v[i] / d[i]);
        }
    }
    for k in 0..NSOC {
        let (x, dx) = (soc(v, k), soc(d, k));
        if dx[0] < 0.0 {
            alpha = alpha.min(-x[0] / dx[0]);
        }
        let (a, b, c) = (
            det(&dx),
            2.0 * (x[0] * dx[0] - x.fixed_rows::<3>(1).dot(&dx.fixed_rows::<3>(1))),
            det(&x),
        );
        let disc = b * b - 4.0 * a * c;
        if disc < 0.0 {
            continue;
        }
        let q = -0.5 * (b + b.signum() * disc.sqrt());
        for root in [q / a, c / q] {
            if root.is_finite() && root > 0.0 {
                alpha = alpha.min(root);
            }
        }
    }
    alpha
}

/// `H + Gᵀ W⁻² G`, assembled from the program's structure instead of dense products: box
/// rows are signed unit rows (diagonal terms), minimum-speed rows rank-one terms, and each
/// second-order block `[0; -(cᵀ ⊗ I₃)]` contributes `(c cᵀ) ⊗ B` with `B = PᵀP`, P the last
/// three columns of that cone's `W⁻¹`.
fn normal_matrix(
    hess: &SMatrix<f64, NDU, NDU>,
    prog: &Program,
    sc: &Scaling,
) -> SMatrix<f64, NDU, NDU> {
    let mut k = *hess;
    for r in 0..2 * NDU {
        let i = r % NDU;
        k[(i, i)] += 1.0 / (sc.w[r] * sc.w[r]);
    }
    if prog.has_min_speed() {
        for row in 0..NL - 2 * NDU {
            let (g, n) = prog.min_speed_row(row);
            let w2 = 1.0 / (sc.w[2 * NDU + row] * sc.w[2 * NDU + row]);
            for a in 0..n {
                for b in 0..n {
                    k[(a, b)] += g[a] * g[b] * w2;
                }
            }
        }
    }
    for (cone, c) in prog.soc_coeff.iter().enumerate() {
        let mut p = SMatrix::<f64, 4, 3>::zeros();
        for j in 0..3 {
            let mut ej = V4::zeros();
            ej[j + 1] = 1.0;
            p.set_column(j, &sc.inv4(cone, &ej));
        }
        let b = p.tr_mul(&p);
        // The upper blocks only; the lower ones are mirrored below (K is symmetric).
        for (a, &ca) in c.iter().enumerate() {
            if ca == 0.0 {
                continue;
            }
            for (bb, &cb) in c.iter().enumerate().skip(a) {
                if cb != 0.0 {
                    let mut blk = k.fixed_view_mut::<3, 3>(3 * a, 3 * bb);
                    blk += b * (ca * cb);
                }
            }
        }
    }
    for a in 0..HU {
        for bb in 0..a {
            let upper = k.fixed_view::<3, 3>(3 * bb, 3 * a).transpose();
            k.fixed_view_mut::<3, 3>(3 * a, 3 * bb).copy_from(&upper);
        }
    }
    k
}

impl Ipm {
    /// Forgets the last solution (the next solve starts cold).
    pub fn forget(&mut self) {
        self.warm = None;
    }

    /// Minimises `½ xᵀ H x + lin·x` subject to `prog`; writes x to `out`.
    pub fn solve(
        &mut self,
        hess: &SMatrix<f64, NDU, NDU>,
        prog: &Program,
        lin: &Increments,
        out: &mut Increments,
        max_iter: u32,
        tol: f64,
    ) -> Result<(), IpmFailure> {
        let h = &prog.h;
        let e = identity();
        let (mut x, mut s, mut z) = match self.warm.take() {
            // Warm: the last solution shifted a step, pushed inside the cone.
            Some((x0, z0)) => {
                let x = shift(&x0);
                let mut s = h - prog.g_mul(&x);
                let mut z = shift_duals(&z0);
                for v in [&mut s, &mut z] {
                    let m = min_eig(v);
                    if m < WARM_MARGIN {
                        *v += e * (WARM_MARGIN - m);
                    }
                }
                (x, s, z)
            }
            // Cold: the least-squares point of [H Gᵀ; G -I], pushed into the cone.
            None => {
                let k0 = normal_matrix(hess, prog, &Scaling::identity())
                    .cholesky()
                    .ok_or(IpmFailure::Numerical)?;
                let x = k0.solve(&(prog.gt_mul(h) - lin));
                let mut s = h - prog.g_mul(&x);
                let mut z = -s;
                for v in [&mut s, &mut z] {
                    let a = -min_eig(v);
                    if a >= -1e-8 {
                        *v += e * (1.0 + a);
                    }
                }
                (x, s, z)
            }
        };
        let degree = (NL + NSOC) as f64;
        let (hn, qn) = (h.amax().max(1.0), lin.amax().max(1.0));
        for it in 0..max_iter {
            self.last_iterations = it;
            let hx = hess * x;
            let rx = hx + lin + prog.gt_mul(&z);
            let rz = prog.g_mul(&x) + s - h;
            let gap = s.dot(&z);
            let pcost = 0.5 * x.dot(&hx) + lin.dot(&x);
            if rz.amax() <= tol * hn && rx.amax() <= tol * qn && gap <= tol * pcost.abs().max(1.0) {
                if !x.iter().all(|v| v.is_finite()) {
                    return Err(IpmFailure::Numerical);
                }
                *out = x;
                self.warm = Some((x, z));
                return Ok(());
            }
            let sc = Scaling::new(&s, &z).ok_or(IpmFailure::Numerical)?;
            let lambda = sc.apply(&z);
            let kk = normal_matrix(hess, prog, &sc)
                .cholesky()
                .ok_or(IpmFailure::Numerical)?;
            let winv_rz = sc.apply_inv(&rz);
            // With Y = W⁻¹G: dx from (H + YᵀY) dx = -rx - Yᵀ(W⁻¹rz + t), then the scaled
            // dz̃ = Y dx + W⁻¹rz + t and ds̃ = t - dz̃ (λ ∘ (ds̃ + dz̃) = rc).
            let step = |rc: &Rows| {
                let t = jdiv(&lambda, rc);
                let dx = kk.solve(&(-rx - prog.gt_mul(&sc.apply_inv(&(winv_rz + t)))));
                let dzt = sc.apply_inv(&prog.g_mul(&dx)) + winv_rz + t;
                let dst = t - dzt;
                (dx, dst, dzt)
            };
            let mu = gap / degree;
            let ll = jprod(&lambda, &lambda);
            let (_, dsa, dza) = step(&(-ll));
            let (ds_a, dz_a) = (sc.apply(&dsa), sc.apply_inv(&dza));
            let alpha_a = max_step(&s, &ds_a, 1.0).min(max_step(&z, &dz_a, 1.0));
            let sigma = ((s + ds_a * alpha_a).dot(&(z + dz_a * alpha_a)) / gap)
                .clamp(0.0, 1.0)
                .powi(3);
            let rc = -ll - jprod(&dsa, &dza) + e * (sigma * mu);
            let (dx, dst, dzt) = step(&rc);
            let (ds, dz) = (sc.apply(&dst), sc.apply_inv(&dzt));
            let alpha = (0.99
                * max_step(&s, &ds, f64::INFINITY).min(max_step(&z, &dz, f64::INFINITY)))
            .min(1.0);
            x += dx * alpha;
            s += ds * alpha;
            z += dz * alpha;
        }
        Err(IpmFailure::MaxIterations)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inside(seed: f64) -> Rows {
        let mut v = Rows::from_fn(|i, _| ((i as f64 + seed) * 0.7).sin());
        for i in 0..NL {
            v[i] = v[i].abs() + 0.1;
        }
        for k in 0..NSOC {
            let n = v.fixed_rows::<3>(NL + 4 * k + 1).norm();
            v[NL + 4 * k] = n + 0.2 + seed.abs() * 0.01;
        }
        v
    }

    #[test]
    fn nt_scaling_maps_z_and_s_to_the_same_point() {
        let (s, z) = (inside(1.0), inside(2.5));
        let sc = Scaling::new(&s, &z).unwrap();
        let (a, b) = (sc.apply(&z), sc.apply_inv(&s));
        assert!((a - b).amax() < 1e-10, "{}", (a - b).amax());
        let back = sc.apply_inv(&sc.apply(&s));
        assert!((back - s).amax() < 1e-10);
    }

    #[test]
    fn structured_normal_matrix_equals_the_dense_product() {
        use super::super::condensed::Condensed;
        use super::super::program::Limits;
        let mut prog = Program::new(
            &Condensed::new(0.1),
            Limits {
                a_max: 4.9,
                v_max: 35.7,
                v_min: 17.8,
                du_max: 4.9,
            },
        );
        let free = super::super::condensed::Stacked::from_fn(|i, _| (i as f64 * 0.37).cos() * 20.0);
        prog.update(
            &free,
            &crate::geometry::Vec3::new(1.0, -0.5, 0.2),
            &crate::geometry::Vec3::new(0.6, 0.8, 0.0),
            20.0,
        );
        let (s, z) = (inside(1.0), inside(2.5));
        let sc = Scaling::new(&s, &z).unwrap();
        let hess = SMatrix::<f64, NDU, NDU>::identity() * 3.0;
        let mut y = SMatrix::<f64, M, NDU>::zeros();
        for col in 0..NDU {
            let c: Rows = prog.g.column(col).into_owned();
            y.set_column(col, &sc.apply_inv(&c));
        }
        let dense = hess + y.tr_mul(&y);
        let fast = normal_matrix(&hess, &prog, &sc);
        assert!(
            (dense - fast).amax() < 1e-9 * dense.amax(),
            "{}",
            (dense - fast).amax()
        );
    }

    #[test]
    fn jordan_division_inverts_the_product() {
        let (l, r) = (inside(0.3), inside(4.0));
        let y = jdiv(&l, &r);
        assert!((jprod(&l, &y) - r).amax() < 1e-10);
    }

    #[test]
    fn max_step_stops_on_the_boundary() {
        let v = inside(1.0);
        let d = -inside(3.0) * 2.0;
        let a = max_step(&v, &d, f64::INFINITY);
        assert!(a.is_finite() && a > 0.0);
        assert!(min_eig(&(v + d * (a * 0.999))) > 0.0);
        assert!(min_eig(&(v + d * (a * 1.001))) < 0.0);
    }
}
