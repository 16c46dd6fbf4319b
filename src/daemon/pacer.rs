//! When the goto mission's control tick runs: on each new position from the autopilot, so a
//! setpoint leaves on telemetry a fraction of a millisecond old instead of up to a whole
//! period; at most `control.rate_hz` on average (a bucket of [`BURST`] ticks absorbs the
//! telemetry's jitter; a sample that comes when the bucket is empty is skipped, not waited
//! on, since the next one is fresher); and, when no position comes, at the latest
//! [`BACKSTOP_PERIODS`] control periods (and [`BACKSTOP_MIN_S`]) after the last tick, so
//! staleness is still judged when telemetry stops.

use std::time::Duration;

use tokio::sync::watch;
use tokio_util::sync::CancellationToken;

use super::{Shared, Telemetry};

/// Ticks the bucket holds: after a late sample the next may follow at once.
pub const BURST: f64 = 2.0;
/// Control periods without a new position before a tick runs anyway.
pub const BACKSTOP_PERIODS: f64 = 1.5;
/// The backstop's least wait, simulated seconds (a control rate above the telemetry's must
/// not tick between two samples).
pub const BACKSTOP_MIN_S: f64 = 0.1;

/// A token bucket of ticks, pure: `rate` ticks a second on average, [`BURST`] at most in a row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bucket {
    rate: f64,
    credit: f64,
    last: f64,
}

impl Bucket {
    /// A full bucket for `rate` ticks per second at time `t` (seconds).
    pub fn new(rate: f64, t: f64) -> Self {
        Bucket {
            rate,
            credit: BURST,
            last: t,
        }
    }

    fn credit_at(&self, t: f64) -> f64 {
        (self.credit + (t - self.last).max(0.0) * self.rate).min(BURST)
    }

    /// Seconds to wait from `t` before a tick may run (0: now).
    pub fn wait(&self, t: f64) -> f64 {
        ((1.0 - self.credit_at(t)) / self.rate).max(0.0)
    }

    /// Spends one tick at `t`.
    pub fn take(&mut self, t: f64) {
        self.credit = (self.credit_at(t) - 1.0).max(0.0);
        self.last = t;
    }
}

/// The goto control loop's clock: waits for a new position (or the backstop), both judged on
/// the daemon's simulated time (in lockstep with a SITL, a stalled simulation ticks no more
/// often per simulated second than a running one).
pub struct Pacer {
    bucket: Bucket,
    period: Duration,
    backstop_s: f64,
    last_tick: f64,
    seen: Option<f64>,
}

impl Pacer {
    /// A pacer at `shared`'s control rate.
    pub fn new(shared: &Shared) -> Self {
        let rate = shared.config.control.rate_hz;
        let now = shared.now();
        Pacer {
            bucket: Bucket::new(rate, now),
            period: shared.wall(1.0 / rate),
            backstop_s: (BACKSTOP_PERIODS / rate).max(BACKSTOP_MIN_S),
            last_tick: now,
            seen: None,
        }
    }

    /// Waits for the next tick; its start on the daemon's clock, or `None` once cancelled or
    /// the telemetry is gone.
    pub async fn next(
        &mut self,
        shared: &Shared,
        tel: &mut watch::Receiver<Telemetry>,
        cancel: &CancellationToken,
    ) -> Option<Duration> {
        loop {
            let left = self.last_tick + self.backstop_s - shared.now();
            if left <= 0.0 {
                break;
            }
            // A nap of at least the wall time `left` takes at the time scale; a lockstep
            // clock may have moved less, which the next turn of the loop sees.
            let nap = shared.wall(left).max(Duration::from_micros(100));
            tokio::select! {
                _ = cancel.cancelled() => return None,
                _ = tokio::time::sleep(nap) => {}
                r = tel.changed() => {
                    r.ok()?;
                    let at = tel.borrow_and_update().local_at;
                    if at == self.seen {
                        continue;
                    }
                    self.seen = at;
                    if self.bucket.wait(shared.now()) == 0.0 {
                        break;
                    }
                }
            }
        }
        let now = shared.now();
        self.bucket.take(now);
        self.last_tick = now;
        Some(shared.clock.elapsed())
    }

    /// Counts an overrun if the tick that began at `started` took longer than the period.
    pub fn done(&self, shared: &Shared, started: Duration) {
        count_overrun(shared, started, self.period);
    }
}

/// Counts an overrun (`counters.overruns`) if a tick that began at `started` on the daemon's
/// clock took longer than `period`.
pub fn count_overrun(shared: &Shared, started: Duration, period: Duration) {
    if shared.clock.elapsed().saturating_sub(started) > period {
        shared
            .counters
            .overruns
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jittery_telemetry_at_the_rate_is_never_held_back() {
        // 50 Hz samples arriving 20 ms +- 3 ms apart, a 50 Hz bucket: no wait at all.
        let mut b = Bucket::new(50.0, 0.0);
        let mut t = 0.0;
        for k in 0..500 {
            t += 0.020 + if k % 2 == 0 { 0.003 } else { -0.003 };
            assert_eq!(b.wait(t), 0.0, "sample {k} held back");
            b.take(t);
        }
    }

    #[test]
    fn faster_telemetry_is_thinned_to_the_rate_on_average() {
        // 200 Hz samples, a 50 Hz bucket: a tick runs when the bucket allows, on the next
        // sample after it refills.
        let mut b = Bucket::new(50.0, 0.0);
        let mut ticks = 0;
        for k in 1..=2000 {
            let t = f64::from(k) * 0.005;
            if b.wait(t) == 0.0 {
                b.take(t);
                ticks += 1;
            }
        }
        // 10 s at 50 Hz, plus the burst.
        assert!((500..=502).contains(&ticks), "{ticks} ticks");
    }

    #[test]
    fn the_wait_is_what_the_bucket_lacks() {
        let mut b = Bucket::new(50.0, 0.0);
        b.take(0.0);
        b.take(0.0);
        assert!((b.wait(0.0) - 0.02).abs() < 1e-12);
        assert!((b.wait(0.015) - 0.005).abs() < 1e-12);
        assert_eq!(b.wait(0.02), 0.0);
    }
}
