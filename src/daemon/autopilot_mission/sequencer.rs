//! Which mission step is flown, pure: a [`Mission`]'s steps one after another, each step's
//! point handed out as the goal (the planner, the fence and the control loop fly it as any
//! goal), its arrival (the control loop's "goal reached") closed by the step's hold or loiter
//! time, a take-off's climb, a speed change at once, RTL and LAND by the stack's LAND once
//! over the spot. Leaving the control mode pauses it (an override: no step ends while paused)
//! and selecting it again resumes the same step; so does a goal from a ground station
//! ([`Pause::GroundGoal`]), until the pilot hands control back. Time is passed in.

use crate::geometry::Vec3;
use crate::mission::{Action, Mission};

/// Why the mission is paused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pause {
    /// The pilot (or a failsafe) left the control mode.
    Override,
    /// A goal from a ground station is flown instead.
    GroundGoal,
    /// The mission on the autopilot changed while it was flown.
    Changed,
}

/// What a re-read mission did to the one flown ([`Sequencer::replace`]).
#[derive(Debug, Clone, PartialEq)]
pub enum Replaced {
    /// The same items (only home or the origin moved): the step flown is kept, its point
    /// placed anew (a new goal if it is being flown to).
    Kept(Option<Vec3>),
    /// Other items while flying: paused (or, with `--auto-engage`, flown from the
    /// autopilot's current item); what to say.
    Changed(String),
    /// Not flying yet (or done): the new mission is flown from the autopilot's current item,
    /// a pause kept.
    New,
}

/// What the sequencer sees each tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Input {
    /// Simulated seconds.
    pub now: f64,
    /// Where the vehicle is (world).
    pub pos: Vec3,
    /// The control loop reached the goal handed out.
    pub reached: bool,
    /// Armed and in the stack's control mode (OFFBOARD, GUIDED).
    pub in_control: bool,
    /// The autopilot's current item (`MISSION_CURRENT.seq`), if heard.
    pub current: Option<u16>,
}

/// What to do this tick.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Output {
    /// A new goal to fly.
    pub goal: Option<Vec3>,
    /// Items done: their numbers and what to say ("waypoint 3/6 reached").
    pub reached: Vec<(u16, String)>,
    /// The autopilot's next current item (MISSION_SET_CURRENT).
    pub set_current: Option<u16>,
    /// A new cruise speed, m/s.
    pub speed: Option<f64>,
    /// Command the stack's LAND now.
    pub land: bool,
    /// Something to journal and say.
    pub news: Option<String>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    /// Not started (waiting for the first tick).
    Idle,
    /// Flying to the step's goal.
    Going(Vec3),
    /// Arrived, holding until then.
    Holding(f64),
    /// LAND commanded, or past the last step.
    Done,
}

/// The mission being flown.
#[derive(Debug, Clone)]
pub struct Sequencer {
    mission: Mission,
    at: usize,
    phase: Phase,
    paused: Option<Pause>,
    was_in_control: bool,
}

impl Sequencer {
    /// Flies `mission`, from the autopilot's current item at the first tick.
    pub fn new(mission: Mission) -> Self {
        Sequencer {
            mission,
            at: 0,
            phase: Phase::Idle,
            paused: None,
            was_in_control: false,
        }
    }

    /// The mission flown.
    pub fn mission(&self) -> &Mission {
        &self.mission
    }

    /// Why it is paused, if it is.
    pub fn paused(&self) -> Option<Pause> {
        self.paused
    }

    /// True once LAND was commanded or the last step is done.
    pub fn done(&self) -> bool {
        self.phase == Phase::Done
    }

    /// The item number being flown (`None` before the start and once done).
    pub fn item(&self) -> Option<u16> {
        match self.phase {
            Phase::Going(_) | Phase::Holding(_) => self.mission.steps.get(self.at).map(|s| s.seq),
            Phase::Idle | Phase::Done => None,
        }
    }

