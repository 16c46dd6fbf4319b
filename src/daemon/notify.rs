//! systemd's notify protocol (`Type=notify`): READY=1 once the autopilot is heard, WATCHDOG=1
//! from the control loop only while it is healthy (at half the `WatchdogSec=` interval), and
//! STOPPING=1 on shutdown. Without NOTIFY_SOCKET every call is a no-op. Time comes from the
//! caller (the daemon's clock), so the kick schedule ([`Kicks`]) is tested without waiting.

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

/// When the next WATCHDOG=1 is due: at half the watchdog interval after the last one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Kicks {
    interval: Duration,
    last: Option<Duration>,
}

impl Kicks {
    /// A schedule for systemd's `WatchdogSec=` of `interval`.
    pub fn new(interval: Duration) -> Self {
        Kicks {
            interval,
            last: None,
        }
    }

    /// True (and remembered) if a kick is due at `now` (wall time on the daemon's clock).
    pub fn due(&mut self, now: Duration) -> bool {
        let due = self
            .last
            .is_none_or(|t| now.saturating_sub(t) >= self.interval / 2);
        if due {
            self.last = Some(now);
        }
        due
    }
}

use sd_notify::NotifyState;

/// The notifier.
#[derive(Debug)]
pub struct Notifier {
    enabled: bool,
    kicks: Option<Mutex<Kicks>>,
    kicked: AtomicU64,
    ready: AtomicBool,
}

impl Notifier {
    /// Reads NOTIFY_SOCKET and WATCHDOG_USEC from the environment.
    pub fn from_env() -> Self {
        let enabled = std::env::var_os("NOTIFY_SOCKET").is_some();
        // As sd_watchdog_enabled(3): WATCHDOG_USEC, for us unless WATCHDOG_PID names another.
        let usec = std::env::var("WATCHDOG_USEC")
            .ok()
            .and_then(|s| s.parse::<u64>().ok())
            .filter(|&u| u > 0);
        let for_us = std::env::var("WATCHDOG_PID")
            .ok()
            .and_then(|s| s.parse::<u32>().ok())
            .is_none_or(|p| p == std::process::id());
        let watchdog = usec
            .filter(|_| enabled && for_us)
            .map(Duration::from_micros);
        Notifier {
            enabled,
            kicks: watchdog.map(|w| Mutex::new(Kicks::new(w))),
            kicked: AtomicU64::new(0),
            ready: AtomicBool::new(false),
        }
    }

    fn send(&self, state: NotifyState) {
        if self.enabled {
            if let Err(e) = sd_notify::notify(false, &[state]) {
                tracing::warn!("systemd notify: {e}");
            }
        }
    }

    /// READY=1, the first time only.
    pub fn ready(&self) {
        if !self.ready.swap(true, Ordering::Relaxed) {
            self.send(NotifyState::Ready);
        }
    }

    /// WATCHDOG=1 if half the watchdog interval has passed since the last one; `now` is the
    /// wall time on the daemon's clock. Called only while healthy.
    pub fn watchdog(&self, now: Duration) {
        let Some(Ok(mut kicks)) = self.kicks.as_ref().map(|k| k.lock()) else {
            return;
        };
        if kicks.due(now) {
            self.kicked.fetch_add(1, Ordering::Relaxed);
            self.send(NotifyState::Watchdog);
        }
    }

    /// WATCHDOG=1 kicks so far.
    pub fn kicks(&self) -> u64 {
        self.kicked.load(Ordering::Relaxed)
    }

    /// A notifier that keeps the watchdog schedule of `interval` but sends nothing (tests).
    pub fn silent_with_watchdog(interval: Duration) -> Self {
        Notifier {
            enabled: false,
            kicks: Some(Mutex::new(Kicks::new(interval))),
            kicked: AtomicU64::new(0),
            ready: AtomicBool::new(false),
        }
    }

    /// STOPPING=1.
    pub fn stopping(&self) {
        self.send(NotifyState::Stopping);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kicks_come_at_half_the_watchdog_interval() {
        let mut k = Kicks::new(Duration::from_secs(2));
        let ms = Duration::from_millis;
        assert!(k.due(ms(100)), "the first is due at once");
        assert!(!k.due(ms(1099)));
        assert!(k.due(ms(1100)));
        assert!(!k.due(ms(2000)));
        assert!(k.due(ms(5000)), "after a gap, at once");
    }
}
