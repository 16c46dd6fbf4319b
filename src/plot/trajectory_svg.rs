//! The flight figure (the paper's figures 5-9 for one flight), drawn with plotters' SVG
//! backend: a top view and a side view of the planned path against the flown trajectory, and
//! the position, speed, acceleration and distance-to-plan histories with the airframe's limits.

use std::iter::once;
use std::path::Path;

use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::PlotError;
use super::common::{
    Area, BUFFER, Chart, Drawn, PATH, boxes, buildings, chart, draw_error, end_keys, finish,
    finite, legend, line_key, map_chart, mesh, quiet_corner, span, write_figure,
};
use crate::geometry::{Aabb, Vec3};
use crate::vehicle::{Profile, Sample};
use crate::world::World;

/// Figure size in pixels: a title line over a 2 x 3 grid of panels.
const SIZE: (u32, u32) = (1600, 1000);
/// Most samples drawn; longer flights are thinned evenly (the last sample is always kept).
const MAX_POINTS: usize = 5000;
const FLOWN: RGBColor = RGBColor(25, 25, 25);
/// Colours of the other vehicles' tracks in the top view, in turn.
const OTHERS: [RGBColor; 4] = [
    RGBColor(150, 60, 190),
    RGBColor(0, 150, 150),
    RGBColor(190, 120, 0),
    RGBColor(120, 120, 120),
];
const LIMIT: RGBColor = RGBColor(210, 30, 30);
const AXES: [(&str, RGBColor); 3] = [
    ("x (north)", RGBColor(200, 40, 40)),
    ("y (east)", RGBColor(30, 140, 30)),
    ("z (up)", PATH),
];

/// What a flight figure shows.
pub struct TrajectoryFigure<'a> {
    /// The world (raw buildings, buffer drawn around them).
    pub world: &'a World,
    /// The upper layer's path (waypoints).
    pub plan: &'a [Vec3],
    /// The flown trajectory, one sample per control tick.
    pub samples: &'a [Sample],
    /// Other vehicles' flown tracks `(label, samples)`, drawn in the top view only (a fleet's
    /// log); empty for one vehicle.
    pub others: &'a [(String, &'a [Sample])],
    /// Limits to draw on the speed and acceleration panels.
    pub profile: &'a Profile,
    /// Title line.
    pub title: &'a str,
}

/// Writes the flight figure of `fig` to `out` as one SVG: top view, side view, position,
/// speed, acceleration and distance to the plan. Non-finite values are skipped, flights of
/// more than 5000 samples are thinned, and empty inputs give empty (but labelled) panels.
pub fn write_trajectory_svg(out: &Path, fig: &TrajectoryFigure) -> Result<(), PlotError> {
    let mut text = String::new();
    draw_trajectory(
        out,
        fig,
        SVGBackend::with_string(&mut text, SIZE).into_drawing_area(),
    )?;
    write_figure(out, &text)
}

/// Draws the figure on `root` (in memory: only [`write_figure`] touches the file system).
fn draw_trajectory(out: &Path, fig: &TrajectoryFigure, root: Area<'_>) -> Result<(), PlotError> {
    let err = draw_error(out);
    root.fill(&WHITE).map_err(err)?;
    let body = root.titled(fig.title, ("sans-serif", 24)).map_err(err)?;
    let panels = body.split_evenly((2, 3));
    let [top, side, pos, speed, acc, off] = &panels[..] else {
        return Err(PlotError::Layout {
            path: out.to_path_buf(),
        });
    };
    let (fl, p) = (Flight::new(fig), fig.profile);
    top_view(top, &fl, &boxes(fig.world)).map_err(err)?;
    side_view(side, &fl).map_err(err)?;
    let xyz = AXES.iter().enumerate();
    let xyz = xyz.map(|(i, (name, c))| fl.line(name, *c, |s| s.pos[i]));
    time_panel(pos, "position", "position [m]", &fl, xyz.collect()).map_err(err)?;
    let lines = [
        Some(fl.line("|v| flown", FLOWN, |s| s.vel.norm())),
        fl.limit("v_max", p.v_max, "m/s", LIMIT),
        fl.limit("v_min", p.v_min, "m/s", BUFFER),
        (fl.limit("cruise", p.cruise, "m/s", PATH)).map(|l| Line { dashed: true, ..l }),
    ];
    let lines = lines.into_iter().flatten().collect();
    time_panel(speed, "speed", "speed |v| [m/s]", &fl, lines).map_err(err)?;
    let lines = [
        Some(fl.line("|a| applied", FLOWN, |s| s.acc.norm())),
        fl.limit("a_max", p.a_max, "m/s²", LIMIT),
    ];
    let (lines, y_desc) = (lines.into_iter().flatten(), "acceleration |a| [m/s²]");
    time_panel(acc, "acceleration", y_desc, &fl, lines.collect()).map_err(err)?;
    let off_plan = |s: &Sample| fl.project(&s.pos).map_or(f64::NAN, |(_, d)| d);
    let lines = vec![fl.line("distance to plan", FLOWN, off_plan)];
    time_panel(off, "tracking", "distance to plan [m]", &fl, lines).map_err(err)?;
    root.present().map_err(err)
}

