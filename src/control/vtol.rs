//! A PX4 VTOL flies as a multicopter or as a fixed-wing, and which one it is now decides which
//! setpoints it flies: `EXTENDED_SYS_STATE.vtol_state` says. In multicopter mode (and in the
//! back transition) PX4's multicopter position controller flies skylane's acceleration
//! setpoints; in forward flight (and in the front transition) `FixedwingPositionControl`
//! flies an offboard setpoint only with a position in it, and ignores an acceleration-only
//! one without a word. So skylane flies a VTOL only in the state its profile plans for (a
//! multicopter profile in MC, a fixed-wing profile in FW with the fixed-wing setpoints), and
//! in any other state, or while the state is not known, sends nothing and says why
//! ([`Withheld`]): the autopilot's own offboard failsafe flies meanwhile.
//!
//! Sources (read in the firmware, see ARCHITECTURE.md "PX4 VTOL"): PX4
//! `src/modules/mavlink/streams/EXTENDED_SYS_STATE.hpp` (`MavlinkStreamExtendedSysState::send`),
//! `src/modules/vtol_att_control/vtol_att_control_main.cpp`,
//! `src/modules/fw_pos_control/FixedwingPositionControl.cpp` (`Run`, `set_control_mode_current`),
//! `src/modules/commander/ModeUtil/control_mode.cpp`.

use mavlink::dialects::ardupilotmega::MavVtolState;

/// A `vtol_state` older than this (seconds) is not known any more. PX4's default rate of
/// EXTENDED_SYS_STATE depends on the MAVLink instance's mode (1 Hz in NORMAL, 5 Hz in
/// ONBOARD, 0.1 Hz in MINIMAL, none in CUSTOM or MAGIC: `Mavlink::configure_streams_to_default`
/// in `mavlink_main.cpp`), so skylane asks a VTOL for it at
/// [`super::streams::VTOL_STATE_RATE_HZ`] ([`super::streams`]).
pub const VTOL_STATE_MAX_AGE_S: f64 = 3.0;

/// Where a VTOL stands, from `EXTENDED_SYS_STATE.vtol_state`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VtolState {
    /// Hovering on its rotors (`MAV_VTOL_STATE_MC`).
    Multicopter,
    /// In the front transition (`MAV_VTOL_STATE_TRANSITION_TO_FW`).
    ToFixedWing,
    /// In forward flight on its wing (`MAV_VTOL_STATE_FW`).
    FixedWing,
    /// In the back transition (`MAV_VTOL_STATE_TRANSITION_TO_MC`).
    ToMulticopter,
}

impl VtolState {
    /// The state `vtol_state` names; `None` for `MAV_VTOL_STATE_UNDEFINED` (PX4 sends it for
    /// a vehicle that is not a VTOL).
    pub fn from_mav(s: MavVtolState) -> Option<Self> {
        match s {
            MavVtolState::MAV_VTOL_STATE_UNDEFINED => None,
            MavVtolState::MAV_VTOL_STATE_MC => Some(VtolState::Multicopter),
            MavVtolState::MAV_VTOL_STATE_TRANSITION_TO_FW => Some(VtolState::ToFixedWing),
            MavVtolState::MAV_VTOL_STATE_FW => Some(VtolState::FixedWing),
            MavVtolState::MAV_VTOL_STATE_TRANSITION_TO_MC => Some(VtolState::ToMulticopter),
        }
    }

    /// True in forward flight or on the way to it: the fixed-wing position controller flies.
    pub fn forward(self) -> bool {
        matches!(self, VtolState::FixedWing | VtolState::ToFixedWing)
    }

    /// The name MAVLink gives it, short: `MC`, `FW`, `TRANSITION_TO_FW`, `TRANSITION_TO_MC`.
    pub fn name(self) -> &'static str {
        match self {
            VtolState::Multicopter => "MC",
            VtolState::ToFixedWing => "TRANSITION_TO_FW",
            VtolState::FixedWing => "FW",
            VtolState::ToMulticopter => "TRANSITION_TO_MC",
        }
    }
}

