//! The demo's summary (text, or one JSON object with `--json`) and its watch on the holds: when
//! the daemon said the vehicle holds (the air left no headway, the position estimate stepped),
//! where it held, and how far it strayed from there while the demo kept watching.

use serde_json::json;
use skylane_model::show::point;

use crate::daemon::CounterSnapshot;
use crate::geometry::{Vec3, point_segment_distance};

/// After the daemon says it holds, the demo watches the hold this long
/// (simulated seconds), then ends the flight.
pub const HOLD_WATCHED_S: f64 = 20.0;

/// The demo's watch on engaging and on the holds (for want of headway, after a position
/// step): each hold is watched while it lasts; one watched for [`HOLD_WATCHED_S`] ends the
/// flight.
#[derive(Debug, Default)]
pub struct AirWatch {
    engaged_at: Option<f64>,
    first_held_at: Option<f64>,
    hold: Option<(f64, Vec3)>,
    strayed_m: f64,
}

/// What the watch saw.
#[derive(Debug, Clone, Copy, Default)]
pub struct AirReport {
    /// When the autopilot first flew the setpoints (armed, in OFFBOARD), simulated seconds.
    pub engaged_at_s: Option<f64>,
    /// When the vehicle first held (for want of headway, or after a position step).
    pub held_at_s: Option<f64>,
    /// How far the vehicle was from where each hold began, at most, while held (metres).
    pub held_within_m: Option<f64>,
}

impl AirWatch {
    /// One look at simulated `now`: engaged, whether the vehicle holds, and the position.
    /// True once the hold it is in has lasted [`HOLD_WATCHED_S`].
    pub fn saw(&mut self, now: f64, engaged: bool, holding: bool, pos: Vec3) -> bool {
        if engaged && self.engaged_at.is_none() {
            self.engaged_at = Some(now);
        }
        if !holding {
            self.hold = None;
            return false;
        }
        self.first_held_at.get_or_insert(now);
        let (at, from) = *self.hold.get_or_insert((now, pos));
        self.strayed_m = self.strayed_m.max((pos - from).norm());
        now - at >= HOLD_WATCHED_S
    }

    /// What was seen.
    pub fn report(&self) -> AirReport {
        AirReport {
            engaged_at_s: self.engaged_at,
            held_at_s: self.first_held_at,
            held_within_m: self.first_held_at.map(|_| self.strayed_m),
        }
    }
}

/// How far the flown track (the telemetry, from engaging on) kept from the planned path.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PathError {
    /// Mean distance, metres (`None`: no sample).
    pub mean_m: Option<f64>,
    /// Largest distance, metres.
    pub max_m: Option<f64>,
}

impl PathError {
    /// The distances of `track` from the polyline `path`.
    pub fn of(track: impl Iterator<Item = Vec3>, path: &[Vec3]) -> Self {
        let (mut sum, mut max, mut n) = (0.0, 0.0f64, 0u32);
        for p in track {
            let d = path
                .windows(2)
                .map(|w| point_segment_distance(&p, &w[0], &w[1]))
                .fold(f64::INFINITY, f64::min);
            if d.is_finite() {
                sum += d;
                max = max.max(d);
                n += 1;
            }
        }
        let some = n > 0;
        PathError {
            mean_m: some.then(|| sum / f64::from(n)),
            max_m: some.then_some(max),
        }
    }
}

