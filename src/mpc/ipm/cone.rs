//! The cone's algebra for the IPM, in place on fixed-size rows: `NL` nonnegative rows, then
//! `NSOC` second-order cones of dimension 4. Nesterov-Todd scaling, Jordan product and
//! division, and the step to the boundary. Nothing here allocates or copies a whole row
//! vector.

use nalgebra::SVector;

use super::super::program::{M, NL, NSOC};

/// A vector of the program's rows (cone order).
pub type Rows = SVector<f64, M>;

/// First row of second-order cone `k`.
pub const fn soc0(k: usize) -> usize {
    NL + 4 * k
}

fn block(v: &Rows, k: usize) -> [f64; 4] {
    let r = soc0(k);
    [v[r], v[r + 1], v[r + 2], v[r + 3]]
}

fn set_block(v: &mut Rows, k: usize, b: [f64; 4]) {
    let r = soc0(k);
    v[r] = b[0];
    v[r + 1] = b[1];
    v[r + 2] = b[2];
    v[r + 3] = b[3];
}

fn det(v: &[f64; 4]) -> f64 {
    v[0] * v[0] - v[1] * v[1] - v[2] * v[2] - v[3] * v[3]
}

fn tail_dot(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
}

/// Nesterov-Todd scaling `W` at one point (`W z = W⁻¹ s = λ`).
#[derive(Debug, Clone)]
pub struct Scaling {
    /// Nonnegative part: `w_i = sqrt(s_i / z_i)`.
    pub w: [f64; NL],
    /// Nonnegative part: `1 / w_i`.
    pub inv_w: [f64; NL],
    /// Per cone: β with `W = β(2vvᵀ - J)`.
    pub beta: [f64; NSOC],
    /// Per cone: v, unit in the cone's metric (`vᵀJv = 1`).
    pub v: [[f64; 4]; NSOC],
}

impl Scaling {
    /// `W = I` (w = 1, β = 1, v = e).
    pub fn identity() -> Self {
        Scaling {
            w: [1.0; NL],
            inv_w: [1.0; NL],
            beta: [1.0; NSOC],
            v: [[1.0, 0.0, 0.0, 0.0]; NSOC],
        }
    }

    /// The scaling of `(s, z)`, and `λ = W z`; `None` unless both are strictly inside.
    #[cfg(test)]
    pub fn new(s: &Rows, z: &Rows, lambda: &mut Rows) -> Option<Self> {
        let mut sc = Scaling::identity();
        sc.update(s, z, lambda).then_some(sc)
    }

    /// Becomes the scaling of `(s, z)` and writes `λ = W z`; false unless both are strictly
    /// inside (then it holds nothing useful).
    pub fn update(&mut self, s: &Rows, z: &Rows, lambda: &mut Rows) -> bool {
        let sc = self;
        // Checked first, so that the square roots below run as one vector loop.
        if !(0..NL).all(|i| s[i] > 0.0 && z[i] > 0.0) {
            return false;
        }
        for i in 0..NL {
            sc.w[i] = (s[i] / z[i]).sqrt();
        }
        for i in 0..NL {
            sc.inv_w[i] = 1.0 / sc.w[i];
            lambda[i] = sc.w[i] * z[i];
        }
        for k in 0..NSOC {
            let (sk, zk) = (block(s, k), block(z, k));
            let (ds, dz) = (det(&sk), det(&zk));
            if !(ds > 0.0 && dz > 0.0 && sk[0] > 0.0 && zk[0] > 0.0) {
                return false;
            }
            let (ns, nz) = (1.0 / ds.sqrt(), 1.0 / dz.sqrt());
            let sb = sk.map(|x| x * ns);
            let zb = zk.map(|x| x * nz);
            // The normalised NT point w̄ (w̄ᵀJw̄ = 1), and v = (w̄ + e)/sqrt(2(w̄₀ + 1)), the
            // square root of w̄'s quadratic representation.
            let gamma = ((1.0 + sb[0] * zb[0] + tail_dot(&sb, &zb)) * 0.5).sqrt();
            let g2 = 0.5 / gamma;
            let wb = [
                (sb[0] + zb[0]) * g2,
                (sb[1] - zb[1]) * g2,
                (sb[2] - zb[2]) * g2,
                (sb[3] - zb[3]) * g2,
            ];
            let n = 1.0 / (2.0 * (wb[0] + 1.0)).sqrt();
            sc.v[k] = [(wb[0] + 1.0) * n, wb[1] * n, wb[2] * n, wb[3] * n];
            sc.beta[k] = (ds * nz * nz).sqrt().sqrt();
            set_block(lambda, k, sc.cone_mul(k, &zk));
        }
        true
    }

