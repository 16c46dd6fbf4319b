//! The plan figure: a top view (a map at equal metres per pixel) and a side view (altitude
//! along the path over the buildings beneath it), drawn with plotters' SVG backend.

use std::path::Path;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use crate::geometry::{Aabb, Vec3};
use crate::world::World;

/// Figure size in pixels: a title line over two panels side by side.
const SIZE: (u32, u32) = (1400, 680);
/// Chart margin and label-area sizes in pixels (the top view's equal scale is derived from them).
const MARGIN: u32 = 12;
const X_LABELS: u32 = 45;
const Y_LABELS: u32 = 65;
/// Most samples taken along the path for the side view's building profile.
const MAX_SAMPLES: f64 = 2000.0;
const PATH: RGBColor = RGBColor(0, 90, 200);
const BUFFER: RGBColor = RGBColor(230, 120, 0);

type Area<'b> = DrawingArea<SVGBackend<'b>, Shift>;
type Chart<'c, 'b> = ChartContext<'c, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;
type DrawErr = DrawingAreaErrorKind<std::io::Error>;
type Drawn = Result<(), DrawErr>;

/// What a plan figure shows.
pub struct PlanFigure<'a> {
    /// The world (raw buildings; the buffer is drawn around them).
    pub world: &'a World,
    /// Roadmap vertices.
    pub vertices: &'a [Vec3],
    /// The final path.
    pub path: &'a [Vec3],
    /// The algorithm's path before shortcutting.
    pub raw_path: &'a [Vec3],
    /// Title line.
    pub title: &'a str,
}

/// Writes the top and side views of `fig` to `out` as one SVG. Non-finite points and boxes are
/// skipped; empty inputs give empty (but labelled) panels.
pub fn write_plan_svg(out: &Path, fig: &PlanFigure) -> Result<(), String> {
    let err = |e: DrawErr| format!("cannot write svg '{}': {e}", out.display());
    let root = SVGBackend::new(out, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let body = root.titled(fig.title, ("sans-serif", 24)).map_err(err)?;
    let (left, right) = body.split_horizontally(SIZE.0 / 2);
    let boxes = boxes(fig.world);
    top_view(&left, fig, &boxes).map_err(err)?;
    side_view(&right, fig, &boxes).map_err(err)?;
    root.present().map_err(err)
}

fn finite(p: &&Vec3) -> bool {
    p.iter().all(|c| c.is_finite())
}

/// The finite buildings as (raw, buffered) boxes, lowest first so taller ones are drawn on top.
fn boxes(w: &World) -> Vec<(Aabb, Aabb)> {
    let buffer = w.buffer.max(0.0); // NaN gives 0; an infinite buffer drops every box below
    let mut v: Vec<(Aabb, Aabb)> = (w.obstacles.iter())
        .map(|o| (o.bounds, o.bounds.grown(buffer)))
        .filter(|(_, g)| finite(&&g.min) && finite(&&g.max))
        .collect();
    v.sort_by(|a, b| a.0.max.z.total_cmp(&b.0.max.z));
    v
}

/// `[lo, hi]` of the finite `vals`, widened by `pad` of the extent (at least 1 m) on each side,
/// so it is never empty or of zero width.
fn span(vals: impl Iterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (lo, hi) = vals
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
            (l.min(v), h.max(v))
        });
    let p = ((hi - lo) * pad).max(1.0);
    if lo > hi || !p.is_finite() || !(lo - p).is_finite() || !(hi + p).is_finite() {
        return (-1.0, 1.0);
    }
    (lo - p, hi + p)
}

fn chart<'c, 'b>(
    area: &'c Area<'b>,
    x: (f64, f64),
    y: (f64, f64),
) -> Result<Chart<'c, 'b>, DrawErr> {
    ChartBuilder::on(area)
        .margin(MARGIN)
        .x_label_area_size(X_LABELS)
        .y_label_area_size(Y_LABELS)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)
}

/// Draws the legend, then the start (green) and goal (red, smaller, so both show when they
/// coincide) markers at the ends of `pts`, so the legend never hides them.
fn finish<'c, 'b: 'c>(chart: &mut Chart<'c, 'b>, pts: &[(f64, f64)]) -> Drawn {
    (chart.configure_series_labels())
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.5))
        .position(SeriesLabelPosition::UpperRight)
        .draw()?;
    let ends = [(pts.first(), 7, GREEN), (pts.last(), 5, RED)];
    let ends = ends
        .into_iter()
        .filter_map(|(p, r, c)| p.map(|p| Circle::new(*p, r, c.filled())));
    chart.draw_series(ends)?;
    Ok(())
}

/// Legend keys: a short line, and a filled swatch.
fn line_key(style: ShapeStyle) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], style)
}

fn box_key(color: RGBColor) -> impl Fn((i32, i32)) -> Rectangle<(i32, i32)> {
    move |(x, y)| Rectangle::new([(x, y - 5), (x + 16, y + 5)], color.filled())
}

