//! The IPM's Newton system: the normal matrix `K = H + Gᵀ W⁻² G` assembled from the
//! program's structure, and its Cholesky factor. Both work on 3x3 blocks (one per pair of
//! control steps, the three axes inside), whose fixed-size products compile to straight-line
//! code, instead of on single entries in loops of varying length.

// Block indices (a, c, j) are the algebra's own; iterators over them would hide it.
#![allow(clippy::needless_range_loop)]

use nalgebra::{Matrix3, SMatrix, Vector3};

use super::super::condensed::{HU, Increments, NDU};
use super::super::program::{NL, Program};
use super::cone::Scaling;

type M3 = Matrix3<f64>;
type V3 = Vector3<f64>;

/// A symmetric matrix of HU x HU blocks of 3x3; only the upper blocks (`b[a][c]`, c >= a)
/// are kept.
#[derive(Debug, Clone, Copy)]
pub struct Upper {
    b: [[M3; HU]; HU],
}

impl Default for Upper {
    fn default() -> Self {
        Upper {
            b: [[M3::zeros(); HU]; HU],
        }
    }
}

impl Upper {
    /// Entry (i, j) of the symmetric matrix.
    #[cfg(test)]
    fn get(&self, i: usize, j: usize) -> f64 {
        let (i, j) = (i.min(j), i.max(j));
        self.b[i / 3][j / 3][(i % 3, j % 3)]
    }
}

/// The 3-vector block `a` of `v`.
fn part(v: &Increments, a: usize) -> V3 {
    V3::new(v[3 * a], v[3 * a + 1], v[3 * a + 2])
}

/// `H + Gᵀ W⁻² G` into `k`. Box rows are signed unit rows (diagonal terms), a minimum-speed
/// row `-θ ⊗ d` adds `θ_a θ_c d dᵀ / w²` to block (a, c), and each second-order block
/// `[0; -(cᵀ ⊗ I₃)]` adds `c_a c_c B`, `B = PᵀP = I/β² + γũũᵀ` (see
/// [`Scaling::cone_gram`]); the cones whose c is all ones (the acceleration cones) by sums of
/// B instead.
pub fn assemble(hess: &SMatrix<f64, NDU, NDU>, prog: &Program, sc: &Scaling, k: &mut Upper) {
    for a in 0..HU {
        for c in a..HU {
            k.b[a][c] = hess.fixed_view::<3, 3>(3 * a, 3 * c).into_owned();
        }
    }
    for a in 0..HU {
        for d in 0..3 {
            let (up, down) = (sc.inv_w[3 * a + d], sc.inv_w[NDU + 3 * a + d]);
            k.b[a][a][(d, d)] += up * up + down * down;
        }
    }
    // Minimum-speed row r is -θ_r ⊗ d: block (a, c) gains θ_ra θ_rc d dᵀ / w_r².
    let mut along = [[0.0; HU]; HU];
    for row in 0..NL - 2 * NDU {
        let (theta, n) = prog.min_speed_blocks(row);
        let w2 = sc.inv_w[2 * NDU + row] * sc.inv_w[2 * NDU + row];
        for a in 0..n {
            for c in a..n {
                along[a][c] += theta[a] * theta[c] * w2;
            }
        }
    }
    let d = prog.direction();
    let dd = d * d.transpose();
    // A cone whose coefficients are ones over its leading n blocks (an acceleration cone)
    // adds B to every block (a, c) with a, c < n, so upper block (a, c >= a) gets the sum of
    // B over the cones with n > c: summed by n, from the longest down.
    let mut by_len = [M3::zeros(); HU + 1];
    for (cone, coeff) in prog.soc_coeff.iter().enumerate() {
        let n = prog.soc_len[cone];
        let (ib2, gamma, u) = sc.cone_gram(cone);
        let u = V3::from(u);
        let b = M3::from_diagonal_element(ib2) + (u * gamma) * u.transpose();
        if prog.soc_unit[cone] {
            by_len[n] += b;
            continue;
        }
        for a in 0..n {
            for c in a..n {
                k.b[a][c] += b * (coeff[a] * coeff[c]);
            }
        }
    }
    let mut suffix = M3::zeros();
    for c in (0..HU).rev() {
        suffix += by_len[c + 1];
        for a in 0..=c {
            k.b[a][c] += suffix + dd * along[a][c];
        }
    }
}

