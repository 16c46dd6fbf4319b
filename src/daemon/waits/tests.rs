use super::*;

/// Runs rounds every `dt` from `from` to `to` raising `wait` while `on(t)`; the sayings.
fn run(
    w: &mut Waits,
    wait: Wait,
    (from, to, dt): (f64, f64, f64),
    on: impl Fn(f64) -> bool,
) -> Vec<Saying> {
    let mut said = Vec::new();
    let n = ((to - from) / dt).round() as usize;
    for k in 0..=n {
        let t = from + dt * k as f64;
        if on(t) {
            w.raise(wait, t);
        }
        said.extend(w.next(t));
    }
    said
}

#[test]
fn a_wait_is_said_on_entry_every_10_s_and_once_when_it_ends() {
    let mut w = Waits::default();
    let origin = Wait::EkfOrigin {
        unanswered: 3,
        local_in: None,
    };
    let said = run(&mut w, origin, (5.0, 50.0, 0.1), |t| t < 40.0);
    let moments: Vec<_> = said.iter().map(|s| (s.moment, s.waited.round())).collect();
    assert_eq!(
        moments,
        [
            (Moment::Entered, 1.0),
            (Moment::Still, 11.0),
            (Moment::Still, 21.0),
            (Moment::Still, 31.0),
            (Moment::Ended, 35.0),
        ]
    );
    assert!(said.iter().all(|s| (s.since - 5.0).abs() < 1e-9));
    assert_eq!(
        said[1].text(None),
        "skylane: waiting 11 s for EKF origin, asked 3x"
    );
    assert!(
        said[1].journal("").contains("3 requests unanswered"),
        "{}",
        said[1].journal("")
    );
    assert_eq!(
        said[4].text(None),
        "skylane: waited 35 s for EKF origin, over"
    );
    assert!(!w.waiting(origin.slot()));
}

#[test]
fn a_wait_over_before_it_was_said_is_not_said_and_one_saying_leaves_per_gap() {
    let mut w = Waits::default();
    // A plan that comes at once is not news.
    w.raise(Wait::NoPlan(NoPlan::Planning), 0.0);
    assert_eq!(w.next(0.0), None);
    assert_eq!(w.next(0.5), None, "over after 0.5 s, never said");
    assert_eq!(w.next(5.0), None);
    // Two at once: the second waits its turn.
    w.raise(Wait::Autopilot, 10.0);
    w.raise(Wait::Fence(FenceStage::Download), 10.0);
    assert_eq!(w.next(10.0), None, "not before ENTER_AFTER_S");
    w.raise(Wait::Autopilot, 11.0);
    w.raise(Wait::Fence(FenceStage::Download), 11.0);
    assert_eq!(w.next(11.0).map(|s| s.wait), Some(Wait::Autopilot));
    w.raise(Wait::Autopilot, 11.5);
    w.raise(Wait::Fence(FenceStage::Download), 11.5);
    assert_eq!(w.next(11.5), None, "one saying per TEXT_GAP_S");
    // The fence is read before its turn: nothing is said of it.
    w.raise(Wait::Autopilot, 12.0);
    assert_eq!(w.next(12.0), None, "the fence ended unsaid");
    // Raised again before its end is said: the same wait, from when it began.
    let mut w = Waits::default();
    w.raise(Wait::NoPlan(NoPlan::Planning), 0.0);
    w.raise(Wait::NoPlan(NoPlan::Planning), 1.0);
    assert_eq!(w.next(1.0).map(|s| s.moment), Some(Moment::Entered));
    w.raise(Wait::Autopilot, 1.2);
    assert_eq!(w.next(1.2), None, "the plan's end waits for the gap");
    w.raise(Wait::NoPlan(NoPlan::Failed), 1.5);
    w.raise(Wait::Autopilot, 1.5);
    assert_eq!(w.next(1.5), None);
    w.raise(Wait::NoPlan(NoPlan::Failed), 2.2);
    w.raise(Wait::Autopilot, 2.2);
    assert_eq!(w.next(2.2).map(|s| s.wait), Some(Wait::Autopilot));
    w.raise(Wait::NoPlan(NoPlan::Failed), 11.0);
    w.raise(Wait::Autopilot, 11.0);
    let s = w.next(11.0).unwrap();
    assert_eq!(
        (s.wait, s.moment, s.since),
        (Wait::NoPlan(NoPlan::Failed), Moment::Still, 0.0),
        "said again 10 s after its entry, with its new detail"
    );
}

