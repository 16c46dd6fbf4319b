//! Whether the air is beyond the airframe: a multicopter that asks for nearly all of its
//! acceleration through a whole window of [`WINDOW_S`] and still makes less than half the
//! headway its path asks for will not get there in any useful time. It says so, with the air's
//! push as the disturbance estimate has it, and holds where it is ([`hold_at`]) instead of
//! crawling on silently; it flies on once holding takes at most [`ROOM_SHARE`] of `a_max` for a
//! whole window (the air has left room for the path), after a hold that grows with each loss
//! on the same goal, or on a new goal or a hand-back.
//!
//! Judged over fixed windows of [`WINDOW_S`]: air beyond the airframe from some instant on
//! fills the next whole window, so it is said at most `2 WINDOW_S` (8 s) after it began.
//! Pure and allocation-free; a leaf of `control`.

use crate::geometry::Vec3;
use crate::mpc::safety;
use crate::vehicle::{Profile, State};

/// Length of one judging window, seconds.
pub const WINDOW_S: f64 = 4.0;
/// A command at least this share of `a_max` is "all it has".
pub const FULL_SHARE: f64 = 0.9;
/// Share of a window's ticks at full command for the window to count as fighting the air.
pub const FULL_TICKS_SHARE: f64 = 0.75;
/// Headway below this share of what the path asked for is no headway.
pub const HEADWAY_SHARE: f64 = 0.5;
/// A window asking for less than this (metres) judges nothing (at a stop, a slow corner).
pub const MIN_ASKED_M: f64 = 4.0;
/// Holding with commands of at most this share of `a_max` for a whole window leaves room to
/// fly the path again.
pub const ROOM_SHARE: f64 = 0.6;
/// After the n-th loss of headway on one goal the hold lasts at least `WINDOW_S 2^(n-1)`
/// (at most [`MAX_BACKOFF_WINDOWS`] windows) before room ends it: air that leaves room to hold
/// but not to fly is said ever more rarely, not every few seconds.
pub const MAX_BACKOFF_WINDOWS: f64 = 16.0;
/// The position hold's gains: 1/s² on the position error and 1/s on the velocity (a pole pair
/// at about 0.7 rad/s, damped 0.85).
const HOLD_KP: f64 = 0.5;
const HOLD_KD: f64 = 1.2;

/// What a window found.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub enum HeadwayChange {
    /// Nothing new.
    #[default]
    None,
    /// No headway: holding from now.
    Lost(NoHeadway),
    /// Room again: the path is flown again.
    Regained,
    /// The position estimate held still after a small step ([`Headway::pin`]): the path is
    /// flown again from the new estimate.
    Steady,
}

/// The window that found no headway.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoHeadway {
    /// The speed made along the path, m/s.
    pub made_mps: f64,
    /// The speed the path asked for, m/s.
    pub asked_mps: f64,
    /// The air's push as estimated (m/s², z up; `None`: not estimated).
    pub push: Option<Vec3>,
    /// Where the vehicle holds.
    pub hold: Vec3,
}

impl NoHeadway {
    /// The push's magnitude (m/s²) and the compass bearing (degrees) the air blows from.
    pub fn push_from(&self) -> Option<(f64, f64)> {
        push_from(self.push)
    }
}

/// A push's magnitude (m/s²) and the compass bearing (degrees) the air blows from (`None`:
/// not estimated).
pub fn push_from(push: Option<Vec3>) -> Option<(f64, f64)> {
    push.map(|p| {
        let toward = p.y.atan2(p.x).to_degrees();
        (p.norm(), (toward + 180.0).rem_euclid(360.0))
    })
}

/// One judging window's sums.
#[derive(Debug, Clone, Copy)]
struct Window {
    since: f64,
    last: f64,
    progress: f64,
    latest: f64,
    asked_m: f64,
    ticks: u32,
    full: u32,
    roomy: bool,
}

/// One control tick as the judge sees it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Sample {
    /// Simulated seconds.
    pub now: f64,
    /// Where the vehicle is.
    pub pos: Vec3,
    /// Its arc length along the path, metres.
    pub progress: f64,
    /// The speed the path asks for now, m/s (0 while holding).
    pub asked_mps: f64,
    /// The command's magnitude, m/s².
    pub command: f64,
    /// The air's push as estimated, m/s² (`None`: not estimated).
    pub push: Option<Vec3>,
}