/// Why no setpoint goes to a VTOL skylane would otherwise fly.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Withheld {
    /// No fresh `vtol_state` (never heard, `UNDEFINED`, or older than
    /// [`VTOL_STATE_MAX_AGE_S`]).
    Unknown,
    /// In this state, which the profile's setpoints are not flown in (`true`: the profile is a
    /// fixed-wing).
    State(VtolState, bool),
}

impl std::fmt::Display for Withheld {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Withheld::Unknown => write!(
                f,
                "the PX4 VTOL's vtol_state (EXTENDED_SYS_STATE) is not known: skylane cannot \
                 tell whether its multicopter or its fixed-wing controller flies; no setpoint \
                 and no engage until it is"
            ),
            Withheld::State(s, false) => write!(
                f,
                "the PX4 VTOL is in vtol_state {}: its fixed-wing position controller flies no \
                 acceleration-only setpoint and the plan is a multicopter's; no setpoint and no \
                 engage until it is back in MC (the autopilot's offboard failsafe flies \
                 meanwhile)",
                s.name()
            ),
            Withheld::State(s, true) => write!(
                f,
                "the PX4 VTOL is in vtol_state {} and the profile is a fixed-wing: skylane flies \
                 it only in forward flight; no setpoint and no engage until it is in FW",
                s.name()
            ),
        }
    }
}

impl Withheld {
    /// The short form for a ground station's STATUSTEXT (at most 50 characters).
    pub fn text(&self) -> &'static str {
        match self {
            Withheld::Unknown => "skylane: VTOL state unknown, no setpoints",
            Withheld::State(_, false) => "skylane: VTOL not in MC, no setpoints",
            Withheld::State(_, true) => "skylane: VTOL not in FW, no setpoints",
        }
    }
}

/// What changed in withholding a VTOL's setpoints this tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WithheldChange {
    /// Nothing.
    #[default]
    None,
    /// Setpoints stopped (or the reason changed): why.
    Started(Withheld),
    /// Setpoints flow again.
    Ended,
}

/// Whether a VTOL in `state` is flown under a profile (`fixed_wing`: a fixed-wing one), or why
/// not: a multicopter profile in MC or the back transition, a fixed-wing profile in FW or the
/// front transition.
pub fn withheld(state: Option<VtolState>, fixed_wing: bool) -> Option<Withheld> {
    match state {
        None => Some(Withheld::Unknown),
        Some(s) if s.forward() == fixed_wing => None,
        Some(s) => Some(Withheld::State(s, fixed_wing)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_vtol_is_flown_only_in_the_state_its_profile_plans_for() {
        use VtolState::*;
        for s in [Multicopter, ToMulticopter] {
            assert_eq!(withheld(Some(s), false), None);
            assert_eq!(withheld(Some(s), true), Some(Withheld::State(s, true)));
        }
        for s in [FixedWing, ToFixedWing] {
            assert_eq!(withheld(Some(s), true), None);
            assert_eq!(withheld(Some(s), false), Some(Withheld::State(s, false)));
        }
        assert_eq!(withheld(None, false), Some(Withheld::Unknown));
        assert_eq!(withheld(None, true), Some(Withheld::Unknown));
        let why = Withheld::State(FixedWing, false).to_string();
        assert!(why.contains("vtol_state FW") && why.contains("acceleration-only"));
        for w in [Withheld::Unknown, Withheld::State(FixedWing, false)] {
            assert!(w.text().len() <= 50, "{}", w.text());
        }
    }

    #[test]
    fn vtol_state_is_read_from_every_mavlink_value() {
        assert_eq!(
            VtolState::from_mav(MavVtolState::MAV_VTOL_STATE_FW),
            Some(VtolState::FixedWing)
        );
        assert_eq!(
            VtolState::from_mav(MavVtolState::MAV_VTOL_STATE_TRANSITION_TO_FW).map(|s| s.forward()),
            Some(true)
        );
        assert_eq!(
            VtolState::from_mav(MavVtolState::MAV_VTOL_STATE_TRANSITION_TO_MC).map(|s| s.forward()),
            Some(false)
        );
        assert_eq!(
            VtolState::from_mav(MavVtolState::MAV_VTOL_STATE_UNDEFINED),
            None
        );
    }
}
