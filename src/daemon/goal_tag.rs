//! Which goal was reached: every goal handed to the goal watch gets a number (its
//! generation), and the control loop's "goal reached" counts only for the goal its tick began
//! on. One shared flag said nothing about which goal: a tick begun on the old goal set it
//! again after the mission handed out the next one, and the next step counted as reached
//! (MISSION_ITEM_REACHED for an item never flown, an RTL/LAND at the previous waypoint).
//! Two atomics, no allocation (the fast loop reads them every tick).
//!
//! May import: nothing of the daemon.

use std::sync::atomic::{AtomicU64, Ordering};

/// The goal's generation and the generation last reached.
#[derive(Debug, Default)]
pub struct GoalTag {
    /// Bumped after each new goal is in the watch.
    generation: AtomicU64,
    /// The generation the control loop last reached (0 at start: none handed out yet).
    reached: AtomicU64,
}

impl GoalTag {
    /// Call after a new goal was put into the goal watch: its generation.
    pub fn handed(&self) -> u64 {
        self.generation.fetch_add(1, Ordering::AcqRel) + 1
    }

    /// Call before the control loop reads the goal watch: the generation its tick flies
    /// (a goal sent meanwhile is newer, so never mistaken for this one).
    pub fn began(&self) -> u64 {
        self.generation.load(Ordering::Acquire)
    }

    /// The control loop's tick begun at `began` reached its goal; true if that goal is still
    /// the current one (the reach counts).
    pub fn reached_at(&self, began: u64) -> bool {
        if self.generation.load(Ordering::Acquire) != began {
            return false;
        }
        self.reached.fetch_max(began, Ordering::AcqRel);
        true
    }

    /// True if the goal of generation `generation` was reached.
    pub fn is_reached(&self, generation: u64) -> bool {
        generation != 0 && self.reached.load(Ordering::Acquire) == generation
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tick_begun_on_the_old_goal_does_not_reach_the_next_one() {
        let tag = GoalTag::default();
        let first = tag.handed();
        // The control loop begins a tick on the first goal...
        let began = tag.began();
        // ...the mission hands out the next goal meanwhile...
        let next = tag.handed();
        // ...and the tick, done, reports the old goal reached: it does not count.
        assert!(!tag.reached_at(began));
        assert!(!tag.is_reached(next));
        assert!(!tag.is_reached(first));
        // A tick begun on the next goal does.
        let began = tag.began();
        assert!(tag.reached_at(began));
        assert!(tag.is_reached(next));
        assert!(!tag.is_reached(first));
    }
}