/// The judge of headway, one per vehicle.
#[derive(Debug, Clone)]
pub struct Headway {
    a_max: f64,
    window: Option<Window>,
    hold: Option<Vec3>,
    /// When the hold began (simulated seconds) and how many losses of headway this goal saw.
    held_since: f64,
    losses: u32,
    /// The hold is not the air's ([`Headway::pin`]): room in the air does not end it.
    pinned: bool,
    /// When a pinned hold ends by itself (simulated seconds; `None`: only a new goal or a
    /// hand-over ends it).
    steady_at: Option<f64>,
}

impl Headway {
    /// A judge for an airframe of `a_max` (m/s²).
    pub fn new(a_max: f64) -> Self {
        Headway {
            a_max,
            window: None,
            hold: None,
            pinned: false,
            steady_at: None,
            held_since: 0.0,
            losses: 0,
        }
    }

    /// Where the vehicle holds for want of headway (`None`: it flies its path).
    pub fn hold(&self) -> Option<Vec3> {
        self.hold
    }

    /// Forgets everything (no path flown, a new goal, control handed over or back).
    pub fn reset(&mut self) {
        self.window = None;
        self.hold = None;
        self.pinned = false;
        self.steady_at = None;
        self.losses = 0;
    }

    /// No path this tick: the window is dropped; a hold for want of headway ends, a pinned
    /// one stays.
    pub fn no_path(&mut self) {
        self.window = None;
        if !self.pinned {
            self.hold = None;
        }
    }

    /// Holds at `at` whatever the air does, the position estimate having stepped
    /// ([`super::jump`]): until the first tick at or after `steady_at` (simulated seconds),
    /// or with `None` until [`Headway::reset`] (a new goal, control handed over or back). A
    /// hold that waits for a reset keeps waiting whatever later steps say.
    pub fn pin(&mut self, at: Vec3, steady_at: Option<f64>) {
        let waits_for_reset = self.pinned && self.steady_at.is_none();
        self.steady_at = if waits_for_reset { None } else { steady_at };
        self.hold = Some(at);
        self.pinned = true;
        self.window = None;
    }

    /// Holds (still) at least until `until` (simulated seconds): a pinned hold keeps its
    /// point and ends no sooner (one that waits for a reset keeps waiting); otherwise, as
    /// [`Headway::pin`] at `at`.
    pub fn hold_steady(&mut self, at: Vec3, until: f64) {
        if !self.pinned {
            self.pin(at, Some(until));
        } else if let Some(t) = self.steady_at.as_mut() {
            *t = t.max(until);
        }
    }

    /// The shortest hold before room may end it (seconds).
    fn backoff(&self) -> f64 {
        let doublings = self.losses.saturating_sub(1).min(8);
        WINDOW_S * f64::from(1u32 << doublings).min(MAX_BACKOFF_WINDOWS)
    }

    /// One tick, flying the path or holding: a change at the end of a window.
    pub fn tick(&mut self, s: &Sample) -> HeadwayChange {
        if self.pinned && self.steady_at.is_some_and(|t| s.now >= t) {
            self.hold = None;
            self.pinned = false;
            self.steady_at = None;
            self.window = None;
            return HeadwayChange::Steady;
        }
        if self.window.is_some_and(|w| s.progress < w.latest) {
            // Progress never goes back on one path: this is a new plan, judged afresh.
            self.window = None;
        }
        let w = self.window.get_or_insert(Window {
            since: s.now,
            last: s.now,
            progress: s.progress,
            latest: s.progress,
            asked_m: 0.0,
            ticks: 0,
            full: 0,
            roomy: true,
        });
        let dt = (s.now - w.last).clamp(0.0, 1.0);
        w.last = s.now;
        w.latest = s.progress;
        w.asked_m += s.asked_mps.max(0.0) * dt;
        w.ticks += 1;
        if s.command >= FULL_SHARE * self.a_max {
            w.full += 1;
        }
        w.roomy &= s.command <= ROOM_SHARE * self.a_max;
        let span = w.last - w.since;
        if span < WINDOW_S {
            return HeadwayChange::None;
        }
        let w = *w;
        self.window = None;
        match self.hold {
            None => {
                let made = s.progress - w.progress;
                let fighting = f64::from(w.full) >= FULL_TICKS_SHARE * f64::from(w.ticks);
                if w.asked_m >= MIN_ASKED_M && made < HEADWAY_SHARE * w.asked_m && fighting {
                    self.hold = Some(s.pos);
                    self.held_since = s.now;
                    self.losses = self.losses.saturating_add(1);
                    HeadwayChange::Lost(NoHeadway {
                        made_mps: made.max(0.0) / span,
                        asked_mps: w.asked_m / span,
                        push: s.push,
                        hold: s.pos,
                    })
                } else {
                    HeadwayChange::None
                }
            }
            Some(_) if w.roomy && !self.pinned && s.now - self.held_since >= self.backoff() => {
                self.hold = None;
                HeadwayChange::Regained
            }
            Some(_) => HeadwayChange::None,
        }
    }
}

