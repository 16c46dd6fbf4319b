//! Tests of the simulated vehicle.
use super::*;
use crate::stack::Stack;
use crate::stack::ardupilot::TAKEOFF_CLIMB_MPS;
use skylane_model::geometry::Aabb;

/// No buildings.
fn none() -> BoxIndex {
    BoxIndex::new(Vec::new())
}

fn armed() -> SimVehicle {
    let mut v = SimVehicle::new(1, Vec3::new(0.0, 0.0, 20.0), Profile::multicopter());
    v.armed = true;
    v
}

#[test]
fn one_metre_per_second_squared_for_two_seconds_adds_two_metres_per_second() {
    let mut v = armed();
    let mut ev = Vec::new();
    for k in 0..500 {
        let t = k as f64 / 250.0;
        v.set_setpoint(Setpoint::Accel(Vec3::new(1.0, 0.0, 0.0)), t);
        v.set_mode(Mode::Offboard);
        v.step(t, 1.0 / 250.0, &none(), &mut ev);
    }
    assert!((v.state.vel.x - 2.0).abs() < 1e-9, "{}", v.state.vel.x);
    assert!(ev.is_empty());
}

#[test]
fn setpoint_loss_drops_to_hold_and_stops() {
    let mut v = armed();
    v.state.vel = Vec3::new(5.0, 0.0, 0.0);
    v.set_setpoint(Setpoint::Accel(Vec3::zeros()), 0.0);
    v.set_mode(Mode::Offboard);
    let mut ev = Vec::new();
    for k in 0..2500 {
        v.step(k as f64 / 250.0, 1.0 / 250.0, &none(), &mut ev);
    }
    assert_eq!(ev, vec![Event::OffboardLost]);
    assert_eq!(v.mode, Mode::Hold);
    assert!(v.state.vel.norm() < 0.05);
}

#[test]
fn flying_into_a_building_is_a_collision() {
    let mut v = armed();
    let wall = Aabb::from_row([10.0, -50.0, 0.0, 12.0, 50.0, 100.0]);
    let walls = BoxIndex::new(vec![wall]);
    let mut ev = Vec::new();
    for k in 0..2500 {
        let t = k as f64 / 250.0;
        v.set_setpoint(
            Setpoint::Velocity(Vec3::new(5.0, 0.0, 0.0), Vec3::zeros()),
            t,
        );
        v.set_mode(Mode::Offboard);
        v.step(t, 1.0 / 250.0, &walls, &mut ev);
    }
    assert!(v.crashed);
    assert!(matches!(ev.as_slice(), [Event::Collision(Some(0), p)] if p.x > 10.0 && p.x < 10.1));
}

#[test]
fn acceleration_is_saturated_and_speed_limited() {
    let mut v = armed();
    let mut ev = Vec::new();
    for k in 0..5000 {
        let t = k as f64 / 250.0;
        v.set_setpoint(Setpoint::Accel(Vec3::new(0.0, 1e6, 0.0)), t);
        v.set_mode(Mode::Offboard);
        v.step(t, 1.0 / 250.0, &none(), &mut ev);
        assert!(v.acc.norm() <= 5.0 + 1e-9);
    }
    assert!((v.state.vel.norm() - 15.0).abs() < 1e-9);
}

fn arducopter_on_the_ground() -> SimVehicle {
    let mut v = SimVehicle::new(1, Vec3::zeros(), Profile::multicopter());
    Stack::ArduPilot.personality().fit(&mut v, false);
    v.set_mode(Mode::Offboard);
    v.armed = true;
    v.armed_at = 0.0;
    v
}

#[test]
fn arducopter_ignores_setpoints_landed_and_takes_off_by_command() {
    let mut v = arducopter_on_the_ground();
    let mut ev = Vec::new();
    let dt = 1.0 / 250.0;
    for k in 0..500 {
        let t = f64::from(k) * dt;
        v.set_setpoint(Setpoint::Accel(Vec3::new(1.0, 0.0, 3.0)), t);
        v.step(t, dt, &none(), &mut ev);
    }
    assert_eq!(
        v.state.pos,
        Vec3::zeros(),
        "GUIDED does nothing on the ground"
    );
    v.takeoff_to = Some(10.0);
    let mut top = 0.0f64;
    let mut t = 2.0;
    while v.takeoff_to.is_some() && t < 30.0 {
        v.step(t, dt, &none(), &mut ev);
        top = top.max(v.state.vel.z);
        t += dt;
    }
    assert!((v.state.pos.z - 10.0).abs() < 0.1, "{}", v.state.pos.z);
    assert!(top <= TAKEOFF_CLIMB_MPS + 1e-9 && top > 2.0, "{top}");
    assert_eq!(ev, vec![Event::TakeoffDone]);
    // Airborne, a setpoint flies; after GUID_TIMEOUT without one it stops, still GUIDED.
    for _ in 0..250 {
        v.set_setpoint(Setpoint::Accel(Vec3::new(2.0, 0.0, 0.0)), t);
        v.step(t, dt, &none(), &mut ev);
        t += dt;
    }
    assert!(v.state.vel.x > 1.9);
    for _ in 0..(250 * 8) {
        v.step(t, dt, &none(), &mut ev);
        t += dt;
    }
    assert!(v.state.vel.norm() < 0.05 && v.mode == Mode::Offboard);
    assert_eq!(ev.len(), 1, "no failsafe, no mode change: {ev:?}");
}