    /// The same items as `other` (numbers and commands): only their points may differ.
    fn same_items(&self, other: &Mission) -> bool {
        let a = &self.mission.steps;
        let b = &other.steps;
        a.len() == b.len()
            && a.iter().zip(b).all(|(x, y)| {
                x.seq == y.seq
                    && std::mem::discriminant(&x.action) == std::mem::discriminant(&y.action)
            })
    }

    /// A re-read `mission` replaces the one flown, from `pos`. Never restarts silently from a
    /// possibly stale MISSION_CURRENT: the same items keep the step flown (and its timers);
    /// other items mid-flight pause until the pilot selects the control mode again, or with
    /// `auto_engage` are flown from the autopilot's current item (said first).
    pub fn replace(&mut self, mission: Mission, pos: Vec3, auto_engage: bool) -> Replaced {
        let flying = matches!(self.phase, Phase::Going(_) | Phase::Holding(_));
        if self.same_items(&mission) {
            self.mission = mission;
            if let Phase::Going(_) = self.phase {
                let g = self.goal_of(pos).unwrap_or(pos);
                self.phase = Phase::Going(g);
                // Paused: handed out at the resume (a ground station's goal stays flown).
                if self.paused.is_none() {
                    return Replaced::Kept(Some(g));
                }
            }
            return Replaced::Kept(None);
        }
        let item = self.item().unwrap_or(0);
        self.mission = mission;
        self.at = 0;
        if !flying {
            self.phase = Phase::Idle;
            return Replaced::New;
        }
        self.phase = Phase::Idle;
        if self.paused.is_some() {
            // Already paused (the pilot's or a ground station's): it stays so, and resumes
            // with the new mission from the autopilot's current item.
            Replaced::Changed(format!(
                "mission changed on the autopilot: paused at item {item}; resumes with the new \
                 mission from the autopilot's current item"
            ))
        } else if auto_engage {
            Replaced::Changed(format!(
                "mission changed on the autopilot at item {item}: flying the new mission from \
                 the autopilot's current item"
            ))
        } else {
            self.paused = Some(Pause::Changed);
            Replaced::Changed(format!(
                "mission changed on the autopilot: paused at item {item}; select the control \
                 mode again to fly the new mission from the autopilot's current item"
            ))
        }
    }

    /// A goal not handed out by the sequencer is flown (a ground station's): paused.
    pub fn ground_goal(&mut self) -> Option<String> {
        if self.done() || self.paused.is_some() {
            return None;
        }
        self.paused = Some(Pause::GroundGoal);
        Some(format!(
            "mission paused at item {}: flying a ground station's goal; hand control back \
             (leave and select the control mode again) to resume",
            self.item().unwrap_or(0)
        ))
    }

    /// One tick.
    pub fn tick(&mut self, i: &Input) -> Output {
        let mut out = Output::default();
        if self.phase == Phase::Done {
            return out;
        }
        let left = self.was_in_control && !i.in_control;
        let back = !self.was_in_control && i.in_control;
        self.was_in_control = i.in_control;
        if self.phase == Phase::Idle {
            if back && self.paused.is_some() {
                self.paused = None;
                out.news = Some("mission resumed".into());
            }
            if self.paused.is_some() {
                return out;
            }
            let from = i.current.unwrap_or(0);
            let at = self
                .mission
                .resume_at(from)
                .unwrap_or(self.mission.steps.len());
            // Nothing is commanded without control: a LAND (after any speed changes) waits
            // until skylane has control (the pilot's OFFBOARD/GUIDED, or the engage).
            let lands = self.mission.steps[at.min(self.mission.steps.len())..]
                .iter()
                .find(|s| !matches!(s.action, Action::Speed { .. }))
                .is_some_and(|s| s.action == Action::Land { over: None });
            if lands && !i.in_control {
                return out;
            }
            self.at = at;
            // Resumed mid-mission: the last speed change before the item applies.
            out.speed = self.mission.steps[..at.min(self.mission.steps.len())]
                .iter()
                .rev()
                .find_map(|s| match s.action {
                    Action::Speed { m_s } => Some(m_s),
                    _ => None,
                });
            self.begin(i, &mut out);
            return out;
        }
        if left {
            self.paused = Some(Pause::Override);
            out.news = Some(format!(
                "mission paused at item {}: the pilot left the control mode (override); \
                 select it again to resume",
                self.item().unwrap_or(0)
            ));
            return out;
        }
        if back && self.paused.is_some() {
            self.paused = None;
            out.news = Some(format!(
                "mission resumed at item {}",
                self.item().unwrap_or(0)
            ));
            // The same step again: its goal handed out anew (the planner plans from here).
            if let Phase::Holding(_) = self.phase {
                self.phase = Phase::Going(self.goal_of(i.pos).unwrap_or(i.pos));
            }
            if let Phase::Going(g) = self.phase {
                out.goal = Some(g);
            }
            return out;
        }
        if self.paused.is_some() || !i.in_control {
            return out;
        }
        match self.phase {
            Phase::Going(_) if i.reached => self.arrived(i, &mut out),
            Phase::Holding(until) if i.now >= until => self.finish(i, &mut out),
            _ => {}
        }
        out
    }

