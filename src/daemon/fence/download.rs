//! A mission-protocol download, pure: the client side for any `mission_type` (FENCE for the
//! geofence, MISSION for the autopilot's mission; the items are the caller's type `T`)
//! (MISSION_REQUEST_LIST, MISSION_COUNT, MISSION_REQUEST_INT per item,
//! MISSION_ITEM_INT, a closing MISSION_ACK). Each request is re-sent after [`TIMEOUT_S`] without
//! its answer, at most [`RETRIES`] times (the protocol's five), then the download is abandoned
//! and tried again after [`RETRY_AFTER_S`]. Time is the daemon's clock, passed in.

/// Seconds before a request is sent again (the protocol's 1500 ms).
pub const TIMEOUT_S: f64 = 1.5;
/// Re-sends of one request before giving up.
pub const RETRIES: u32 = 5;
/// After giving up, seconds before the whole download is tried again.
pub const RETRY_AFTER_S: f64 = 10.0;
/// Most items taken (PX4 keeps at most a few hundred fence items; more is not a fence).
pub const MAX_ITEMS: u16 = 1024;
/// Most mission items taken (ArduPilot keeps up to a few thousand on an SD card).
pub const MAX_MISSION_ITEMS: u16 = 4096;

/// One fence item as the autopilot holds it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FenceItem {
    /// The MAV_CMD (5000..=5004).
    pub command: u16,
    /// The MAV_FRAME.
    pub frame: u8,
    /// Vertex count (polygons) or radius (circles).
    pub param1: f32,
    /// Latitude, degrees × 1e7.
    pub x: i32,
    /// Longitude, degrees × 1e7.
    pub y: i32,
    /// Altitude, metres.
    pub z: f32,
}

/// A message the download wants sent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ask {
    /// MISSION_REQUEST_LIST.
    List,
    /// MISSION_REQUEST_INT for this item.
    Item(u16),
    /// MISSION_ACK, accepted (the download is complete).
    Ack,
}

/// The outcome of one event.
#[derive(Debug, Clone, PartialEq)]
pub struct Step<T = FenceItem> {
    /// A message to send.
    pub ask: Option<Ask>,
    /// The whole list, when it has arrived, with the autopilot's id for it (`opaque_id`).
    pub done: Option<(Vec<T>, u32)>,
    /// The download was given up (no answer after every retry).
    pub gave_up: bool,
}

