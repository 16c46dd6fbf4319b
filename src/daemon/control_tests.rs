//! The goto control task in virtual time (tokio's paused clock, which is the daemon's clock):
//! setpoints and watchdog kicks stop exactly when telemetry goes stale and resume on the
//! first fresh sample.

use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Duration;

use mavlink::dialects::ardupilotmega::MavMessage;
use tokio::sync::{mpsc, watch};
use tokio_util::sync::CancellationToken;

use super::notify::Notifier;
use super::{Clock, Outgoing, Shared, Telemetry, control};
use crate::config::RawConfig;
use crate::geometry::Vec3;

fn shared() -> Arc<Shared> {
    shared_on(None)
}

/// As [`shared`], on a lockstep clock when `sim` is given.
fn shared_on(sim: Option<skylane_model::sim_clock::SimClock>) -> Arc<Shared> {
    let config = RawConfig::default().validate().unwrap();
    let scale = config.control.time_scale;
    let clock = match sim {
        Some(sim) => Clock::lockstep(scale, sim),
        None => Clock::start(scale),
    };
    let notify = Notifier::silent_with_watchdog(Duration::from_millis(200));
    let state = Shared::new(config, clock, notify);
    state.fence_settled.store(true, Ordering::Relaxed);
    Arc::new(state)
}

/// Simulated times (ms) of the setpoints queued so far.
fn setpoint_times(rx: &mut mpsc::Receiver<Outgoing>) -> Vec<u32> {
    let mut t = Vec::new();
    while let Ok(o) = rx.try_recv() {
        if let MavMessage::SET_POSITION_TARGET_LOCAL_NED(d) = o.msg {
            t.push(d.time_boot_ms);
        }
    }
    t
}

/// The goto control task on `shared`, with no plan or goal: its telemetry, its outgoing
/// queue, and what stops it (the plan and goal senders kept open).
struct Running {
    tel: watch::Sender<Telemetry>,
    out: mpsc::Receiver<Outgoing>,
    cancel: CancellationToken,
    task: tokio::task::JoinHandle<()>,
    _plan: watch::Sender<Option<Arc<crate::flight::FlightPlan>>>,
    _goal: watch::Sender<Option<Vec3>>,
}

/// No telemetry yet but a PX4 quadrotor's heartbeat: nothing is sent before one.
fn px4_quadrotor_heard() -> Telemetry {
    Telemetry {
        identity: Some(crate::control::Identity {
            autopilot: mavlink::dialects::ardupilotmega::MavAutopilot::MAV_AUTOPILOT_PX4,
            mav_type: mavlink::dialects::ardupilotmega::MavType::MAV_TYPE_QUADROTOR,
        }),
        ..Telemetry::default()
    }
}

fn start(shared: &Arc<Shared>) -> Running {
    // A PX4 quadrotor's heartbeat heard: nothing is sent before one.
    let (tel, tel_rx) = watch::channel(px4_quadrotor_heard());
    let (plan, plan_rx) = watch::channel(None);
    let (goal, goal_rx) = watch::channel(None::<Vec3>);
    let (out_tx, out) = mpsc::channel(4096);
    let cancel = CancellationToken::new();
    let task = tokio::spawn(control::run(
        shared.clone(),
        tel_rx,
        plan_rx,
        goal_rx,
        watch::channel(Arc::new(super::fence::Fence::default())).1,
        out_tx,
        cancel.clone(),
    ));
    Running {
        tel,
        out,
        cancel,
        task,
        _plan: plan,
        _goal: goal,
    }
}

/// A fresh position measured at simulated time `now`.
fn fresh(tx: &watch::Sender<Telemetry>, now: f64) {
    tx.send_modify(|t| {
        t.at = Some(now);
        t.local_at = Some(now);
        t.state.pos = Vec3::new(0.0, 0.0, 20.0);
    })
}

