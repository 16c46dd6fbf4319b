//! The fast loop allocates nothing per tick, counted by a global allocator: reference
//! sampling, the unconstrained optimum, the safety limits and the model step; a whole MPC tick
//! solved by the specialised solver; and a whole vehicle-control-core tick (goto path and
//! surveillance rollout); and the send path of a setpoint (encoded into a reused buffer, its
//! peers listed without a Vec). Only a tick the specialised solver fails falls back to Clarabel,
//! whose `solve` may allocate inside; such ticks are counted apart and reported.
#![expect(unsafe_code, reason = "the counting allocator forwards to System")]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use skylane::control::{ControlSettings, Guide, Observation, VehicleControl};
use skylane::daemon::surveil::fleet_settings;
use skylane::flight::{Scenario, prepare};
use skylane::geometry::Vec3;
use skylane::mpc::{Horizon, Mpc, MpcConfig, safety};
use skylane::planner::PlannerConfig;
use skylane::surveil::Reference;
use skylane::vehicle::{Profile, State};
use skylane::world::World;

struct Counting;

thread_local! {
    // Per thread: the tests run in parallel, and one test's set-up must not count in another's
    // window. Const-initialised, so reading it never allocates.
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    // `try_with`: during thread teardown the slot may be gone; nothing to count then.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made by this thread while `f` runs.
fn allocations_in(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.with(Cell::get);
    f();
    ALLOCATIONS.with(Cell::get) - before
}

#[test]
fn reference_and_model_code_allocate_nothing_per_tick() {
    let world = World::from_yaml(skylane::DEFAULT_CITY, "city").unwrap();
    for profile in [Profile::multicopter(), Profile::fixed_wing()] {
        let sc = Scenario {
            world: world.clone(),
            start: Vec3::new(20.0, 20.0, 40.0),
            goal: Vec3::new(1980.0, 1980.0, 60.0),
            initial_velocity: None,
        };
        let plan = prepare(&sc, profile, &PlannerConfig::default()).unwrap();
        let mut reference = plan.reference();
        let mut mpc = Mpc::new(profile, MpcConfig::default()).unwrap();
        let mut state = State {
            pos: sc.start,
            vel: plan.initial_velocity,
        };
        let mut horizon = Horizon::default();
        let dt = mpc.dt();
        let mut ours = 0;
        let (mut solved, mut backup) = (0, 0);
        for _ in 0..300 {
            ours += allocations_in(|| reference.horizon(&state, dt, &mut horizon));
            ours += allocations_in(|| {
                std::hint::black_box(mpc.unconstrained(&state, &horizon));
            });
            let failures = mpc.stats().ipm_failures;
            let mut cmd = None;
            let n = allocations_in(|| cmd = Some(mpc.control(&state, &horizon)));
            if mpc.stats().ipm_failures == failures {
                solved += n;
            } else {
                backup += n;
            }
            let acc = cmd.unwrap().acc;
            ours += allocations_in(|| {
                let a = safety::limit(&acc, &state.vel, &profile, dt);
                state = state.step(&a, dt);
            });
        }
        assert_eq!(
            ours, 0,
            "{:?}: our per-tick code allocated {ours} times",
            profile.kind
        );
        assert_eq!(
            solved, 0,
            "{:?}: MPC ticks solved by the specialised solver allocated {solved} times",
            profile.kind
        );
        println!(
            "{:?}: ticks that fell back to Clarabel allocated {backup} times in 300 ticks",
            profile.kind
        );
    }
}

#[test]
fn a_vehicle_control_core_tick_allocates_nothing() {
    let world = World::from_yaml(skylane::DEFAULT_CITY, "city").unwrap();
    let sc = Scenario {
        world,
        start: Vec3::new(20.0, 20.0, 40.0),
        goal: Vec3::new(1980.0, 1980.0, 60.0),
        initial_velocity: None,
    };
    let profile = Profile::multicopter();
    let plan = prepare(&sc, profile, &PlannerConfig::default()).unwrap();
    let mut reference = plan.reference();
    let settings = ControlSettings::goto(profile, MpcConfig::default(), 0.5, true);
    let mut core = VehicleControl::new(settings).unwrap();
    let dt = core.dt();
    let mut state = State {
        pos: sc.start,
        vel: plan.initial_velocity,
    };
    let (mut allocations, mut streams, mut commands) = (0, 0, 0);
    for k in 0..300 {
        let now = k as f64 * dt;
        // A PX4 heartbeat whose position rate climbs through 10 Hz: the stream requests, the
        // low-rate wait and the engage commands all run inside the counted ticks.
        let obs = Observation {
            state,
            at: Some(now),
            identity: Some(skylane::control::Identity {
                autopilot: mavlink::dialects::ardupilotmega::MavAutopilot::MAV_AUTOPILOT_PX4,
                mav_type: mavlink::dialects::ardupilotmega::MavType::MAV_TYPE_QUADROTOR,
            }),
            position_rate_hz: Some(if k < 100 { 1.0 } else { 50.0 }),
            ..Observation::default()
        };
        let mut tick = None;
        allocations += allocations_in(|| {
            tick = Some(core.tick(now, &obs, Guide::Path(&mut reference, sc.goal)));
        });
        let t = tick.as_ref().unwrap();
        streams += usize::from(t.streams.is_some());
        commands += usize::from(t.command.is_some());
        let acc = tick.unwrap().setpoint.unwrap_or_else(Vec3::zeros);
        state = state.step(&acc, dt);
    }
    assert_eq!(core.mpc_stats().ipm_failures, 0, "the backup solver ran");
    assert!(
        streams > 0 && commands > 0,
        "{streams} stream requests, {commands} commands"
    );
    assert_eq!(
        allocations, 0,
        "goto core ticks allocated {allocations} times"
    );
    // A surveillance vehicle on a rollout (built before counting).
    let mut fleet = VehicleControl::new(fleet_settings(&MpcConfig::default(), 0.5, true)).unwrap();
    let samples = (0..200)
        .map(|j| State {
            pos: Vec3::new(22.0 * 0.1 * j as f64, 0.0, 100.0),
            vel: Vec3::new(22.0, 0.0, 0.0),
        })
        .collect();
    let rollout = Reference {
        t0: 0.0,
        dt: 0.1,
        samples,
    };
    let mut state = State {
        pos: Vec3::new(0.0, 5.0, 100.0),
        vel: Vec3::new(22.0, 0.0, 0.0),
    };
    let mut allocations = 0;
    for k in 0..100 {
        let now = k as f64 * 0.1;
        let obs = Observation {
            state,
            at: Some(now),
            ..Observation::default()
        };
        let mut tick = None;
        allocations += allocations_in(|| {
            tick = Some(fleet.tick(now, &obs, Guide::Rollout(&rollout)));
        });
        let acc = tick.unwrap().setpoint.unwrap_or_else(Vec3::zeros);
        state = state.step(&acc, 0.1);
    }
    assert_eq!(fleet.mpc_stats().ipm_failures, 0, "the backup solver ran");
    assert_eq!(
        allocations, 0,
        "fleet core ticks allocated {allocations} times"
    );
}

#[test]
fn the_send_path_allocates_nothing_per_setpoint() {
    use skylane::config::LinkAddr;
    use skylane::daemon::link::{Link, encode_into};
    use skylane::daemon::messages;
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    rt.block_on(async {
        let sink = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
        let to: LinkAddr = format!("udpout:{}", sink.local_addr().unwrap())
            .parse()
            .unwrap();
        let mut tasks = tokio::task::JoinSet::new();
        let cancel = tokio_util::sync::CancellationToken::new();
        let link = Link::open(&to, &mut tasks, &cancel).await.unwrap();
        let (mut bytes, mut targets) = (Vec::with_capacity(280), Vec::with_capacity(64));
        let one = |k: u32, bytes: &mut Vec<u8>, targets: &mut Vec<_>| {
            let msg = messages::setpoint(&Vec3::new(1.0, -2.0, 0.5), None, k, (1, 1));
            let header = mavlink::MavHeader {
                system_id: 1,
                component_id: 191,
                sequence: k as u8,
            };
            encode_into(header, &msg, bytes);
            targets.clear();
            link.each_peer(|p| targets.push(p));
        };
        one(0, &mut bytes, &mut targets);
        let n = allocations_in(|| {
            for k in 1..1000 {
                one(k, &mut bytes, &mut targets);
            }
        });
        assert_eq!(n, 0, "{n} allocations in 999 frames");
        assert_eq!(targets.len(), 1);
        for &p in &targets {
            assert!(link.send_to(&bytes, p).await);
        }
        let mut buf = [0u8; 300];
        let got = sink.recv(&mut buf).unwrap();
        assert_eq!(&buf[..got], &bytes[..], "the frame arrived as encoded");
    });
}

#[test]
fn the_wait_reporter_allocates_nothing_between_its_sayings() {
    use skylane::daemon::waits::{FenceStage, NoPlan, Seen, Waits};
    let mut w = Waits::default();
    let seen = Seen {
        heard: true,
        fence: Some(FenceStage::Download),
        no_plan: Some(NoPlan::Planning),
        overridden: Some("OFFBOARD"),
        ..Seen::default()
    };
    // Entered and said (a Saying is a copy; words are made only by the one who says it).
    let (mut t, mut said) = (0.0, 0);
    let n = allocations_in(|| {
        while t < 60.0 {
            w.raise_seen(&seen, t);
            said += usize::from(w.next(t).is_some());
            t += 0.02;
        }
    });
    assert_eq!(n, 0, "{n} allocations in 3000 rounds");
    assert!(said >= 3 * 6, "{said} sayings in 60 s");
}
