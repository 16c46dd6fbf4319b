//! The surveillance airframe as the MPC sees it: one [`Profile`] from the fixed-wing's limits.
//! Pure (no I/O): the config reports it as the limits a surveil mission flies, and the daemon's
//! surveil control loop builds its MPCs from it.

use skylane_model::fixed_wing::{FwLimits, G};

use crate::vehicle::{Profile, ProfileKind};

/// The MPC's limits for the surveillance airframe: its speed band, and the largest
/// acceleration the split into along-track `u_a` and cross-track `g tan(bank)` allows
/// (each part is then limited on its own by the daemon's `airframe_limit`).
pub fn mpc_profile(lim: &FwLimits) -> Profile {
    Profile {
        kind: ProfileKind::FixedWing,
        v_min: lim.v_min,
        v_max: lim.v_max,
        a_max: lim.accel_max.hypot(G * lim.bank_max.tan()),
        cruise: 0.5 * (lim.v_min + lim.v_max),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_mpc_profile_is_valid_and_covers_the_airframe() {
        let lim = FwLimits::default();
        let p = mpc_profile(&lim);
        assert!(p.validate().is_ok(), "{p:?}");
        assert_eq!((p.v_min, p.v_max), (18.0, 27.0));
        assert!(p.a_max > G * lim.bank_max.tan());
    }
}