/// The Cholesky factor of a 3x3 block `m = L Lᵀ`: L's entries below the diagonal and the
/// reciprocals of its diagonal. Applied by substitution, never as an explicit inverse (which
/// loses digits when the block is ill-conditioned, as near the solution, where an active
/// row's weight is 1e9 times an inactive one's).
#[derive(Debug, Clone, Copy, Default)]
struct Chol3 {
    /// l10, l20, l21.
    low: [f64; 3],
    inv_diag: [f64; 3],
}

impl Chol3 {
    /// `None` if `m` is not numerically positive definite.
    fn new(m: &M3) -> Option<Self> {
        let pivot = |v: f64| (v > 0.0 && v.is_finite()).then(|| v.sqrt());
        let l00 = pivot(m[(0, 0)])?;
        let (l10, l20) = (m[(1, 0)] / l00, m[(2, 0)] / l00);
        let l11 = pivot(m[(1, 1)] - l10 * l10)?;
        let l21 = (m[(2, 1)] - l20 * l10) / l11;
        let l22 = pivot(m[(2, 2)] - l20 * l20 - l21 * l21)?;
        Some(Chol3 {
            low: [l10, l20, l21],
            inv_diag: [1.0 / l00, 1.0 / l11, 1.0 / l22],
        })
    }

    /// `L⁻¹ b` (forward substitution).
    fn forward(&self, b: &V3) -> V3 {
        let ([l10, l20, l21], [i0, i1, i2]) = (self.low, self.inv_diag);
        let y0 = b[0] * i0;
        let y1 = (b[1] - l10 * y0) * i1;
        V3::new(y0, y1, (b[2] - l20 * y0 - l21 * y1) * i2)
    }

    /// `L⁻ᵀ b` (back substitution).
    fn backward(&self, b: &V3) -> V3 {
        let ([l10, l20, l21], [i0, i1, i2]) = (self.low, self.inv_diag);
        let x2 = b[2] * i2;
        let x1 = (b[1] - l21 * x2) * i1;
        V3::new((b[0] - l10 * x1 - l20 * x2) * i0, x1, x2)
    }

    /// `L⁻¹ m`, column by column.
    fn forward_cols(&self, m: &M3) -> M3 {
        let mut out = M3::zeros();
        for c in 0..3 {
            out.set_column(c, &self.forward(&m.column(c).into_owned()));
        }
        out
    }
}

/// The block Cholesky factor of a positive definite `K = UᵀU`, U block upper triangular
/// (its diagonal blocks kept as the inverses of their transposes), factored in place by
/// outer products of block rows (right-looking).
#[derive(Debug, Clone, Default)]
pub struct Factor {
    /// K before [`Factor::factor`], U after.
    pub u: Upper,
    /// `L_jj` with `U_jj = L_jjᵀ`.
    diag: [Chol3; HU],
}

impl Factor {
    /// Factors the matrix in `u` in place; false if it is not numerically positive definite
    /// (then `u` holds nothing useful).
    pub fn factor(&mut self) -> bool {
        let u = &mut self.u.b;
        for j in 0..HU {
            let Some(l) = Chol3::new(&u[j][j]) else {
                return false;
            };
            self.diag[j] = l;
            for c in j + 1..HU {
                u[j][c] = l.forward_cols(&u[j][c]);
            }
            // The trailing blocks lose the outer product of block row j with itself.
            for a in j + 1..HU {
                let ujat = u[j][a].transpose();
                for c in a..HU {
                    let p = ujat * u[j][c];
                    u[a][c] -= p;
                }
            }
        }
        true
    }

