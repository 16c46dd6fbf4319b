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
            (Moment::Entered, 0.0),
            (Moment::Still, 10.0),
            (Moment::Still, 20.0),
            (Moment::Still, 30.0),
            (Moment::Ended, 35.0),
        ]
    );
    assert!(said.iter().all(|s| (s.since - 5.0).abs() < 1e-9));
    assert_eq!(
        said[1].text(None),
        "skylane: waiting 10 s for EKF origin, asked 3x"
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
    w.raise(Wait::Autopilot, 0.0);
    w.raise(Wait::Fence(FenceStage::Download), 0.0);
    let first = w.next(0.0).map(|s| s.wait);
    assert_eq!(first, Some(Wait::Autopilot));
    // The fence's entry waits its turn: the fence is read in the meantime.
    w.raise(Wait::Autopilot, 0.5);
    assert_eq!(w.next(0.5), None, "one saying per TEXT_GAP_S");
    w.raise(Wait::Autopilot, 1.0);
    assert_eq!(w.next(1.0), None, "the fence ended unsaid: nothing");
    // Raised again before its end is said: the same wait, from when it began.
    let mut w = Waits::default();
    w.raise(Wait::NoPlan(NoPlan::Planning), 0.0);
    assert_eq!(w.next(0.0).map(|s| s.moment), Some(Moment::Entered));
    w.raise(Wait::Autopilot, 0.2);
    assert_eq!(w.next(0.2), None, "the plan's end waits for the gap");
    w.raise(Wait::NoPlan(NoPlan::Failed), 1.0);
    w.raise(Wait::Autopilot, 1.0);
    let s = w.next(1.0).unwrap();
    assert_eq!((s.wait, s.moment), (Wait::Autopilot, Moment::Entered));
    w.raise(Wait::NoPlan(NoPlan::Failed), 10.0);
    w.raise(Wait::Autopilot, 10.0);
    let s = w.next(10.0).unwrap();
    assert_eq!(
        (s.wait, s.moment, s.since),
        (Wait::NoPlan(NoPlan::Failed), Moment::Still, 0.0)
    );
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
