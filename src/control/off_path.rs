//! The margin the planning buffer gives, watched while the vehicle makes headway: a multicopter
//! pushed more than [`FLY_ON_SHARE`] of the buffer from its path (a gust, lag through a corner)
//! has lost the margin the plan assumed, and that is said, with the air's push, once per
//! excursion: it is back once within [`BACK_SHARE`] of the buffer for [`STEADY_S`]. A vehicle
//! that has not yet been within the margin of its path (an ArduCopter climbing to it in its
//! own take-off) has not left it: judged from the first tick within it. The
//! vehicle flies on: stopping it on its path was measured (48 gusty flights, ARCHITECTURE.md)
//! to cost arrivals for no clear gain in clearance. Pure, no allocation.

use super::jump::{FLY_ON_SHARE, STEADY_S};
use crate::geometry::Vec3;

/// Back within this share of the buffer (for [`STEADY_S`]), the excursion is over.
pub const BACK_SHARE: f64 = 0.25;

/// What the watch found on a tick.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub enum OffPathChange {
    /// Nothing new.
    #[default]
    None,
    /// Beyond the margin from now: this far from the path.
    Beyond {
        /// Distance from the path, metres.
        off_m: f64,
        /// The most the buffer leaves, metres.
        margin_m: f64,
        /// The air's push as estimated (m/s², z up; `None`: not estimated; the watch leaves
        /// it to the core).
        push: Option<Vec3>,
    },
    /// Back near the path for [`STEADY_S`].
    Back,
}

/// Watches the vehicle's distance from its path.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct OffPathWatch {
    joined: bool,
    beyond: bool,
    back_since: Option<f64>,
}

impl OffPathWatch {
    /// Judges a tick at simulated `now` that found the vehicle `off_m` from its path, planned
    /// with a buffer of `buffer_m` (not above 0 or not finite: nothing judged).
    pub fn judge(&mut self, now: f64, off_m: f64, buffer_m: f64) -> OffPathChange {
        if !(buffer_m.is_finite() && buffer_m > 0.0 && off_m.is_finite()) {
            return OffPathChange::None;
        }
        let margin_m = FLY_ON_SHARE * buffer_m;
        if !self.joined {
            self.joined = off_m <= margin_m;
            return OffPathChange::None;
        }
        if !self.beyond {
            if off_m > margin_m {
                self.beyond = true;
                self.back_since = None;
                return OffPathChange::Beyond {
                    off_m,
                    margin_m,
                    push: None,
                };
            }
            return OffPathChange::None;
        }
        if off_m > BACK_SHARE * buffer_m {
            self.back_since = None;
            return OffPathChange::None;
        }
        let since = *self.back_since.get_or_insert(now);
        if now - since >= STEADY_S {
            self.beyond = false;
            self.back_since = None;
            return OffPathChange::Back;
        }
        OffPathChange::None
    }

    /// Forgets an excursion (the setpoints not flown): the next is judged afresh.
    pub fn reset(&mut self) {
        *self = OffPathWatch::default();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn beyond_half_the_buffer_is_said_once_until_back_within_a_quarter_for_five_seconds() {
        let mut w = OffPathWatch::default();
        assert_eq!(w.judge(0.0, 7.4, 15.0), OffPathChange::None);
        assert_eq!(
            w.judge(0.1, 7.6, 15.0),
            OffPathChange::Beyond {
                off_m: 7.6,
                margin_m: 7.5,
                push: None
            }
        );
        // Further out: not said again. Coming back, not within 3.75 m yet; then within, but
        // pushed out again at 5 s.
        assert_eq!(w.judge(0.5, 12.0, 15.0), OffPathChange::None);
        assert_eq!(w.judge(1.0, 5.0, 15.0), OffPathChange::None);
        assert_eq!(w.judge(2.0, 3.0, 15.0), OffPathChange::None);
        assert_eq!(w.judge(5.0, 4.0, 15.0), OffPathChange::None);
        assert_eq!(w.judge(6.0, 1.0, 15.0), OffPathChange::None);
        assert_eq!(w.judge(10.9, 1.0, 15.0), OffPathChange::None);
        assert_eq!(w.judge(11.0, 1.0, 15.0), OffPathChange::Back);
        // A new excursion is said again.
        assert!(matches!(
            w.judge(12.0, 8.0, 15.0),
            OffPathChange::Beyond { .. }
        ));
    }

    #[test]
    fn without_a_buffer_or_a_distance_nothing_is_judged() {
        let mut w = OffPathWatch::default();
        for (off, buffer) in [(50.0, 0.0), (50.0, f64::NAN), (f64::NAN, 15.0)] {
            assert_eq!(w.judge(0.0, off, buffer), OffPathChange::None);
        }
        let _ = w.judge(0.0, 1.0, 15.0);
        assert!(matches!(
            w.judge(0.1, 9.0, 15.0),
            OffPathChange::Beyond { .. }
        ));
        w.reset();
        assert_eq!(w.judge(1.0, 9.0, 15.0), OffPathChange::None, "not joined");
    }

    #[test]
    fn a_vehicle_climbing_to_its_path_has_not_left_it() {
        let mut w = OffPathWatch::default();
        // An ArduCopter's take-off: 10 m below the path's first point, then up to it.
        for (k, off) in [10.0, 9.0, 8.0].iter().enumerate() {
            assert_eq!(w.judge(k as f64, *off, 15.0), OffPathChange::None);
        }
        assert_eq!(w.judge(3.0, 2.0, 15.0), OffPathChange::None);
        assert!(matches!(
            w.judge(4.0, 8.0, 15.0),
            OffPathChange::Beyond { .. }
        ));
    }
}
