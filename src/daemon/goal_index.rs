//! The flown world's buildings indexed once for the goals' inside-a-building check (issue 27):
//! shared by every link's receive task, built again only when a new world is published.
//!
//! May import: `planner` and the model crate.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use crate::planner::{Planner, PlannerConfig};
use crate::world::World;

/// The flown world's buildings, buffered and indexed for the goals' inside-a-building check,
/// shared by every link's receive task: built once per world published (a new `Arc`), so a
/// goal costs one grid cell's boxes, not a copy and an index of the whole city per command.
/// The world's `Arc` is held, so a pointer match is the same world.
#[derive(Debug, Default)]
pub struct GoalIndex {
    held: Mutex<Option<(Arc<World>, Arc<Planner>)>>,
    builds: AtomicU64,
}

impl GoalIndex {
    /// The planner (its index) of `world`, built if it is not the one held.
    pub fn planner(&self, world: &Arc<World>) -> Arc<Planner> {
        // A poisoned lock only means a panic elsewhere while it was held: the slot is whole.
        let mut held = self.held.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((_, p)) = held.as_ref().filter(|(w, _)| Arc::ptr_eq(w, world)) {
            return p.clone();
        }
        // The old index goes first: two cities' indexes are never held at once.
        *held = None;
        self.builds.fetch_add(1, Ordering::Relaxed);
        let p = Arc::new(Planner::new((**world).clone(), PlannerConfig::default()));
        *held = Some((world.clone(), p.clone()));
        p
    }

    /// How many indexes were built.
    pub fn builds(&self) -> u64 {
        self.builds.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_same_world_is_indexed_once_a_new_one_again() {
        let w = Arc::new(World::from_boxes(0.0, []));
        let index = GoalIndex::default();
        let a = index.planner(&w);
        assert!(Arc::ptr_eq(&a, &index.planner(&w)));
        assert_eq!(index.builds(), 1);
        let other = Arc::new(World::from_boxes(0.0, []));
        assert!(!Arc::ptr_eq(&a, &index.planner(&other)));
        assert_eq!(index.builds(), 2);
    }
}