/// East (y) across, north (x) up, the same metres per pixel on both axes.
fn top_view(area: &Area, fig: &PlanFigure, boxes: &[(Aabb, Aabb)]) -> Drawn {
    let area = area.titled("top view", ("sans-serif", 18))?;
    let pts = || (fig.vertices.iter().chain(fig.path).chain(fig.raw_path)).filter(finite);
    let corners = || boxes.iter().flat_map(|(_, g)| [g.min, g.max]);
    let (e0, e1) = span(pts().map(|p| p.y).chain(corners().map(|c| c.y)), 0.05);
    let (n0, n1) = span(pts().map(|p| p.x).chain(corners().map(|c| c.x)), 0.05);
    let (w, h) = area.dim_in_pixel(); // minus the layout `chart` uses: the plotting area
    let pw = f64::from(w.saturating_sub(2 * MARGIN + Y_LABELS).max(1));
    let ph = f64::from(h.saturating_sub(2 * MARGIN + X_LABELS).max(1));
    let mpp = ((e1 - e0) / pw).max((n1 - n0) / ph);
    let (ce, cn) = ((e0 + e1) / 2.0, (n0 + n1) / 2.0);
    let (he, hn) = (mpp * pw / 2.0, mpp * ph / 2.0);
    let mut chart = chart(&area, (ce - he, ce + he), (cn - hn, cn + hn))?;
    (chart.configure_mesh())
        .x_desc("east y [m]")
        .y_desc("north x [m]")
        .light_line_style(WHITE)
        .draw()?;

    let (z0, z1) = span(boxes.iter().map(|(b, _)| b.max.z), 0.0);
    let shade = move |z: f64| {
        let v = (215.0 - 165.0 * ((z - z0) / (z1 - z0)).clamp(0.0, 1.0)) as u8;
        RGBColor(v, v, v.saturating_add(10))
    };
    let ring = |b: &Aabb| {
        let (a, c) = (b.min, b.max);
        vec![(a.y, a.x), (c.y, a.x), (c.y, c.x), (a.y, c.x), (a.y, a.x)]
    };
    if !boxes.is_empty() {
        let fills = boxes.iter().map(|(b, _)| {
            Rectangle::new(
                [(b.min.y, b.min.x), (b.max.y, b.max.x)],
                shade(b.max.z).filled(),
            )
        });
        (chart.draw_series(fills)?)
            .label("building (darker = taller)")
            .legend(box_key(shade(z1)));
        let style = BUFFER.stroke_width(1);
        let outlines = boxes
            .iter()
            .map(|(_, g)| DashedPathElement::new(ring(g), 5, 3, style));
        (chart.draw_series(outlines)?)
            .label("buffer zone")
            .legend(line_key(style));
    }
    if fig.vertices.iter().any(|p| finite(&p)) {
        let dot = PATH.mix(0.35).filled();
        let dots = fig.vertices.iter().filter(finite);
        (chart.draw_series(dots.map(|p| Circle::new((p.y, p.x), 2, dot)))?)
            .label("roadmap vertex")
            .legend(move |(x, y)| Circle::new((x + 8, y), 2, dot));
    }
    let map = |pts: &[Vec3]| -> Vec<(f64, f64)> {
        pts.iter().filter(finite).map(|p| (p.y, p.x)).collect()
    };
    let raw = map(fig.raw_path);
    if raw.len() >= 2 {
        let style = RGBColor(110, 110, 110).stroke_width(1);
        (chart.draw_series(std::iter::once(DashedPathElement::new(raw, 6, 4, style)))?)
            .label("raw path")
            .legend(line_key(style));
    }
    let path = map(fig.path);
    (chart.draw_series(LineSeries::new(path.iter().copied(), PATH.stroke_width(3)))?)
        .label("path (start green, goal red)")
        .legend(line_key(PATH.stroke_width(3)));
    finish(&mut chart, &path)
}

