//! The SITL's simulated clock: the fixed physics rate every rate and period in the SITL is
//! counted in. A leaf: it imports nothing of the crate, so the vehicle, the personalities
//! (`stack`) and the core can all count steps the same way.

/// Physics rate, Hz: step k is at k / `PHYSICS_HZ` simulated seconds.
pub const PHYSICS_HZ: u32 = 250;