#[test]
fn arducopter_disarms_itself_when_no_takeoff_follows() {
    let mut v = arducopter_on_the_ground();
    let mut ev = Vec::new();
    let dt = 1.0 / 250.0;
    for k in 0..(250 * 11) {
        v.step(f64::from(k) * dt, dt, &none(), &mut ev);
    }
    assert!(!v.armed);
    assert_eq!(ev, vec![Event::AutoDisarmed]);
}

#[test]
fn the_descent_speed_goes_from_fast_to_slow_between_the_two_heights() {
    let l = Landing::default();
    assert_eq!(l.descent(30.0), 1.5);
    assert_eq!(l.descent(10.0), 1.5);
    assert!((l.descent(7.5) - 1.1).abs() < 1e-9);
    assert_eq!(l.descent(5.0), 0.7);
    assert_eq!(l.descent(0.0), 0.7);
}

/// Flies LAND from 20 m with `stack`'s numbers, a setpoint pulling east all the while; the
/// fastest descent above 12 m and below 4 m, when it disarmed, where it ended.
fn land_from_20_m(stack: Stack) -> (f64, f64, Option<f64>, SimVehicle, Vec<Event>) {
    let mut v = SimVehicle::new(1, Vec3::new(5.0, -3.0, 20.0), Profile::multicopter());
    stack.personality().fit(&mut v, false);
    v.armed = true;
    v.armed_at = 0.0;
    v.set_mode(Mode::Land);
    let (mut high, mut low, mut disarmed) = (0.0f64, 0.0f64, None);
    let mut ev = Vec::new();
    let dt = 1.0 / 250.0;
    for k in 0..(250 * 60) {
        let t = f64::from(k) * dt;
        v.set_setpoint(
            Setpoint::Velocity(Vec3::new(0.0, 5.0, 0.0), Vec3::zeros()),
            t,
        );
        v.step(t, dt, &none(), &mut ev);
        let down = -v.state.vel.z;
        if v.state.pos.z > 12.0 {
            high = high.max(down);
        } else if v.state.pos.z < 4.0 && v.state.pos.z > 0.5 {
            low = low.max(down);
        }
        if !v.armed && disarmed.is_none() {
            disarmed = Some(t);
            break;
        }
    }
    (high, low, disarmed, v, ev)
}

#[test]
fn land_descends_at_the_stacks_speeds_ignores_setpoints_and_disarms_on_the_ground() {
    use crate::stack::{ardupilot, px4};
    for (stack, l) in [
        (Stack::Px4, px4::LANDING),
        (Stack::ArduPilot, ardupilot::LANDING),
    ] {
        let (high, low, disarmed, v, ev) = land_from_20_m(stack);
        assert!(
            (high - l.fast_mps).abs() < 0.05,
            "{stack:?}: {high} high up"
        );
        assert!(
            (low - l.slow_mps).abs() < 0.05,
            "{stack:?}: {low} near the ground"
        );
        assert!(disarmed.is_some(), "{stack:?}: never disarmed");
        assert!(
            !v.crashed && v.state.pos.z.abs() < 0.01,
            "{stack:?}: {:?}",
            v.state
        );
        let moved = (v.state.pos.x - 5.0).hypot(v.state.pos.y + 3.0);
        assert!(moved < 0.01, "{stack:?}: the setpoint moved it {moved} m");
        assert_eq!(ev, vec![Event::LandDisarmed], "{stack:?}");
    }
}

#[test]
fn land_disarms_the_stacks_delay_after_touchdown() {
    for (stack, delay) in [(Stack::Px4, 2.0), (Stack::ArduPilot, 1.0)] {
        let mut v = SimVehicle::new(1, Vec3::new(0.0, 0.0, 0.3), Profile::multicopter());
        stack.personality().fit(&mut v, false);
        v.armed = true;
        v.set_mode(Mode::Land);
        let (mut touched, mut off) = (None, None);
        let dt = 1.0 / 250.0;
        let mut ev = Vec::new();
        for k in 0..(250 * 10) {
            let t = f64::from(k) * dt;
            v.step(t, dt, &none(), &mut ev);
            if touched.is_none() && v.landed() {
                touched = Some(t);
            }
            if !v.armed {
                off = Some(t);
                break;
            }
        }
        let (touched, off) = (touched.expect("touched down"), off.expect("disarmed"));
        assert!(
            (off - touched - delay).abs() < 0.01,
            "{stack:?}: {touched} {off}"
        );
    }
}