/// What is drawn of a flight: the finite plan points with their distance along the plan, the
/// samples with a finite time (thinned to at most `MAX_POINTS + 1`), and the time axis range.
struct Flight<'a> {
    plan: Vec<Vec3>,
    along: Vec<f64>,
    samples: Vec<&'a Sample>,
    t: (f64, f64),
    /// The other vehicles' finite positions (thinned), with their labels.
    others: Vec<(&'a str, Vec<Vec3>)>,
}

impl<'a> Flight<'a> {
    fn new(fig: &TrajectoryFigure<'a>) -> Self {
        let plan: Vec<Vec3> = fig.plan.iter().filter(finite).copied().collect();
        let timed: Vec<&Sample> = fig.samples.iter().filter(|s| s.t.is_finite()).collect();
        let samples = thin(&timed);
        let t = span(samples.iter().map(|s| s.t), 0.02);
        let others = fig.others.iter().map(|(label, track)| {
            let all: Vec<&Sample> = track.iter().collect();
            let pos = thin(&all).into_iter().map(|s| s.pos);
            (label.as_str(), pos.filter(|p| finite(&p)).collect())
        });
        Flight {
            along: along(&plan),
            plan,
            samples,
            t,
            others: others.collect(),
        }
    }

    /// `(t, f(sample))` for the samples where both are finite, as a solid line.
    fn line(&self, label: &str, color: RGBColor, f: impl Fn(&Sample) -> f64) -> Line {
        let pts = self.samples.iter().map(|s| (s.t, f(s)));
        let pts = pts.filter(|(_, v)| v.is_finite()).collect();
        Line {
            label: label.to_string(),
            pts,
            color,
            dashed: false,
        }
    }

    /// A horizontal line at the limit `v` across the time range, when `v` is finite and > 0.
    fn limit(&self, name: &str, v: f64, unit: &str, color: RGBColor) -> Option<Line> {
        let label = format!("{name} = {v:.1} {unit}");
        let pts = vec![(self.t.0, v), (self.t.1, v)];
        let line = Line {
            label,
            pts,
            color,
            dashed: false,
        };
        (v.is_finite() && v > 0.0).then_some(line)
    }

    /// The nearest point of the plan to `p`: (its distance along the plan, its distance to
    /// `p`); `None` without a plan.
    fn project(&self, p: &Vec3) -> Option<(f64, f64)> {
        let mut best = self.plan.first().map(|a| (0.0, (p - a).norm()))?;
        for (i, w) in self.plan.windows(2).enumerate() {
            let d = w[1] - w[0];
            let l2 = d.norm_squared();
            let u = ((p - w[0]).dot(&d) / l2.max(f64::MIN_POSITIVE)).clamp(0.0, 1.0);
            let off = (p - (w[0] + d * u)).norm();
            if off < best.1 {
                best = (self.along[i] + u * (self.along[i + 1] - self.along[i]), off);
            }
        }
        Some(best)
    }
}

