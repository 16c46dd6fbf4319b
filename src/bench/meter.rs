//! The heap meter behind the city-scale bench's "peak planner memory": bytes live now and the
//! most live since the last reset, kept by the `skylane` binary's global allocator (a thin
//! wrapper around `std::alloc::System` in `src/main.rs`, the only unsafe part) calling
//! [`HeapMeter::on_alloc`] and [`HeapMeter::on_dealloc`]. Safe code only: the library denies
//! unsafe. Relaxed atomics: the counts are figures, not synchronisation; with one thread
//! planning (the bench's case) the peak is exact; with several it counts all of them.
//!
//! Cost: two relaxed read-modify-writes and a load per allocation (a compare only when a new
//! peak is reached), a few nanoseconds on a malloc of tens; [`meter_cost_ns`] measures it and
//! the bench reports it. The daemon pays it too (it allocates nothing per control tick, see
//! `tests/alloc_free.rs`, so it pays it only when planning or loading).

use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// Live heap bytes and their peak since the last [`HeapMeter::reset_peak`].
#[derive(Debug)]
pub struct HeapMeter {
    current: AtomicUsize,
    peak: AtomicUsize,
}

/// The meter the `skylane` binary's allocator feeds; stays at zero in a program (a test
/// binary) without that allocator.
pub static HEAP: HeapMeter = HeapMeter::new();

impl HeapMeter {
    /// A meter at zero.
    pub const fn new() -> Self {
        HeapMeter {
            current: AtomicUsize::new(0),
            peak: AtomicUsize::new(0),
        }
    }

    /// `size` bytes were allocated.
    #[inline]
    pub fn on_alloc(&self, size: usize) {
        let now = self
            .current
            .fetch_add(size, Ordering::Relaxed)
            .wrapping_add(size);
        if now > self.peak.load(Ordering::Relaxed) {
            self.peak.fetch_max(now, Ordering::Relaxed);
        }
    }

    /// `size` bytes were freed.
    #[inline]
    pub fn on_dealloc(&self, size: usize) {
        self.current.fetch_sub(size, Ordering::Relaxed);
    }

    /// Live bytes now.
    pub fn current(&self) -> usize {
        self.current.load(Ordering::Relaxed)
    }

    /// Most live bytes since the last reset.
    pub fn peak(&self) -> usize {
        self.peak.load(Ordering::Relaxed)
    }

    /// Starts a new peak window at the live bytes now; returns them (the window's baseline).
    pub fn reset_peak(&self) -> usize {
        let now = self.current();
        self.peak.store(now, Ordering::Relaxed);
        now
    }

    /// True when an allocator feeds this meter (something was ever counted).
    pub fn is_fed(&self) -> bool {
        self.peak() > 0 || self.current() > 0
    }

    /// Bytes allocated at the peak of `f` above what was live before it, and `f`'s value.
    pub fn peak_during<T>(&self, f: impl FnOnce() -> T) -> (usize, T) {
        let base = self.reset_peak();
        let out = f();
        (self.peak().saturating_sub(base), out)
    }
}

impl Default for HeapMeter {
    fn default() -> Self {
        HeapMeter::new()
    }
}

/// What the meter adds to one allocation and its free, nanoseconds: `n` pairs of
/// [`HeapMeter::on_alloc`] and [`HeapMeter::on_dealloc`] on a meter of its own, timed.
pub fn meter_cost_ns(n: usize) -> f64 {
    let meter = HeapMeter::new();
    let started = Instant::now();
    for k in 0..n {
        let size = std::hint::black_box(64 + (k & 63));
        meter.on_alloc(size);
        meter.on_dealloc(size);
    }
    std::hint::black_box(meter.peak());
    started.elapsed().as_secs_f64() * 1e9 / n.max(1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_peak_window_counts_bytes_above_its_baseline() {
        let m = HeapMeter::new();
        assert!(!m.is_fed());
        m.on_alloc(1000);
        assert!(m.is_fed());
        let (peak, v) = m.peak_during(|| {
            m.on_alloc(300);
            m.on_alloc(200);
            m.on_dealloc(500);
            m.on_alloc(100);
            7
        });
        assert_eq!((peak, v), (500, 7));
        assert_eq!(m.current(), 1100);
        // A window in which nothing new is allocated peaks at its baseline.
        assert_eq!(m.peak_during(|| m.on_dealloc(100)).0, 0);
        assert!(meter_cost_ns(1000).is_finite());
    }
}