#[test]
fn what_a_loop_sees_raises_the_root_cause_only() {
    let mut w = Waits::default();
    let seen = Seen {
        heard: true,
        origin: Some((4, None)),
        fence: Some(FenceStage::Download),
        no_plan: Some(NoPlan::NoGoal),
        ..Seen::default()
    };
    w.raise_seen(&seen, 0.0);
    w.raise_seen(&seen, 1.0);
    let s = w.next(1.0).unwrap();
    assert!(
        matches!(s.wait, Wait::EkfOrigin { unanswered: 4, .. }),
        "{s:?}"
    );
    assert!(
        !w.waiting(Wait::Fence(FenceStage::Download).slot()),
        "no fence before the origin"
    );
    assert!(
        !w.waiting(Wait::NoPlan(NoPlan::NoGoal).slot()),
        "no plan before the origin"
    );
    let mut w = Waits::default();
    w.raise_seen(&Seen::default(), 0.0);
    assert_eq!(w.next(0.0), None);
    assert!(w.waiting(Wait::Autopilot.slot()));
    let seen = Seen {
        heard: true,
        fence: Some(FenceStage::Limits),
        overridden: Some("GUIDED"),
        ..Seen::default()
    };
    w.raise_seen(&seen, 0.5);
    assert_eq!(w.next(0.5), None);
    assert!(w.waiting(Wait::Fence(FenceStage::Limits).slot()));
    assert!(w.waiting(Wait::Override("GUIDED").slot()));
    assert!(!w.waiting(Wait::Autopilot.slot()));
}

#[test]
fn every_wait_has_its_own_slot_and_every_text_fits_a_statustext() {
    let all = [
        Wait::Autopilot,
        Wait::TelemetryRate(999.4),
        Wait::EkfOrigin {
            unanswered: 9999,
            local_in: Some(9.0),
        },
        Wait::Fence(FenceStage::Download),
        Wait::Fence(FenceStage::Limits),
        Wait::NoPlan(NoPlan::NoGoal),
        Wait::NoPlan(NoPlan::GoalRefused),
        Wait::NoPlan(NoPlan::Planning),
        Wait::NoPlan(NoPlan::Failed),
        Wait::Override("OFFBOARD"),
        Wait::Mission(MissionWait::Download),
        Wait::Mission(MissionWait::Refused(65535)),
        Wait::Mission(MissionWait::Paused(65535)),
    ];
    let mut seen = [false; SLOTS];
    for w in all {
        seen[w.slot()] = true;
        for moment in [Moment::Entered, Moment::Still, Moment::Ended] {
            let s = Saying {
                wait: w,
                moment,
                since: 0.0,
                waited: 999.0,
            };
            let text = s.text(None);
            assert!(text.len() <= TEXT_MAX, "{text}");
            assert!(
                !text.ends_with(' ') && text.starts_with("skylane: "),
                "{text}"
            );
            assert!(s.text(Some(255)).len() <= TEXT_MAX);
            assert!(!s.journal("vehicle 3: ").is_empty());
        }
    }
    assert!(seen.iter().all(|&s| s), "every slot used: {seen:?}");
    let long = Saying {
        wait: Wait::EkfOrigin {
            unanswered: 9999,
            local_in: None,
        },
        moment: Moment::Still,
        since: 0.0,
        waited: 99_999.0,
    };
    assert_eq!(long.text(Some(200)).len(), TEXT_MAX, "cut, not overflowed");
}

#[test]
fn the_missions_waits_are_said_and_replace_waiting_for_a_goal() {
    for w in [
        MissionWait::Download,
        MissionWait::Refused(4),
        MissionWait::Paused(3),
    ] {
        assert_eq!(MissionWait::from_u32(MissionWait::to_u32(Some(w))), Some(w));
    }
    assert_eq!(MissionWait::from_u32(0), None);
    let mut w = Waits::default();
    let seen = Seen {
        heard: true,
        no_plan: Some(NoPlan::NoGoal),
        mission: Some(MissionWait::Refused(4)),
        ..Seen::default()
    };
    w.raise_seen(&seen, 0.0);
    w.raise_seen(&seen, 1.5);
    let s = w.next(1.5).expect("said on entry");
    assert_eq!(s.wait, Wait::Mission(MissionWait::Refused(4)));
    assert!(
        s.journal("").contains("item 4 refused"),
        "{}",
        s.journal("")
    );
    assert!(
        !w.waiting(Wait::NoPlan(NoPlan::NoGoal).slot()),
        "no 'waiting for a goal'"
    );
}
