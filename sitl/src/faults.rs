//! Seeded link faults for tests: loss, latency, duplication and reordering, applied to every
//! datagram in both directions. Times are simulated seconds, so faults scale with
//! `--time-scale` like everything else.
//!
//! A leaf: it imports nothing of the crate.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Fault settings (probabilities in 0..=1, latency in seconds).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FaultConfig {
    /// Probability a datagram is dropped.
    pub loss: f64,
    /// Fixed one-way delay, seconds.
    pub latency: f64,
    /// Probability a datagram is delivered twice.
    pub duplicate: f64,
    /// Probability a datagram is held back behind the next ones.
    pub reorder: f64,
}

/// A delay line with faults.
#[derive(Debug)]
pub struct Faults<T> {
    cfg: FaultConfig,
    rng: ChaCha8Rng,
    queue: Vec<(f64, u64, T)>,
    seq: u64,
    /// Datagrams dropped so far.
    pub dropped: u64,
}

impl<T: Clone> Faults<T> {
    /// A delay line with `cfg`, seeded.
    pub fn new(cfg: FaultConfig, seed: u64) -> Self {
        Faults {
            cfg,
            rng: ChaCha8Rng::seed_from_u64(seed),
            queue: Vec::new(),
            seq: 0,
            dropped: 0,
        }
    }

    /// Offers `item` at time `now`.
    pub fn push(&mut self, now: f64, item: T) {
        if self.cfg.loss > 0.0 && self.rng.gen_bool(self.cfg.loss.clamp(0.0, 1.0)) {
            self.dropped += 1;
            return;
        }
        let copies =
            if self.cfg.duplicate > 0.0 && self.rng.gen_bool(self.cfg.duplicate.clamp(0.0, 1.0)) {
                2
            } else {
                1
            };
        for _ in 0..copies {
            let mut due = now + self.cfg.latency;
            if self.cfg.reorder > 0.0 && self.rng.gen_bool(self.cfg.reorder.clamp(0.0, 1.0)) {
                due += 0.005 + self.rng.gen_range(0.0..0.02);
            }
            self.seq += 1;
            self.queue.push((due, self.seq, item.clone()));
        }
    }

    /// Moves every item due at `now` into `out`, in delivery order.
    pub fn drain_due(&mut self, now: f64, out: &mut Vec<T>) {
        if self.queue.is_empty() {
            return;
        }
        self.queue
            .sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let n = self
            .queue
            .iter()
            .take_while(|(due, _, _)| *due <= now)
            .count();
        out.extend(self.queue.drain(..n).map(|(_, _, item)| item));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_faults_is_a_pass_through() {
        let mut f = Faults::new(FaultConfig::default(), 1);
        let mut out = Vec::new();
        for i in 0..10 {
            f.push(0.0, i);
        }
        f.drain_due(0.0, &mut out);
        assert_eq!(out, (0..10).collect::<Vec<_>>());
    }

    #[test]
    fn loss_and_latency_are_applied_and_seeded() {
        let cfg = FaultConfig {
            loss: 0.2,
            latency: 0.05,
            duplicate: 0.05,
            reorder: 0.05,
        };
        let run = |seed| {
            let mut f = Faults::new(cfg, seed);
            let mut out = Vec::new();
            for i in 0..1000 {
                f.push(i as f64 * 0.01, i);
                f.drain_due(i as f64 * 0.01, &mut out);
            }
            f.drain_due(1e9, &mut out);
            out
        };
        let a = run(7);
        assert_eq!(a, run(7));
        assert!(a.len() > 700 && a.len() < 900, "{}", a.len());
        let mut f = Faults::new(
            FaultConfig {
                latency: 0.05,
                ..FaultConfig::default()
            },
            1,
        );
        let mut out = Vec::new();
        f.push(0.0, 1);
        f.drain_due(0.049, &mut out);
        assert!(out.is_empty());
        f.drain_due(0.05, &mut out);
        assert_eq!(out, vec![1]);
    }
}
