//! The optimiser's descent: projected gradient on the box of normalised controls.

/// Projected gradient descent on the box `[-1, 1]^n` with Barzilai-Borwein steps and Armijo
/// backtracking. `f(z, Some(g))` returns the cost and writes the gradient.
pub fn descend(
    mut z: Vec<f64>,
    iterations: usize,
    mut f: impl FnMut(&[f64], Option<&mut [f64]>) -> f64,
) -> (f64, Vec<f64>) {
    let n = z.len();
    z.iter_mut().for_each(|v| *v = v.clamp(-1.0, 1.0));
    let mut g = vec![0.0; n];
    let mut cost = f(&z, Some(&mut g));
    let (mut trial, mut g_trial) = (vec![0.0; n], vec![0.0; n]);
    let gmax = g.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let mut alpha = if gmax > 0.0 { 0.2 / gmax } else { 1.0 };
    for _ in 0..iterations {
        let mut accepted = false;
        for _ in 0..12 {
            let mut slope = 0.0;
            for k in 0..n {
                trial[k] = (z[k] - alpha * g[k]).clamp(-1.0, 1.0);
                slope += g[k] * (trial[k] - z[k]);
            }
            if slope > -1e-12 {
                return (cost, z);
            }
            let c = f(&trial, Some(&mut g_trial));
            if c.is_finite() && c <= cost + 1e-4 * slope {
                let (mut ss, mut sy) = (0.0, 0.0);
                for k in 0..n {
                    let s = trial[k] - z[k];
                    ss += s * s;
                    sy += s * (g_trial[k] - g[k]);
                }
                alpha = if sy > 1e-12 {
                    (ss / sy).clamp(1e-5, 1e3)
                } else {
                    alpha * 2.0
                };
                std::mem::swap(&mut z, &mut trial);
                std::mem::swap(&mut g, &mut g_trial);
                cost = c;
                accepted = true;
                break;
            }
            alpha *= 0.5;
        }
        if !accepted {
            break;
        }
    }
    (cost, z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn descent_finds_a_box_constrained_minimum() {
        // (z0 - 2)² + (z1 + 0.3)²: the minimum on the box is (1, -0.3).
        let (c, z) = descend(vec![0.0, 0.5], 50, |z, g| {
            if let Some(g) = g {
                g[0] = 2.0 * (z[0] - 2.0);
                g[1] = 2.0 * (z[1] + 0.3);
            }
            (z[0] - 2.0).powi(2) + (z[1] + 0.3).powi(2)
        });
        assert!(
            (z[0] - 1.0).abs() < 1e-9 && (z[1] + 0.3).abs() < 1e-6,
            "{z:?}"
        );
        assert!((c - 1.0).abs() < 1e-6);
    }
}
