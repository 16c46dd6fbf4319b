use skylane::geometry::Vec3;
use skylane::mpc::{Horizon, Mpc, MpcConfig};
use skylane::planner::PlannerConfig;
use skylane::sim::{Scenario, prepare};
use skylane::vehicle::{Profile, State};
use skylane::world::World;
use std::time::Instant;
fn main() {
    let profile = Profile::fixed_wing();
    let cfg = MpcConfig::default();
    let world = World::from_yaml(skylane::DEFAULT_CITY, "city.yaml").unwrap();
    let scenario = Scenario {
        world,
        start: Vec3::new(20.0, 20.0, 40.0),
        goal: Vec3::new(1980.0, 1980.0, 60.0),
        initial_velocity: None,
    };
    let plan = prepare(&scenario, profile, &PlannerConfig::default()).unwrap();
    let mut mpc = Mpc::new(profile, cfg.clone()).unwrap();
    let mut reference = plan.reference();
    let mut state = State {
        pos: scenario.start,
        vel: plan.initial_velocity,
    };
    let mut seq = Vec::new();
    let mut href = Vec::new();
    for _ in 0..2000 {
        let mut horizon = Horizon::default();
        let t = Instant::now();
        reference.horizon(&state, cfg.dt, &mut horizon);
        href.push(t.elapsed().as_secs_f64() * 1e6);
        let before = mpc.stats().iterations;
        let cmd = mpc.control(&state, &horizon);
        if std::env::var("DIAG").is_ok() && (seq.len() < 90 || (545..580).contains(&seq.len())) {
            eprintln!("tick {} it {} speed {:.2} z {:.1} ref z0 {:.1} zend {:.1} refv {:.1} acc {:.2},{:.2},{:.2} |a| {:.2}",
              seq.len(), mpc.stats().iterations - before, state.vel.norm(), state.pos.z, horizon.pos[0].z, horizon.pos[19].z,
              horizon.vel[0].norm(), cmd.acc.x, cmd.acc.y, cmd.acc.z, cmd.acc.norm());
        }
        seq.push((state, horizon));
        state = state.step(&cmd.acc, cfg.dt);
    }
    href.sort_by(f64::total_cmp);
    println!(
        "reference.horizon median {:.2} p99 {:.2} us",
        href[1000], href[1980]
    );
    let reps: usize = std::env::var("REPS").ok().and_then(|v| v.parse().ok()).unwrap_or(30);
    let mut per_tick = vec![f64::INFINITY; seq.len()];
    let mut first = Vec::new();
    let mut iters = 0;
    for _ in 0..reps {
        let m = &mut Mpc::new(profile, cfg.clone()).unwrap();
        for (k, (s, h)) in seq.iter().enumerate() {
            let t = Instant::now();
            std::hint::black_box(m.control(s, h));
            let e = t.elapsed().as_secs_f64() * 1e6;
            per_tick[k] = per_tick[k].min(e);
            if first.len() < seq.len() { first.push(e); }
        }
        iters = m.stats().iterations;
    }
    {
        let m = &mut Mpc::new(profile, cfg.clone()).unwrap();
        let mut hist = [0usize; 41];
        let mut prev = 0;
        for (s, h) in &seq {
            m.control(s, h);
            let it = m.stats().iterations;
            hist[(it - prev) as usize] += 1; if it - prev >= 6 { eprint!("{} ", hist.iter().sum::<usize>() - 1); }
            prev = it;
        }
        let mut acc = 0;
        let mut p99 = 0;
        for (i, &c) in hist.iter().enumerate() {
            acc += c;
            if acc * 100 >= 99 * seq.len() && p99 == 0 {
                p99 = i;
            }
        }
        println!(
            "iterations hist {:?} p99 {p99} fallbacks {}",
            hist.iter()
                .enumerate()
                .filter(|(_, c)| **c > 0)
                .collect::<Vec<_>>(),
            m.stats().fallbacks
        );
    }
    first.sort_by(f64::total_cmp);
    println!("single pass: median {:.2} p95 {:.2} p98 {:.2} p99 {:.2} p99.5 {:.2}", first[1000], first[1900], first[1960], first[1980], first[1990]);
    let mean = per_tick.iter().sum::<f64>() / per_tick.len() as f64;
    let mut sorted = per_tick.clone();
    sorted.sort_by(f64::total_cmp);
    let p = |q: f64| sorted[((sorted.len() - 1) as f64 * q).round() as usize];
    println!(
        "tick (min over {reps} reps per tick): mean {mean:.2} median {:.2} p99 {:.2} max {:.2} us; iterations/tick {:.3}",
        p(0.5),
        p(0.99),
        p(1.0),
        iters as f64 / seq.len() as f64
    );
}
