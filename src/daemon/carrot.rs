//! ArduPlane's carrots against the geofence skylane holds, before one is sent, pure. Current
//! ArduPlane DENIES a `DO_REPOSITION` outside its fence
//! (`GCS_MAVLINK_Plane::handle_command_int_do_reposition`, `AC_Fence::check_destination_within_fence`:
//! the altitude limit, the circle, the polygons), so a carrot that skylane knows breaks the
//! fence is never sent: the plan's own point (the MPC horizon's end, which the planner kept
//! inside) is flown instead, and when that too is outside nothing is sent (the plane circles
//! the last carrot it took). Each such burst is said once ([`CarrotJournal`]). "Inside" is
//! by the loiter circle's margin and along the straight line to the point ([`check`]).

use crate::daemon::fence::Fence;
use crate::daemon::fence::volumes::Breach;
use crate::geometry::Vec3;

/// A carrot checked against the fence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CarrotCheck {
    /// Inside by the margin, and so is the line to it: sent.
    Inside(Vec3),
    /// Outside (why): the plan's own point, inside by the margin, is sent instead.
    Nearer(Vec3, Breach),
    /// Outside, and so is the plan's point, or there is none (why): nothing is sent.
    Held(Breach),
}

/// `carrot` (world point) against `fence`, with the plan's point `on_plan` as the fallback,
/// for a vehicle at `from`. ArduPlane circles the point it was sent (`WP_LOITER_RAD`), so a
/// point is flown only when the circle of radius `margin`
/// ([`crate::control::carrot_margin`]) around it is inside the fence, and the straight line
/// from the vehicle to it crosses no edge ([`Fence::breach_circled`]). When neither is,
/// nothing is sent: the plane circles the last point it took, which passed the same check.
pub fn check(
    fence: &Fence,
    from: Vec3,
    carrot: Vec3,
    on_plan: Option<Vec3>,
    margin: f64,
) -> CarrotCheck {
    let Some(why) = fence.breach_circled(&from, &carrot, margin) else {
        return CarrotCheck::Inside(carrot);
    };
    match on_plan.filter(|p| fence.breach_circled(&from, p, margin).is_none()) {
        Some(p) => CarrotCheck::Nearer(p, why),
        None => CarrotCheck::Held(why),
    }
}

/// Seconds between two journal lines of carrots kept back (a plan along the fence's edge
/// would otherwise flicker in and out at the carrots' 5 Hz).
pub const SAY_EVERY_S: f64 = 10.0;

/// Says a fenced carrot once per burst: a line when the carrots leave the fence (or go from
/// the plan's point to none), at most once per [`SAY_EVERY_S`] unless it got worse, none while
/// they stay so, and one when they are inside again after a line was said.
#[derive(Debug, Default)]
pub struct CarrotJournal {
    /// 0 inside, 1 the plan's point flown, 2 held.
    state: u8,
    /// When an outside line was last said, and of which state.
    said: Option<(f64, u8)>,
    /// An outside line was said since the carrots were last inside.
    owed_inside: bool,
}

impl CarrotJournal {
    /// The journal line `c` at simulated time `now` calls for, if any.
    pub fn say(&mut self, c: &CarrotCheck, now: f64) -> Option<String> {
        let state = match c {
            CarrotCheck::Inside(_) => 0,
            CarrotCheck::Nearer(..) => 1,
            CarrotCheck::Held(_) => 2,
        };
        if std::mem::replace(&mut self.state, state) == state {
            return None;
        }
        // A line of carrots kept back is formatted only when it is due.
        let due = self
            .said
            .is_none_or(|(at, worst)| now - at >= SAY_EVERY_S || state > worst);
        if !due && !matches!(c, CarrotCheck::Inside(_)) {
            return None;
        }
        let line = match c {
            CarrotCheck::Inside(_) => {
                return std::mem::take(&mut self.owed_inside)
                    .then(|| "carrots inside the geofence again".to_string());
            }
            CarrotCheck::Nearer(_, why) => format!(
                "a carrot {why} was not sent (ArduPlane would deny it): flying the plan's own \
                 point instead"
            ),
            CarrotCheck::Held(why) => format!(
                "a carrot {why} was not sent (ArduPlane would deny it), nor is the plan's point \
                 inside: holding (the plane circles the last point it took)"
            ),
        };
        self.said = Some((now, state));
        self.owed_inside = true;
        Some(line)
    }
}