/// Every `ceil(n / MAX_POINTS)`-th item of `items`, and the last one.
fn thin<'a>(items: &[&'a Sample]) -> Vec<&'a Sample> {
    let step = items.len().div_ceil(MAX_POINTS).max(1);
    let mut v: Vec<&Sample> = items.iter().step_by(step).copied().collect();
    v.extend(items.last().filter(|_| (items.len() - 1) % step != 0));
    v
}

/// Cumulative 3-D distance along `pts`, starting at 0.
fn along(pts: &[Vec3]) -> Vec<f64> {
    let mut s = 0.0;
    let steps = pts.windows(2).map(|w| {
        s += (w[1] - w[0]).norm();
        s
    });
    pts.first().map(|_| 0.0).into_iter().chain(steps).collect()
}

/// Draws the flown trajectory (solid) and over it the plan (dashed, with waypoint markers),
/// then the legend in the corner with the fewest points (of these and `others`), and the start
/// and goal markers at the plan's ends (the flight's, without a plan).
fn plan_and_flown<'c, 'b: 'c>(
    chart: &mut Chart<'c, 'b>,
    plan: &[(f64, f64)],
    flown: &[(f64, f64)],
    others: &[(f64, f64)],
) -> Drawn {
    let style = FLOWN.stroke_width(2);
    (chart.draw_series(LineSeries::new(flown.iter().copied(), style))?)
        .label("flown")
        .legend(line_key(style));
    let style = PATH.stroke_width(2);
    if plan.len() >= 2 {
        chart.draw_series(once(DashedPathElement::new(plan.to_vec(), 8, 5, style)))?;
    }
    (chart.draw_series(plan.iter().map(|p| Cross::new(*p, 5, style)))?)
        .label("plan (x = waypoint)")
        .legend(line_key(style));
    let ends = if plan.is_empty() { flown } else { plan };
    if !ends.is_empty() {
        end_keys(chart)?;
    }
    let corner = quiet_corner(chart, plan.iter().chain(flown).chain(others).copied());
    finish(chart, ends, corner)
}

/// East (y) across, north (x) up at equal scale, over the buildings.
fn top_view(area: &Area, fl: &Flight, boxes: &[(Aabb, Aabb)]) -> Drawn {
    let area = area.titled("top view", ("sans-serif", 18))?;
    let plan: Vec<(f64, f64)> = fl.plan.iter().map(|p| (p.y, p.x)).collect();
    let flown = fl.samples.iter().map(|s| &s.pos).filter(finite);
    let flown: Vec<(f64, f64)> = flown.map(|p| (p.y, p.x)).collect();
    let corners = || {
        boxes.iter().flat_map(|(_, g)| {
            let (a, b, c) = (g.min, g.max, g.center());
            [(a.y, a.x), (b.y, b.x), (a.y, b.x), (b.y, a.x), (c.y, c.x)]
        })
    };
    let others: Vec<(&str, Vec<(f64, f64)>)> = (fl.others.iter())
        .map(|(label, pos)| (*label, pos.iter().map(|p| (p.y, p.x)).collect()))
        .collect();
    let other_pts = || others.iter().flat_map(|(_, t)| t.iter().copied());
    let pts = || {
        (plan.iter().chain(&flown).copied())
            .chain(corners())
            .chain(other_pts())
    };
    let e = span(pts().map(|p| p.0), 0.05);
    let n = span(pts().map(|p| p.1), 0.05);
    let mut chart = map_chart(&area, e, n)?;
    buildings(&mut chart, boxes)?;
    for ((label, track), color) in others.iter().zip(OTHERS.iter().cycle()) {
        let style = color.stroke_width(2);
        (chart.draw_series(LineSeries::new(track.iter().copied(), style))?)
            .label(format!("{label} flown"))
            .legend(line_key(style));
    }
    let quiet: Vec<(f64, f64)> = corners().chain(other_pts()).collect();
    plan_and_flown(&mut chart, &plan, &flown, &quiet)
}

