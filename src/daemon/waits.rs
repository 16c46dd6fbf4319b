//! No silent waits: one vehicle's wait reporter, pure (time passed in, the daemon's clock).
//! Every state in which the daemon streams without engaging, or does not stream at all, is a
//! [`Wait`]. Its owner raises each wait that holds, once per round ([`Waits::raise`]), then asks
//! for what is due ([`Waits::next`]): a wait is said when it is entered, again every
//! [`SAY_EVERY_S`] while it holds (how long, and its detail: "8 requests unanswered"), and once
//! when it ends (a round that does not raise it). At most one saying leaves per
//! [`TEXT_GAP_S`] (the STATUSTEXT rate limit); the others wait their turn, and a wait that ends
//! before its entry was said is never said. Nothing allocates: a [`Saying`] is a small copy,
//! and words are made ([`Saying::journal`], [`Saying::text`]) only when one is said.
//!
//! Adding a wait (the mission's, say): one [`Wait`] variant with its slot and words below, and
//! one place that raises it.

/// A wait is first said once it has held this long, seconds.
pub const ENTER_AFTER_S: f64 = 1.0;
/// While a wait holds, it is said again this often, seconds.
pub const SAY_EVERY_S: f64 = 10.0;
/// At most one saying per this many seconds (journal and STATUSTEXT), per reporter.
pub const TEXT_GAP_S: f64 = 1.0;
/// A STATUSTEXT carries this many bytes.
pub const TEXT_MAX: usize = 50;

/// Why no plan is flown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NoPlan {
    /// No goal: none configured, none sent from the ground.
    NoGoal,
    /// No goal, and the last goals sent from the ground were refused (DENIED).
    GoalRefused,
    /// A goal, and the planner is still at it.
    Planning,
    /// A goal the planner could not plan (its error was journalled).
    Failed,
}

/// What the geofence task is at, as the control loop reads it ([`FenceStage::from_u8`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FenceStage {
    /// Downloading the fence (or about to).
    Download,
    /// The fence is in; the stack's altitude and distance limits are being read.
    Limits,
}

impl FenceStage {
    /// The stage stored in `Shared::fence_stage`.
    pub fn to_u8(self) -> u8 {
        match self {
            FenceStage::Download => 0,
            FenceStage::Limits => 1,
        }
    }

    /// The stage of a stored number (anything unknown: the download).
    pub fn from_u8(n: u8) -> FenceStage {
        match n {
            1 => FenceStage::Limits,
            _ => FenceStage::Download,
        }
    }
}

/// One state the daemon waits in, with what it waits for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Wait {
    /// No HEARTBEAT from the autopilot yet: nothing is sent.
    Autopilot,
    /// LOCAL_POSITION_NED arrives at this rate (Hz), below the 10 Hz engaging needs.
    TelemetryRate(f64),
    /// The autopilot's EKF origin (GPS_GLOBAL_ORIGIN) is not known: `unanswered` requests
    /// so far; `local_in`: a world without origin flies the local frame after this many more
    /// seconds (`None`: a world with an origin, which waits for as long as it takes).
    EkfOrigin {
        /// Requests sent and not answered.
        unanswered: u32,
        /// Seconds left before the local frame is flown, if it will be.
        local_in: Option<f64>,
    },
    /// The autopilot's geofence is not read yet: no engaging.
    Fence(FenceStage),
    /// No plan is flown (why).
    NoPlan(NoPlan),
    /// The pilot (or a failsafe, or a ground station) took the vehicle out of the control
    /// mode named here: hands off until it is selected again.
    Override(&'static str),
}

/// How many waits there are (one slot each).
pub const SLOTS: usize = 6;

impl Wait {
    /// This wait's slot: one per kind, whatever its detail.
    pub fn slot(&self) -> usize {
        match self {
            Wait::Autopilot => 0,
            Wait::TelemetryRate(_) => 1,
            Wait::EkfOrigin { .. } => 2,
            Wait::Fence(_) => 3,
            Wait::NoPlan(_) => 4,
            Wait::Override(_) => 5,
        }
    }