impl CarrotJournal {
    /// The core's `carrot` for a vehicle at `from` ([`check`]): the point to send (`None`:
    /// held), and the journal line it calls for, if any, with whether it is of a carrot kept
    /// back (which the ground is told too).
    pub fn judge(
        &mut self,
        fence: &Fence,
        from: Vec3,
        carrot: Vec3,
        on_plan: Option<Vec3>,
        margin: f64,
        now: f64,
    ) -> (Option<Vec3>, Option<(String, bool)>) {
        let checked = check(fence, from, carrot, on_plan, margin);
        // Judged without allocating: a line is formatted only when it is said.
        let outside = !matches!(checked, CarrotCheck::Inside(_));
        let line = self.say(&checked, now).map(|l| (l, outside));
        let send = match checked {
            CarrotCheck::Inside(p) | CarrotCheck::Nearer(p, _) => Some(p),
            CarrotCheck::Held(_) => None,
        };
        (send, line)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::daemon::fence::volumes::Shape;

    /// The vehicle, near the inclusion square's corner.
    const O: Vec3 = Vec3::new(50.0, 50.0, 80.0);

    /// An inclusion square 0..1000 m with an exclusion square 400..600 m in it.
    fn fence() -> Fence {
        let square =
            |lo: f64, hi: f64| Shape::Polygon(vec![[lo, lo], [hi, lo], [hi, hi], [lo, hi]]);
        Fence {
            inclusions: vec![square(0.0, 1000.0)],
            exclusions: vec![square(400.0, 600.0)],
            ..Fence::default()
        }
    }

    #[test]
    fn a_carrot_outside_the_fence_is_not_sent() {
        let f = fence();
        let inside = Vec3::new(100.0, 100.0, 80.0);
        assert_eq!(check(&f, O, inside, None, 0.0), CarrotCheck::Inside(inside));
        // Past the inclusion's edge: the plan's point instead.
        let out = Vec3::new(1100.0, 100.0, 80.0);
        let near = Vec3::new(950.0, 100.0, 80.0);
        assert!(
            matches!(check(&f, O, out, Some(near), 0.0), CarrotCheck::Nearer(p, _) if p == near)
        );
        // Into the exclusion, and the plan's point there too: nothing.
        let excluded = Vec3::new(500.0, 500.0, 80.0);
        let CarrotCheck::Held(why) =
            check(&f, O, excluded, Some(Vec3::new(450.0, 450.0, 80.0)), 0.0)
        else {
            panic!("held");
        };
        assert!(why.to_string().contains("exclusion"), "{why}");
        assert!(matches!(check(&f, O, out, None, 0.0), CarrotCheck::Held(_)));
        // Above the ceiling (the altitude limit) is outside too.
        let capped = Fence {
            ceiling: Some(100.0),
            ..fence()
        };
        assert!(matches!(
            check(&capped, O, Vec3::new(100.0, 100.0, 150.0), None, 0.0),
            CarrotCheck::Held(_)
        ));
    }

    #[test]
    fn a_fenced_carrot_is_said_once_per_burst() {
        let f = fence();
        let mut j = CarrotJournal::default();
        let out = |p| check(&f, O, Vec3::new(1100.0, 100.0, 80.0), p, 0.0);
        let inside = check(&f, O, Vec3::new(100.0, 100.0, 80.0), None, 0.0);
        assert_eq!(j.say(&inside, 0.0), None, "inside from the start");
        let near = Some(Vec3::new(950.0, 100.0, 80.0));
        assert!(j.say(&out(near), 1.0).is_some());
        assert_eq!(j.say(&out(near), 1.2), None);
        assert!(
            j.say(&out(None), 1.4).unwrap().contains("holding"),
            "worse: said"
        );
        assert_eq!(j.say(&out(None), 1.6), None);
        assert!(j.say(&inside, 1.8).unwrap().contains("again"));
        // Flickering along the edge: not said again within 10 s.
        for k in 0..20 {
            let t = 2.0 + 0.2 * f64::from(k);
            let c = if k % 2 == 0 { out(near) } else { inside };
            assert_eq!(j.say(&c, t), None, "{t}");
        }
        assert!(j.say(&out(near), 12.0).is_some(), "a new burst, 10 s on");
    }

    #[test]
    fn a_carrot_whose_loiter_circle_or_line_crosses_the_fence_is_not_sent() {
        let f = fence();
        let margin = crate::control::carrot_margin(&crate::vehicle::Profile::fixed_wing());
        assert!(
            margin >= 60.0,
            "at least ArduPlane's WP_LOITER_RAD: {margin}"
        );
        // 30 m inside the north edge: the point is inside, its circle is not.
        let from = Vec3::new(700.0, 250.0, 80.0);
        let edge = Vec3::new(970.0, 250.0, 80.0);
        let CarrotCheck::Held(why) = check(&f, from, edge, Some(edge), margin) else {
            panic!("held: the plan's point is as near the edge");
        };
        assert!(
            why.to_string().contains("within") && why.to_string().contains("inclusion zone 1"),
            "{why}"
        );
        // The plan's point, far enough inside, is flown instead.
        let plan = Vec3::new(780.0, 250.0, 80.0);
        assert_eq!(
            check(&f, from, edge, Some(plan), margin),
            CarrotCheck::Nearer(plan, why)
        );
        // Beyond the exclusion square: the point is clear of it (by 10 m here), the line to
        // it crosses it.
        let (west, east) = (Vec3::new(500.0, 300.0, 80.0), Vec3::new(500.0, 700.0, 80.0));
        let CarrotCheck::Held(why) = check(&f, west, east, None, 10.0) else {
            panic!("held: the line crosses the exclusion");
        };
        assert!(
            why.to_string().contains("line") && why.to_string().contains("exclusion zone 1"),
            "{why}"
        );
        // Far from every edge, with a clear line: sent.
        let clear = Vec3::new(200.0, 800.0, 80.0);
        assert_eq!(
            check(&f, Vec3::new(200.0, 150.0, 80.0), clear, None, margin),
            CarrotCheck::Inside(clear)
        );
    }

    #[test]
    fn a_fenced_carrot_is_judged_without_allocating() {
        // Nothing in a judged carrot owns the heap (the reason is a small enum, formatted
        // only when a journal line is due), and the judging itself builds no string.
        assert!(!std::mem::needs_drop::<CarrotCheck>());
        assert!(!std::mem::needs_drop::<Breach>());
        let f = fence();
        let c = check(&f, O, Vec3::new(1100.0, 100.0, 80.0), None, 70.0);
        assert_eq!(c, CarrotCheck::Held(Breach::Inclusion(0)));
    }
}