#[tokio::test(start_paused = true)]
async fn setpoints_and_watchdog_kicks_stop_at_stale_after_s_and_resume_on_fresh_telemetry() {
    let shared = shared();
    let stale_after = shared.config.control.stale_after_s;
    let Running {
        tel: tel_tx,
        out: mut out_rx,
        cancel,
        task,
        ..
    } = start(&shared);
    // Two seconds of 50 Hz telemetry: a setpoint every tick, the watchdog kicked.
    let mut last = 0.0;
    while shared.now() < 2.0 {
        last = shared.now();
        fresh(&tel_tx, last);
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let healthy = setpoint_times(&mut out_rx);
    assert!(
        healthy.len() >= 35,
        "{} setpoints in 2 s at 20 Hz",
        healthy.len()
    );
    let kicks = shared.notify.kicks();
    assert!(kicks >= 9, "{kicks} kicks in 2 s at a 200 ms watchdog");
    // Silence: the last setpoint is at or before stale_after_s after the last telemetry, and
    // no earlier than one backstop tick (no telemetry: every 100 ms) before it.
    tokio::time::sleep(Duration::from_secs(2)).await;
    let after = setpoint_times(&mut out_rx);
    let last_ms = *after.last().unwrap_or(healthy.last().unwrap());
    let limit_ms = ((last + stale_after) * 1000.0) as u32;
    assert!(
        last_ms <= limit_ms,
        "setpoint at {last_ms} ms, limit {limit_ms} ms"
    );
    let backstop_ms = (crate::daemon::pacer::BACKSTOP_MIN_S * 1000.0) as u32;
    assert!(
        last_ms + backstop_ms >= limit_ms,
        "stopped early: {last_ms} ms"
    );
    assert_eq!(shared.counters.stale.load(Ordering::Relaxed), 1);
    assert!(!shared.healthy.load(Ordering::Relaxed));
    let kicks_when_stale = shared.notify.kicks();
    tokio::time::sleep(Duration::from_secs(1)).await;
    assert_eq!(
        shared.notify.kicks(),
        kicks_when_stale,
        "no kicks while stale"
    );
    assert!(setpoint_times(&mut out_rx).is_empty());
    // One fresh sample: the next tick sends and kicks again.
    let back = shared.now();
    fresh(&tel_tx, back);
    tokio::time::sleep(Duration::from_millis(60)).await;
    let resumed = setpoint_times(&mut out_rx);
    let first = *resumed.first().expect("no setpoint after fresh telemetry");
    assert!(first >= (back * 1000.0) as u32 && first <= ((back + 0.05) * 1000.0) as u32 + 1);
    assert!(shared.notify.kicks() > kicks_when_stale);
    assert!(shared.healthy.load(Ordering::Relaxed));
    cancel.cancel();
    task.await.unwrap();
}

/// Samples `steps` of a 50 Hz simulation in lockstep: the clock set, then a fresh position.
async fn fly_in_lockstep(
    sim: &skylane_model::sim_clock::SimClock,
    tel: &watch::Sender<Telemetry>,
    steps: std::ops::RangeInclusive<u32>,
) {
    for k in steps {
        let now = f64::from(k) * 0.02;
        sim.set(now);
        fresh(tel, now);
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

#[tokio::test(start_paused = true)]
async fn in_lockstep_a_paused_simulation_gets_no_extra_ticks_and_no_staleness() {
    let sim = skylane_model::sim_clock::SimClock::new();
    let shared = shared_on(Some(sim.clone()));
    let Running {
        tel: tel_tx,
        out: mut out_rx,
        cancel,
        task,
        ..
    } = start(&shared);
    // One simulated second at 50 Hz: 20 Hz of setpoints.
    fly_in_lockstep(&sim, &tel_tx, 1..=50).await;
    let running = setpoint_times(&mut out_rx).len();
    assert!((15..=25).contains(&running), "{running} setpoints");
    // The simulation pauses for ten wall seconds: on a wall-time backstop that would be 100
    // ticks on the same sample, and then staleness; in lockstep, nothing.
    tokio::time::sleep(Duration::from_secs(10)).await;
    assert!(setpoint_times(&mut out_rx).is_empty());
    assert_eq!(shared.counters.stale.load(Ordering::Relaxed), 0);
    // It goes on: setpoints again, at the same rate.
    fly_in_lockstep(&sim, &tel_tx, 51..=100).await;
    let again = setpoint_times(&mut out_rx).len();
    assert!((15..=25).contains(&again), "{again} setpoints");
    assert_eq!(shared.counters.stale.load(Ordering::Relaxed), 0);
    cancel.cancel();
    task.await.unwrap();
}

/// The `afx` (north acceleration) of the setpoints queued so far.
fn north_accelerations(rx: &mut mpsc::Receiver<Outgoing>) -> Vec<f32> {
    let mut a = Vec::new();
    while let Ok(o) = rx.try_recv() {
        if let MavMessage::SET_POSITION_TARGET_LOCAL_NED(d) = o.msg {
            a.push(d.afx);
        }
    }
    a
}

#[tokio::test(start_paused = true)]
async fn an_unread_fence_item_holds_an_engaged_vehicle() {
    use crate::flight::{Scenario, prepare};
    use crate::planner::PlannerConfig;
    use crate::vehicle::Profile;
    use crate::world::World;
    let shared = shared();
    // The fence task found an item it cannot read (mavlink.fence: strict).
    shared.fence_blocked.store(true, Ordering::Relaxed);
    // A PX4 quadrotor's heartbeat heard: nothing is sent before one.
    let (tel, tel_rx) = watch::channel(px4_quadrotor_heard());
    let goal = Vec3::new(200.0, 0.0, 20.0);
    let scenario = Scenario {
        world: World::from_boxes(0.0, []),
        start: Vec3::new(0.0, 0.0, 20.0),
        goal,
        initial_velocity: None,
    };
    let flight = prepare(&scenario, Profile::multicopter(), &PlannerConfig::default()).unwrap();
    let (plan_tx, plan_rx) = watch::channel(None);
    let (_goal, goal_rx) = watch::channel(Some(goal));
    let (out_tx, mut out) = mpsc::channel(4096);
    let cancel = CancellationToken::new();
    let task = tokio::spawn(control::run(
        shared.clone(),
        tel_rx,
        plan_rx,
        goal_rx,
        watch::channel(Arc::new(super::fence::Fence::default())).1,
        out_tx,
        cancel.clone(),
    ));
    // The plan comes once the task runs, as the planner task sends it.
    plan_tx.send_replace(Some(Arc::new(flight)));
    // Engaged: armed, in OFFBOARD, at rest at the plan's start.
    let engaged = |tx: &watch::Sender<Telemetry>, now: f64| {
        fresh(tx, now);
        tx.send_modify(|t| {
            t.armed = true;
            t.custom_mode = skylane_model::px4::OFFBOARD;
        });
    };
    let fly_for = |s: f64| {
        let tel = &tel;
        let shared = &shared;
        async move {
            let end = shared.now() + s;
            while shared.now() < end {
                engaged(tel, shared.now());
                tokio::time::sleep(Duration::from_millis(20)).await;
            }
        }
    };
    fly_for(1.0).await;
    let held = north_accelerations(&mut out);
    assert!(held.len() >= 15, "{} setpoints in 1 s", held.len());
    assert!(
        held.iter().all(|a| a.abs() < 0.05),
        "a blocked vehicle is not flown toward the goal: {held:?}"
    );
    // The fence is read: the plan is flown.
    shared.fence_blocked.store(false, Ordering::Relaxed);
    fly_for(1.0).await;
    let flown = north_accelerations(&mut out);
    assert!(
        flown.iter().any(|a| *a > 0.5),
        "flown toward the goal once the fence is read: {flown:?}"
    );
    cancel.cancel();
    task.await.unwrap();
}

/// The STATUSTEXTs queued so far.
fn texts(rx: &mut mpsc::Receiver<Outgoing>) -> Vec<String> {
    let mut t = Vec::new();
    while let Ok(o) = rx.try_recv() {
        if let MavMessage::STATUSTEXT(d) = o.msg {
            let s = String::from_utf8_lossy(d.text.as_ref()).into_owned();
            t.push(s.trim_end_matches('\0').to_string());
        }
    }
    t
}

/// Fresh telemetry every 20 ms for `s` simulated seconds; each STATUSTEXT with when it was
/// seen (to half a second).
async fn stream_for(
    shared: &Shared,
    tel: &watch::Sender<Telemetry>,
    out: &mut mpsc::Receiver<Outgoing>,
    s: f64,
) -> Vec<(f64, String)> {
    let end = shared.now() + s;
    let mut seen = Vec::new();
    let mut look = shared.now() + 0.5;
    while shared.now() < end {
        fresh(tel, shared.now());
        tokio::time::sleep(Duration::from_millis(20)).await;
        if shared.now() >= look {
            look += 0.5;
            seen.extend(texts(out).into_iter().map(|t| (shared.now(), t)));
        }
    }
    seen.extend(texts(out).into_iter().map(|t| (shared.now(), t)));
    seen
}

#[tokio::test(start_paused = true)]
async fn the_wait_for_the_autopilots_geofence_is_said_every_10_s_not_once() {
    // The defect (issue 26): "not engaging yet: waiting for the autopilot's geofence" was
    // journalled once, and then nothing for as long as the fence did not come.
    let shared = shared();
    shared.fence_settled.store(false, Ordering::Relaxed);
    let mut r = start(&shared);
    // The EKF origin is known: the fence is all it waits for.
    let origin = skylane_model::geo::GeoPoint {
        lat: 47.4,
        lon: 8.5,
        alt: 500.0,
    };
    r.tel.send_modify(|t| {
        let _ = t.anchor.set_origin(origin, skylane_model::geo::Plane::Px4);
    });
    let said = stream_for(&shared, &r.tel, &mut r.out, 35.0).await;
    let fence: Vec<&(f64, String)> = said
        .iter()
        .filter(|(_, t)| t.contains("geofence"))
        .collect();
    assert!(fence.len() >= 4, "said at 0, 10, 20, 30 s: {said:?}");
    for pair in fence.windows(2) {
        let gap = pair[1].0 - pair[0].0;
        assert!((9.0..=11.0).contains(&gap), "gap {gap:.1} s: {fence:?}");
    }
    assert!(
        fence[2].1.contains("waiting 21 s for geofence"),
        "{fence:?}"
    );
    // The fence is read: said once that the wait is over, then nothing more of it.
    shared.fence_settled.store(true, Ordering::Relaxed);
    let after = stream_for(&shared, &r.tel, &mut r.out, 25.0).await;
    let fence: Vec<_> = after
        .iter()
        .filter(|(_, t)| t.contains("geofence"))
        .collect();
    assert_eq!(fence.len(), 1, "{after:?}");
    assert!(fence[0].1.contains("over"), "{fence:?}");
    r.cancel.cancel();
    r.task.await.unwrap();
}

#[tokio::test(start_paused = true)]
async fn a_world_with_an_origin_keeps_waiting_for_the_ekf_origin_and_says_so_every_10_s() {
    let shared = shared();
    let mut r = start(&shared);
    let origin = skylane_model::geo::GeoPoint {
        lat: 47.4,
        lon: 8.5,
        alt: 500.0,
    };
    // Heard, a world drawn on the Earth, no EKF origin ever (no GPS): nothing is flown.
    r.tel.send_modify(|t| {
        t.anchor = super::anchor::Anchor::new(Some(origin));
        t.heartbeat_at = Some(0.0);
    });
    let mut said = Vec::new();
    while shared.now() < 35.0 {
        tokio::time::sleep(Duration::from_millis(100)).await;
        r.tel.send_modify(|t| t.heartbeat_at = Some(shared.now()));
        for o in std::iter::from_fn(|| r.out.try_recv().ok()) {
            match o.msg {
                MavMessage::STATUSTEXT(d) => {
                    let s = String::from_utf8_lossy(d.text.as_ref()).into_owned();
                    said.push((shared.now(), s.trim_end_matches('\0').to_string()));
                }
                MavMessage::SET_POSITION_TARGET_LOCAL_NED(_) => panic!("a setpoint"),
                MavMessage::COMMAND_LONG(c) => {
                    use mavlink::dialects::ardupilotmega::MavCmd as C;
                    let engaging = [
                        C::MAV_CMD_DO_SET_MODE,
                        C::MAV_CMD_COMPONENT_ARM_DISARM,
                        C::MAV_CMD_NAV_TAKEOFF,
                    ];
                    assert!(!engaging.contains(&c.command), "{:?}", c.command);
                }
                _ => {}
            }
        }
    }
    let origin: Vec<_> = said
        .iter()
        .filter(|(_, t)| t.contains("EKF origin"))
        .collect();
    assert!(origin.len() >= 4, "{said:?}");
    for pair in origin.windows(2) {
        assert!(
            (9.5..=10.5).contains(&(pair[1].0 - pair[0].0)),
            "{origin:?}"
        );
    }
    assert!(
        origin[3].1.contains("asked 1"),
        "asked every 2 s: {origin:?}"
    );
    r.cancel.cancel();
    r.task.await.unwrap();
}