    /// The goal of the current step, from `pos` (a take-off climbs where the vehicle is).
    fn goal_of(&self, pos: Vec3) -> Option<Vec3> {
        match self.mission.steps.get(self.at)?.action {
            Action::TakeOff { z } => Some(Vec3::new(pos.x, pos.y, z)),
            a => a.point(),
        }
    }

    /// Starts step `self.at` (speed changes are done at once, the next one started).
    fn begin(&mut self, i: &Input, out: &mut Output) {
        loop {
            let Some(step) = self.mission.steps.get(self.at).copied() else {
                self.phase = Phase::Done;
                out.news.get_or_insert_with(|| "mission complete".into());
                return;
            };
            match step.action {
                Action::Speed { m_s } => {
                    out.speed = Some(m_s);
                    out.reached
                        .push((step.seq, format!("speed {m_s:.1} m/s (item {})", step.seq)));
                    self.at += 1;
                }
                Action::Land { over: None } => {
                    out.land = true;
                    out.reached.push((step.seq, "landing".into()));
                    self.phase = Phase::Done;
                    return;
                }
                _ => {
                    let g = self.goal_of(i.pos).unwrap_or(i.pos);
                    self.phase = Phase::Going(g);
                    out.goal = Some(g);
                    return;
                }
            }
        }
    }

    /// The step's goal was reached.
    fn arrived(&mut self, i: &Input, out: &mut Output) {
        let Some(step) = self.mission.steps.get(self.at).copied() else {
            return;
        };
        match step.action {
            Action::Waypoint { hold_s, .. } if hold_s > 0.0 => {
                self.phase = Phase::Holding(i.now + hold_s);
            }
            Action::Loiter { seconds, .. } => {
                self.phase = Phase::Holding(seconds.map_or(f64::INFINITY, |s| i.now + s));
            }
            Action::ReturnHome { .. } | Action::Land { .. } => {
                out.land = true;
                let what = match step.action {
                    Action::ReturnHome { .. } => "home reached, landing",
                    _ => "over the landing spot, landing",
                };
                out.reached.push((step.seq, what.into()));
                self.phase = Phase::Done;
            }
            _ => self.finish(i, out),
        }
    }

    /// The step is done: said, and the next one begun.
    fn finish(&mut self, i: &Input, out: &mut Output) {
        let Some(step) = self.mission.steps.get(self.at).copied() else {
            return;
        };
        let text = match (step.action, self.mission.waypoint_number(self.at)) {
            (_, Some((k, n))) => format!("waypoint {k}/{n} reached"),
            (Action::TakeOff { .. }, _) => "take-off done".to_string(),
            (Action::Loiter { .. }, _) => format!("loiter at item {} done", step.seq),
            _ => format!("item {} done", step.seq),
        };
        out.reached.push((step.seq, text));
        self.at += 1;
        out.set_current = self.mission.steps.get(self.at).map(|s| s.seq);
        self.begin(i, out);
    }
}

#[cfg(test)]
#[path = "sequencer_tests.rs"]
mod tests;
