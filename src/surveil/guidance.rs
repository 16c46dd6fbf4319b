//! What flies the fleet in the closed loop: a guidance law gives each UAV's controls from the
//! fleet's states and the scenario. The optimiser and the orbit baseline both implement it.

use skylane_model::fixed_wing::{FwControl, FwState};

use super::Scenario;

/// A fleet guidance law, called every [`Guidance::period`] seconds of simulated time.
pub trait Guidance {
    /// Seconds between calls; the controls are held in between.
    fn period(&self) -> f64;
    /// Controls for every UAV at time `t` (one per entry of `fleet`).
    fn controls(&mut self, t: f64, fleet: &[FwState], scenario: &Scenario) -> Vec<FwControl>;
    /// Controls at predicted states (a rollout of the plan into the future), without
    /// replanning and without taking a predicted sight for a real one; laws without a plan or
    /// a latch answer as [`Guidance::controls`] does.
    fn predict(&mut self, t: f64, fleet: &[FwState], scenario: &Scenario) -> Vec<FwControl> {
        self.controls(t, fleet, scenario)
    }
    /// Whether the last call planned (its time counts as a replan); laws that plan at every
    /// call keep the default.
    fn replanned(&self) -> bool {
        true
    }
    /// Which UAVs have had the target in view, for a law that latches it (the orbit law's
    /// chase); empty for others.
    fn acquired(&self) -> Vec<bool> {
        Vec::new()
    }
    /// Takes over `acquired` from the law this one replaces, built anew for the same target
    /// and fleet (a new wind, a new world): a settled orbit does not chase again.
    fn keep_acquired(&mut self, _acquired: &[bool]) {}
}
