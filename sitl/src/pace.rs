//! How the SITL keeps simulated time against the wall clock: `time_scale` simulated seconds a
//! wall second while the process gets the CPU, never a burst to catch up after it did not
//! (a starved SITL slips: the world waits, as a simulator's real-time factor drops), and, in
//! lockstep, never far ahead of a companion whose setpoints stream (a starved companion is
//! waited for, a bounded time per gap, as PX4's lockstep simulation waits for the autopilot).
//!
//! May import: `link` (the inbound datagrams it waits for), `vehicle`. Never `core` or `run`.

use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

use crate::link::Inbound;
use crate::vehicle::{Mode, SimVehicle};

/// The most simulated time the SITL runs behind the wall schedule before it slips instead of
/// catching up (at x50, 2 ms of wall time).
pub const MAX_BEHIND_S: f64 = 0.1;
/// Lockstep: how far, simulated seconds, a vehicle runs past its last setpoint before the SITL
/// waits for the next (three 50 Hz samples).
pub const LOCKSTEP_AHEAD_S: f64 = 0.06;
/// Lockstep: a vehicle whose last setpoint is older than this (simulated seconds) is not
/// streaming, and not waited for: the autopilot's failsafes run as they would.
pub const LOCKSTEP_STREAMING_S: f64 = 0.5;
/// Lockstep: the most wall time spent waiting for one late setpoint.
pub const LOCKSTEP_WAIT: Duration = Duration::from_millis(250);

/// What the pacing did, for the run's counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PaceStats {
    /// Times the SITL fell more than [`MAX_BEHIND_S`] behind the wall schedule and slipped.
    pub slips: u64,
    /// Lockstep waits for a late setpoint.
    pub lockstep_waits: u64,
    /// Wall microseconds spent in lockstep waits.
    pub lockstep_wait_us: u64,
}

/// The wall schedule of simulated time.
#[derive(Debug)]
pub struct Pace {
    scale: f64,
    lockstep: bool,
    /// Wall instant at which simulated time `origin_t` is due.
    origin: Instant,
    origin_t: f64,
    /// The late setpoint waited for last, and the wall time already spent on it.
    waited_for: f64,
    spent: Duration,
    stats: PaceStats,
}

impl Pace {
    /// A schedule starting now at simulated time 0 (`scale` validated, in 1..=50).
    pub fn new(scale: f64, lockstep: bool) -> Self {
        Pace {
            scale,
            lockstep,
            origin: Instant::now(),
            origin_t: 0.0,
            waited_for: f64::NAN,
            spent: Duration::ZERO,
            stats: PaceStats::default(),
        }
    }

    /// What the pacing did so far.
    pub fn stats(&self) -> PaceStats {
        self.stats
    }

    /// Sleeps until simulated time `t` is due; if the wall clock is past it by more than
    /// [`MAX_BEHIND_S`] (the process did not get the CPU), the schedule slips to now instead.
    pub fn wait_until(&mut self, t: f64) {
        if let Some(wait) = self.wait_at(t, Instant::now()) {
            std::thread::sleep(wait);
        }
    }

    /// How long to sleep at wall instant `now` before simulated time `t` is due (`None`: due
    /// already; a schedule too far behind slips to `now` first).
    fn wait_at(&mut self, t: f64, now: Instant) -> Option<Duration> {
        let due =
            self.origin + Duration::from_secs_f64(((t - self.origin_t) / self.scale).max(0.0));
        match due.checked_duration_since(now) {
            Some(wait) => Some(wait),
            None if (now - due).as_secs_f64() * self.scale > MAX_BEHIND_S => {
                self.stats.slips += 1;
                self.slip_to(t, now);
                None
            }
            None => None,
        }
    }

    fn slip_to(&mut self, t: f64, now: Instant) {
        self.origin = now;
        self.origin_t = t;
    }

    /// Lockstep: the late setpoint at `t` (see [`late_setpoint`]) still to wait for, if any:
    /// `None` when not in lockstep, when every stream is on time or stopped, or when that
    /// setpoint's [`LOCKSTEP_WAIT`] is spent.
    pub fn awaits(&mut self, t: f64, vehicles: &[SimVehicle]) -> Option<Duration> {
        if !self.lockstep {
            return None;
        }
        let late = late_setpoint(vehicles, t)?;
        if late.to_bits() != self.waited_for.to_bits() {
            self.waited_for = late;
            self.spent = Duration::ZERO;
        }
        LOCKSTEP_WAIT
            .checked_sub(self.spent)
            .filter(|left| !left.is_zero())
    }

