//! The flown world's buildings indexed once for the goals' inside-a-building check (issue 27):
//! shared by every link's receive task, built again only when a new world is published, and
//! built ahead ([`keep`], on a blocking thread) so that a goal does not wait for it on a
//! runtime worker.
//!
//! May import: `planner` and the model crate.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use tokio::sync::watch;
use tokio_util::sync::CancellationToken;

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

/// Keeps `index` built for the newest `world`, on a blocking thread (tens of ms at 32,000
/// buildings), until cancelled. A goal that comes before it is done builds it itself.
pub async fn keep(
    index: Arc<GoalIndex>,
    mut world: watch::Receiver<Arc<World>>,
    cancel: CancellationToken,
) {
    loop {
        let w = world.borrow_and_update().clone();
        let i = index.clone();
        // A panic in the build is the goal's to meet again (it builds on demand).
        let _ = tokio::task::spawn_blocking(move || i.planner(&w)).await;
        tokio::select! {
            _ = cancel.cancelled() => break,
            r = world.changed() => if r.is_err() { break },
        }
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

    #[tokio::test]
    async fn a_published_world_is_indexed_ahead_of_any_goal() {
        let w = Arc::new(World::from_boxes(0.0, []));
        let (tx, rx) = watch::channel(w.clone());
        let (index, cancel) = (Arc::new(GoalIndex::default()), CancellationToken::new());
        let task = tokio::spawn(keep(index.clone(), rx, cancel.clone()));
        let built = |n| {
            let index = index.clone();
            async move {
                while index.builds() < n {
                    tokio::time::sleep(std::time::Duration::from_millis(1)).await;
                }
            }
        };
        tokio::time::timeout(std::time::Duration::from_secs(5), built(1))
            .await
            .unwrap();
        let next = Arc::new(World::from_boxes(1.0, []));
        tx.send_replace(next.clone());
        tokio::time::timeout(std::time::Duration::from_secs(5), built(2))
            .await
            .unwrap();
        // The goal finds it built: no third build.
        index.planner(&next);
        assert_eq!(index.builds(), 2);
        cancel.cancel();
        task.await.unwrap();
    }
}
