//! skylane's shared model, used by the daemon and by the SITL: 3-D geometry, the world file
//! (buildings and no-fly zones), the double-integrator vehicle and its profiles, the surveillance
//! fixed-wing with its camera, the comma-separated number parser of the command lines and PX4's
//! custom-mode encoding, the links' transport layer (`transport`: serial lines, the MAVLink
//! framing of byte streams, peer tables, reconnect backoff), the geodesy of local frames
//! (`geo`) and the simulated clock a SITL shares with a daemon in one process. A crate of its
//! own so that the simulator can depend on it and the `skylane` binary on the simulator.

pub mod files;
pub mod fixed_wing;
pub mod geo;
pub mod geometry;
pub mod parse;
pub mod plan_file;
pub mod px4;
pub mod show;
pub mod sim_clock;
pub mod transport;
pub mod vehicle;
pub mod world;

/// The frame cutter's old path, kept for callers that name it.
pub use transport::framing;

/// The one range of time scales (simulated seconds per wall second) of every command that has
/// one: `skylane demo --time-scale`, `control.time_scale` (and `skylane run`), and
/// `skylane-sitl --time-scale`. 1 is real time, as on a real aircraft; slower than real time
/// gains nothing; above 50 the daemon's 20 Hz loop would tick more often than every
/// millisecond, the SITL's 250 Hz physics 12,500 times a wall second, and PX4's one-second
/// offboard timeout would be 20 ms of wall time, which two cores no longer keep reliably.
pub const TIME_SCALES: std::ops::RangeInclusive<f64> = 1.0..=50.0;

/// A time scale outside [`TIME_SCALES`] (or not a number): `100 must be in 1..=50`.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("{} must be in {}..={}", show::num(*.value), TIME_SCALES.start(), TIME_SCALES.end())]
pub struct TimeScaleError {
    /// The refused scale.
    pub value: f64,
}

/// `Ok` for a time scale in [`TIME_SCALES`], else a [`TimeScaleError`].
pub fn check_time_scale(v: f64) -> Result<f64, TimeScaleError> {
    if v.is_finite() && TIME_SCALES.contains(&v) {
        Ok(v)
    } else {
        Err(TimeScaleError { value: v })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_time_scale_range_real_time_to_fifty() {
        assert_eq!(check_time_scale(1.0), Ok(1.0));
        assert_eq!(check_time_scale(50.0), Ok(50.0));
        for bad in [0.0, 0.5, 50.5, 1000.0, f64::NAN, f64::INFINITY, -8.0] {
            assert!(check_time_scale(bad).is_err(), "{bad}");
        }
        assert_eq!(
            check_time_scale(100.0).unwrap_err().to_string(),
            "100 must be in 1..=50"
        );
    }
}