/// Altitude against 3-D distance along the path, over the raw (filled) and buffered (line) building tops beneath it.
fn side_view(area: &Area, fig: &PlanFigure, boxes: &[(Aabb, Aabb)]) -> Drawn {
    let area = area.titled("side view", ("sans-serif", 18))?;
    let path: Vec<Vec3> = fig.path.iter().filter(finite).copied().collect();
    let mut dist = vec![0.0; path.len()];
    for i in 1..path.len() {
        dist[i] = dist[i - 1] + (path[i] - path[i - 1]).norm();
    }
    let total = dist.last().copied().unwrap_or(0.0);
    let inside = |b: &Aabb, p: &Vec3| {
        (b.min.x..=b.max.x).contains(&p.x) && (b.min.y..=b.max.y).contains(&p.y)
    };
    let tops = |p: &Vec3| {
        let top = |pick: fn(&(Aabb, Aabb)) -> &Aabb| {
            let hit = boxes.iter().map(pick).filter(|b| inside(b, p));
            hit.map(|b| b.max.z).fold(0.0f64, f64::max)
        };
        (top(|b| &b.0), top(|b| &b.1))
    };
    let step = (total / MAX_SAMPLES).max(0.5);
    let mut samples: Vec<(f64, (f64, f64))> = Vec::new();
    for (i, seg) in path.windows(2).enumerate() {
        let len = dist[i + 1] - dist[i];
        let n = ((len / step).ceil() as usize).max(1);
        for k in 0..n {
            let t = k as f64 / n as f64;
            samples.push((dist[i] + len * t, tops(&(seg[0] + (seg[1] - seg[0]) * t))));
        }
    }
    if let (Some(p), true) = (path.last(), path.len() >= 2) {
        samples.push((total, tops(p)));
    }

    let x = span([0.0, total].into_iter(), 0.02);
    let heights = samples.iter().map(|(_, (_, b))| *b);
    let y = span(path.iter().map(|p| p.z).chain(heights).chain([0.0]), 0.08);
    let mut chart = chart(&area, x, y)?;
    (chart.configure_mesh())
        .x_desc("distance along path [m]")
        .y_desc("altitude z [m]")
        .light_line_style(WHITE)
        .draw()?;
    if samples.iter().any(|(_, (_, b))| *b > 0.0) {
        let grey = RGBColor(170, 170, 175);
        let mut outline: Vec<(f64, f64)> = vec![(0.0, 0.0)];
        outline.extend(samples.iter().map(|(s, (h, _))| (*s, *h)));
        outline.push((total, 0.0));
        (chart.draw_series(std::iter::once(Polygon::new(outline, grey.filled())))?)
            .label("buildings under path")
            .legend(box_key(grey));
        let buffered = samples.iter().map(|(s, (_, b))| (*s, *b));
        (chart.draw_series(LineSeries::new(buffered, BUFFER.stroke_width(1)))?)
            .label("buffered top")
            .legend(line_key(BUFFER.stroke_width(1)));
    }
    let profile: Vec<(f64, f64)> = dist.iter().zip(&path).map(|(s, p)| (*s, p.z)).collect();
    let line = LineSeries::new(profile.iter().copied(), PATH.stroke_width(3));
    (chart.draw_series(line)?)
        .label("path altitude")
        .legend(line_key(PATH.stroke_width(3)));
    finish(&mut chart, &profile)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pts(rows: &[[f64; 3]]) -> Vec<Vec3> {
        rows.iter().map(|r| Vec3::from(*r)).collect()
    }

    fn figure<'a>(world: &'a World, path: &'a [Vec3], title: &'a str) -> PlanFigure<'a> {
        PlanFigure {
            world,
            vertices: &[],
            path,
            raw_path: &[],
            title,
        }
    }

    /// Writes `fig` to a fresh temp file and returns the text, checked to be an SVG document.
    fn write_and_read(fig: &PlanFigure, tag: &str) -> String {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos());
        let name = format!("skylane_plan_{tag}_{}_{nanos}.svg", std::process::id());
        let out = std::env::temp_dir().join(name);
        write_plan_svg(&out, fig).unwrap();
        assert!(out.exists());
        let text = std::fs::read_to_string(&out).unwrap();
        let _ = std::fs::remove_file(&out);
        let body = text.trim_start();
        let body = match body.strip_prefix("<?xml") {
            Some(rest) => rest.split_once("?>").map_or("", |(_, r)| r).trim_start(),
            None => body,
        };
        assert!(body.starts_with("<svg"), "not an svg");
        text
    }

    #[test]
    fn small_world_figure_has_buildings_and_paths() {
        let tall = Aabb::from_row([10.0, 10.0, 0.0, 30.0, 20.0, 40.0]);
        let low = Aabb::from_row([40.0, 0.0, 0.0, 50.0, 25.0, 15.0]);
        let world = World::from_boxes(2.0, [tall, low]);
        let path = pts(&[[0.0, 0.0, 5.0], [35.0, 22.0, 45.0], [60.0, 30.0, 10.0]]);
        let mut raw = pts(&[[0.0, 0.0, 5.0], [8.0, 22.0, 44.0], [36.0, 24.0, 45.0]]);
        raw.push(path[2]);
        let mut vertices = raw.clone();
        vertices.push(Vec3::new(f64::NAN, 1.0, f64::INFINITY));
        let fig = PlanFigure {
            vertices: &vertices,
            raw_path: &raw,
            ..figure(&world, &path, "a <b> & c")
        };
        let text = write_and_read(&fig, "small");
        assert!(text.contains("<rect"));
        assert!(text.contains("<polyline") || text.contains("<path"));
        assert!(text.contains("a &lt;b&gt; &amp; c"));
        assert!(text.contains("east y [m]") && text.contains("altitude z [m]"));
    }

    #[test]
    fn empty_world_with_two_point_path_still_writes() {
        let world = World::from_boxes(0.0, []);
        let path = pts(&[[1.0, 1.0, 10.0], [1.0, 1.0, 10.0]]);
        write_and_read(&figure(&world, &path, ""), "empty");
        write_and_read(&figure(&world, &[], "nothing"), "nothing");
    }

    #[test]
    fn unwritable_path_is_an_error() {
        let world = World::from_boxes(0.0, []);
        let out = std::env::temp_dir().join("skylane_no_such_dir_4c1f/fig.svg");
        let e = write_plan_svg(&out, &figure(&world, &[], "x")).unwrap_err();
        assert!(e.contains("cannot write svg"), "{e}");
    }
}
