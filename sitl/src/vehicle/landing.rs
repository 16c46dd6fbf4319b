//! How a stack's LAND comes down: the personality's numbers, the vehicle's mechanism.

/// How the stack's LAND descends and ends: the descent speed goes from `fast_mps` above
/// `fast_above_m` to `slow_mps` below `slow_below_m`, linearly between (PX4's `math::gradual` in
/// `FlightTaskAuto::_prepareLandSetpoints`; ArduCopter's `land_run_vertical_control`, its
/// `sqrt_controller` taken as its linear part), height above the ground (z = 0); landed for
/// `disarm_after_s`, it disarms ([`Event::LandDisarmed`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Landing {
    /// The final descent speed (PX4 `MPC_LAND_SPEED`, ArduCopter `LAND_SPEED`), m/s.
    pub slow_mps: f64,
    /// The descent speed high up (PX4 `MPC_Z_V_AUTO_DN`, ArduCopter `WPNAV_SPEED_DN`), m/s.
    pub fast_mps: f64,
    /// Below this height, the final speed (PX4 `MPC_LAND_ALT2`, ArduCopter `LAND_ALT_LOW`), m.
    pub slow_below_m: f64,
    /// Above this height, the fast speed (PX4 `MPC_LAND_ALT1`), m.
    pub fast_above_m: f64,
    /// Landed this long, it disarms (PX4 `COM_DISARM_LAND`, ArduCopter's land detector
    /// `LAND_DETECTOR_TRIGGER_SEC`), s.
    pub disarm_after_s: f64,
}

impl Default for Landing {
    /// PX4's defaults (`mc_pos_control_params.c`, `commander_params.c`).
    fn default() -> Self {
        Landing {
            slow_mps: 0.7,
            fast_mps: 1.5,
            slow_below_m: 5.0,
            fast_above_m: 10.0,
            disarm_after_s: 2.0,
        }
    }
}

impl Landing {
    /// The descent speed at `height` above the ground, m/s (positive down).
    pub fn descent(&self, height: f64) -> f64 {
        let (lo, hi) = (self.slow_below_m, self.fast_above_m.max(self.slow_below_m));
        if height <= lo || hi <= lo {
            self.slow_mps
        } else if height >= hi {
            self.fast_mps
        } else {
            self.slow_mps + (self.fast_mps - self.slow_mps) * (height - lo) / (hi - lo)
        }
    }
}