    /// `W x` for a 4-vector of cone `k`: `β(2v(vᵀx) - Jx)`.
    fn cone_mul(&self, k: usize, x: &[f64; 4]) -> [f64; 4] {
        let (v, b) = (&self.v[k], self.beta[k]);
        let f = 2.0 * (v[0] * x[0] + tail_dot(v, x));
        [
            b * (f * v[0] - x[0]),
            b * (f * v[1] + x[1]),
            b * (f * v[2] + x[2]),
            b * (f * v[3] + x[3]),
        ]
    }

    /// `W⁻¹ x` for a 4-vector of cone `k`: `(2u(uᵀx) - Jx)/β` with `u = Jv`.
    fn cone_inv(&self, k: usize, x: &[f64; 4]) -> [f64; 4] {
        let (v, b) = (&self.v[k], 1.0 / self.beta[k]);
        let f = 2.0 * (v[0] * x[0] - tail_dot(v, x));
        [
            b * (f * v[0] - x[0]),
            b * (x[1] - f * v[1]),
            b * (x[2] - f * v[2]),
            b * (x[3] - f * v[3]),
        ]
    }

    /// `out = W x`.
    pub fn apply(&self, x: &Rows, out: &mut Rows) {
        for i in 0..NL {
            out[i] = x[i] * self.w[i];
        }
        for k in 0..NSOC {
            set_block(out, k, self.cone_mul(k, &block(x, k)));
        }
    }

    /// `out = W⁻¹ x`.
    pub fn apply_inv(&self, x: &Rows, out: &mut Rows) {
        for i in 0..NL {
            out[i] = x[i] * self.inv_w[i];
        }
        for k in 0..NSOC {
            set_block(out, k, self.cone_inv(k, &block(x, k)));
        }
    }

    /// For cone `k`, the 3x3 block `PᵀP` (P: the last three columns of that cone's `W⁻¹`) as
    /// `(1/β², γ, ũ)` with `PᵀP = I/β² + γ ũũᵀ`: with `u = Jv`, P = (2uũᵀ + [0; I])/β, so
    /// `PᵀP = (I + 4(1 + uᵀu) ũũᵀ)/β²`.
    pub fn cone_gram(&self, k: usize) -> (f64, f64, [f64; 3]) {
        let v = &self.v[k];
        let ib2 = 1.0 / (self.beta[k] * self.beta[k]);
        let uu = v[0] * v[0] + tail_dot(v, v);
        (ib2, 4.0 * (1.0 + uu) * ib2, [v[1], v[2], v[3]])
    }
}