/// Altitude against distance along the plan (the flown samples at their nearest point of the
/// plan); against distance flown when the plan has fewer than two points.
fn side_view(area: &Area, fl: &Flight) -> Drawn {
    let area = area.titled("side view", ("sans-serif", 18))?;
    let plan = fl.along.iter().zip(&fl.plan);
    let plan: Vec<(f64, f64)> = plan.map(|(s, p)| (*s, p.z)).collect();
    let pos = fl.samples.iter().map(|s| s.pos);
    let pos: Vec<Vec3> = pos.filter(|p| finite(&p)).collect();
    let (flown, x_desc): (Vec<(f64, f64)>, _) = if plan.len() >= 2 {
        let at = |p: &Vec3| fl.project(p).map(|(s, _)| (s, p.z));
        let s = pos.iter().filter_map(at);
        (s.collect(), "distance along plan [m]")
    } else {
        let s = along(&pos).into_iter().zip(&pos).map(|(s, p)| (s, p.z));
        (s.collect(), "distance flown [m]")
    };
    let pts = || plan.iter().chain(&flown);
    let x = span(pts().map(|p| p.0), 0.02);
    let y = span(pts().map(|p| p.1).chain([0.0]), 0.08);
    let mut chart = chart(&area, x, y)?;
    mesh(&mut chart, x_desc, "altitude z [m]")?;
    plan_and_flown(&mut chart, &plan, &flown, &[])
}

/// One labelled line of a time panel.
struct Line {
    label: String,
    pts: Vec<(f64, f64)>,
    color: RGBColor,
    dashed: bool,
}