/// The demo flight's figures.
#[derive(Debug)]
pub struct Summary {
    /// The profile's name.
    pub profile: &'static str,
    /// Start.
    pub from: Vec3,
    /// Goal.
    pub to: Vec3,
    /// The goal was reached.
    pub reached: bool,
    /// Distance flown (metres, the daemon's telemetry).
    pub flown_m: f64,
    /// Straight-line distance start to goal.
    pub straight_m: f64,
    /// Flight time, simulated seconds.
    pub time_s: f64,
    /// The time scale.
    pub time_scale: f64,
    /// Minimum clearance to the raw buildings in the daemon's telemetry (the estimate).
    pub clearance_m: f64,
    /// The SITL's true track's closest approach to a raw building (`None`: beyond 50 m).
    pub true_clearance_m: Option<f64>,
    /// The world's buffer.
    pub buffer_m: f64,
    /// Speed range flown.
    pub speed_mps: (f64, f64),
    /// The profile's speed limit.
    pub v_max: f64,
    /// Largest |acceleration| sent.
    pub acc_max: f64,
    /// The profile's acceleration limit.
    pub a_max: f64,
    /// The daemon's counters.
    pub counters: CounterSnapshot,
    /// Times the demo asked to engage again after the offboard failsafe.
    pub reengaged: u32,
    /// The SITL's counters.
    pub sitl: skylane_sitl::core::Counters,
    /// The watch on the air.
    pub air: AirReport,
    /// The track's distance from the planned path.
    pub path_error: PathError,
}

impl Summary {
    /// Prints the summary: text, or one JSON object.
    pub fn print(&self, as_json: bool) -> anyhow::Result<()> {
        let c = &self.counters;
        let pace = &self.sitl.pace;
        if as_json {
            let row = |p: &Vec3| [p.x, p.y, p.z];
            let v = json!({
                "profile": self.profile,
                "from": row(&self.from),
                "to": row(&self.to),
                "reached": self.reached,
                "flown_m": self.flown_m,
                "time_s": self.time_s,
                "clearance_m": self.clearance_m,
                "true_clearance_m": self.true_clearance_m,
                "buffer_m": self.buffer_m,
                "speed_max_mps": self.speed_mps.1,
                "acc_max": self.acc_max,
                "collisions": self.sitl.collisions,
                "replans": c.replans,
                "solver_fallbacks": c.solver_fallbacks,
                "refused_commands": c.refused_commands,
                "no_headway": c.no_headway,
                "position_jumps": c.position_jumps,
                "holds_ended": c.holds_ended,
                "uncertain": c.uncertain,
                "off_path": c.off_path,
                "engaged_at_s": self.air.engaged_at_s,
                "held_at_s": self.air.held_at_s,
                "held_within_m": self.air.held_within_m,
                "path_error_mean_m": self.path_error.mean_m,
                "path_error_max_m": self.path_error.max_m,
                "sitl_refused": self.sitl.setpoints_refused,
                "lockstep_waits": pace.lockstep_waits,
                "slips": pace.slips,
            });
            println!("{}", serde_json::to_string(&v)?);
            return Ok(());
        }
        let (from, to) = (point(&self.from), point(&self.to));
        println!("skylane demo: {} from {from} to {to}", self.profile);
        let result = match (self.reached, self.air.held_at_s) {
            (true, _) => "goal reached".to_string(),
            (false, Some(at)) => format!(
                "NOT reached: held from {at:.1} s (within {:.1} m): {}",
                self.air.held_within_m.unwrap_or(0.0),
                if c.no_headway > 0 {
                    "no headway against the air"
                } else {
                    "the position estimate stepped"
                }
            ),
            (false, None) => "NOT reached".to_string(),
        };
        println!("  result             {result}");
        println!(
            "  distance flown     {:.0} m (straight line {:.0} m)",
            self.flown_m, self.straight_m
        );
        println!(
            "  time               {:.1} s (simulated, x{} wall)",
            self.time_s, self.time_scale
        );
        println!(
            "  min clearance      {:.1} m to the raw buildings (buffer {} m)",
            self.clearance_m, self.buffer_m
        );
        if let (Some(mean), Some(max)) = (self.path_error.mean_m, self.path_error.max_m) {
            println!("  off the path       mean {mean:.2} m, worst {max:.1} m (from engaging)");
        }
        if let Some(d) = self.true_clearance_m.filter(|_| !self.air_is_ideal()) {
            println!("  true clearance     {d:.1} m (the SITL's true track)");
        }
        println!(
            "  speed              {:.1} .. {:.1} m/s (limit {} m/s)",
            self.speed_mps.0, self.speed_mps.1, self.v_max
        );
        println!(
            "  |acceleration|     0 .. {:.2} m/s² (limit {} m/s²)",
            self.acc_max, self.a_max
        );
        println!(
            "  replans            {}; solver fallbacks {}; setpoints {}; stale {}; re-engaged {}",
            c.replans, c.solver_fallbacks, c.setpoints, c.stale, self.reengaged
        );
        println!(
            "  SITL               {} setpoints taken, {} refused; lockstep waits {} ({:.2} s \
             wall); slips {}; {} collisions",
            self.sitl.setpoints,
            self.sitl.setpoints_refused,
            pace.lockstep_waits,
            pace.lockstep_wait_us as f64 * 1e-6,
            pace.slips,
            self.sitl.collisions
        );
        Ok(())
    }