/// `Σ f(i)` over the rows, in four independent partial sums (a single running sum would
/// chain every addition on the one before).
pub fn sum_rows(f: impl Fn(usize) -> f64) -> f64 {
    let mut acc = [0.0; 4];
    for c in 0..M / 4 {
        for (q, a) in acc.iter_mut().enumerate() {
            *a += f(4 * c + q);
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

/// `out = x ∘ y` (Jordan product).
pub fn jprod(x: &Rows, y: &Rows, out: &mut Rows) {
    for i in 0..NL {
        out[i] = x[i] * y[i];
    }
    for k in 0..NSOC {
        let (a, b) = (block(x, k), block(y, k));
        let p = [
            a[0] * b[0] + tail_dot(&a, &b),
            a[0] * b[1] + b[0] * a[1],
            a[0] * b[2] + b[0] * a[2],
            a[0] * b[3] + b[0] * a[3],
        ];
        set_block(out, k, p);
    }
}

/// `out = y` with `λ ∘ y = r`.
pub fn jdiv(l: &Rows, r: &Rows, out: &mut Rows) {
    for i in 0..NL {
        out[i] = r[i] / l[i];
    }
    for k in 0..NSOC {
        let (a, b) = (block(l, k), block(r, k));
        let y0 = (a[0] * b[0] - tail_dot(&a, &b)) / det(&a);
        let i0 = 1.0 / a[0];
        let y = [
            y0,
            (b[1] - a[1] * y0) * i0,
            (b[2] - a[2] * y0) * i0,
            (b[3] - a[3] * y0) * i0,
        ];
        set_block(out, k, y);
    }
}

/// `v += c e`, e the cone's identity element.
pub fn add_identity(v: &mut Rows, c: f64) {
    for i in 0..NL {
        v[i] += c;
    }
    for k in 0..NSOC {
        v[soc0(k)] += c;
    }
}

/// Pushes `s` and `z` inside their cones block by block (a nonnegative row or a cone), each
/// only as far as it needs: a block whose smallest eigenvalue is below its floor gains the
/// difference times the identity. A block's floor is `mu` over its partner's largest
/// eigenvalue (`z`'s for `s`; then `s`'s, pushed, for `z`), kept within `[low, high]`: an
/// active block (a large multiplier) starts near its boundary, an inactive one `high` inside,
/// and no block's complementarity starts far above `mu`.
pub fn push_inside(s: &mut Rows, z: &mut Rows, mu: f64, low: f64, high: f64) {
    let lift = |least: f64, partner_largest: f64| -> f64 {
        let floor = if partner_largest > mu / high {
            (mu / partner_largest).max(low)
        } else {
            high
        };
        (floor - least).max(0.0)
    };
    for i in 0..NL {
        s[i] += lift(s[i], z[i]);
        z[i] += lift(z[i], s[i]);
    }
    for k in 0..NSOC {
        let r = soc0(k);
        let (bs, bz) = (block(s, k), block(z, k));
        let (ts, tz) = (tail_dot(&bs, &bs).sqrt(), tail_dot(&bz, &bz).sqrt());
        s[r] += lift(bs[0] - ts, bz[0] + tz);
        z[r] += lift(bz[0] - tz, s[r] + ts);
    }
}

/// The smallest "eigenvalue" of second-order cone `k`'s block of `v`: `v₀ - |ṽ|` (the
/// block is inside its cone iff it is > 0).
pub fn cone_eig(v: &Rows, k: usize) -> f64 {
    v[soc0(k)] - tail_norm(v, k)
}

/// `|ṽ|`, the norm of the tail of second-order cone `k`'s block of `v`.
pub fn tail_norm(v: &Rows, k: usize) -> f64 {
    let x = block(v, k);
    tail_dot(&x, &x).sqrt()
}

/// Smallest "eigenvalue" of v over all cones (v is inside iff it is > 0); NaN if any entry
/// is NaN, so that no test of the form `min_eig(v) >= bound` passes on one.
pub fn min_eig(v: &Rows) -> f64 {
    let mut m = f64::INFINITY;
    let mut low = |x: f64| {
        if x < m || x.is_nan() {
            m = x;
        }
    };
    for i in 0..NL {
        low(v[i]);
    }
    for k in 0..NSOC {
        low(cone_eig(v, k));
    }
    m
}

/// A point strictly inside the cone, prepared for many step lengths from it: the
/// reciprocals of its nonnegative rows, and per cone the Lorentz boost `H` that maps its
/// normalised block `a = v/sqrt(det v)` to `e`. `v + αd` stays in a cone while
/// `sqrt(det v) + α y₀ >= α ‖y₁‖`, `y = H d`, so each step length costs one square root and
/// no division.
#[derive(Debug, Clone)]
pub struct StepBase {
    inv: [f64; NL],
    /// Per cone: a, `a₁/(1 + a₀)`, and `1/sqrt(det v)`.
    cones: [([f64; 4], [f64; 3], f64); NSOC],
}

impl StepBase {
    /// Prepares `v` (strictly inside).
    pub fn new(v: &Rows) -> Self {
        let mut inv = [0.0; NL];
        for (i, x) in inv.iter_mut().enumerate() {
            *x = 1.0 / v[i];
        }
        let cones = std::array::from_fn(|k| {
            let x = block(v, k);
            let r = 1.0 / det(&x).sqrt();
            let a = x.map(|c| c * r);
            let f = 1.0 / (1.0 + a[0]);
            (a, [a[1] * f, a[2] * f, a[3] * f], r)
        });
        StepBase { inv, cones }
    }

    /// Largest α >= 0 (capped at `cap`) with `v + α d` in the cone.
    pub fn max_step(&self, d: &Rows, cap: f64) -> f64 {
        // ρ = 1/α over every row and cone; the step is 1/max ρ.
        let mut rho = 0.0f64;
        for i in 0..NL {
            rho = rho.max(-d[i] * self.inv[i]);
        }
        for (k, (a, c, r)) in self.cones.iter().enumerate() {
            let dk = block(d, k);
            let t = tail_dot(a, &dk);
            let y0 = a[0] * dk[0] - t;
            let y = [
                dk[1] - a[1] * dk[0] + c[0] * t,
                dk[2] - a[2] * dk[0] + c[1] * t,
                dk[3] - a[3] * dk[0] + c[2] * t,
            ];
            let n = (y[0] * y[0] + y[1] * y[1] + y[2] * y[2]).sqrt();
            rho = rho.max((n - y0) * r);
        }
        if rho * cap > 1.0 { 1.0 / rho } else { cap }
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    /// A point strictly inside the cone.
    pub(in crate::mpc::ipm) fn inside(seed: f64) -> Rows {
        let mut v = Rows::from_fn(|i, _| ((i as f64 + seed) * 0.7).sin());
        for i in 0..NL {
            v[i] = v[i].abs() + 0.1;
        }
        for k in 0..NSOC {
            let n = v.fixed_rows::<3>(soc0(k) + 1).norm();
            v[soc0(k)] = n + 0.2 + seed.abs() * 0.01;
        }
        v
    }

    #[test]
    fn nt_scaling_maps_z_and_s_to_the_same_point() {
        let (s, z) = (inside(1.0), inside(2.5));
        let mut lambda = Rows::zeros();
        let sc = Scaling::new(&s, &z, &mut lambda).unwrap();
        let (mut a, mut b, mut back) = (Rows::zeros(), Rows::zeros(), Rows::zeros());
        sc.apply(&z, &mut a);
        sc.apply_inv(&s, &mut b);
        assert!((a - b).amax() < 1e-10, "{}", (a - b).amax());
        assert!((a - lambda).amax() < 1e-12);
        sc.apply(&s, &mut a);
        sc.apply_inv(&a, &mut back);
        assert!((back - s).amax() < 1e-10);
    }

    #[test]
    fn the_closed_form_gram_block_equals_the_product() {
        let (s, z) = (inside(0.4), inside(3.1));
        let sc = Scaling::new(&s, &z, &mut Rows::zeros()).unwrap();
        for k in 0..NSOC {
            let mut p = nalgebra::SMatrix::<f64, 4, 3>::zeros();
            for j in 0..3 {
                let mut e = [0.0; 4];
                e[j + 1] = 1.0;
                p.set_column(j, &nalgebra::Vector4::from(sc.cone_inv(k, &e)));
            }
            let dense = p.tr_mul(&p);
            let (ib2, g, u) = sc.cone_gram(k);
            for a in 0..3 {
                for b in 0..3 {
                    let want = if a == b { ib2 } else { 0.0 } + g * u[a] * u[b];
                    assert!((dense[(a, b)] - want).abs() < 1e-10 * dense.amax());
                }
            }
        }
    }

    #[test]
    fn jordan_division_inverts_the_product() {
        let (l, r) = (inside(0.3), inside(4.0));
        let (mut y, mut back) = (Rows::zeros(), Rows::zeros());
        jdiv(&l, &r, &mut y);
        jprod(&l, &y, &mut back);
        assert!((back - r).amax() < 1e-10);
    }

    #[test]
    fn the_step_length_stops_on_the_boundary() {
        let v = inside(1.0);
        let d = -inside(3.0) * 2.0;
        let base = StepBase::new(&v);
        let a = base.max_step(&d, f64::INFINITY);
        assert!(a.is_finite() && a > 0.0);
        assert!(min_eig(&(v + d * (a * 0.999))) > 0.0);
        assert!(min_eig(&(v + d * (a * 1.001))) < 0.0);
        assert_eq!(
            base.max_step(&d, a * 0.5),
            a * 0.5,
            "the cap when it is shorter"
        );
        // Each cone alone: a direction that leaves through one second-order cone only.
        for k in 0..NSOC {
            let mut d = Rows::zeros();
            d[soc0(k) + 1 + k % 3] = if k % 2 == 0 { 3.0 } else { -3.0 };
            let a = base.max_step(&d, f64::INFINITY);
            assert!(min_eig(&(v + d * (a * 0.999))) > 0.0, "cone {k}");
            assert!(min_eig(&(v + d * (a * 1.001))) < 0.0, "cone {k}");
        }
    }

    #[test]
    fn the_smallest_eigenvalue_is_nan_on_a_nan_entry() {
        let mut v = inside(1.0);
        assert!(min_eig(&v) > 0.0);
        for r in [3, soc0(2) + 1] {
            let mut w = v;
            w[r] = f64::NAN;
            assert!(min_eig(&w).is_nan(), "row {r}");
        }
        v[0] = -1.0;
        assert_eq!(min_eig(&v), -1.0);
    }

    #[test]
    fn a_step_into_the_cone_is_unlimited() {
        let v = inside(2.0);
        assert_eq!(StepBase::new(&v).max_step(&inside(5.0), 7.0), 7.0);
    }

    #[test]
    fn the_push_keeps_complementarity_near_mu_and_leaves_roomy_blocks_alone() {
        // Row 0 active (s on the boundary, z large), row 1 inactive (s large, z zero), row 2
        // roomy on both sides; cone 0 active, cone 1 outside on both sides.
        let (mut s, mut z) = (inside(1.0), inside(2.0));
        (s[0], z[0]) = (0.0, 50.0);
        (s[1], z[1]) = (30.0, -1e-9);
        (s[2], z[2]) = (3.0, 4.0);
        let c = soc0(0);
        (s[c], s[c + 1], s[c + 2], s[c + 3]) = (5.0, 3.0, 4.0, 0.0);
        (z[c], z[c + 1], z[c + 2], z[c + 3]) = (100.0, -60.0, -80.0, 0.0);
        let d = soc0(1);
        (s[d], z[d]) = (-1.0, -1.0);
        push_inside(&mut s, &mut z, 1.0, 0.005, 0.2);
        assert!(min_eig(&s) > 0.0 && min_eig(&z) > 0.0);
        assert!((s[0] - 1.0 / 50.0).abs() < 1e-12, "{}", s[0]);
        assert_eq!(z[0], 50.0);
        assert_eq!(s[1], 30.0);
        assert!((z[1] - 1.0 / 30.0).abs() < 1e-9, "{}", z[1]);
        assert_eq!((s[2], z[2]), (3.0, 4.0));
        // The active cone's s: its smallest eigenvalue lifted to 1/200 (z's largest is 200).
        assert!((s[c] - (5.0 + 1.0 / 200.0)).abs() < 1e-12, "{}", s[c]);
        assert!(min_eig(&s) >= 0.005 - 1e-12);
    }
}
