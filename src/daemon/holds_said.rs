//! What the daemon says when a vehicle holds: the air leaves it no headway, and when it flies
//! on ([`crate::control::headway`]); the position estimate stepped ([`crate::control::jump`]);
//! the estimator reports a deviation beyond what the buffer holds
//! ([`crate::control::uncertain`]), or sends no report to judge by; the vehicle was pushed
//! beyond the margin its buffer leaves ([`crate::control::off_path`]). A journal line with the figures, a STATUSTEXT to every
//! peer, and the `no_headway`, `position_jumps`, `uncertain` and `holds_ended` counters; and
//! (a journal line) the air's push skylane takes over with from the autopilot's lean.

use std::sync::atomic::Ordering;

use mavlink::dialects::ardupilotmega::MavSeverity;
use tokio::sync::mpsc;

use super::{Outgoing, Shared};
use crate::control::Events;
use crate::control::headway::{self, HeadwayChange, NoHeadway, ROOM_SHARE, WINDOW_S};
use crate::control::jump::{FLY_ON_SHARE, PositionStep, REPORTED_WITHIN_S, STEADY_S, StepHold};
use crate::control::off_path::{self, OffPathChange};
use crate::control::streams::ESTIMATOR_UNHEARD_S;
use crate::control::uncertain::UncertainChange;
use crate::geometry::Vec3;

/// What the journal says of a vehicle that cannot stop for a doubtful estimate.
const NOT_HELD: &str = "not held (this vehicle cannot stop): the pilot should judge the estimate";

/// Says what `ev` holds of the holds for the vehicle `who` names ("" for a goto mission's one
/// vehicle).
pub(super) fn report(shared: &Shared, out: &mpsc::Sender<Outgoing>, ev: &Events, who: &str) {
    if let Some(PositionStep {
        step,
        hold,
        reported,
    }) = ev.position_jump
    {
        shared
            .counters
            .position_jumps
            .fetch_add(1, Ordering::Relaxed);
        tracing::warn!("{who}{}", jump_journal(&step, hold, reported));
        let then = match hold {
            StepHold::NotHeld => "",
            StepHold::UntilSteady | StepHold::UntilPilot => ", holding",
        };
        let text = format!("skylane: position jumped {:.1} m{then}", step.norm());
        shared.say(out, MavSeverity::MAV_SEVERITY_WARNING, &text);
    }
    if ev.estimator_reset {
        tracing::warn!(
            "{who}the autopilot reports an estimator reset (ODOMETRY reset_counter changed); a \
             position step within {REPORTED_WITHIN_S} s of it is that reset"
        );
    }
    if ev.estimator_unheard {
        tracing::warn!(
            "{who}the autopilot sends no estimator report (PX4 ODOMETRY, ArduPilot \
             EKF_STATUS_REPORT), asked for {ESTIMATOR_UNHEARD_S} s: an uncertain or lost \
             position estimate will not be seen or held for"
        );
        let text = "skylane: no estimator report, accuracy unjudged";
        shared.say(out, MavSeverity::MAV_SEVERITY_WARNING, text);
    }
    match ev.uncertain {
        UncertainChange::None => {}
        UncertainChange::Started { .. } | UncertainChange::Lost => {
            shared.counters.uncertain.fetch_add(1, Ordering::Relaxed);
            let holds = shared.config.profile().kind == crate::vehicle::ProfileKind::Multicopter;
            let (line, what) = match ev.uncertain {
                UncertainChange::Started {
                    sigma_m,
                    limit_m,
                    sigmas,
                } => (
                    uncertain_journal(sigma_m, limit_m, sigmas, holds),
                    format!("position uncertain {sigma_m:.1}m"),
                ),
                _ => (lost_journal(holds), "EKF has no position".to_string()),
            };
            tracing::warn!("{who}{line}");
            let then = if holds { ", holding" } else { "" };
            let text = format!("skylane: {what}{then}");
            shared.say(out, MavSeverity::MAV_SEVERITY_WARNING, &text);
        }
        UncertainChange::Ended { sigma_m } => {
            let now = match sigma_m {
                Some(s) => format!(
                    "the estimator's deviation is back to {s:.1} m, within what the buffer holds"
                ),
                None => "the autopilot's EKF has a horizontal position again".to_string(),
            };
            tracing::info!("{who}{now}: flying on after {STEADY_S} s of it");
        }
    }
    if let Some(push) = ev.push_at_takeover {
        let a_max = shared.config.profile().a_max;
        tracing::info!("{who}{}", takeover_journal(push, a_max));
    }
    match ev.off_path {
        OffPathChange::None => {}
        OffPathChange::Beyond {
            off_m,
            margin_m,
            push,
        } => {
            shared.counters.off_path.fetch_add(1, Ordering::Relaxed);
            let a_max = shared.config.profile().a_max;
            tracing::warn!("{who}{}", off_path_journal(off_m, margin_m, push, a_max));
            let text = off_path_statustext(off_m, push);
            shared.say(out, MavSeverity::MAV_SEVERITY_WARNING, &text);
        }
        OffPathChange::Back => tracing::info!(
            "{who}back near the path for {STEADY_S} s (within a quarter of the planning buffer)"
        ),
    }
    match &ev.headway {
        HeadwayChange::None => {}
        HeadwayChange::Lost(n) => {
            shared.counters.no_headway.fetch_add(1, Ordering::Relaxed);
            tracing::warn!("{who}{}", journal(n, shared.config.profile().a_max));
            shared.say(out, MavSeverity::MAV_SEVERITY_WARNING, &statustext(n));
        }
        HeadwayChange::Regained => {
            shared.counters.holds_ended.fetch_add(1, Ordering::Relaxed);
            tracing::info!(
                "{who}the air leaves room again (holding took at most {:.0} % of a_max for {WINDOW_S} s): flying the path",
                ROOM_SHARE * 100.0
            );
            let text = "skylane: headway back, flying on";
            shared.say(out, MavSeverity::MAV_SEVERITY_NOTICE, text);
        }
        HeadwayChange::Steady => {
            shared.counters.holds_ended.fetch_add(1, Ordering::Relaxed);
            tracing::info!(
                "{who}the position estimate held still (and within what the buffer holds) for {STEADY_S} s: flying the path on from it"
            );
            let text = "skylane: position steady, flying on";
            shared.say(out, MavSeverity::MAV_SEVERITY_NOTICE, text);
        }
    }
}

