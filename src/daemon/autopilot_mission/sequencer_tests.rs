use super::*;
use crate::mission::{Mission, Step};

fn wp(seq: u16, x: f64, hold_s: f64) -> Step {
    Step {
        seq,
        action: Action::Waypoint {
            to: Vec3::new(x, 0.0, 20.0),
            hold_s,
            accept_m: None,
        },
    }
}

fn mission() -> Mission {
    Mission {
        items: 6,
        steps: vec![
            Step {
                seq: 1,
                action: Action::TakeOff { z: 20.0 },
            },
            wp(2, 50.0, 0.0),
            Step {
                seq: 3,
                action: Action::Speed { m_s: 4.0 },
            },
            wp(4, 100.0, 5.0),
            Step {
                seq: 5,
                action: Action::ReturnHome {
                    to: Vec3::new(0.0, 0.0, 20.0),
                },
            },
        ],
        not_performed: vec![],
    }
}

fn input(now: f64, reached: bool, in_control: bool) -> Input {
    Input {
        now,
        pos: Vec3::new(1.0, 2.0, 0.0),
        reached,
        in_control,
        current: Some(0),
    }
}

#[test]
fn flies_each_step_in_order_holds_and_lands_after_rtl() {
    let mut s = Sequencer::new(mission());
    let o = s.tick(&input(0.0, false, false));
    assert_eq!(
        o.goal,
        Some(Vec3::new(1.0, 2.0, 20.0)),
        "take-off where it is"
    );
    assert_eq!(
        s.tick(&input(0.1, true, false)),
        Output::default(),
        "not in control"
    );
    let o = s.tick(&input(1.0, true, true));
    assert_eq!(o.reached, vec![(1, "take-off done".to_string())]);
    assert_eq!(
        (o.goal, o.set_current),
        (Some(Vec3::new(50.0, 0.0, 20.0)), Some(2))
    );
    let o = s.tick(&input(2.0, true, true));
    assert_eq!(o.reached[0], (2, "waypoint 1/2 reached".to_string()));
    assert_eq!(o.reached[1].0, 3, "the speed change is done at once");
    assert_eq!(o.speed, Some(4.0));
    assert_eq!(o.goal, Some(Vec3::new(100.0, 0.0, 20.0)));
    let o = s.tick(&input(3.0, true, true));
    assert!(o.reached.is_empty(), "holds 5 s: {o:?}");
    assert!(s.tick(&input(7.9, true, true)).reached.is_empty());
    let o = s.tick(&input(8.0, true, true));
    assert_eq!(o.reached, vec![(4, "waypoint 2/2 reached".to_string())]);
    assert_eq!(o.goal, Some(Vec3::new(0.0, 0.0, 20.0)));
    let o = s.tick(&input(9.0, true, true));
    assert!(o.land && o.reached == vec![(5, "home reached, landing".to_string())]);
    assert!(s.done());
    assert_eq!(
        s.tick(&input(10.0, false, false)),
        Output::default(),
        "done"
    );
}

#[test]
fn starts_at_the_autopilots_current_item() {
    let mut s = Sequencer::new(mission());
    let o = s.tick(&Input {
        current: Some(4),
        ..input(0.0, false, false)
    });
    assert_eq!(o.goal, Some(Vec3::new(100.0, 0.0, 20.0)));
    assert_eq!(s.item(), Some(4));
}

#[test]
fn an_override_pauses_and_selecting_the_mode_again_resumes_the_same_item() {
    let mut s = Sequencer::new(mission());
    s.tick(&input(0.0, false, true));
    s.tick(&input(1.0, true, true)); // take-off done, flying to item 2
    let o = s.tick(&input(2.0, false, false));
    assert_eq!(s.paused(), Some(Pause::Override));
    assert!(o.news.unwrap().contains("paused at item 2"));
    assert!(s.tick(&input(3.0, true, false)).reached.is_empty());
    let o = s.tick(&input(4.0, false, true));
    assert_eq!(s.paused(), None);
    assert_eq!(
        o.goal,
        Some(Vec3::new(50.0, 0.0, 20.0)),
        "the same item again"
    );
    assert!(o.news.unwrap().contains("resumed at item 2"));
}

#[test]
fn a_ground_stations_goal_pauses_until_control_is_handed_back() {
    let mut s = Sequencer::new(mission());
    s.tick(&input(0.0, false, true));
    assert!(s.ground_goal().is_some());
    assert_eq!(s.ground_goal(), None, "said once");
    assert!(s.tick(&input(1.0, true, true)).reached.is_empty(), "paused");
    s.tick(&input(2.0, false, false));
    let o = s.tick(&input(3.0, false, true));
    assert_eq!(
        o.goal,
        Some(Vec3::new(1.0, 2.0, 20.0)),
        "the take-off again"
    );
}

