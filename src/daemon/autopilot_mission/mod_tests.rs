use super::resend::{RESEND_S, RESENDS};
use super::*;

#[test]
fn land_keeps_the_heading_and_lands_here_yaw_nan_not_north() {
    assert!(LAND_PARAMS[..3].iter().all(|p| *p == 0.0));
    assert!(
        LAND_PARAMS[3..].iter().all(|p| p.is_nan()),
        "{LAND_PARAMS:?}"
    );
}

#[test]
fn a_land_not_taken_is_sent_again_bounded_then_said() {
    let mut l = Resend::new((), 0.0);
    assert_eq!(l.due(0.5, false), Ok(None), "not yet");
    let mut sent = 0;
    let mut t = 1.0;
    loop {
        match l.due(t, false) {
            Ok(Some(())) => sent += 1,
            Ok(None) => {}
            Err(()) => break,
        }
        t += RESEND_S;
        assert!(t < 100.0, "never gives up");
    }
    assert_eq!(sent, RESENDS);
    let mut l = Resend::new((), 0.0);
    assert_eq!(l.due(5.0, true), Ok(None), "taken: never again");
}

#[test]
fn a_failed_download_for_a_new_mission_id_is_asked_again_after_retry_after_s() {
    assert!(!ask_again(true, true, 100.0, 0.0), "still downloading");
    assert!(!ask_again(true, false, RETRY_AFTER_S - 0.1, 0.0));
    assert!(ask_again(true, false, RETRY_AFTER_S, 0.0));
    assert!(!ask_again(false, false, 1000.0, 0.0));
}

#[test]
fn a_local_frame_daemon_downloads_and_refuses_global_items_with_no_global_position() {
    let t = Telemetry::default();
    assert!(!t.anchor.can_place(), "no origin, no world");
    assert!(placeable(&t, true), "the local frame flown: downloaded");
    assert!(!placeable(&t, false));
    let e = no_gps(
        MissionError::Unplaceable {
            seq: 2,
            why: "no origin".into(),
        },
        true,
    );
    assert!(
        refusal_text(&e).contains("item 2 no global position"),
        "{e}"
    );
}
