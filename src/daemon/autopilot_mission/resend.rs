//! A command to the autopilot sent again until it shows it taken (LAND, set-current),
//! bounded; and LAND's params.

/// Seconds before a command not seen taken (LAND, set-current) is sent again.
pub const RESEND_S: f64 = 1.0;
/// Times a command is sent again before giving up (and saying so).
pub const RESENDS: u32 = 5;

/// A command sent until the autopilot shows it taken, bounded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Resend<T> {
    /// What was sent.
    pub what: T,
    /// When to send it again.
    pub at: f64,
    /// Sent again so many times.
    pub tries: u32,
}

impl<T: Copy> Resend<T> {
    /// `what` sent at `now`.
    pub fn new(what: T, now: f64) -> Self {
        Resend {
            what,
            at: now + RESEND_S,
            tries: 0,
        }
    }

    /// At `now`, not yet `taken`: `Ok(Some(what))` to send again, `Err(what)` when the
    /// retries are spent (say so), `Ok(None)` otherwise.
    pub fn due(&mut self, now: f64, taken: bool) -> Result<Option<T>, T> {
        if taken || now < self.at {
            return Ok(None);
        }
        if self.tries >= RESENDS {
            return Err(self.what);
        }
        self.tries += 1;
        self.at = now + RESEND_S;
        Ok(Some(self.what))
    }
}

/// MAV_CMD_NAV_LAND's params, PX4's and MAVSDK's convention (`ActionImpl::land_async`):
/// params 1-3 zero (no abort altitude, no precision land), yaw (param4) NaN = keep the
/// heading (0 would mean face north), latitude, longitude, altitude NaN = here.
pub const LAND_PARAMS: [f32; 7] = [0.0, 0.0, 0.0, f32::NAN, f32::NAN, f32::NAN, f32::NAN];
