//! A small multilayer perceptron on fixed-size nalgebra matrices: inputs scaled to unit range,
//! one hidden tanh layer ([`tanh_approx`], the same in training), a linear output layer scaled
//! back to physical units. Gives the forward pass and the input Jacobian (the second paper's
//! eq. 10: `dz/dx = D_o W2 D_h W1 D_i`, the D's diagonal), one input at a time or a batch, and
//! reads/writes the weights as JSON (checked: shapes and finite numbers, since the file comes
//! from outside).

use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

use super::activation::tanh_approx;

/// Why a weight file was refused.
#[derive(Debug, thiserror::Error)]
pub enum NetworkError {
    /// Not valid JSON for a network.
    #[error("not a network file: {0}")]
    Json(serde_json::Error),
    /// The shapes do not match what this network needs.
    #[error("'{field}' has shape {found}, expected {expected}")]
    Shape {
        /// Field name.
        field: &'static str,
        /// Shape found.
        found: String,
        /// Shape expected.
        expected: String,
    },
    /// A weight is NaN or infinite, or a scale is zero.
    #[error("'{0}' holds a non-finite number or a zero scale")]
    NotFinite(&'static str),
    /// The file is for another network.
    #[error("network kind '{found}', expected '{expected}'")]
    Kind {
        /// Kind in the file.
        found: String,
        /// Kind wanted.
        expected: String,
    },
}

/// By hand, not `#[from]`: the JSON error is in the message, so it is not also a `source()`
/// (a chain would print it twice).
impl From<serde_json::Error> for NetworkError {
    fn from(e: serde_json::Error) -> Self {
        NetworkError::Json(e)
    }
}

/// One-hidden-layer tanh network with `I` inputs, `H` hidden units and `O` outputs.
#[derive(Debug, Clone, PartialEq)]
pub struct Mlp<const I: usize, const H: usize, const O: usize> {
    /// Input offset: the network sees `(x - in_offset) * in_scale`.
    pub in_offset: SVector<f64, I>,
    /// Input scale.
    pub in_scale: SVector<f64, I>,
    /// Hidden weights.
    pub w1: SMatrix<f64, H, I>,
    /// Hidden biases.
    pub b1: SVector<f64, H>,
    /// Output weights.
    pub w2: SMatrix<f64, O, H>,
    /// Output biases.
    pub b2: SVector<f64, O>,
    /// Output offset: the result is `out_offset + out_scale * z`.
    pub out_offset: SVector<f64, O>,
    /// Output scale.
    pub out_scale: SVector<f64, O>,
}

impl<const I: usize, const H: usize, const O: usize> Mlp<I, H, O> {
    /// Hidden activations for a scaled input.
    fn hidden(&self, xs: &SVector<f64, I>) -> SVector<f64, H> {
        (self.w1 * xs + self.b1).map(tanh_approx)
    }

    /// Scaled input.
    fn scaled(&self, x: &SVector<f64, I>) -> SVector<f64, I> {
        (x - self.in_offset).component_mul(&self.in_scale)
    }

    /// The network's output for input `x`.
    pub fn forward(&self, x: &SVector<f64, I>) -> SVector<f64, O> {
        let h = self.hidden(&self.scaled(x));
        self.out_offset + (self.w2 * h + self.b2).component_mul(&self.out_scale)
    }

    /// The output and its Jacobian with respect to the input (chain rule through the layers).
    pub fn forward_jacobian(&self, x: &SVector<f64, I>) -> (SVector<f64, O>, SMatrix<f64, O, I>) {
        let h = self.hidden(&self.scaled(x));
        let y = self.out_offset + (self.w2 * h + self.b2).component_mul(&self.out_scale);
        let mut w1 = self.w1;
        for (r, hr) in h.iter().enumerate() {
            let d = 1.0 - hr * hr;
            for c in 0..I {
                w1[(r, c)] *= d * self.in_scale[c];
            }
        }
        let mut j = self.w2 * w1;
        for (r, s) in self.out_scale.iter().enumerate() {
            j.row_mut(r).scale_mut(*s);
        }
        (y, j)
    }

