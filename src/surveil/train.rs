//! `skylane train`: training data from the exact kinematics and camera geometry, and a
//! deterministic (seeded, single-threaded) Adam fit of the two networks, with the fit error
//! on a held-out set in physical units. The hidden activation is the inference one
//! ([`tanh_approx`]), its derivative taken as `1 - h²`.

use nalgebra::{SMatrix, SVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use skylane_model::fixed_wing::{Camera, FwLimits};

use super::activation::tanh_approx;
use super::models::{ExactSegment, ExactView, SEG_OUT, SegIn, SegmentNet, ViewIn, ViewNet};
use super::network::Mlp;

/// What to train and how.
#[derive(Debug, Clone, Copy)]
pub struct TrainConfig {
    /// Seed of the data and of the initial weights.
    pub seed: u64,
    /// Training samples of the segment network (a quarter as many more are held out).
    pub segment_samples: usize,
    /// Training samples of the view network.
    pub view_samples: usize,
    /// Passes over the data.
    pub epochs: usize,
    /// Segment length, seconds.
    pub segment_s: f64,
    /// Height above the target, metres.
    pub height: f64,
    /// Largest target distance the view network is trained for, metres.
    pub view_range: f64,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            seed: 1,
            segment_samples: 8_000,
            view_samples: 60_000,
            epochs: 60,
            segment_s: 2.0,
            height: 100.0,
            view_range: 1500.0,
        }
    }
}

/// Held-out fit error of one network, per output, in physical units.
#[derive(Debug, Clone, Serialize)]
pub struct Fit {
    /// Root-mean-square error per output.
    pub rms: Vec<f64>,
    /// Largest absolute error per output.
    pub max: Vec<f64>,
    /// Held-out samples.
    pub samples: usize,
}