impl<T> Default for Step<T> {
    fn default() -> Self {
        Step {
            ask: None,
            done: None,
            gave_up: false,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    Idle,
    Listing,
    Fetching { count: u16, next: u16 },
}

/// The download's state (of fence items unless said otherwise).
#[derive(Debug, Clone)]
pub struct Download<T = FenceItem> {
    phase: Phase,
    items: Vec<T>,
    id: u32,
    asked_at: f64,
    retries: u32,
    not_before: f64,
    max_items: u16,
}

impl<T> Default for Download<T> {
    fn default() -> Self {
        Download::with_limit(MAX_ITEMS)
    }
}

impl<T> Download<T> {
    /// A download that takes at most `max_items` items (more: given up).
    pub fn with_limit(max_items: u16) -> Self {
        Download {
            phase: Phase::Idle,
            items: Vec::new(),
            id: 0,
            asked_at: 0.0,
            retries: 0,
            not_before: 0.0,
            max_items,
        }
    }

    /// True while a download is under way.
    pub fn busy(&self) -> bool {
        self.phase != Phase::Idle
    }

    /// Starts a download at `now` (unless one is under way or a given-up one waits).
    pub fn start(&mut self, now: f64) -> Step<T> {
        if self.busy() || now < self.not_before {
            return Step::default();
        }
        self.phase = Phase::Listing;
        self.items.clear();
        self.asked(now);
        Step {
            ask: Some(Ask::List),
            ..Step::default()
        }
    }

    fn asked(&mut self, now: f64) {
        self.asked_at = now;
        self.retries = 0;
    }

    /// MISSION_COUNT (of this download's type) arrived.
    pub fn on_count(&mut self, count: u16, id: u32, now: f64) -> Step<T> {
        if self.phase != Phase::Listing {
            return Step::default();
        }
        self.id = id;
        if count > self.max_items {
            // Too many: the last list is kept.
            return self.give_up(now);
        }
        if count == 0 {
            self.phase = Phase::Idle;
            return Step {
                ask: Some(Ask::Ack),
                done: Some((Vec::new(), id)),
                gave_up: false,
            };
        }
        self.phase = Phase::Fetching { count, next: 0 };
        self.asked(now);
        Step {
            ask: Some(Ask::Item(0)),
            ..Step::default()
        }
    }

    /// MISSION_ITEM_INT (of this download's type) number `seq` arrived.
    pub fn on_item(&mut self, seq: u16, item: T, now: f64) -> Step<T> {
        let Phase::Fetching { count, next } = self.phase else {
            return Step::default();
        };
        if seq != next {
            // A duplicate or one out of order: the one we want is asked again by the timeout.
            return Step::default();
        }
        self.items.push(item);
        if next + 1 < count {
            self.phase = Phase::Fetching {
                count,
                next: next + 1,
            };
            self.asked(now);
            return Step {
                ask: Some(Ask::Item(next + 1)),
                ..Step::default()
            };
        }
        self.phase = Phase::Idle;
        Step {
            ask: Some(Ask::Ack),
            done: Some((std::mem::take(&mut self.items), self.id)),
            gave_up: false,
        }
    }

    /// The autopilot refused the transfer (a MISSION_ACK that is not ACCEPTED, e.g. no fence
    /// support): given up until [`RETRY_AFTER_S`].
    pub fn on_refusal(&mut self, now: f64) -> Step<T> {
        if !self.busy() {
            return Step::default();
        }
        self.give_up(now)
    }

    fn give_up(&mut self, now: f64) -> Step<T> {
        self.phase = Phase::Idle;
        self.not_before = now + RETRY_AFTER_S;
        Step {
            gave_up: true,
            ..Step::default()
        }
    }

    /// The re-send due at `now`, if the last request went unanswered.
    pub fn tick(&mut self, now: f64) -> Step<T> {
        let ask = match self.phase {
            Phase::Idle => return Step::default(),
            Phase::Listing => Ask::List,
            Phase::Fetching { next, .. } => Ask::Item(next),
        };
        if now - self.asked_at < TIMEOUT_S {
            return Step::default();
        }
        if self.retries >= RETRIES {
            return self.give_up(now);
        }
        self.retries += 1;
        self.asked_at = now;
        Step {
            ask: Some(ask),
            ..Step::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn item(n: i32) -> FenceItem {
        FenceItem {
            command: 5002,
            frame: 0,
            param1: 3.0,
            x: n,
            y: n,
            z: 0.0,
        }
    }

    #[test]
    fn lists_then_fetches_each_item_then_acks() {
        let mut d = Download::default();
        assert_eq!(d.start(0.0).ask, Some(Ask::List));
        assert_eq!(d.start(0.1), Step::default(), "one at a time");
        assert_eq!(d.on_count(3, 77, 0.2).ask, Some(Ask::Item(0)));
        assert_eq!(d.on_item(0, item(0), 0.3).ask, Some(Ask::Item(1)));
        assert_eq!(
            d.on_item(0, item(0), 0.3),
            Step::default(),
            "duplicate ignored"
        );
        assert_eq!(d.on_item(1, item(1), 0.4).ask, Some(Ask::Item(2)));
        let s = d.on_item(2, item(2), 0.5);
        assert_eq!(s.ask, Some(Ask::Ack));
        assert_eq!(s.done, Some((vec![item(0), item(1), item(2)], 77)));
        assert!(!d.busy());
    }

    #[test]
    fn no_fence_is_an_empty_one() {
        let mut d: Download = Download::default();
        let _ = d.start(0.0);
        let s = d.on_count(0, 0, 0.1);
        assert_eq!((s.ask, s.done), (Some(Ask::Ack), Some((Vec::new(), 0))));
    }

    #[test]
    fn an_unanswered_request_is_sent_again_five_times_then_given_up() {
        let mut d: Download = Download::default();
        let _ = d.start(0.0);
        let _ = d.on_count(2, 1, 0.0);
        assert_eq!(d.tick(1.0), Step::default(), "not yet");
        for k in 1..=RETRIES {
            let s = d.tick(1.5 * f64::from(k));
            assert_eq!(s.ask, Some(Ask::Item(0)), "retry {k}");
        }
        let s = d.tick(1.5 * f64::from(RETRIES + 1));
        assert!(s.gave_up && !d.busy());
        assert_eq!(d.start(10.0), Step::default(), "waits before trying again");
        assert_eq!(d.start(20.0).ask, Some(Ask::List));
    }

    #[test]
    fn the_same_client_downloads_another_item_type_with_its_own_limit() {
        let mut d: Download<u32> = Download::with_limit(MAX_MISSION_ITEMS);
        let _ = d.start(0.0);
        assert_eq!(
            d.on_count(2000, 9, 0.1).ask,
            Some(Ask::Item(0)),
            "2000 mission items"
        );
        let mut d: Download<u32> = Download::default();
        let _ = d.start(0.0);
        assert!(
            d.on_count(2000, 9, 0.1).gave_up,
            "a fence of 2000 is not one"
        );
        let mut d: Download<u32> = Download::with_limit(MAX_MISSION_ITEMS);
        let _ = d.start(0.0);
        let _ = d.on_count(1, 5, 0.1);
        assert_eq!(d.on_item(0, 42, 0.2).done, Some((vec![42], 5)));
    }

    #[test]
    fn a_refusal_gives_up_and_stray_messages_are_ignored() {
        let mut d = Download::default();
        assert_eq!(d.on_item(0, item(0), 0.0), Step::default());
        assert_eq!(d.on_count(1, 1, 0.0), Step::default());
        let _ = d.start(0.0);
        assert!(d.on_refusal(0.5).gave_up);
        assert!(!d.busy());
    }
}