    /// What it waits for, in a few words (the STATUSTEXT's).
    fn what(&self) -> &'static str {
        match *self {
            Wait::Autopilot => "autopilot",
            Wait::TelemetryRate(_) => "10 Hz position",
            Wait::EkfOrigin { .. } => "EKF origin",
            Wait::Fence(FenceStage::Download) => "geofence",
            Wait::Fence(FenceStage::Limits) => "geofence limits",
            Wait::NoPlan(NoPlan::NoGoal) => "a goal",
            Wait::NoPlan(NoPlan::GoalRefused) => "a goal (refused)",
            Wait::NoPlan(NoPlan::Planning) => "a plan",
            Wait::NoPlan(NoPlan::Failed) => "a plan (failed)",
            Wait::Override(mode) => mode,
        }
    }

    /// Its detail for the STATUSTEXT (empty, or ", asked 8x").
    fn detail(&self) -> String {
        match *self {
            Wait::TelemetryRate(hz) => format!(", at {:.0}", hz.clamp(0.0, 999.0)),
            Wait::EkfOrigin { unanswered, .. } => format!(", asked {}x", unanswered.min(9999)),
            Wait::Override(_) => " (override)".into(),
            _ => String::new(),
        }
    }

    /// What it waits for, in full (the journal's).
    fn long(&self) -> String {
        match *self {
            Wait::Autopilot => "for the autopilot's HEARTBEAT: nothing is sent".into(),
            Wait::TelemetryRate(hz) => format!(
                "to engage: LOCAL_POSITION_NED at {hz:.1} Hz, below {} Hz (asking for more)",
                crate::control::MIN_ENGAGE_RATE_HZ
            ),
            Wait::EkfOrigin {
                unanswered,
                local_in: None,
            } => format!(
                "for the autopilot's EKF origin (GPS_GLOBAL_ORIGIN), {unanswered} requests \
                 unanswered: not flying yet: the world has an origin, so nothing is planned, \
                 sent or engaged until it is known"
            ),
            Wait::EkfOrigin {
                unanswered,
                local_in: Some(left),
            } => format!(
                "for the autopilot's EKF origin (GPS_GLOBAL_ORIGIN), {unanswered} requests \
                 unanswered; the world has no origin: in {left:.0} s the local frame is flown \
                 without the autopilot's geofence (mavlink.origin_wait_s)"
            ),
            Wait::Fence(FenceStage::Download) => {
                "to engage: downloading the autopilot's geofence".into()
            }
            Wait::Fence(FenceStage::Limits) => {
                "to engage: reading the autopilot's altitude and distance limits".into()
            }
            Wait::NoPlan(NoPlan::NoGoal) => "for a goal: no plan, nothing engaged".into(),
            Wait::NoPlan(NoPlan::GoalRefused) => {
                "for a goal: the last goal sent was refused (see above); no plan".into()
            }
            Wait::NoPlan(NoPlan::Planning) => "for the plan: the planner is at it".into(),
            Wait::NoPlan(NoPlan::Failed) => {
                "for a plan: the planner failed (see above) and retries; holding".into()
            }
            Wait::Override(mode) => format!(
                "after an override: hands off until {mode} is selected again or a new goal \
                 arrives"
            ),
        }
    }
}

/// Which moment of a wait is said.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Moment {
    /// It has just begun.
    Entered,
    /// It still holds.
    Still,
    /// It is over.
    Ended,
}

/// One thing to say: a wait, the moment, and how long it has held.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Saying {
    /// The wait (its detail as last raised).
    pub wait: Wait,
    /// Entered, still, or ended.
    pub moment: Moment,
    /// When it began, simulated seconds on the daemon's clock.
    pub since: f64,
    /// How long it has held (or held), seconds.
    pub waited: f64,
}

impl Saying {
    /// The journal's line; `who` names a fleet vehicle ("vehicle 3: "), empty for a goto.
    pub fn journal(&self, who: &str) -> String {
        let (waited, since) = (self.waited.max(0.0), self.since.max(0.0));
        match self.moment {
            Moment::Entered => format!("{who}waiting {} (since t={since:.1} s)", self.wait.long()),
            Moment::Still => format!(
                "{who}still waiting after {waited:.0} s (since t={since:.1} s) {}",
                self.wait.long()
            ),
            Moment::Ended => format!(
                "{who}no longer waiting for {} after {waited:.0} s",
                self.wait.what()
            ),
        }
    }

    /// The STATUSTEXT (at most [`TEXT_MAX`] bytes); `vehicle` names a fleet vehicle.
    pub fn text(&self, vehicle: Option<u8>) -> String {
        let who = vehicle.map_or_else(String::new, |id| format!("v{id} "));
        let s = self.waited.clamp(0.0, 99_999.0);
        let (what, detail) = (self.wait.what(), self.wait.detail());
        let text = match self.moment {
            Moment::Entered => format!("skylane: {who}waiting for {what}{detail}"),
            Moment::Still => format!("skylane: {who}waiting {s:.0} s for {what}{detail}"),
            Moment::Ended => format!("skylane: {who}waited {s:.0} s for {what}, over"),
        };
        cut(text)
    }
}

/// `text` cut to [`TEXT_MAX`] bytes on a character boundary.
fn cut(mut text: String) -> String {
    if text.len() > TEXT_MAX {
        let mut end = TEXT_MAX;
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        text.truncate(end);
    }
    text
}

