//! The SITL's counters, printed at exit ([`crate::run::summary`]) and read by the demo. Part of
//! `core`: imports as the core does.

use crate::codec::DecodeStats;
use crate::pace::PaceStats;

/// Counters printed at exit.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct Counters {
    /// Frame-level decode results.
    pub decode: DecodeStats,
    /// Setpoints taken.
    pub setpoints: u64,
    /// Setpoints refused (frame, NaN, absurd, empty mask).
    pub setpoints_refused: u64,
    /// Messages for other system ids or components.
    pub other_targets: u64,
    /// Commands answered.
    pub commands: u64,
    /// Datagrams dropped by fault injection.
    pub fault_drops: u64,
    /// Collisions judged (with a building or the ground).
    pub collisions: u64,
    /// Geofence breaches judged: entries into an exclusion shape or out of the inclusion
    /// shapes, not steps spent there.
    pub fence_breaches: u64,
    /// Fixed-wing setpoints whose velocity asks for an airspeed (its horizontal part less the
    /// wind) outside the airframe's range by more than [`crate::fixed_wing::AIRSPEED_SLACK`].
    pub airspeed_beyond: u64,
    /// The true track's closest approach to a raw building, millimetres (`None`: never within
    /// 50 m); [`Counters::closest_approach_m`].
    pub closest_approach_mm: Option<u64>,
    /// How the wall-clock pacing went (filled in by the I/O shell, `run`).
    pub pace: PaceStats,
}
