//! The plan figure: a top view (a map at equal metres per pixel) and a side view (altitude
//! along the path over the buildings beneath it), drawn with plotters' SVG backend.

use std::path::Path;

use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::PlotError;
use super::common::{
    Area, BUFFER, Drawn, PATH, box_key, boxes, buildings, chart, draw_error, finish, finite,
    line_key, map_chart, mesh, span, write_figure,
};
use crate::geometry::{Aabb, Vec3};
use crate::world::World;

/// Figure size in pixels: a title line over two panels side by side.
const SIZE: (u32, u32) = (1400, 680);
/// Most samples taken along the path for the side view's building profile.
const MAX_SAMPLES: f64 = 2000.0;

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
pub fn write_plan_svg(out: &Path, fig: &PlanFigure) -> Result<(), PlotError> {
    let mut text = String::new();
    draw_plan(
        out,
        fig,
        SVGBackend::with_string(&mut text, SIZE).into_drawing_area(),
    )?;
    write_figure(out, &text)
}

/// Draws the figure on `root` (in memory: only [`write_figure`] touches the file system).
fn draw_plan(out: &Path, fig: &PlanFigure, root: Area<'_>) -> Result<(), PlotError> {
    let err = draw_error(out);
    root.fill(&WHITE).map_err(err)?;
    let body = root.titled(fig.title, ("sans-serif", 24)).map_err(err)?;
    let (left, right) = body.split_horizontally(SIZE.0 / 2);
    let boxes = boxes(fig.world);
    top_view(&left, fig, &boxes).map_err(err)?;
    side_view(&right, fig, &boxes).map_err(err)?;
    root.present().map_err(err)
}

/// East (y) across, north (x) up, the same metres per pixel on both axes.
fn top_view(area: &Area, fig: &PlanFigure, boxes: &[(Aabb, Aabb)]) -> Drawn {
    let area = area.titled("top view", ("sans-serif", 18))?;
    let pts = || (fig.vertices.iter().chain(fig.path).chain(fig.raw_path)).filter(finite);
    let corners = || boxes.iter().flat_map(|(_, g)| [g.min, g.max]);
    let (e0, e1) = span(pts().map(|p| p.y).chain(corners().map(|c| c.y)), 0.05);
    let (n0, n1) = span(pts().map(|p| p.x).chain(corners().map(|c| c.x)), 0.05);
    let mut chart = map_chart(&area, (e0, e1), (n0, n1))?;
    buildings(&mut chart, boxes)?;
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
    finish(&mut chart, &path, SeriesLabelPosition::UpperRight)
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
    mesh(&mut chart, "distance along path [m]", "altitude z [m]")?;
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
    finish(&mut chart, &profile, SeriesLabelPosition::UpperRight)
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
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join(format!("skylane_plan_{tag}.svg"));
        write_plan_svg(&out, fig).unwrap();
        assert!(out.exists());
        let text = std::fs::read_to_string(&out).unwrap();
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
        assert!(matches!(e, PlotError::Write { .. }), "{e}");
        let e = e.to_string();
        assert!(
            e.contains("cannot write figure") && e.contains("os error"),
            "{e}"
        );
        assert!(!e.contains("backend error"), "{e}");
    }
}
