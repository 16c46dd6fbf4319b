//! Candidate vertices, in two modes.
//!
//! `sections` (the paper): plane P1 is vertical through start S and goal T, plane P2 contains
//! S–T and is perpendicular to P1. Each buffered box gives the 2 top corners of its P1 section
//! (the fly-over points; only when P1 crosses the footprint) and the 4 points where P2 cuts its
//! vertical edges, clamped to the edge (the fly-around points): 6 per box. When S is straight
//! below or above T, P1 is taken north–south and P2 east–west, both vertical, and each gives
//! its section's top corners.
//!
//! `corners`: the buffered top corners plus points along the top and vertical edges at a
//! configurable spacing (bottom corners and edges too for boxes that float above the ground).
//!
//! Either way every vertex is pushed [`PUSH_OUT`] off its box's surface, and vertices inside
//! another buffered box or below the ground are dropped.

use crate::geometry::{Aabb, Vec3};

/// How far a vertex is pushed off the surface it was made on (metres).
pub const PUSH_OUT: f64 = 1e-3;

/// The vertex generation mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum VertexMode {
    /// The paper's two section planes: 6 vertices per building.
    Sections,
    /// Box corners and points along the edges, for near-optimal 3-D paths.
    Corners,
}

impl VertexMode {
    /// The name as the config and the command line spell it.
    pub fn name(self) -> &'static str {
        match self {
            VertexMode::Sections => "sections",
            VertexMode::Corners => "corners",
        }
    }
}

/// The two section planes through S and T, as unit normals.
#[derive(Debug, Clone, Copy)]
pub struct SectionPlanes {
    origin: Vec3,
    n1: Vec3,
    n2: Vec3,
}

impl SectionPlanes {
    /// The planes for start `s` and goal `t`.
    pub fn new(s: &Vec3, t: &Vec3) -> Self {
        let d = t - s;
        let horizontal = (d.x * d.x + d.y * d.y).sqrt();
        let (n1, n2) = if horizontal <= 1e-9 * (1.0 + d.norm()) {
            (Vec3::new(0.0, 1.0, 0.0), Vec3::new(1.0, 0.0, 0.0))
        } else {
            let n1 = Vec3::new(-d.y, d.x, 0.0) / horizontal;
            (n1, d.cross(&n1).normalize())
        };
        SectionPlanes { origin: *s, n1, n2 }
    }

    /// Unit normal of the vertical plane P1.
    pub fn p1_normal(&self) -> Vec3 {
        self.n1
    }
}

/// Vertices of one buffered box in `mode`, before the inside-another-box filter.
pub fn box_vertices(b: &Aabb, mode: VertexMode, planes: &SectionPlanes, spacing: f64) -> Vec<Vec3> {
    let raw = match mode {
        VertexMode::Sections => section_vertices(b, planes),
        VertexMode::Corners => corner_vertices(b, spacing),
    };
    let mut out: Vec<Vec3> = Vec::with_capacity(raw.len());
    for p in raw {
        let mut q = b.push_out(&p, PUSH_OUT);
        if p.z >= 0.0 && q.z < 0.0 {
            q.z = 0.0; // a ground-level vertex of a box standing on the ground stays on it
        }
        if q.z >= 0.0 && !out.iter().any(|o| (o - q).norm() < 1e-6) {
            out.push(q);
        }
    }
    out
}

fn section_vertices(b: &Aabb, pl: &SectionPlanes) -> Vec<Vec3> {
    let mut v = top_of_vertical_section(b, &pl.origin, &pl.n1);
    if pl.n2.z.abs() < 1e-12 {
        v.extend(top_of_vertical_section(b, &pl.origin, &pl.n2));
        return v;
    }
    let floor = b.min.z.max(0.0);
    for (x, y) in [
        (b.min.x, b.min.y),
        (b.max.x, b.min.y),
        (b.max.x, b.max.y),
        (b.min.x, b.max.y),
    ] {
        let off = pl.n2.x * (x - pl.origin.x) + pl.n2.y * (y - pl.origin.y);
        let z = (pl.origin.z - off / pl.n2.z).clamp(floor, b.max.z);
        v.push(Vec3::new(x, y, z));
    }
    v
}

/// The two top corners of the section of `b` by the vertical plane through `o` with
/// horizontal unit normal `n` (none when the plane misses the footprint).
fn top_of_vertical_section(b: &Aabb, o: &Vec3, n: &Vec3) -> Vec<Vec3> {
    // The plane's trace on the top face: o + s * dir, dir horizontal and perpendicular to n.
    let dir = (-n.y, n.x);
    let (mut s0, mut s1) = (f64::NEG_INFINITY, f64::INFINITY);
    for (p, dp, lo, hi) in [
        (o.x, dir.0, b.min.x, b.max.x),
        (o.y, dir.1, b.min.y, b.max.y),
    ] {
        if dp.abs() < 1e-12 {
            if p < lo || p > hi {
                return Vec::new();
            }
        } else {
            let (a, c) = ((lo - p) / dp, (hi - p) / dp);
            s0 = s0.max(a.min(c));
            s1 = s1.min(a.max(c));
        }
    }
    if s0 > s1 {
        return Vec::new();
    }
    let at = |s: f64| {
        let x = (o.x + s * dir.0).clamp(b.min.x, b.max.x);
        let y = (o.y + s * dir.1).clamp(b.min.y, b.max.y);
        Vec3::new(
            snap(x, b.min.x, b.max.x),
            snap(y, b.min.y, b.max.y),
            b.max.z,
        )
    };
    vec![at(s0), at(s1)]
}

