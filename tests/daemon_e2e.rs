//! The daemon flies the real SITL over real UDP on 127.0.0.1: auto-engage, plan, MPC,
//! setpoints, goal reached, and the SITL (the independent judge) records no collision.
// clippy.toml lets #[test] fns unwrap but not their helpers (rust-clippy#11119).
#![allow(clippy::unwrap_used, clippy::expect_used, reason = "test code")]

#[path = "common/flight.rs"]
mod flight;

use flight::fly_until_goal;
use skylane::config::RawConfig;
use skylane::daemon::Daemon;
use skylane::geometry::Vec3;
use skylane::world::World;
use tokio_util::sync::CancellationToken;

#[test]
fn the_daemon_flies_the_sitl_to_the_goal_without_a_collision() {
    let world = World::from_yaml(
        "buffer: 10\nobstacles:\n  - [100, -40, 0, 140, 40, 120]\n  - [220, 20, 0, 260, 90, 60]\n",
        "e2e",
    )
    .unwrap();
    let record = std::env::temp_dir().join(format!("skylane-e2e-{}.csv", std::process::id()));
    let mut cfg = RawConfig::default();
    // The daemon binds a port the OS picks; the SITL is told the real one once it is bound, so
    // no other process can take the port in between.
    cfg.mavlink.links = vec!["udpin:127.0.0.1:0".to_string()];
    cfg.mission.goal = Some([350.0, 30.0, 30.0]);
    cfg.mission.auto_engage = true;
    cfg.control.time_scale = 8.0;
    let cfg = cfg.validate().unwrap();
    let profile = cfg.profile();
    let sitl_record = record.clone();
    let rt = skylane::daemon::runtime().unwrap();
    let reached = rt.block_on(async move {
        let cancel = CancellationToken::new();
        let daemon = Daemon::start(cfg, world.clone(), cancel.clone(), false)
            .await
            .unwrap();
        let port = daemon.shared.links[0].local_addr().unwrap().port();
        let sitl = skylane_sitl::SitlConfig {
            world: Some(world),
            time_scale: 8.0,
            record: Some(sitl_record),
            ..skylane_sitl::SitlConfig::new(
                vec![format!("udpout:127.0.0.1:{port}")],
                vec![Vec3::new(0.0, 0.0, 30.0)],
                profile,
            )
        };
        let sitl = skylane_sitl::Sitl::open(sitl).unwrap();
        let (reached, _) = fly_until_goal(&daemon, sitl).await;
        cancel.cancel();
        let counters = daemon.join().await;
        assert!(counters.setpoints > 100, "{counters:?}");
        assert_eq!(counters.solver_fallbacks, 0);
        reached
    });
    assert!(reached, "goal not reached");
    let csv = std::fs::read_to_string(&record).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert!(
        rows.iter().all(|r| r.ends_with(",0")),
        "the SITL recorded a crash"
    );
    assert!(
        rows.iter().any(|r| r.contains(",offboard,1,")),
        "never flew in offboard"
    );
    let last: Vec<f64> = rows
        .last()
        .unwrap()
        .split(',')
        .take(5)
        .map(|x| x.parse().unwrap())
        .collect();
    assert!(
        (Vec3::new(last[2], last[3], last[4]) - Vec3::new(350.0, 30.0, 30.0)).norm() < 2.0,
        "{last:?}"
    );
    std::fs::remove_file(&record).ok();
}

/// A PX4 whose MAVLink instance is in Normal mode sends LOCAL_POSITION_NED at 1 Hz: the daemon
/// asks for 50 Hz (SET_MESSAGE_INTERVAL) and engages only once the rate has arrived, then
/// flies to the goal. Judged from the daemon's own tlog (every frame in and out, timestamped).
#[test]
fn a_normal_mode_link_is_raised_to_50_hz_before_the_daemon_engages() {
    use mavlink::dialects::ardupilotmega::{MavCmd, MavMessage};
    let dir = tempfile::tempdir().unwrap();
    let tlog = dir.path().join("normal.tlog");
    let mut cfg = RawConfig::default();
    cfg.mavlink.links = vec!["udpin:127.0.0.1:0".to_string()];
    cfg.mission.goal = Some([120.0, 0.0, 30.0]);
    cfg.mission.auto_engage = true;
    cfg.control.time_scale = 8.0;
    cfg.log.tlog = Some(tlog.clone());
    let cfg = cfg.validate().unwrap();
    let profile = cfg.profile();
    let rt = skylane::daemon::runtime().unwrap();
    let reached = rt.block_on(async move {
        let cancel = CancellationToken::new();
        let world = World::from_boxes(0.0, []);
        let daemon = Daemon::start(cfg, world, cancel.clone(), false)
            .await
            .unwrap();
        let port = daemon.shared.links[0].local_addr().unwrap().port();
        let sitl = skylane_sitl::SitlConfig {
            time_scale: 8.0,
            link_mode: skylane_sitl::config::LinkMode::Normal,
            ..skylane_sitl::SitlConfig::new(
                vec![format!("udpout:127.0.0.1:{port}")],
                vec![Vec3::new(0.0, 0.0, 30.0)],
                profile,
            )
        };
        let sitl = skylane_sitl::Sitl::open(sitl).unwrap();
        let (reached, _) = fly_until_goal(&daemon, sitl).await;
        cancel.cancel();
        daemon.join().await;
        reached
    });
    assert!(reached, "goal not reached");
    let data = std::fs::read(&tlog).unwrap();
    let (records, _) = skylane::tlog::read(&data);
    let ours = |r: &&skylane::tlog::Record| r.header.system_id == 1 && r.header.component_id == 191;
    let command = |cmd: MavCmd| {
        records
            .iter()
            .filter(ours)
            .position(|r| matches!(&r.msg, Some(MavMessage::COMMAND_LONG(c)) if c.command == cmd))
    };
    let sent: Vec<&skylane::tlog::Record> = records.iter().filter(ours).collect();
    let asked = command(MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL).expect("no SET_MESSAGE_INTERVAL");
    let engage = command(MavCmd::MAV_CMD_DO_SET_MODE).expect("never engaged");
    assert!(asked < engage, "engaged before asking for the rate");
    // In the 0.1 s of wall time before the first engage command (x8: 0.8 s simulated) the
    // positions came at more than 10 Hz of simulated time (at 1 Hz: one at most).
    let t_engage = sent[engage].t_us;
    let positions = records
        .iter()
        .filter(|r| r.header.system_id == 1 && r.header.component_id == 1)
        .filter(|r| matches!(r.msg, Some(MavMessage::LOCAL_POSITION_NED(_))))
        .filter(|r| r.t_us < t_engage && r.t_us + 100_000 >= t_engage)
        .count();
    assert!(
        positions > 8,
        "{positions} positions in the 0.8 s before engaging"
    );
}