/// The journal's line for a step of the position estimate.
fn jump_journal(step: &Vec3, hold: StepHold, reported: bool) -> String {
    let then = match hold {
        StepHold::UntilSteady => format!(
            "holding where it is now said to be; within {:.0} % of the planning buffer, the \
             path is flown on from the new estimate after {STEADY_S} s without a further step",
            FLY_ON_SHARE * 100.0
        ),
        StepHold::UntilPilot => format!(
            "over {:.0} % of the planning buffer: holding where it is now said to be until a \
             new goal or the pilot",
            FLY_ON_SHARE * 100.0
        ),
        StepHold::NotHeld => NOT_HELD.to_string(),
    };
    let cause = if reported {
        "the autopilot reports it as its estimator's reset (ODOMETRY reset_counter), which \
         does not say which estimate is right: an EKF resets to a glitching GPS too"
    } else {
        "a GPS glitch or an EKF reset; which estimate is right cannot be told"
    };
    format!(
        "the position estimate stepped {:.1} m (north {:.1}, east {:.1}, up {:.1}) between two \
         samples, beyond what the velocity explains: {cause}; {then}",
        step.norm(),
        step.x,
        step.y,
        step.z
    )
}

/// The journal's line for an estimate gone uncertain.
fn uncertain_journal(sigma_m: f64, limit_m: f64, sigmas: f64, holds: bool) -> String {
    let then = if holds {
        format!(
            "holding where it is said to be until the deviation is back within that for \
             {STEADY_S} s (a new goal holds too; the pilot may take over)"
        )
    } else {
        NOT_HELD.to_string()
    };
    format!(
        "the position estimate is uncertain: the autopilot reports a horizontal deviation of \
         {sigma_m:.1} m (ODOMETRY's covariance), and {sigmas} of them are more than {:.0} % \
         of the planning buffer (the most it holds: {limit_m:.1} m); {then}",
        FLY_ON_SHARE * 100.0
    )
}

/// The journal's line for an EKF without a horizontal position.
fn lost_journal(holds: bool) -> String {
    let then = if holds {
        format!(
            "holding where it was last said to be until it has one again for {STEADY_S} s \
             (the autopilot's own failsafe may take over; the pilot may)"
        )
    } else {
        NOT_HELD.to_string()
    };
    format!(
        "the position estimate is uncertain: the autopilot's EKF reports no horizontal \
         position (EKF_STATUS_REPORT: neither the relative nor the absolute one, as an \
         ArduPilot EKF without GPS for 7 s does); {then}"
    )
}

/// The journal's line for a loss of headway.
fn journal(n: &NoHeadway, a_max: f64) -> String {
    let air = air_words(n.push, a_max);
    format!(
        "the air is beyond the airframe: at full command the vehicle made {:.1} m/s of the \
         {:.1} m/s its path asks for over {WINDOW_S} s; {air}; holding at {} until holding \
         takes at most {:.0} % of a_max for {WINDOW_S} s, a new goal or the pilot",
        n.made_mps,
        n.asked_mps,
        skylane_model::show::point(&n.hold),
        ROOM_SHARE * 100.0
    )
}

