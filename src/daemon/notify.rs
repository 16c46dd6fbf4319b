//! systemd's notify protocol (`Type=notify`): READY=1 once the autopilot is heard, WATCHDOG=1
//! from the control loop only while it is healthy (at half the `WatchdogSec=` interval), and
//! STOPPING=1 on shutdown. Without NOTIFY_SOCKET every call is a no-op.

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use sd_notify::NotifyState;

/// The notifier.
#[derive(Debug)]
pub struct Notifier {
    enabled: bool,
    watchdog: Option<Duration>,
    last_kick: Mutex<Option<Instant>>,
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
            watchdog,
            last_kick: Mutex::new(None),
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

    /// WATCHDOG=1 if half the watchdog interval has passed since the last one.
    pub fn watchdog(&self) {
        let Some(interval) = self.watchdog else {
            return;
        };
        let Ok(mut last) = self.last_kick.lock() else {
            return;
        };
        if last.is_none_or(|t| t.elapsed() >= interval / 2) {
            *last = Some(Instant::now());
            self.send(NotifyState::Watchdog);
        }
    }

    /// STOPPING=1.
    pub fn stopping(&self) {
        self.send(NotifyState::Stopping);
    }
}