/// The command that holds `state` at `at` against the air's estimated `push` (zero if none),
/// within the profile's limits.
pub fn hold_at(at: &Vec3, state: &State, push: Option<Vec3>, profile: &Profile, dt: f64) -> Vec3 {
    let against = push.unwrap_or_else(Vec3::zeros);
    let acc = (at - state.pos) * HOLD_KP - state.vel * HOLD_KD - against;
    safety::limit(&acc, &state.vel, profile, dt)
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.02;

    /// A vehicle being judged: its clock and its arc length.
    struct Flight {
        h: Headway,
        t: f64,
        s: f64,
    }

    impl Flight {
        fn new() -> Self {
            Flight {
                h: Headway::new(5.0),
                t: 0.0,
                s: 0.0,
            }
        }

        /// Flies `seconds` at `speed` made along the path, `asked` asked, commanding
        /// `command`: the first change seen and how long into these seconds.
        fn fly(
            &mut self,
            seconds: f64,
            speed: f64,
            asked: f64,
            command: f64,
        ) -> (f64, HeadwayChange) {
            let mut found = (f64::NAN, HeadwayChange::None);
            let n = (seconds / DT).round() as usize;
            for k in 0..n {
                self.t += DT;
                self.s += speed * DT;
                let ch = self.h.tick(&Sample {
                    now: self.t,
                    pos: Vec3::new(self.s, 0.0, 30.0),
                    progress: self.s,
                    asked_mps: asked,
                    command,
                    push: Some(Vec3::new(-4.2, 0.0, 0.0)),
                });
                if ch != HeadwayChange::None && found.1 == HeadwayChange::None {
                    found = ((k + 1) as f64 * DT, ch);
                }
            }
            found
        }
    }

    #[test]
    fn full_command_at_a_third_of_the_asked_speed_is_said_within_two_windows_and_held() {
        let mut f = Flight::new();
        // Flying well for 10 s, then a headwind: 2.6 of 8 m/s at full command.
        assert_eq!(f.fly(10.0, 8.0, 8.0, 3.0).1, HeadwayChange::None);
        let (after, lost) = f.fly(12.0, 2.6, 8.0, 5.0);
        let HeadwayChange::Lost(n) = lost else {
            panic!("{lost:?}")
        };
        assert!(after <= 2.0 * WINDOW_S, "{after}");
        assert!(
            (n.made_mps - 2.6).abs() < 0.1 && (n.asked_mps - 8.0).abs() < 0.1,
            "{n:?}"
        );
        let (push, from) = n.push_from().unwrap_or_default();
        assert!(
            (push - 4.2).abs() < 1e-9 && (from - 0.0).abs() < 1e-9,
            "{push} {from}"
        );
        assert_eq!(f.h.hold(), Some(n.hold));
    }

    #[test]
    fn a_slow_start_or_a_corner_is_not_a_loss_of_headway() {
        let mut f = Flight::new();
        // Full command but the speed made is what was asked: accelerating, not fighting.
        assert_eq!(f.fly(20.0, 6.0, 8.0, 5.0).1, HeadwayChange::None);
        // Slow and at full command, but asked for almost nothing: a stop.
        f.h.reset();
        assert_eq!(f.fly(20.0, 0.1, 0.5, 5.0).1, HeadwayChange::None);
        // Slow, not at full command: the controller is not fighting the air.
        f.h.reset();
        assert_eq!(f.fly(20.0, 1.0, 8.0, 3.0).1, HeadwayChange::None);
        assert_eq!(f.h.hold(), None);
    }

    #[test]
    fn a_new_plan_starts_the_window_afresh() {
        let mut f = Flight::new();
        assert_eq!(f.fly(3.0, 8.0, 8.0, 5.0).1, HeadwayChange::None);
        // A replan: the new path's arc length starts again from 0, which is no loss of headway.
        f.s = 0.0;
        assert_eq!(f.fly(3.0, 8.0, 8.0, 5.0).1, HeadwayChange::None);
        assert_eq!(f.h.hold(), None);
    }

    #[test]
    fn a_pinned_hold_ends_only_on_a_reset() {
        let mut f = Flight::new();
        f.h.pin(Vec3::new(1.0, 2.0, 30.0), None);
        // A later small step does not shorten a hold that waits for the pilot.
        f.h.pin(Vec3::new(1.0, 2.0, 30.0), Some(f.t + 1.0));
        assert_eq!(f.fly(20.0, 0.0, 0.0, 0.5).1, HeadwayChange::None);
        assert_eq!(f.h.hold(), Some(Vec3::new(1.0, 2.0, 30.0)));
        // No path for a while (a plan failed): still held.
        f.h.no_path();
        assert_eq!(f.h.hold(), Some(Vec3::new(1.0, 2.0, 30.0)));
        f.h.reset();
        assert_eq!(f.h.hold(), None);
    }

    #[test]
    fn a_hold_pinned_until_steady_ends_at_its_time_and_a_new_step_starts_it_again() {
        let mut f = Flight::new();
        let at = Vec3::new(1.0, 2.0, 30.0);
        f.h.pin(at, Some(f.t + 5.0));
        assert_eq!(f.fly(3.0, 0.0, 0.0, 4.5).1, HeadwayChange::None);
        // Another step 3 s in: five seconds from it.
        f.h.pin(at, Some(f.t + 5.0));
        let (after, steady) = f.fly(10.0, 0.0, 0.0, 4.5);
        assert_eq!(steady, HeadwayChange::Steady);
        assert!((after - 5.0).abs() < 0.05, "{after}");
        assert_eq!(f.h.hold(), None);
    }

    #[test]
    fn air_that_leaves_room_to_hold_but_not_to_fly_is_said_ever_more_rarely() {
        let mut f = Flight::new();
        let mut held_for = Vec::new();
        for _ in 0..4 {
            let (lost_after, lost) = f.fly(12.0, 1.0, 8.0, 5.0);
            assert!(matches!(lost, HeadwayChange::Lost(_)));
            // Room to hold at once: the hold lasts at least the back-off.
            let mut t = 12.0 - lost_after;
            while f.fly(0.02, 0.0, 0.0, 1.0).1 != HeadwayChange::Regained {
                t += 0.02;
                assert!(t < 200.0);
            }
            held_for.push(t);
        }
        // At least 4, 8, 16 and 32 s: the n-th hold lasts the back-off at least.
        for (i, held) in held_for.iter().enumerate() {
            assert!(*held >= WINDOW_S * f64::from(1u32 << i), "{held_for:?}");
        }
        // A new goal starts the back-off again.
        f.h.reset();
        assert!(matches!(
            f.fly(12.0, 1.0, 8.0, 5.0).1,
            HeadwayChange::Lost(_)
        ));
        let (after, back) = f.fly(12.0, 0.0, 0.0, 1.0);
        assert_eq!(back, HeadwayChange::Regained);
        assert!(after <= 2.0 * WINDOW_S, "{after}");
    }

    #[test]
    fn holding_with_room_to_spare_for_a_whole_window_flies_on() {
        let mut f = Flight::new();
        assert!(matches!(
            f.fly(12.0, 1.0, 8.0, 5.0).1,
            HeadwayChange::Lost(_)
        ));
        // Still fighting while held: stays held.
        assert_eq!(f.fly(12.0, 0.0, 0.0, 4.0).1, HeadwayChange::None);
        let (after, back) = f.fly(12.0, 0.0, 0.0, 1.0);
        assert_eq!(back, HeadwayChange::Regained);
        assert!(after <= 2.0 * WINDOW_S, "{after}");
        assert_eq!(f.h.hold(), None);
    }

    #[test]
    fn the_hold_pulls_back_to_its_point_against_the_push_within_the_limit() {
        let p = Profile::multicopter();
        let s = State {
            pos: Vec3::new(3.0, 0.0, 30.0),
            vel: Vec3::zeros(),
        };
        let push = Some(Vec3::new(2.0, 0.0, 0.0));
        let a = hold_at(&Vec3::new(0.0, 0.0, 30.0), &s, push, &p, 0.02);
        assert!(a.x < -2.0 && a.norm() <= p.a_max + 1e-9, "{a:?}");
        let far = hold_at(&Vec3::new(-500.0, 0.0, 30.0), &s, push, &p, 0.02);
        assert!(far.norm() <= p.a_max + 1e-9 && far.iter().all(|c| c.is_finite()));
    }
}