/// The journal's words for the air's push (the disturbance estimate) against `a_max`.
fn air_words(push: Option<Vec3>, a_max: f64) -> String {
    match headway::push_from(push) {
        Some((push, from)) => format!(
            "the air pushes {push:.2} m/s² from {from:.0}° (the disturbance estimate; a_max {a_max} m/s²)"
        ),
        None => "the air's push is not estimated (mpc.disturbance_bandwidth 0)".to_string(),
    }
}

/// The journal's line for taking over from the autopilot's own controller with the push its
/// lean showed.
fn takeover_journal(push: Vec3, a_max: f64) -> String {
    format!(
        "taking over from the autopilot's own control with {} as its lean showed it (from \
         ATTITUDE), not from zero",
        air_words(Some(push), a_max)
    )
}

/// The journal's line for a vehicle pushed beyond its margin.
fn off_path_journal(off_m: f64, margin_m: f64, push: Option<Vec3>, a_max: f64) -> String {
    format!(
        "the margin cannot be kept: the vehicle is {off_m:.1} m from its path, more than the \
         {margin_m:.1} m half the planning buffer leaves; {}; flying on: the pilot should \
         judge the air (said again after {STEADY_S} s within {:.1} m of the path)",
        air_words(push, a_max),
        off_path::BACK_SHARE * margin_m / FLY_ON_SHARE
    )
}

/// The STATUSTEXT for a vehicle pushed beyond its margin (at most 50 characters).
fn off_path_statustext(off_m: f64, push: Option<Vec3>) -> String {
    match headway::push_from(push) {
        Some((push, from)) => {
            format!("skylane: {off_m:.1}m off path; air {push:.1}m/s2 from {from:.0}")
        }
        None => format!("skylane: {off_m:.1}m off path, margin lost"),
    }
}

/// The STATUSTEXT for a loss of headway (at most 50 characters).
fn statustext(n: &NoHeadway) -> String {
    match n.push_from() {
        Some((push, from)) => {
            format!("skylane: no headway, hold; air {push:.1}m/s2 from {from:.0}")
        }
        None => "skylane: no headway against the air, holding".to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_statustext_names_the_push_and_where_the_air_blows_from_within_50_characters() {
        let n = NoHeadway {
            made_mps: 2.6,
            asked_mps: 8.0,
            push: Some(Vec3::new(-2.97, -2.97, 0.0)),
            hold: Vec3::new(1.0, 2.0, 30.0),
        };
        let text = statustext(&n);
        assert_eq!(text, "skylane: no headway, hold; air 4.2m/s2 from 45");
        assert!(text.len() <= 50);
        let unknown = statustext(&NoHeadway { push: None, ..n });
        assert!(unknown.len() <= 50, "{unknown}");
        let line = journal(&n, 5.0);
        let jump = jump_journal(&Vec3::new(20.0, 0.0, 0.0), StepHold::UntilPilot, true);
        assert!(
            jump.contains("reports it as its estimator's reset"),
            "{jump}"
        );
        assert!(jump.contains("stepped 20.0 m (north 20.0"), "{jump}");
        assert!(lost_journal(true).contains("no horizontal position"));
        let unsure = uncertain_journal(3.1, 2.5, 3.0, true);
        assert!(
            unsure.contains("deviation of 3.1 m") && unsure.contains("2.5 m"),
            "{unsure}"
        );
        assert!("skylane: position uncertain 12.3m, holding".len() <= 50);
        let small = jump_journal(&Vec3::new(0.0, 5.0, 0.0), StepHold::UntilSteady, false);
        assert!(small.contains("flown on from the new estimate"), "{small}");
        assert!(
            line.contains("made 2.6 m/s of the 8.0 m/s") && line.contains("from 45°"),
            "{line}"
        );
    }

    #[test]
    fn off_its_path_the_words_carry_the_distance_the_margin_and_the_air() {
        let push = Some(Vec3::new(0.0, -3.2, 0.0));
        let text = off_path_statustext(123.4, push);
        assert_eq!(text, "skylane: 123.4m off path; air 3.2m/s2 from 90");
        assert!(off_path_statustext(123.4, None).len() <= 50);
        let line = off_path_journal(8.1, 7.5, push, 5.0);
        assert!(
            line.contains("8.1 m from its path, more than the 7.5 m")
                && line.contains("from 90°")
                && line.contains("within 3.8 m"),
            "{line}"
        );
    }

    #[test]
    fn taking_over_the_journal_names_the_push_read_from_the_lean() {
        let line = takeover_journal(Vec3::new(0.0, 2.7, 0.0), 5.0);
        assert!(
            line.contains("pushes 2.70 m/s² from 270°") && line.contains("ATTITUDE"),
            "{line}"
        );
    }
}