/// Snaps a coordinate within a micrometre of a face onto it, so `push_out` sees the face.
fn snap(v: f64, lo: f64, hi: f64) -> f64 {
    if (v - lo).abs() < 1e-7 {
        lo
    } else if (v - hi).abs() < 1e-7 {
        hi
    } else {
        v
    }
}

fn corner_vertices(b: &Aabb, spacing: f64) -> Vec<Vec3> {
    let floor = b.min.z.max(0.0);
    let floating = b.min.z > 0.0;
    let xs = [b.min.x, b.max.x];
    let ys = [b.min.y, b.max.y];
    let mut v = Vec::new();
    let mut levels = vec![b.max.z];
    if floating {
        levels.push(b.min.z);
    }
    for &z in &levels {
        for &x in &xs {
            for &y in &ys {
                v.push(Vec3::new(x, y, z));
            }
        }
        if spacing > 0.0 {
            for &y in &ys {
                v.extend(interior_steps(b.min.x, b.max.x, spacing).map(|x| Vec3::new(x, y, z)));
            }
            for &x in &xs {
                v.extend(interior_steps(b.min.y, b.max.y, spacing).map(|y| Vec3::new(x, y, z)));
            }
        }
    }
    for &x in &xs {
        for &y in &ys {
            if !floating {
                v.push(Vec3::new(x, y, floor));
            }
            if spacing > 0.0 {
                v.extend(interior_steps(floor, b.max.z, spacing).map(|z| Vec3::new(x, y, z)));
            }
        }
    }
    v
}

/// Evenly spaced points strictly between `lo` and `hi`, at most `spacing` apart.
fn interior_steps(lo: f64, hi: f64, spacing: f64) -> impl Iterator<Item = f64> {
    let n = ((hi - lo) / spacing).ceil().max(1.0) as usize;
    let step = (hi - lo) / n as f64;
    (1..n).map(move |k| lo + step * k as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lone() -> Aabb {
        Aabb::from_row([400.0, -100.0, -20.0, 600.0, 100.0, 150.0])
    }

    #[test]
    fn a_lone_building_between_start_and_goal_gives_six_vertices() {
        let (s, t) = (Vec3::new(0.0, 10.0, 50.0), Vec3::new(1000.0, -10.0, 60.0));
        let pl = SectionPlanes::new(&s, &t);
        let v = box_vertices(&lone(), VertexMode::Sections, &pl, 0.0);
        assert_eq!(v.len(), 6, "{v:?}");
        let b = lone();
        for p in &v {
            assert!(!b.contains_interior(p));
            assert!(b.distance(p) > 0.0, "{p:?} not pushed out");
            assert!(b.distance(p) < 0.01);
        }
        // Two fly-over points on top, four fly-around points at the height of the S-T line.
        assert_eq!(v.iter().filter(|p| p.z > b.max.z).count(), 2);
        assert_eq!(v.iter().filter(|p| (p.z - 55.0).abs() < 5.0).count(), 4);
    }

    #[test]
    fn p1_top_corners_lie_in_the_vertical_plane() {
        let (s, t) = (Vec3::new(0.0, 0.0, 10.0), Vec3::new(1000.0, 100.0, 10.0));
        let pl = SectionPlanes::new(&s, &t);
        let n = pl.p1_normal();
        let v = box_vertices(&lone(), VertexMode::Sections, &pl, 0.0);
        let top: Vec<_> = v.iter().filter(|p| p.z > lone().max.z).collect();
        assert_eq!(top.len(), 2);
        for p in top {
            assert!((n.dot(&(p - s))).abs() < 0.01, "{p:?}");
        }
    }

    #[test]
    fn plane_parallel_to_a_face() {
        // S-T runs exactly along the y = -100 face of the buffered box.
        let (s, t) = (
            Vec3::new(0.0, -100.0, 30.0),
            Vec3::new(1000.0, -100.0, 30.0),
        );
        let v = box_vertices(
            &lone(),
            VertexMode::Sections,
            &SectionPlanes::new(&s, &t),
            0.0,
        );
        assert!(v.len() >= 5 && v.len() <= 6, "{v:?}");
        assert!(v.iter().all(|p| p.iter().all(|c| c.is_finite())));
    }

    #[test]
    fn start_straight_below_the_goal() {
        let (s, t) = (Vec3::new(500.0, 0.0, 0.0), Vec3::new(500.0, 0.0, 400.0));
        let v = box_vertices(
            &lone(),
            VertexMode::Sections,
            &SectionPlanes::new(&s, &t),
            0.0,
        );
        assert_eq!(v.len(), 4, "{v:?}");
        assert!(v.iter().all(|p| p.z > lone().max.z));
    }

    #[test]
    fn corners_mode_spaces_points_along_edges() {
        let b = Aabb::from_row([0.0, 0.0, -10.0, 100.0, 50.0, 90.0]);
        let pl = SectionPlanes::new(&Vec3::zeros(), &Vec3::new(1.0, 0.0, 0.0));
        let v = box_vertices(&b, VertexMode::Corners, &pl, 0.0);
        assert_eq!(v.len(), 8); // 4 top corners + 4 at the ground
        let dense = box_vertices(&b, VertexMode::Corners, &pl, 25.0);
        // top edges: 2*(3) + 2*(1) interior points; vertical edges: 4*(3) interior points
        assert_eq!(dense.len(), 8 + 8 + 12);
        assert!(dense.iter().all(|p| p.z >= 0.0));
    }
}
