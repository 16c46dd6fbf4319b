//! The reconnect policy of every link that heals (`tcpout` connecting, `serial` reopening):
//! wait 100 ms before the first retry, double the wait after each failure up to 5 s, and start
//! again from 100 ms once a connection was up. A plain value with no clock: the daemon sleeps
//! on tokio's timer, the SITL in ticks that notice a stopped link.
//!
//! Imports only `std`.

use std::time::Duration;

/// How long one connection attempt may take (a peer that drops SYNs would otherwise hold it
/// for the kernel's two minutes).
pub const CONNECT_TIMEOUT: Duration = Duration::from_secs(5);

/// The wait before the next attempt to (re)connect.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Backoff {
    wait: Duration,
}

impl Backoff {
    /// The first wait, and the wait after a connection that was up.
    pub const MIN: Duration = Duration::from_millis(100);
    /// The longest wait between two attempts.
    pub const MAX: Duration = Duration::from_secs(5);

    /// A policy at its first wait, [`Backoff::MIN`].
    pub fn new() -> Backoff {
        Backoff { wait: Self::MIN }
    }

    /// How long to wait before the next attempt.
    pub fn wait(&self) -> Duration {
        self.wait
    }

    /// An attempt failed: the next wait doubles, up to [`Backoff::MAX`].
    pub fn failed(&mut self) {
        self.wait = (self.wait * 2).min(Self::MAX);
    }

    /// A connection was up (and has ended): the next wait is [`Backoff::MIN`] again.
    pub fn reset(&mut self) {
        self.wait = Self::MIN;
    }
}

impl Default for Backoff {
    fn default() -> Backoff {
        Backoff::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_backoff_doubles_from_100_ms_up_to_5_s_and_resets() {
        let mut b = Backoff::new();
        let mut seen = vec![b.wait()];
        for _ in 0..10 {
            b.failed();
            seen.push(b.wait());
        }
        assert_eq!(seen[0], Duration::from_millis(100));
        assert_eq!(seen[1], Duration::from_millis(200));
        assert_eq!(seen[5], Duration::from_millis(3200));
        assert!(seen[6..].iter().all(|&w| w == Backoff::MAX), "{seen:?}");
        b.reset();
        assert_eq!(b.wait(), Backoff::MIN);
    }
}
