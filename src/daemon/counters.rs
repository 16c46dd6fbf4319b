//! The daemon's counters: atomics the tasks bump, and the snapshot logs, the demo and the
//! benchmarks read.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use serde::Serialize;

/// Counters of a run (reported in logs, the demo summary and benchmarks).
#[derive(Debug, Default)]
pub struct Counters {
    /// Telemetry from systems other than the configured autopilot, dropped.
    pub foreign: AtomicU64,
    /// Frames that failed to decode, MAVLink 1 frames, and on stream links each loss of
    /// synchronisation (a run of garbage skipped, a frame cut short).
    pub bad_frames: AtomicU64,
    /// Position messages refused (NaN, absurd).
    pub bad_telemetry: AtomicU64,
    /// Outgoing messages dropped because the send queue was full.
    pub queue_full: AtomicU64,
    /// Frames that could not be sent: a socket error, or on a stream link no such connection
    /// (gone, not yet up) or its send queue full.
    pub send_errors: AtomicU64,
    /// Setpoints (and ArduPlane carrots) queued for sending.
    pub setpoints: AtomicU64,
    /// ArduPlane carrots not sent: no GLOBAL_POSITION_INT heard yet to place them.
    pub no_global: AtomicU64,
    /// Positions (LOCAL_POSITION_NED) taken from the autopilot or the fleet.
    pub positions: AtomicU64,
    /// Commands that failed the last check (not finite or beyond `a_max`) and were not sent.
    pub refused_commands: AtomicU64,
    /// Control ticks that took longer than the period.
    pub overruns: AtomicU64,
    /// Times telemetry went stale.
    pub stale: AtomicU64,
    /// Plans made.
    pub replans: AtomicU64,
    /// Plans that failed.
    pub plan_failures: AtomicU64,
    /// MPC solver fallbacks.
    pub solver_fallbacks: AtomicU64,
    /// Goals accepted / denied from the GCS.
    pub goals_accepted: AtomicU64,
    /// Goals denied.
    pub goals_denied: AtomicU64,
    /// The tlog writer's records written, dropped (queue full) and errors.
    pub tlog: Arc<crate::tlog::TlogStats>,
    /// Commands from a system not in `mavlink.gcs_systems`, DENIED.
    pub commands_refused: AtomicU64,
    /// Signing on: unsigned frames refused (commands always, telemetry by policy).
    pub unsigned_refused: AtomicU64,
    /// Signing on: frames with a wrong signature (not our key, or altered).
    pub bad_signatures: AtomicU64,
    /// Signing on: frames signed with our key but an old or repeated timestamp (replays).
    pub replayed: AtomicU64,
    /// Times the air left no headway and the vehicle held ([`crate::control::headway`]).
    pub no_headway: AtomicU64,
    /// Steps of the position estimate seen ([`crate::control::jump`]).
    pub position_jumps: AtomicU64,
    /// Holds that ended by themselves: headway back, or the estimate steady after a step.
    pub holds_ended: AtomicU64,
    /// Times the estimator's reported deviation went over what the buffer holds
    /// ([`crate::control::uncertain`]).
    pub uncertain: AtomicU64,
    /// Times a vehicle was pushed beyond the margin its buffer leaves
    /// ([`crate::control::off_path`]).
    pub off_path: AtomicU64,
}

/// A copy of the counters.
#[derive(Debug, Clone, Copy, Default, Serialize)]
#[expect(missing_docs, reason = "mirrors `Counters`, documented there")]
pub struct CounterSnapshot {
    pub foreign: u64,
    pub bad_frames: u64,
    pub bad_telemetry: u64,
    pub queue_full: u64,
    pub send_errors: u64,
    pub setpoints: u64,
    pub no_global: u64,
    pub positions: u64,
    pub refused_commands: u64,
    pub overruns: u64,
    pub stale: u64,
    pub replans: u64,
    pub plan_failures: u64,
    pub solver_fallbacks: u64,
    pub goals_accepted: u64,
    pub goals_denied: u64,
    pub tlog_written: u64,
    pub tlog_dropped: u64,
    pub tlog_errors: u64,
    pub commands_refused: u64,
    pub unsigned_refused: u64,
    pub bad_signatures: u64,
    pub replayed: u64,
    pub no_headway: u64,
    pub position_jumps: u64,
    pub holds_ended: u64,
    pub uncertain: u64,
    pub off_path: u64,
}

impl Counters {
    /// A snapshot.
    pub fn snapshot(&self) -> CounterSnapshot {
        let g = |a: &AtomicU64| a.load(Ordering::Relaxed);
        CounterSnapshot {
            foreign: g(&self.foreign),
            bad_frames: g(&self.bad_frames),
            bad_telemetry: g(&self.bad_telemetry),
            queue_full: g(&self.queue_full),
            send_errors: g(&self.send_errors),
            setpoints: g(&self.setpoints),
            no_global: g(&self.no_global),
            positions: g(&self.positions),
            refused_commands: g(&self.refused_commands),
            overruns: g(&self.overruns),
            stale: g(&self.stale),
            replans: g(&self.replans),
            plan_failures: g(&self.plan_failures),
            solver_fallbacks: g(&self.solver_fallbacks),
            goals_accepted: g(&self.goals_accepted),
            goals_denied: g(&self.goals_denied),
            tlog_written: g(&self.tlog.written),
            tlog_dropped: g(&self.tlog.dropped),
            tlog_errors: g(&self.tlog.errors),
            commands_refused: g(&self.commands_refused),
            unsigned_refused: g(&self.unsigned_refused),
            bad_signatures: g(&self.bad_signatures),
            replayed: g(&self.replayed),
            no_headway: g(&self.no_headway),
            position_jumps: g(&self.position_jumps),
            holds_ended: g(&self.holds_ended),
            uncertain: g(&self.uncertain),
            off_path: g(&self.off_path),
        }
    }
}