    /// Outputs and input Jacobians of every input of `xs`, written to the same index of `out`
    /// (as many as the shorter holds); equal to [`Mlp::forward_jacobian`] up to rounding.
    /// The Jacobian's layer products `out_scale[r] w2[r, h] w1[h, c] in_scale[c]` are formed
    /// once per batch, so a sample costs its hidden layer and one weighted sum of the hidden
    /// derivatives per Jacobian entry. Allocation-free (the products live on the stack).
    pub fn forward_jacobian_batch(
        &self,
        xs: &[SVector<f64, I>],
        out: &mut [(SVector<f64, O>, SMatrix<f64, O, I>)],
    ) {
        // Per hidden unit: its scaled output weights and Jacobian products, contiguous.
        let mut w2s = [[0.0f64; O]; H];
        let mut prod = [[[0.0f64; I]; O]; H];
        for (h, (w2h, prod_h)) in w2s.iter_mut().zip(prod.iter_mut()).enumerate() {
            for (r, (w, prod_hr)) in w2h.iter_mut().zip(prod_h.iter_mut()).enumerate() {
                *w = self.w2[(r, h)] * self.out_scale[r];
                for (c, p) in prod_hr.iter_mut().enumerate() {
                    *p = *w * self.w1[(h, c)] * self.in_scale[c];
                }
            }
        }
        let y0 = self.out_offset + self.b2.component_mul(&self.out_scale);
        // Column-major: column c of w1 is w1s[c * H..(c + 1) * H].
        let w1s = self.w1.as_slice();
        for (x, (y, j)) in xs.iter().zip(out.iter_mut()) {
            let xs = self.scaled(x);
            let mut hid = [0.0f64; H];
            hid.copy_from_slice(self.b1.as_slice());
            for (c, col) in w1s.chunks_exact(H).enumerate() {
                for (a, w) in hid.iter_mut().zip(col) {
                    *a += w * xs[c];
                }
            }
            let mut der = [0.0f64; H];
            for (a, d) in hid.iter_mut().zip(der.iter_mut()) {
                let t = tanh_approx(*a);
                *a = t;
                *d = 1.0 - t * t;
            }
            *y = y0;
            *j = SMatrix::zeros();
            for h in 0..H {
                for r in 0..O {
                    y[r] += w2s[h][r] * hid[h];
                    for c in 0..I {
                        j[(r, c)] += prod[h][r][c] * der[h];
                    }
                }
            }
        }
    }

    /// The weights as a JSON document of kind `kind`, with free-form metadata `meta`.
    pub fn to_json(&self, kind: &str, meta: serde_json::Value) -> serde_json::Value {
        fn rows<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> Vec<Vec<f64>> {
            (0..R).map(|r| m.row(r).iter().copied().collect()).collect()
        }
        fn vec<const N: usize>(v: &SVector<f64, N>) -> Vec<f64> {
            v.iter().copied().collect()
        }
        serde_json::json!({
            "kind": kind,
            "inputs": I, "hidden": H, "outputs": O,
            "meta": meta,
            "in_offset": vec(&self.in_offset), "in_scale": vec(&self.in_scale),
            "w1": rows(&self.w1), "b1": vec(&self.b1),
            "w2": rows(&self.w2), "b2": vec(&self.b2),
            "out_offset": vec(&self.out_offset), "out_scale": vec(&self.out_scale),
        })
    }