    /// Whether the true track is the telemetry (no position noise): then one clearance says it.
    fn air_is_ideal(&self) -> bool {
        self.true_clearance_m
            .is_none_or(|d| (d - self.clearance_m).abs() < 0.05)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_hold_is_watched_for_its_time_and_the_stray_from_it_kept() {
        let mut w = AirWatch::default();
        assert!(!w.saw(1.0, false, false, Vec3::zeros()));
        assert!(!w.saw(2.0, true, false, Vec3::zeros()));
        assert!(!w.saw(9.0, true, true, Vec3::new(50.0, 0.0, 30.0)));
        assert!(!w.saw(19.0, true, true, Vec3::new(53.0, 4.0, 30.0)));
        assert!(w.saw(29.0, true, true, Vec3::new(51.0, 0.0, 30.0)));
        let r = w.report();
        assert_eq!(r.engaged_at_s, Some(2.0));
        assert_eq!(r.held_at_s, Some(9.0));
        assert_eq!(r.held_within_m, Some(5.0));
    }

    #[test]
    fn the_path_error_is_the_mean_and_worst_distance_from_the_polyline() {
        let path = [
            Vec3::new(0.0, 0.0, 30.0),
            Vec3::new(100.0, 0.0, 30.0),
            Vec3::new(100.0, 100.0, 30.0),
        ];
        let track = [
            Vec3::new(50.0, 1.0, 30.0),
            Vec3::new(103.0, 50.0, 30.0),
            Vec3::new(100.0, 100.0, 32.0),
        ];
        let e = PathError::of(track.into_iter(), &path);
        assert!((e.mean_m.unwrap_or_default() - 2.0).abs() < 1e-12, "{e:?}");
        assert_eq!(e.max_m, Some(3.0));
        assert_eq!(PathError::of(std::iter::empty(), &path).mean_m, None);
        // No segment: nothing measured.
        assert_eq!(PathError::of(track.into_iter(), &path[..1]).max_m, None);
    }

    #[test]
    fn a_hold_that_ends_is_not_watched_on_and_the_next_is_watched_afresh() {
        let mut w = AirWatch::default();
        assert!(!w.saw(9.0, true, true, Vec3::new(50.0, 0.0, 30.0)));
        assert!(!w.saw(14.0, true, true, Vec3::new(51.0, 0.0, 30.0)));
        // Flying on: far from the hold, not a stray.
        assert!(!w.saw(20.0, true, false, Vec3::new(150.0, 0.0, 30.0)));
        assert!(!w.saw(35.0, true, true, Vec3::new(300.0, 0.0, 30.0)));
        assert!(!w.saw(50.0, true, true, Vec3::new(302.0, 0.0, 30.0)));
        assert!(w.saw(55.0, true, true, Vec3::new(302.0, 0.0, 30.0)));
        let r = w.report();
        assert_eq!(r.held_at_s, Some(9.0));
        assert_eq!(r.held_within_m, Some(2.0));
    }
}