#[test]
fn a_land_here_item_lands_at_once_and_an_empty_mission_is_complete() {
    let mut m = mission();
    m.steps = vec![Step {
        seq: 1,
        action: Action::Land { over: None },
    }];
    let mut s = Sequencer::new(m.clone());
    assert!(s.tick(&input(0.0, false, true)).land);
    m.steps.clear();
    let mut s = Sequencer::new(m);
    assert_eq!(
        s.tick(&input(0.0, false, true)).news.as_deref(),
        Some("mission complete")
    );
}

fn land_here() -> Mission {
    let mut m = mission();
    m.steps = vec![Step {
        seq: 6,
        action: Action::Land { over: None },
    }];
    m
}

#[test]
fn a_new_sequencer_never_commands_land_without_control() {
    let mut s = Sequencer::new(land_here());
    // The pilot re-armed in LOITER, MISSION_CURRENT still at the LAND item.
    let o = s.tick(&Input {
        current: Some(6),
        ..input(0.0, false, false)
    });
    assert!(!o.land, "LAND commanded without control: {o:?}");
    assert!(o.set_current.is_none());
    let o = s.tick(&Input {
        current: Some(6),
        ..input(1.0, false, true)
    });
    assert!(o.land, "with control it lands");
}

#[test]
fn a_rebuilt_sequencer_keeps_the_pause() {
    let mut s = Sequencer::new(mission());
    s.tick(&input(0.0, false, true));
    s.tick(&input(1.0, false, false)); // the pilot leaves: paused
    assert_eq!(s.paused(), Some(Pause::Override));
    // Home moved: the same items, re-placed.
    let mut moved = mission();
    moved.steps[0].action = Action::TakeOff { z: 25.0 };
    assert_eq!(
        s.replace(moved, Vec3::new(1.0, 2.0, 0.0), false),
        Replaced::Kept(None),
        "paused: no goal handed out"
    );
    assert_eq!(s.paused(), Some(Pause::Override), "the pause survives");
    assert!(s.tick(&input(2.0, true, false)).reached.is_empty());
    let o = s.tick(&input(3.0, false, true));
    assert_eq!(
        o.goal,
        Some(Vec3::new(1.0, 2.0, 25.0)),
        "re-placed at the resume"
    );
}

#[test]
fn a_re_read_mission_with_the_same_items_keeps_the_step_flown_and_its_timer() {
    let mut s = Sequencer::new(mission());
    s.tick(&input(0.0, false, true));
    s.tick(&input(1.0, true, true)); // take-off done
    s.tick(&input(2.0, true, true)); // item 2, speed, flying to item 4
    s.tick(&input(3.0, true, true)); // at item 4: holding 5 s
    let mut moved = mission();
    moved.steps[3] = wp(4, 101.0, 5.0);
    assert_eq!(s.replace(moved, Vec3::zeros(), false), Replaced::Kept(None));
    assert_eq!(
        s.item(),
        Some(4),
        "the same step, although MISSION_CURRENT says 0"
    );
    assert!(
        s.tick(&input(7.9, true, true)).reached.is_empty(),
        "the same timer"
    );
    let o = s.tick(&input(8.0, true, true));
    assert_eq!(o.reached, vec![(4, "waypoint 2/2 reached".to_string())]);
}

#[test]
fn a_mission_changed_mid_flight_pauses_until_the_mode_is_selected_again() {
    let mut s = Sequencer::new(mission());
    s.tick(&input(0.0, false, true));
    s.tick(&input(1.0, true, true)); // flying to item 2
    let mut other = mission();
    other.steps.remove(2);
    let Replaced::Changed(news) = s.replace(other.clone(), Vec3::zeros(), false) else {
        panic!("not said")
    };
    assert!(news.contains("paused at item 2"), "{news}");
    assert_eq!(s.paused(), Some(Pause::Changed));
    let o = s.tick(&input(2.0, true, true));
    assert_eq!(o, Output::default(), "held, nothing flown");
    s.tick(&input(3.0, false, false));
    let o = s.tick(&Input {
        current: Some(4),
        ..input(4.0, false, true)
    });
    assert_eq!(
        o.goal,
        Some(Vec3::new(100.0, 0.0, 20.0)),
        "from MISSION_CURRENT"
    );
    // With --auto-engage: said, flown from the current item at once.
    let mut s = Sequencer::new(mission());
    s.tick(&input(0.0, false, true));
    assert!(matches!(
        s.replace(other, Vec3::zeros(), true),
        Replaced::Changed(_)
    ));
    let o = s.tick(&Input {
        current: Some(4),
        ..input(1.0, false, true)
    });
    assert_eq!(o.goal, Some(Vec3::new(100.0, 0.0, 20.0)));
}

#[test]
fn a_resume_applies_the_last_speed_change_before_the_resume_item() {
    let mut s = Sequencer::new(mission());
    let o = s.tick(&Input {
        current: Some(4),
        ..input(0.0, false, true)
    });
    assert_eq!(o.speed, Some(4.0), "item 3's DO_CHANGE_SPEED");
    let mut s = Sequencer::new(mission());
    assert_eq!(
        s.tick(&input(0.0, false, true)).speed,
        None,
        "from the start"
    );
}