    /// Read a network of kind `kind` from JSON text, checking every shape and number.
    pub fn from_json(kind: &str, text: &str) -> Result<(Self, serde_json::Value), NetworkError> {
        let f: File = serde_json::from_str(text)?;
        if f.kind != kind {
            return Err(NetworkError::Kind {
                found: f.kind,
                expected: kind.to_owned(),
            });
        }
        let net = Mlp {
            in_offset: vector("in_offset", &f.in_offset)?,
            in_scale: scale("in_scale", &f.in_scale)?,
            w1: matrix("w1", &f.w1)?,
            b1: vector("b1", &f.b1)?,
            w2: matrix("w2", &f.w2)?,
            b2: vector("b2", &f.b2)?,
            out_offset: vector("out_offset", &f.out_offset)?,
            out_scale: scale("out_scale", &f.out_scale)?,
        };
        Ok((net, f.meta))
    }
}

#[derive(Deserialize, Serialize)]
struct File {
    kind: String,
    #[serde(default)]
    meta: serde_json::Value,
    in_offset: Vec<f64>,
    in_scale: Vec<f64>,
    w1: Vec<Vec<f64>>,
    b1: Vec<f64>,
    w2: Vec<Vec<f64>>,
    b2: Vec<f64>,
    out_offset: Vec<f64>,
    out_scale: Vec<f64>,
    #[serde(default)]
    inputs: usize,
    #[serde(default)]
    hidden: usize,
    #[serde(default)]
    outputs: usize,
}

fn vector<const N: usize>(field: &'static str, v: &[f64]) -> Result<SVector<f64, N>, NetworkError> {
    if v.len() != N {
        return Err(NetworkError::Shape {
            field,
            found: v.len().to_string(),
            expected: N.to_string(),
        });
    }
    if !v.iter().all(|x| x.is_finite()) {
        return Err(NetworkError::NotFinite(field));
    }
    Ok(SVector::from_column_slice(v))
}

fn scale<const N: usize>(field: &'static str, v: &[f64]) -> Result<SVector<f64, N>, NetworkError> {
    let s = vector::<N>(field, v)?;
    if s.iter().any(|x| *x == 0.0) {
        return Err(NetworkError::NotFinite(field));
    }
    Ok(s)
}

fn matrix<const R: usize, const C: usize>(
    field: &'static str,
    rows: &[Vec<f64>],
) -> Result<SMatrix<f64, R, C>, NetworkError> {
    let shape_err = || NetworkError::Shape {
        field,
        found: format!("{}x{}", rows.len(), rows.first().map_or(0, |r| r.len())),
        expected: format!("{R}x{C}"),
    };
    if rows.len() != R || rows.iter().any(|r| r.len() != C) {
        return Err(shape_err());
    }
    if !rows.iter().flatten().all(|x| x.is_finite()) {
        return Err(NetworkError::NotFinite(field));
    }
    Ok(SMatrix::from_fn(|r, c| rows[r][c]))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Mlp<3, 5, 2> {
        let f = |r: usize, c: usize| ((r * 7 + c * 3) % 11) as f64 / 11.0 - 0.4;
        Mlp {
            in_offset: SVector::from_fn(|r, _| r as f64),
            in_scale: SVector::from_fn(|r, _| 0.5 + r as f64),
            w1: SMatrix::from_fn(f),
            b1: SVector::from_fn(|r, _| f(r, 9)),
            w2: SMatrix::from_fn(|r, c| f(c, r + 4)),
            b2: SVector::from_fn(|r, _| f(r, 1)),
            out_offset: SVector::from_fn(|r, _| 3.0 * r as f64),
            out_scale: SVector::from_fn(|r, _| 2.0 + r as f64),
        }
    }

    #[test]
    fn jacobian_matches_central_differences() {
        let net = sample();
        let x = SVector::<f64, 3>::new(0.3, -1.2, 2.0);
        let (y, j) = net.forward_jacobian(&x);
        assert_eq!(y, net.forward(&x));
        for c in 0..3 {
            let mut e = SVector::<f64, 3>::zeros();
            e[c] = 1e-6;
            let d = (net.forward(&(x + e)) - net.forward(&(x - e))) / 2e-6;
            for r in 0..2 {
                assert!((d[r] - j[(r, c)]).abs() < 1e-7, "{r},{c}");
            }
        }
    }

    #[test]
    fn batch_matches_one_at_a_time() {
        let net = sample();
        let xs: Vec<SVector<f64, 3>> = (0..7)
            .map(|k| {
                SVector::<f64, 3>::new(0.4 * k as f64 - 1.0, 2.0 - 0.3 * k as f64, 0.1 * k as f64)
            })
            .collect();
        let mut out = vec![(SVector::zeros(), SMatrix::zeros()); xs.len()];
        net.forward_jacobian_batch(&xs, &mut out);
        for (x, (y, j)) in xs.iter().zip(&out) {
            let (y1, j1) = net.forward_jacobian(x);
            assert!((y - y1).amax() < 1e-12 && (j - j1).amax() < 1e-12, "{x}");
        }
    }

    #[test]
    fn json_round_trip_is_exact() {
        let net = sample();
        let text = net
            .to_json("test", serde_json::json!({"seed": 1}))
            .to_string();
        let (back, meta) = Mlp::<3, 5, 2>::from_json("test", &text).unwrap();
        assert_eq!(back, net);
        assert_eq!(meta["seed"], 1);
    }

    #[test]
    fn rejects_wrong_shapes_kinds_and_nan() {
        let net = sample();
        let good = net.to_json("test", serde_json::Value::Null);
        assert!(matches!(
            Mlp::<3, 6, 2>::from_json("test", &good.to_string()),
            Err(NetworkError::Shape { field: "w1", .. })
        ));
        assert!(matches!(
            Mlp::<3, 5, 2>::from_json("other", &good.to_string()),
            Err(NetworkError::Kind { .. })
        ));
        let mut zero = good.clone();
        zero["in_scale"][1] = serde_json::json!(0.0);
        assert!(matches!(
            Mlp::<3, 5, 2>::from_json("test", &zero.to_string()),
            Err(NetworkError::NotFinite("in_scale"))
        ));
        let huge = good.to_string().replace("\"b2\":[", "\"b2\":[1e999,");
        assert!(Mlp::<3, 5, 2>::from_json("test", &huge).is_err());
        assert!(Mlp::<3, 5, 2>::from_json("test", "{").is_err());
    }
}