#[test]
fn hold_entered_mid_flight_from_offboard_or_land_stops_where_it_is_and_offboard_resumes() {
    let mut v = armed();
    let dt = 1.0 / 250.0;
    let mut ev = Vec::new();
    let mut t = 0.0;
    let mut fly = |v: &mut SimVehicle, secs: f64, sp: Option<Setpoint>, t: &mut f64| {
        for _ in 0..(secs * 250.0) as u32 {
            if let Some(sp) = sp {
                v.set_setpoint(sp, *t);
            }
            v.step(*t, dt, &none(), &mut ev);
            *t += dt;
        }
    };
    let east = Setpoint::Velocity(Vec3::new(0.0, 3.0, 0.0), Vec3::zeros());
    v.set_setpoint(east, t);
    v.set_mode(Mode::Offboard);
    fly(&mut v, 4.0, Some(east), &mut t);
    assert!(v.state.vel.y > 2.9);
    v.set_mode(Mode::Hold);
    fly(&mut v, 6.0, None, &mut t);
    let held = v.state.pos;
    assert!(v.state.vel.norm() < 0.05);
    v.set_mode(Mode::Offboard);
    fly(&mut v, 3.0, Some(east), &mut t);
    assert!(
        v.state.vel.y > 2.9 && v.state.pos.y > held.y + 5.0,
        "offboard resumed"
    );
    v.set_mode(Mode::Land);
    fly(&mut v, 4.0, None, &mut t);
    let low = v.state.pos;
    v.set_mode(Mode::Hold);
    fly(&mut v, 6.0, None, &mut t);
    assert!(
        (v.state.pos - low).norm() < 3.0 && v.state.pos.z < held.z - 2.0,
        "hold after LAND holds near where it was, not at the old hold point: {:?}",
        v.state.pos
    );
}

#[test]
fn arducopter_loiter_mid_flight_holds_and_guided_again_follows_the_setpoints() {
    let mut v = arducopter_on_the_ground();
    v.state.pos.z = 20.0;
    let dt = 1.0 / 250.0;
    let mut ev = Vec::new();
    let mut t = 0.0;
    let north = Setpoint::Velocity(Vec3::new(4.0, 0.0, 0.0), Vec3::zeros());
    let mut fly = |v: &mut SimVehicle, secs: f64, t: &mut f64| {
        for _ in 0..(secs * 250.0) as u32 {
            // The companion streams all the while, as skylane does.
            v.set_setpoint(north, *t);
            v.step(*t, dt, &none(), &mut ev);
            *t += dt;
        }
    };
    fly(&mut v, 3.0, &mut t);
    assert!(v.state.vel.x > 3.9, "GUIDED follows");
    v.set_mode(Mode::Hold);
    fly(&mut v, 5.0, &mut t);
    assert!(
        v.state.vel.norm() < 0.05,
        "LOITER holds whatever is streamed"
    );
    let held = v.state.pos;
    v.set_mode(Mode::Offboard);
    fly(&mut v, 3.0, &mut t);
    assert!(
        v.state.vel.x > 3.9 && v.state.pos.x > held.x + 5.0,
        "GUIDED again follows"
    );
    assert!(v.armed && ev.is_empty(), "{ev:?}");
}

/// Issue 27: the collision judge scanned every building at the physics rate (32,000 boxes,
/// 250 times a second); with the index it names the building a scan would, on random points
/// in a street-grid city, inside and outside buildings, on the ground and above the roofs.
#[test]
fn the_indexed_collision_judge_names_the_building_a_scan_of_every_box_would() {
    use rand::{Rng, SeedableRng};
    use skylane_model::world::{StreetGrid, street_grid};
    let city = street_grid(3, &StreetGrid::with_buildings(600));
    let raw: Vec<Aabb> = city.obstacles.iter().map(|o| o.bounds).collect();
    let index = BoxIndex::new(raw.clone());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(27);
    let (mut inside, mut outside) = (0, 0);
    for _ in 0..5_000 {
        let p = Vec3::new(
            rng.gen_range(-100.0..1_500.0),
            rng.gen_range(-100.0..1_500.0),
            rng.gen_range(0.0..130.0),
        );
        let scan = raw.iter().position(|b| b.contains_interior(&p));
        let mut v = armed();
        v.state.pos = p;
        let mut ev = Vec::new();
        // dt = 0: the judge looks at the point itself.
        v.step(0.0, 0.0, &index, &mut ev);
        let judged = ev.iter().find_map(|e| match e {
            Event::Collision(b, _) => Some(*b),
            _ => None,
        });
        match scan {
            Some(i) => {
                inside += 1;
                assert_eq!(judged, Some(Some(i)), "{p:?}");
            }
            None => {
                outside += 1;
                assert_eq!(judged, None, "{p:?}");
            }
        }
    }
    assert!(
        inside > 500 && outside > 500,
        "{inside} inside, {outside} outside"
    );
}