/// Train the segment network.
pub fn train_segment(cfg: &TrainConfig, limits: &FwLimits) -> (SegmentNet, Fit) {
    let exact = ExactSegment {
        segment_s: cfg.segment_s,
        limits: *limits,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let draw = |rng: &mut ChaCha8Rng| {
        let x = SegIn::new(
            rng.gen_range(limits.v_min..=limits.v_max),
            rng.gen_range(-limits.bank_max..=limits.bank_max),
            edge_biased(rng, limits.accel_max),
            edge_biased(rng, limits.bank_max),
        );
        (x, exact.eval(&x))
    };
    let train: Vec<_> = (0..cfg.segment_samples).map(|_| draw(&mut rng)).collect();
    let test: Vec<_> = (0..cfg.segment_samples / 4)
        .map(|_| draw(&mut rng))
        .collect();
    let net = fit(&train, cfg.epochs, &mut rng);
    let f = fit_error(&net, &test);
    (net, f)
}

/// Train the view network.
pub fn train_view(cfg: &TrainConfig, camera: &Camera, limits: &FwLimits) -> (ViewNet, Fit) {
    let exact = ExactView {
        camera: *camera,
        height: cfg.height,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x005e_ed0f_u64);
    let r = cfg.view_range;
    let draw = |rng: &mut ChaCha8Rng| {
        // Half the samples anywhere in range, half where the camera can see (to the right).
        let (f, side) = if rng.gen_bool(0.5) {
            (rng.gen_range(-r..=r), rng.gen_range(-r..=r))
        } else {
            (rng.gen_range(-0.4 * r..=0.4 * r), rng.gen_range(0.0..=r))
        };
        let x = ViewIn::new(f, side, rng.gen_range(-limits.bank_max..=limits.bank_max));
        (x, exact.eval(&x))
    };
    let train: Vec<_> = (0..cfg.view_samples).map(|_| draw(&mut rng)).collect();
    let test: Vec<_> = (0..cfg.view_samples / 4).map(|_| draw(&mut rng)).collect();
    let net = fit(&train, cfg.epochs, &mut rng);
    let f = fit_error(&net, &test);
    (net, f)
}

/// Uniform on `[-m, m]` with a fifth of the draws on the bounds (optimal controls often sit
/// there).
fn edge_biased(rng: &mut ChaCha8Rng, m: f64) -> f64 {
    match rng.gen_range(0..10) {
        0 => -m,
        1 => m,
        _ => rng.gen_range(-m..=m),
    }
}

/// Mean and standard deviation (never zero) of each component.
fn moments<const N: usize>(
    xs: impl Iterator<Item = SVector<f64, N>> + Clone,
) -> [SVector<f64, N>; 2] {
    let n = xs.clone().count().max(1) as f64;
    let mean = xs.clone().fold(SVector::zeros(), |a, x| a + x) / n;
    let var = xs.fold(SVector::zeros(), |a: SVector<f64, N>, x| {
        a + (x - mean).component_mul(&(x - mean))
    }) / n;
    [mean, var.map(|v| v.sqrt().max(1e-9))]
}

/// Adam on the mean squared error of the standardised outputs, minibatches of 64, learning
/// rate decayed from 1e-2 to 1e-4.
fn fit<const I: usize, const H: usize, const O: usize>(
    data: &[(SVector<f64, I>, SVector<f64, O>)],
    epochs: usize,
    rng: &mut ChaCha8Rng,
) -> Mlp<I, H, O> {
    let [in_mean, in_sd] = moments(data.iter().map(|d| d.0));
    let [out_mean, out_sd] = moments(data.iter().map(|d| d.1));
    let lim1 = (6.0 / (I + H) as f64).sqrt();
    let lim2 = (6.0 / (H + O) as f64).sqrt();
    let mut net: Mlp<I, H, O> = Mlp {
        in_offset: in_mean,
        in_scale: in_sd.map(|s| 1.0 / s),
        w1: SMatrix::from_fn(|_, _| rng.gen_range(-lim1..=lim1)),
        b1: SVector::zeros(),
        w2: SMatrix::from_fn(|_, _| rng.gen_range(-lim2..=lim2)),
        b2: SVector::zeros(),
        out_offset: out_mean,
        out_scale: out_sd,
    };
    let xs: Vec<SVector<f64, I>> = data
        .iter()
        .map(|d| (d.0 - in_mean).component_mul(&net.in_scale))
        .collect();
    let ts: Vec<SVector<f64, O>> = data
        .iter()
        .map(|d| (d.1 - out_mean).component_div(&out_sd))
        .collect();
    let mut adam = Adam::<I, H, O>::default();
    let mut order: Vec<usize> = (0..data.len()).collect();
    let batches = data.len().div_ceil(64).max(1);
    let total = (epochs * batches).max(1) as f64;
    let mut step = 0usize;
    for _ in 0..epochs {
        for i in (1..order.len()).rev() {
            order.swap(i, rng.gen_range(0..=i));
        }
        for batch in order.chunks(64) {
            let mut g = Grad::<I, H, O>::default();
            for &i in batch {
                // The inference activation, so the weights fit the function they run with.
                let h: SVector<f64, H> = (net.w1 * xs[i] + net.b1).map(tanh_approx);
                let dy = net.w2 * h + net.b2 - ts[i];
                g.w2 += dy * h.transpose();
                g.b2 += dy;
                let dz = (net.w2.transpose() * dy).component_mul(&h.map(|v| 1.0 - v * v));
                g.w1 += dz * xs[i].transpose();
                g.b1 += dz;
            }
            let lr = 1e-2 * (1e-2f64).powf(step as f64 / total);
            step += 1;
            adam.apply(&mut net, &g, batch.len() as f64, lr);
        }
    }
    net
}

#[derive(Clone)]
struct Grad<const I: usize, const H: usize, const O: usize> {
    w1: SMatrix<f64, H, I>,
    b1: SVector<f64, H>,
    w2: SMatrix<f64, O, H>,
    b2: SVector<f64, O>,
}

impl<const I: usize, const H: usize, const O: usize> Default for Grad<I, H, O> {
    fn default() -> Self {
        Grad {
            w1: SMatrix::zeros(),
            b1: SVector::zeros(),
            w2: SMatrix::zeros(),
            b2: SVector::zeros(),
        }
    }
}

#[derive(Default)]
struct Adam<const I: usize, const H: usize, const O: usize> {
    m: Grad<I, H, O>,
    v: Grad<I, H, O>,
    t: i32,
}

impl<const I: usize, const H: usize, const O: usize> Adam<I, H, O> {
    fn apply(&mut self, net: &mut Mlp<I, H, O>, g: &Grad<I, H, O>, n: f64, lr: f64) {
        const B1: f64 = 0.9;
        const B2: f64 = 0.999;
        self.t += 1;
        let c1 = 1.0 - B1.powi(self.t);
        let c2 = 1.0 - B2.powi(self.t);
        let upd = |p: &mut f64, m: &mut f64, v: &mut f64, g: f64| {
            let g = g / n;
            *m = B1 * *m + (1.0 - B1) * g;
            *v = B2 * *v + (1.0 - B2) * g * g;
            *p -= lr * (*m / c1) / ((*v / c2).sqrt() + 1e-8);
        };
        macro_rules! each {
            ($f:ident) => {
                for ((p, m), (v, g)) in net
                    .$f
                    .iter_mut()
                    .zip(self.m.$f.iter_mut())
                    .zip(self.v.$f.iter_mut().zip(g.$f.iter()))
                {
                    upd(p, m, v, *g);
                }
            };
        }
        each!(w1);
        each!(b1);
        each!(w2);
        each!(b2);
    }
}

fn fit_error<const I: usize, const H: usize, const O: usize>(
    net: &Mlp<I, H, O>,
    test: &[(SVector<f64, I>, SVector<f64, O>)],
) -> Fit {
    let mut sq = SVector::<f64, O>::zeros();
    let mut max = SVector::<f64, O>::zeros();
    for (x, y) in test {
        let e = (net.forward(x) - y).abs();
        sq += e.component_mul(&e);
        max = max.sup(&e);
    }
    let n = test.len().max(1) as f64;
    Fit {
        rms: sq.iter().map(|s| (s / n).sqrt()).collect(),
        max: max.iter().copied().collect(),
        samples: test.len(),
    }
}

/// Names of the segment network's outputs, for reports.
pub fn segment_output_names() -> Vec<String> {
    let mut v: Vec<String> = (1..=SEG_OUT / 4)
        .flat_map(|k| ["forward", "right", "dpsi", "phi"].map(|n| format!("{n}{k}")))
        .collect();
    v.push("v_end".into());
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn training_is_deterministic_and_learns() {
        let cfg = TrainConfig {
            segment_samples: 600,
            epochs: 15,
            ..TrainConfig::default()
        };
        let (a, fit_a) = train_segment(&cfg, &FwLimits::default());
        let (b, _) = train_segment(&cfg, &FwLimits::default());
        assert_eq!(a, b);
        // The forward displacement spans ~36-54 m; even a short fit gets it within a few metres.
        let fwd_end = fit_a.rms[SEG_OUT - 5];
        assert!(fwd_end < 3.0, "{fit_a:?}");
        assert_eq!(segment_output_names().len(), SEG_OUT);
    }
}
