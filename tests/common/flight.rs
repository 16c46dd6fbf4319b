//! Flying the SITL with the daemon in one test process: the SITL on its own thread until the
//! daemon reports the goal reached.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use skylane::daemon::Daemon;

/// Runs the opened SITL on its own thread until the daemon reports the goal reached (at most
/// 60 s of wall time); stops it and returns whether the goal was reached, with the SITL's
/// counters.
pub async fn fly_until_goal(
    daemon: &Daemon,
    sitl: skylane_sitl::Sitl,
) -> (bool, skylane_sitl::core::Counters) {
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    let handle = std::thread::spawn(move || sitl.run(s));
    let mut reached = false;
    for _ in 0..600 {
        tokio::time::sleep(Duration::from_millis(100)).await;
        if daemon.shared.goal_reached.load(Ordering::Relaxed) {
            reached = true;
            break;
        }
    }
    stop.store(true, Ordering::Relaxed);
    let counters = handle
        .join()
        .expect("the SITL thread ends")
        .expect("the SITL runs");
    (reached, counters)
}
