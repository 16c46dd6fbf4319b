//! A point's (and the line to it's) breach of the fence, allocation-free: [`Breach`] says
//! why, formatted only when said. ArduPlane circles a guided point at `WP_LOITER_RAD` (60 m by
//! default), so a carrot is judged with that margin and along the straight line to it
//! ([`Fence::breach_circled`]).

use super::{Fence, Shape};
use crate::geometry::Vec3;

impl Shape {
    /// Distance from `p` to the shape's edge, metres (inside or out).
    fn edge_distance(&self, p: [f64; 2]) -> f64 {
        match self {
            Shape::Circle(c, r) => ((p[0] - c[0]).hypot(p[1] - c[1]) - r).abs(),
            Shape::Polygon(v) => v
                .iter()
                .zip(v.iter().cycle().skip(1))
                .map(|(a, b)| segment_distance(p, *a, *b))
                .fold(f64::INFINITY, f64::min),
        }
    }

    /// True when the straight line `a`-`b` crosses (or touches) the shape's edge.
    fn crossed_by(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        match self {
            Shape::Circle(c, r) => {
                // Convex: both ends inside never crosses; else it crosses when it comes
                // within the radius.
                !(self.contains(a) && self.contains(b)) && segment_distance(*c, a, b) <= *r
            }
            Shape::Polygon(v) => v
                .iter()
                .zip(v.iter().cycle().skip(1))
                .any(|(p, q)| segments_meet(a, b, *p, *q)),
        }
    }
}

impl Fence {
    /// Why a point to be circled at `margin` metres (ArduPlane's loiter radius, and a
    /// buffer), and flown to straight from `from`, breaks the fence: `p` itself
    /// ([`Fence::breach`]), then any edge nearer than `margin`, then the line from `from`
    /// crossing an edge. Allocates nothing.
    pub fn breach_circled(&self, from: &Vec3, p: &Vec3, margin: f64) -> Option<Breach> {
        if let Some(b) = self.breach_at(p) {
            return Some(b);
        }
        let (a, q) = ([from.x, from.y], [p.x, p.y]);
        let near = |s: &Shape| s.edge_distance(q) < margin;
        if let Some(k) = self.exclusions.iter().position(near) {
            return Some(Breach::NearExclusion(k, margin));
        }
        let home = self.home_circle.iter();
        if self.inclusion_union {
            let clear = |s: &&Shape| s.contains(q) && !near(s);
            if !self.inclusions.is_empty() && !self.inclusions.iter().any(|s| clear(&s)) {
                return Some(Breach::NearInclusion(None, margin));
            }
        } else if let Some(k) = self.inclusions.iter().position(near) {
            return Some(Breach::NearInclusion(Some(k), margin));
        }
        if home.clone().any(near) {
            return Some(Breach::NearHomeCircle(margin));
        }
        let crossed = |s: &Shape| s.crossed_by(a, q);
        if let Some(k) = self.exclusions.iter().position(crossed) {
            return Some(Breach::LineExclusion(k));
        }
        if self.inclusion_union {
            let within = |s: &Shape| s.contains(a) && s.contains(q) && !crossed(s);
            if !self.inclusions.is_empty() && !self.inclusions.iter().any(within) {
                return Some(Breach::LineInclusion(None));
            }
        } else if let Some(k) = self.inclusions.iter().position(crossed) {
            return Some(Breach::LineInclusion(Some(k)));
        }
        if self.home_circle.iter().any(crossed) {
            return Some(Breach::LineHomeCircle);
        }
        None
    }

    /// Why world point `p` breaks the fence, as a [`Breach`] (allocates nothing).
    pub fn breach_at(&self, p: &Vec3) -> Option<Breach> {
        let q = [p.x, p.y];
        if let Some(k) = self.exclusions.iter().position(|s| s.contains(q)) {
            return Some(Breach::Exclusion(k));
        }
        if self.inclusion_union {
            if !self.inclusions.is_empty() && !self.inclusions.iter().any(|s| s.contains(q)) {
                return Some(Breach::EveryInclusion);
            }
        } else if let Some(k) = self.inclusions.iter().position(|s| !s.contains(q)) {
            return Some(Breach::Inclusion(k));
        }
        if let Some(c) = self.ceiling.filter(|&c| p.z > c) {
            return Some(Breach::Ceiling(c));
        }
        if let Some(Shape::Circle(_, r)) = self.home_circle.as_ref().filter(|s| !s.contains(q)) {
            return Some(Breach::HomeCircle(*r));
        }
        None
    }
}

/// Distance from `p` to the segment `a`-`b`.
fn segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
}