    /// `K⁻¹ b`.
    pub fn solve(&self, b: &Increments) -> Increments {
        let mut y: [V3; HU] = std::array::from_fn(|a| part(b, a));
        // Uᵀ y = b, each solved block updating the ones after it.
        for j in 0..HU {
            y[j] = self.diag[j].forward(&y[j]);
            for c in j + 1..HU {
                let d = self.u.b[j][c].tr_mul(&y[j]);
                y[c] -= d;
            }
        }
        // U x = y, from the last block up.
        for j in (0..HU).rev() {
            let mut r = y[j];
            for c in j + 1..HU {
                r -= self.u.b[j][c] * y[c];
            }
            y[j] = self.diag[j].backward(&r);
        }
        Increments::from_fn(|i, _| y[i / 3][i % 3])
    }
}

#[cfg(test)]
mod tests {
    use super::super::cone::{Rows, Scaling};
    use super::*;
    use crate::mpc::condensed::{Condensed, Stacked};
    use crate::mpc::program::{Limits, M};

    fn inside(seed: f64) -> Rows {
        super::super::cone::tests::inside(seed)
    }

    fn program(v_min: f64) -> Program {
        let limits = Limits {
            a_max: 4.9,
            v_max: 35.7,
            v_min,
            du_max: 4.9,
        };
        let mut prog = Program::new(&Condensed::new(0.1), limits);
        let free = Stacked::from_fn(|i, _| (i as f64 * 0.37).cos() * 20.0);
        let dir = crate::geometry::Vec3::new(0.6, 0.8, 0.0);
        prog.update(
            &free,
            &crate::geometry::Vec3::new(1.0, -0.5, 0.2),
            &dir,
            20.0,
            &crate::geometry::Vec3::zeros(),
            &crate::geometry::Vec3::zeros(),
        );
        prog
    }

    #[test]
    fn structured_normal_matrix_equals_the_dense_product() {
        for v_min in [0.0, 17.8] {
            let prog = program(v_min);
            let (s, z) = (inside(1.0), inside(2.5));
            let sc = Scaling::new(&s, &z, &mut Rows::zeros()).unwrap();
            let hess = SMatrix::<f64, NDU, NDU>::from_fn(|i, j| {
                if i == j {
                    3.0
                } else {
                    0.1 / (1.0 + (i + j) as f64)
                }
            });
            let mut y = SMatrix::<f64, M, NDU>::zeros();
            let mut col = Rows::zeros();
            for c in 0..NDU {
                sc.apply_inv(&prog.g.column(c).into_owned(), &mut col);
                y.set_column(c, &col);
            }
            let dense = hess + y.tr_mul(&y);
            let mut fast = Upper::default();
            assemble(&hess, &prog, &sc, &mut fast);
            for i in 0..NDU {
                for j in 0..NDU {
                    let e = (dense[(i, j)] - fast.get(i, j)).abs();
                    assert!(e < 1e-9 * dense.amax(), "({i},{j}) {e}");
                }
            }
        }
    }

    #[test]
    fn the_factor_solves_like_nalgebras_cholesky() {
        let a = SMatrix::<f64, NDU, NDU>::from_fn(|i, j| ((i * 7 + j * 3) as f64 * 0.3).sin());
        let k = a * a.transpose() + SMatrix::identity() * 0.5;
        let mut upper = Upper::default();
        for a in 0..HU {
            for c in a..HU {
                upper.b[a][c] = k.fixed_view::<3, 3>(3 * a, 3 * c).into_owned();
            }
        }
        let b = Increments::from_fn(|i, _| i as f64 - 4.0);
        let mut f = Factor {
            u: upper,
            ..Factor::default()
        };
        assert!(f.factor());
        let x = f.solve(&b);
        assert!((k * x - b).amax() < 1e-9, "{}", (k * x - b).amax());
    }

    #[test]
    fn an_indefinite_matrix_has_no_factor() {
        let mut k = Upper::default();
        for a in 0..HU {
            k.b[a][a] = M3::identity();
        }
        k.b[2][2][(1, 1)] = -1.0;
        let mut f = Factor {
            u: k,
            ..Factor::default()
        };
        assert!(!f.factor());
    }
}
