//! Engaging offboard control: arm, then switch to OFFBOARD, each retried with a doubling
//! backoff (1, 2, 4, 8, 8 ... s) until the heartbeat confirms armed and OFFBOARD. Pure: the
//! caller passes the time and the vehicle's last heartbeat.

use mavlink::dialects::common::MavCmd;
use skylane_model::px4::MAIN_OFFBOARD;
pub use skylane_model::px4::OFFBOARD as PX4_OFFBOARD;

/// The longest wait between two attempts, seconds.
pub const MAX_BACKOFF_S: f64 = 8.0;

/// A command to send to the autopilot: the command and its params 1-3.
pub type EngageCommand = (MavCmd, [f32; 3]);

/// The engage state machine.
#[derive(Debug, Default, Clone)]
pub struct Engage {
    next_try: f64,
    backoff: f64,
    reported: bool,
}

impl Engage {
    /// The command due at `now` for a vehicle with this heartbeat, if any.
    pub fn step(&mut self, now: f64, armed: bool, mode: u32) -> Option<EngageCommand> {
        if (armed && mode == PX4_OFFBOARD) || now < self.next_try {
            return None;
        }
        self.backoff = if self.backoff == 0.0 {
            1.0
        } else {
            (self.backoff * 2.0).min(MAX_BACKOFF_S)
        };
        self.next_try = now + self.backoff;
        Some(if !armed {
            (MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, [1.0, 0.0, 0.0])
        } else {
            (
                MavCmd::MAV_CMD_DO_SET_MODE,
                [1.0, f32::from(MAIN_OFFBOARD), 0.0],
            )
        })
    }

    /// True once, when the heartbeat first shows armed and OFFBOARD.
    pub fn confirmed(&mut self, armed: bool, mode: u32) -> bool {
        if armed && mode == PX4_OFFBOARD && !self.reported {
            self.reported = true;
            self.backoff = 0.0;
            return true;
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arms_first_then_offboard_with_a_doubling_backoff() {
        let mut e = Engage::default();
        let arm = MavCmd::MAV_CMD_COMPONENT_ARM_DISARM;
        let mode = MavCmd::MAV_CMD_DO_SET_MODE;
        assert_eq!(e.step(10.0, false, 0).map(|c| c.0), Some(arm));
        assert_eq!(e.step(10.9, false, 0), None);
        assert_eq!(e.step(11.0, false, 0).map(|c| c.0), Some(arm), "after 1 s");
        assert_eq!(e.step(12.9, false, 0), None);
        assert_eq!(
            e.step(13.0, true, 0),
            Some((mode, [1.0, 6.0, 0.0])),
            "after 2 s"
        );
        let mut t = 13.0;
        for wait in [4.0, 8.0, 8.0] {
            assert_eq!(e.step(t + wait - 0.01, true, 0), None);
            t += wait;
            assert!(e.step(t, true, 0).is_some(), "retry after {wait} s");
        }
        assert_eq!(
            e.step(t + 100.0, true, PX4_OFFBOARD),
            None,
            "engaged: nothing"
        );
        assert!(e.confirmed(true, PX4_OFFBOARD));
        assert!(!e.confirmed(true, PX4_OFFBOARD), "reported once");
    }
}