/// True when segments `a`-`b` and `c`-`d` meet (touching counts).
fn segments_meet(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    let cross = |o: [f64; 2], p: [f64; 2], q: [f64; 2]| {
        (p[0] - o[0]) * (q[1] - o[1]) - (p[1] - o[1]) * (q[0] - o[0])
    };
    let (d1, d2) = (cross(c, d, a), cross(c, d, b));
    let (d3, d4) = (cross(a, b, c), cross(a, b, d));
    if (d1 > 0.0) != (d2 > 0.0) && (d3 > 0.0) != (d4 > 0.0) && d1 != 0.0 && d3 != 0.0 {
        return true;
    }
    // Collinear or an end on the other segment.
    let on = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| segment_distance(r, p, q) <= 1e-9;
    on(c, d, a) || on(c, d, b) || on(a, b, c) || on(a, b, d)
}

/// Why a point (or the line to it) breaks the fence: small and copied, said only when
/// formatted (`Display`), so judging allocates nothing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Breach {
    /// Inside exclusion zone `k` (from 0).
    Exclusion(usize),
    /// Outside inclusion zone `k` (from 0).
    Inclusion(usize),
    /// Outside every inclusion zone (under the union).
    EveryInclusion,
    /// Above the ceiling (its world z).
    Ceiling(f64),
    /// Farther from home than the distance limit (its radius).
    HomeCircle(f64),
    /// Within the margin (metres) of exclusion zone `k`'s edge.
    NearExclusion(usize, f64),
    /// Within the margin (metres) of inclusion zone `k`'s edge (or of every one's, `None`).
    NearInclusion(Option<usize>, f64),
    /// Within the margin (metres) of the distance limit.
    NearHomeCircle(f64),
    /// The straight line from the vehicle crosses exclusion zone `k`'s edge.
    LineExclusion(usize),
    /// The straight line from the vehicle leaves inclusion zone `k` (or every one, `None`).
    LineInclusion(Option<usize>),
    /// The straight line from the vehicle crosses the distance limit.
    LineHomeCircle,
}

impl std::fmt::Display for Breach {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let zone =
            |k: &Option<usize>| k.map_or("every one of the".into(), |k| format!("{}", k + 1));
        match self {
            Breach::Exclusion(k) => write!(f, "inside the geofence's exclusion zone {}", k + 1),
            Breach::Inclusion(k) => write!(f, "outside the geofence's inclusion zone {}", k + 1),
            Breach::EveryInclusion => {
                write!(f, "outside every one of the geofence's inclusion zones")
            }
            Breach::Ceiling(c) => write!(f, "above the geofence's ceiling (z {c:.1})"),
            Breach::HomeCircle(r) => write!(f, "farther than the geofence's {r:.0} m from home"),
            Breach::NearExclusion(k, m) => write!(
                f,
                "within {m:.0} m of the geofence's exclusion zone {} (the loiter circle)",
                k + 1
            ),
            Breach::NearInclusion(k, m) => write!(
                f,
                "within {m:.0} m of the edge of the geofence's inclusion zone {} (the loiter circle)",
                zone(k)
            ),
            Breach::NearHomeCircle(m) => write!(
                f,
                "within {m:.0} m of the geofence's distance from home (the loiter circle)"
            ),
            Breach::LineExclusion(k) => write!(
                f,
                "beyond the geofence's exclusion zone {} (the line to it crosses it)",
                k + 1
            ),
            Breach::LineInclusion(k) => write!(
                f,
                "beyond the geofence's inclusion zone {} (the line to it leaves it)",
                zone(k)
            ),
            Breach::LineHomeCircle => write!(
                f,
                "beyond the geofence's distance from home (the line to it leaves it)"
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_through_a_circle_or_out_of_an_inclusion_breaks_the_fence() {
        let f = Fence {
            inclusions: vec![Shape::Circle([0.0, 0.0], 1000.0)],
            exclusions: vec![Shape::Circle([0.0, 500.0], 100.0)],
            ..Fence::default()
        };
        let at = |x: f64, y: f64| Vec3::new(x, y, 50.0);
        // Both ends clear of the exclusion circle, the line through it.
        assert_eq!(
            f.breach_circled(&at(0.0, 300.0), &at(0.0, 700.0), 10.0),
            Some(Breach::LineExclusion(0))
        );
        // Passing beside it: clear.
        assert_eq!(
            f.breach_circled(&at(200.0, 300.0), &at(200.0, 700.0), 10.0),
            None
        );
        // From outside the inclusion (a plane already out) to inside: the line leaves it.
        assert_eq!(
            f.breach_circled(&at(1100.0, 0.0), &at(600.0, 0.0), 10.0),
            Some(Breach::LineInclusion(Some(0)))
        );
        // Near the inclusion's edge, by the margin.
        assert_eq!(
            f.breach_circled(&at(0.0, 0.0), &at(-950.0, 0.0), 60.0),
            Some(Breach::NearInclusion(Some(0), 60.0))
        );
    }
}
