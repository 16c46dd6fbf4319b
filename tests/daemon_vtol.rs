//! Issue 25, item 8, end to end: the daemon and the SITL's PX4 VTOL over real UDP on
//! 127.0.0.1. In forward flight (`vtol_state` FW) the VTOL's fixed-wing controller would ignore
//! a multicopter's acceleration setpoints: the daemon sends none and engages nothing; in MC it
//! streams and engages as for any PX4 multicopter.
// clippy.toml lets #[test] fns unwrap but not their helpers (rust-clippy#11119).
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "test code")]

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::sync::atomic::Ordering;
use std::time::Duration;

use mavlink::dialects::common::MavVtolState;
use skylane::config::RawConfig;
use skylane::daemon::Daemon;
use skylane::geometry::Vec3;
use skylane::world::World;
use tokio_util::sync::CancellationToken;

/// Flies `wall_s` wall seconds (at 8x) with the SITL's VTOL held in `state`: the daemon's
/// setpoints, the SITL's setpoints taken and refused, and whether the daemon engaged.
fn fly(state: MavVtolState, wall_s: u64) -> (u64, u64, u64) {
    let world = World::from_yaml("buffer: 5\n", "vtol").unwrap();
    let mut cfg = RawConfig::default();
    cfg.mavlink.links = vec!["udpin:127.0.0.1:0".to_string()];
    cfg.mission.goal = Some([200.0, 0.0, 30.0]);
    cfg.mission.auto_engage = true;
    cfg.control.time_scale = 8.0;
    let cfg = cfg.validate().unwrap();
    let profile = cfg.profile();
    let rt = skylane::daemon::runtime().unwrap();
    rt.block_on(async move {
        let cancel = CancellationToken::new();
        let daemon = Daemon::start(cfg, world.clone(), cancel.clone(), false)
            .await
            .unwrap();
        let port = daemon.shared.links[0].local_addr().unwrap().port();
        let sitl = skylane_sitl::SitlConfig {
            world: Some(world),
            time_scale: 8.0,
            vtol: Some(state),
            ..skylane_sitl::SitlConfig::new(
                vec![format!("udpout:127.0.0.1:{port}")],
                vec![Vec3::new(0.0, 0.0, 30.0)],
                profile,
            )
        };
        let sitl = skylane_sitl::Sitl::open(sitl).unwrap();
        let stop = Arc::new(AtomicBool::new(false));
        let s = stop.clone();
        let handle = std::thread::spawn(move || sitl.run(s));
        tokio::time::sleep(Duration::from_secs(wall_s)).await;
        stop.store(true, Ordering::Relaxed);
        let sitl = handle.join().unwrap().unwrap();
        cancel.cancel();
        let daemon = daemon.join().await;
        (daemon.setpoints, sitl.setpoints, sitl.setpoints_refused)
    })
}

#[test]
fn a_px4_vtol_in_forward_flight_is_sent_no_setpoint_and_in_mc_is_flown() {
    let (sent, taken, refused) = fly(MavVtolState::MAV_VTOL_STATE_FW, 3);
    assert_eq!((sent, taken, refused), (0, 0, 0), "FW: nothing streamed");
    let (sent, taken, refused) = fly(MavVtolState::MAV_VTOL_STATE_MC, 3);
    assert!(
        sent > 100 && taken > 100 && refused == 0,
        "MC: {sent} {taken} {refused}"
    );
}