#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Slot {
    /// The wait as last raised (`None`: not waiting).
    wait: Option<Wait>,
    since: f64,
    /// Raised in the round under way.
    raised: bool,
    /// Its entry has been said.
    said: bool,
    /// Over, its end not said yet (at this time).
    ended_at: Option<f64>,
    next_say: f64,
}

/// One vehicle's waits.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Waits {
    slots: [Slot; SLOTS],
    next_text: f64,
}

impl Waits {
    /// `wait` holds at `now` (call it every round it holds; a round without it ends it).
    pub fn raise(&mut self, wait: Wait, now: f64) {
        let Some(s) = self.slots.get_mut(wait.slot()) else {
            return;
        };
        if s.wait.is_none() {
            *s = Slot {
                wait: Some(wait),
                since: now,
                raised: true,
                said: false,
                ended_at: None,
                next_say: now + ENTER_AFTER_S,
            };
            return;
        }
        // Raised again before its end was said: it goes on, from when it began.
        s.wait = Some(wait);
        s.raised = true;
        s.ended_at = None;
    }

    /// Closes the round at `now` (waits not raised in it are over) and returns what is due,
    /// at most one saying per [`TEXT_GAP_S`].
    pub fn next(&mut self, now: f64) -> Option<Saying> {
        for s in &mut self.slots {
            if s.wait.is_some() && !s.raised && s.ended_at.is_none() {
                if s.said {
                    s.ended_at = Some(now);
                } else {
                    // Over before it was said: nothing to say.
                    *s = Slot::default();
                }
            }
            s.raised = false;
        }
        if now < self.next_text {
            return None;
        }
        let saying = self.slots.iter_mut().find_map(|s| {
            let wait = s.wait?;
            let (moment, at) = match s.ended_at {
                Some(at) => (Moment::Ended, at),
                None if now >= s.next_say => {
                    let m = if s.said {
                        Moment::Still
                    } else {
                        Moment::Entered
                    };
                    (m, now)
                }
                None => return None,
            };
            let saying = Saying {
                wait,
                moment,
                since: s.since,
                waited: at - s.since,
            };
            match moment {
                Moment::Ended => *s = Slot::default(),
                Moment::Entered => {
                    s.said = true;
                    s.next_say = now + SAY_EVERY_S;
                }
                Moment::Still => {
                    // Every 10 s from its entry, not from when a busy reporter got to it.
                    while s.next_say <= now {
                        s.next_say += SAY_EVERY_S;
                    }
                }
            }
            Some(saying)
        })?;
        self.next_text = now + TEXT_GAP_S;
        Some(saying)
    }

    /// True while `slot` (a [`Wait::slot`]) is waited on.
    pub fn waiting(&self, slot: usize) -> bool {
        self.slots
            .get(slot)
            .is_some_and(|s| s.wait.is_some() && s.ended_at.is_none())
    }
}

/// What a vehicle's control loop sees at one tick, as its waits read it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Seen {
    /// A HEARTBEAT has been heard.
    pub heard: bool,
    /// The EKF origin is awaited: requests unanswered, and seconds before a world without
    /// origin flies the local frame (`None`: a world with an origin); `None` if not awaited.
    pub origin: Option<(u32, Option<f64>)>,
    /// The geofence is not settled: the stage the fence task is at.
    pub fence: Option<FenceStage>,
    /// Engaging is held for a LOCAL_POSITION_NED rate this low (Hz).
    pub low_rate: Option<f64>,
    /// Overridden: hands off until this control mode is selected again.
    pub overridden: Option<&'static str>,
    /// No plan is flown, and why (`None`: a plan is flown).
    pub no_plan: Option<NoPlan>,
}

impl Waits {
    /// Raises what `seen` waits on at `now`: nothing but the autopilot until it is heard, and
    /// no plan is waited on while the EKF origin is (nothing is planned without it).
    pub fn raise_seen(&mut self, seen: &Seen, now: f64) {
        if !seen.heard {
            self.raise(Wait::Autopilot, now);
            return;
        }
        if let Some((unanswered, local_in)) = seen.origin {
            let wait = Wait::EkfOrigin {
                unanswered,
                local_in,
            };
            self.raise(wait, now);
        }
        if let (Some(stage), None) = (seen.fence, seen.origin) {
            // The fence is downloaded once its points can be placed: the origin comes first.
            self.raise(Wait::Fence(stage), now);
        }
        if let Some(hz) = seen.low_rate {
            self.raise(Wait::TelemetryRate(hz), now);
        }
        if let Some(mode) = seen.overridden {
            self.raise(Wait::Override(mode), now);
        }
        if let (Some(why), None) = (seen.no_plan, seen.origin) {
            self.raise(Wait::NoPlan(why), now);
        }
    }
}

#[cfg(test)]
mod tests;
