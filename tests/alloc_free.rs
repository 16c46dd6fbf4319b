//! The controller's own per-tick work allocates nothing: reference sampling, the cost and
//! model arithmetic, the unconstrained optimum, the safety limits and the model step are
//! counted by a global allocator. (Clarabel's `solve` may allocate inside; that is allowed and
//! reported, not asserted.)
#![expect(unsafe_code, reason = "the counting allocator forwards to System")]

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use skylane::geometry::Vec3;
use skylane::mpc::{Horizon, Mpc, MpcConfig, safety};
use skylane::planner::PlannerConfig;
use skylane::sim::{Scenario, prepare};
use skylane::vehicle::{Profile, State};
use skylane::world::World;

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_in(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    f();
    ALLOCATIONS.load(Ordering::SeqCst) - before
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
        let mut solver = 0;
        for _ in 0..300 {
            ours += allocations_in(|| reference.horizon(&state, dt, &mut horizon));
            ours += allocations_in(|| {
                std::hint::black_box(mpc.unconstrained(&state, &horizon));
            });
            let mut cmd = None;
            solver += allocations_in(|| cmd = Some(mpc.control(&state, &horizon)));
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
        println!(
            "{:?}: Clarabel's solve allocated {solver} times in 300 ticks",
            profile.kind
        );
    }
}