    /// Lockstep: waits up to `left` (from [`Pace::awaits`]) for a datagram and hands it and
    /// any that follow to `offer`; the schedule then restarts from now. One datagram is
    /// enough to step again: the step hands it to the core, a setpoint among them ends the
    /// gap, anything else waits again on the same budget.
    pub fn wait_for_companion(
        &mut self,
        t: f64,
        left: Duration,
        rx: &Receiver<Inbound>,
        offer: &mut impl FnMut(Inbound),
    ) {
        let began = Instant::now();
        match rx.recv_timeout(left) {
            Ok(pkt) => offer(pkt),
            Err(RecvTimeoutError::Timeout | RecvTimeoutError::Disconnected) => {}
        }
        while let Ok(pkt) = rx.try_recv() {
            offer(pkt);
        }
        let waited = began.elapsed();
        self.spent += waited;
        self.stats.lockstep_waits += 1;
        self.stats.lockstep_wait_us += u64::try_from(waited.as_micros()).unwrap_or(u64::MAX);
        self.slip_to(t, Instant::now());
    }
}

/// The oldest last setpoint at `t` of a vehicle flying offboard on a stream that is late by
/// more than [`LOCKSTEP_AHEAD_S`] but not yet older than [`LOCKSTEP_STREAMING_S`].
fn late_setpoint(vehicles: &[SimVehicle], t: f64) -> Option<f64> {
    vehicles
        .iter()
        .filter(|v| v.armed && !v.crashed && v.mode == Mode::Offboard)
        .map(|v| v.last_setpoint)
        .filter(|&s| (LOCKSTEP_AHEAD_S..LOCKSTEP_STREAMING_S).contains(&(t - s)))
        .reduce(f64::min)
}

#[cfg(test)]
mod tests {
    use skylane_model::geometry::Vec3;
    use skylane_model::vehicle::Profile;

    use super::*;

    fn flying(last_setpoint: f64) -> SimVehicle {
        let mut v = SimVehicle::new(1, Vec3::new(0.0, 0.0, 10.0), Profile::multicopter());
        v.armed = true;
        v.mode = Mode::Offboard;
        v.last_setpoint = last_setpoint;
        v
    }

    #[test]
    fn only_a_streaming_vehicle_whose_setpoint_is_late_is_waited_for() {
        assert_eq!(late_setpoint(&[flying(9.99)], 10.0), None, "on time");
        assert_eq!(late_setpoint(&[flying(9.9)], 10.0), Some(9.9));
        assert_eq!(
            late_setpoint(&[flying(9.0)], 10.0),
            None,
            "stopped streaming"
        );
        let mut held = flying(9.9);
        held.mode = Mode::Hold;
        assert_eq!(late_setpoint(&[held], 10.0), None, "not offboard");
        assert_eq!(
            late_setpoint(&[flying(9.8), flying(9.9), flying(9.99)], 10.0),
            Some(9.8)
        );
    }

    #[test]
    fn a_late_setpoint_is_waited_for_a_bounded_time_in_all() {
        let (_tx, rx) = std::sync::mpsc::channel();
        let mut pace = Pace::new(50.0, true);
        let v = [flying(9.9)];
        let began = Instant::now();
        while let Some(left) = pace.awaits(10.0, &v) {
            pace.wait_for_companion(10.0, left, &rx, &mut |_| {});
        }
        let s = pace.stats();
        assert!(s.lockstep_waits >= 1, "{s:?}");
        assert!(began.elapsed() >= LOCKSTEP_WAIT);
        assert_eq!(
            Pace::new(50.0, false).awaits(10.0, &v),
            None,
            "not in lockstep"
        );
    }

    #[test]
    fn a_datagram_ends_the_wait() {
        let (tx, rx) = std::sync::mpsc::channel();
        let pkt = Inbound {
            link: 0,
            from: "127.0.0.1:1".parse().unwrap(),
            bytes: vec![0xfd],
        };
        tx.send(pkt).unwrap();
        let mut pace = Pace::new(50.0, true);
        let mut got = 0;
        let left = pace.awaits(10.0, &[flying(9.9)]).unwrap();
        pace.wait_for_companion(10.0, left, &rx, &mut |_| got += 1);
        assert_eq!(got, 1);
        assert_eq!(pace.stats().lockstep_waits, 1);
    }

    #[test]
    fn a_starved_schedule_slips_instead_of_bursting() {
        let mut pace = Pace::new(50.0, false);
        let start = pace.origin;
        let ms = |n: u64| start + Duration::from_millis(n);
        // On schedule: the step at 0.05 s is due 1 ms of wall time in.
        assert_eq!(pace.wait_at(0.05, start), Some(Duration::from_millis(1)));
        // 1 ms late (0.05 s simulated): within the bound, stepped at once, no slip.
        assert_eq!(pace.wait_at(0.05, ms(2)), None);
        assert_eq!(pace.stats().slips, 0);
        // 20 ms of wall time starved: 1 s of simulated time behind, so it slips ...
        assert_eq!(pace.wait_at(0.1, ms(22)), None);
        assert_eq!(pace.stats().slips, 1);
        // ... and the next step is due one step after the slip, not at once (no burst).
        assert_eq!(pace.wait_at(0.15, ms(22)), Some(Duration::from_millis(1)));
        assert_eq!(pace.stats().slips, 1);
    }
}