/// Values against time, with head room above for the legend; from just below 0 when none is
/// negative.
fn time_panel(area: &Area, title: &str, y_desc: &str, fl: &Flight, lines: Vec<Line>) -> Drawn {
    let area = area.titled(title, ("sans-serif", 18))?;
    let vals = || lines.iter().flat_map(|l| l.pts.iter().map(|p| p.1));
    let (lo, hi) = span(vals().chain([0.0]), 0.04);
    let negative = vals().any(|v| v < 0.0);
    let lo = if negative { lo } else { -0.03 * hi };
    let mut chart = chart(&area, fl.t, (lo, hi + 0.3 * (hi - lo)))?;
    mesh(&mut chart, "time t [s]", y_desc)?;
    for l in lines {
        let style = l.color.stroke_width(if l.dashed { 1 } else { 2 });
        let anno = if l.dashed {
            chart.draw_series(once(DashedPathElement::new(l.pts, 8, 5, style)))?
        } else {
            chart.draw_series(LineSeries::new(l.pts, style))?
        };
        anno.label(l.label).legend(line_key(style));
    }
    legend(&mut chart, SeriesLabelPosition::UpperRight)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `n` samples 0.1 s apart along a climbing arc of radius 40 m.
    fn arc(n: usize) -> Vec<Sample> {
        let at = |t: f64| {
            let (s, c) = (t / 10.0).sin_cos();
            let pos = Vec3::new(40.0 * s, 40.0 * (1.0 - c), 5.0 + t);
            let (vel, acc) = (
                Vec3::new(4.0 * c, 4.0 * s, 1.0),
                Vec3::new(-0.4 * s, 0.4 * c, 0.0),
            );
            Sample { t, pos, vel, acc }
        };
        (0..n).map(|i| at(i as f64 * 0.1)).collect()
    }

    /// Writes the figure to a fresh temp file and returns the text, checked to be an SVG.
    fn write_and_read(
        world: &World,
        plan: &[Vec3],
        samples: &[Sample],
        profile: &Profile,
    ) -> String {
        let (title, pid, n) = ("flight & <test>", std::process::id(), samples.len());
        let out = std::env::temp_dir().join(format!("skylane_traj_{n}_{pid}.svg"));
        let fig = TrajectoryFigure {
            world,
            plan,
            samples,
            others: &[],
            profile,
            title,
        };
        write_trajectory_svg(&out, &fig).unwrap();
        let text = std::fs::read_to_string(&out).unwrap();
        let _ = std::fs::remove_file(&out);
        let body = text.trim_start();
        let body = match body.strip_prefix("<?xml") {
            Some(rest) => rest.split_once("?>").map_or("", |(_, r)| r).trim_start(),
            None => body,
        };
        assert!(body.starts_with("<svg"), "not an svg");
        assert!(text.contains("flight &amp; &lt;test&gt;"));
        text
    }

    #[test]
    fn synthetic_flight_draws_every_panel() {
        let world = World::from_boxes(2.0, [Aabb::from_row([10.0, 20.0, 0.0, 20.0, 30.0, 12.0])]);
        let plan = [[0.0, 0.0, 5.0], [30.0, 10.0, 15.0], [35.0, 45.0, 25.0]].map(Vec3::from);
        let mut samples = arc(200);
        samples[50].pos.x = f64::NAN;
        samples[60].t = f64::NAN;
        let profile = Profile::fixed_wing();
        let text = write_and_read(&world, &plan, &samples, &profile);
        assert!(text.contains("<polyline") || text.contains("<path"));
        assert!(text.contains(&format!("a_max = {:.1} m/s²", profile.a_max)));
        assert!(text.contains("v_min = ") && text.contains("cruise = "));
        assert!(text.contains("east y [m]") && text.contains("time t [s]"));
        assert!(!text.contains("NaN"));
        let labels: Vec<&str> = text.lines().map(str::trim).collect();
        for key in ["building (darker = taller)", "buffer zone", "start", "goal"] {
            assert!(labels.contains(&key), "no legend entry '{key}'");
        }
    }

    #[test]
    fn other_vehicles_are_drawn_and_keyed_in_the_top_view() {
        let world = World::from_boxes(0.0, []);
        let (mine, theirs) = (arc(50), arc(40));
        let others = [("vehicle 12".to_string(), &theirs[..])];
        let out =
            std::env::temp_dir().join(format!("skylane_traj_fleet_{}.svg", std::process::id()));
        let fig = TrajectoryFigure {
            world: &world,
            plan: &[],
            samples: &mine,
            others: &others,
            profile: &Profile::fixed_wing(),
            title: "fleet",
        };
        write_trajectory_svg(&out, &fig).unwrap();
        let text = std::fs::read_to_string(&out).unwrap();
        let _ = std::fs::remove_file(&out);
        assert!(text.lines().any(|l| l.trim() == "vehicle 12 flown"));
        assert!(
            text.contains("stroke=\"#963CBE\""),
            "the other track in its colour"
        );
    }

    #[test]
    fn empty_and_tiny_flights_still_write_and_bad_paths_fail() {
        let world = World::from_boxes(0.0, []);
        let profile = Profile::multicopter();
        for (plan, samples) in [(vec![], vec![]), (vec![Vec3::repeat(f64::NAN)], arc(1))] {
            let text = write_and_read(&world, &plan, &samples, &profile);
            assert!(!text.contains("v_min = ") && text.contains("a_max = "));
        }
        let out = std::env::temp_dir().join("skylane_no_such_dir_7e2a/fig.svg");
        let (world, plan, samples, profile, title) = (&world, &[], &[], &profile, "");
        let fig = TrajectoryFigure {
            world,
            plan,
            samples,
            others: &[],
            profile,
            title,
        };
        let e = write_trajectory_svg(&out, &fig).unwrap_err();
        assert!(matches!(e, PlotError::Write { .. }), "{e}");
        let e = e.to_string();
        assert!(
            e.contains("cannot write figure") && e.contains("os error"),
            "{e}"
        );
        assert!(!e.contains("backend error"), "{e}");
    }

    #[test]
    fn long_flights_are_thinned_keeping_the_last_sample() {
        let samples = arc(12_345);
        let refs: Vec<&Sample> = samples.iter().collect();
        let kept = thin(&refs);
        assert!(kept.len() <= MAX_POINTS + 1 && kept.len() > MAX_POINTS / 2);
        assert_eq!(kept.last().map(|s| s.t), samples.last().map(|s| s.t));
        assert_eq!(thin(&refs[..3]).len(), 3);
        assert!(thin(&[]).is_empty());
    }
}
