//! Pieces shared by the figures: chart layout, range padding, the equal-scale map frame, the
//! shaded buildings with their buffer outlines, legend keys and start/goal markers.

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::PlotError;
use crate::geometry::{Aabb, Vec3};
use crate::world::World;

/// Chart margin and label-area sizes in pixels (the top view's equal scale is derived from them).
const MARGIN: u32 = 12;
const X_LABELS: u32 = 45;
const Y_LABELS: u32 = 65;
/// Colours of the (planned) path and of the buffer zone.
pub(super) const PATH: RGBColor = RGBColor(0, 90, 200);
pub(super) const BUFFER: RGBColor = RGBColor(230, 120, 0);

pub(super) type Area<'b> = DrawingArea<SVGBackend<'b>, Shift>;
pub(super) type Chart<'c, 'b> =
    ChartContext<'c, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;
pub(super) type DrawErr = DrawingAreaErrorKind<std::io::Error>;
pub(super) type Drawn = Result<(), DrawErr>;

/// Writes a drawn figure to `out`: "cannot write figure 'out': <the OS error>" if it cannot (a
/// missing directory, no permission), rather than plotters' "Drawing backend error".
pub(super) fn write_figure(out: &std::path::Path, svg: &str) -> Result<(), PlotError> {
    std::fs::write(out, svg).map_err(|cause| PlotError::Write {
        path: out.to_path_buf(),
        cause,
    })
}

/// The error of drawing the figure of `out`.
pub(super) fn draw_error(out: &std::path::Path) -> impl Fn(DrawErr) -> PlotError + Copy + '_ {
    |cause| PlotError::Draw {
        path: out.to_path_buf(),
        cause,
    }
}

/// True when every coordinate of the point is finite.
pub(super) fn finite(p: &&Vec3) -> bool {
    p.iter().all(|c| c.is_finite())
}

/// The finite buildings as (raw, buffered) boxes, lowest first so taller ones are drawn on top.
pub(super) fn boxes(w: &World) -> Vec<(Aabb, Aabb)> {
    let buffer = w.buffer.max(0.0); // NaN gives 0; an infinite buffer drops every box below
    let mut v: Vec<(Aabb, Aabb)> = (w.obstacles.iter())
        .map(|o| (o.bounds, o.bounds.grown(buffer)))
        .filter(|(_, g)| finite(&&g.min) && finite(&&g.max))
        .collect();
    v.sort_by(|a, b| a.0.max.z.total_cmp(&b.0.max.z));
    v
}

/// `[lo, hi]` of the finite `vals`, widened by `pad` of the extent (at least 1 unit) on each
/// side, so it is never empty or of zero width.
pub(super) fn span(vals: impl Iterator<Item = f64>, pad: f64) -> (f64, f64) {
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

/// A chart on `area` with the standard margin and label areas.
pub(super) fn chart<'c, 'b>(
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

/// A map chart on `area` (east y across, north x up) covering the east range `e` and north
/// range `n` at the same metres per pixel on both axes, with its mesh drawn.
pub(super) fn map_chart<'c, 'b>(
    area: &'c Area<'b>,
    e: (f64, f64),
    n: (f64, f64),
) -> Result<Chart<'c, 'b>, DrawErr> {
    let (w, h) = area.dim_in_pixel(); // minus the layout `chart` uses: the plotting area
    let pw = f64::from(w.saturating_sub(2 * MARGIN + Y_LABELS).max(1));
    let ph = f64::from(h.saturating_sub(2 * MARGIN + X_LABELS).max(1));
    let mpp = ((e.1 - e.0) / pw).max((n.1 - n.0) / ph);
    let (ce, cn) = ((e.0 + e.1) / 2.0, (n.0 + n.1) / 2.0);
    let (he, hn) = (mpp * pw / 2.0, mpp * ph / 2.0);
    let mut chart = chart(area, (ce - he, ce + he), (cn - hn, cn + hn))?;
    mesh(&mut chart, "east y [m]", "north x [m]")?;
    Ok(chart)
}

/// Draws the axes with their descriptions and the major grid (no minor grid lines, which
/// would only add invisible elements to the file).
pub(super) fn mesh<'c, 'b: 'c>(chart: &mut Chart<'c, 'b>, x_desc: &str, y_desc: &str) -> Drawn {
    (chart.configure_mesh())
        .x_desc(x_desc)
        .y_desc(y_desc)
        .max_light_lines(0)
        .light_line_style(WHITE)
        .draw()
}

/// Draws the buildings shaded by height (darker = taller) and dashed buffer outlines.
pub(super) fn buildings<'c, 'b: 'c>(chart: &mut Chart<'c, 'b>, boxes: &[(Aabb, Aabb)]) -> Drawn {
    if boxes.is_empty() {
        return Ok(());
    }
    let (z0, z1) = span(boxes.iter().map(|(b, _)| b.max.z), 0.0);
    let shade = move |z: f64| {
        let v = (215.0 - 165.0 * ((z - z0) / (z1 - z0)).clamp(0.0, 1.0)) as u8;
        RGBColor(v, v, v.saturating_add(10))
    };
    let ring = |b: &Aabb| {
        let (a, c) = (b.min, b.max);
        vec![(a.y, a.x), (c.y, a.x), (c.y, c.x), (a.y, c.x), (a.y, a.x)]
    };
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
    Ok(())
}

/// Draws the legend of the labelled series at `pos`, on a translucent white box.
pub(super) fn legend<'c, 'b: 'c>(chart: &mut Chart<'c, 'b>, pos: SeriesLabelPosition) -> Drawn {
    (chart.configure_series_labels())
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.5))
        .position(pos)
        .draw()
}

/// The legend corner of `chart` over the fewest of `pts` (a corner being 45% of the width by
/// 30% of the height); upper right on ties.
pub(super) fn quiet_corner<'c, 'b: 'c>(
    chart: &Chart<'c, 'b>,
    pts: impl Iterator<Item = (f64, f64)> + Clone,
) -> SeriesLabelPosition {
    use SeriesLabelPosition::{LowerLeft, LowerRight, UpperLeft, UpperRight};
    let (x, y) = (chart.x_range(), chart.y_range());
    let frac = |v: f64, r: &std::ops::Range<f64>| (v - r.start) / (r.end - r.start);
    let count = |right: bool, upper: bool| {
        let hit = |&(px, py): &(f64, f64)| {
            let (fx, fy) = (frac(px, &x), frac(py, &y));
            (if right { fx > 0.55 } else { fx < 0.45 }) && (if upper { fy > 0.7 } else { fy < 0.3 })
        };
        pts.clone().filter(hit).count()
    };
    let corners = [
        (UpperRight, true, true),
        (UpperLeft, false, true),
        (LowerRight, true, false),
        (LowerLeft, false, false),
    ];
    let best = corners.into_iter().min_by_key(|(_, r, u)| count(*r, *u));
    best.map_or(UpperRight, |c| c.0)
}

/// Draws the legend at `pos`, then the start (green) and goal (red, smaller, so both show when
/// they coincide) markers at the ends of `pts`, so the legend never hides them.
pub(super) fn finish<'c, 'b: 'c>(
    chart: &mut Chart<'c, 'b>,
    pts: &[(f64, f64)],
    pos: SeriesLabelPosition,
) -> Drawn {
    legend(chart, pos)?;
    let ends = [(pts.first(), 7, GREEN), (pts.last(), 5, RED)];
    let ends = ends
        .into_iter()
        .filter_map(|(p, r, c)| p.map(|p| Circle::new(*p, r, c.filled())));
    chart.draw_series(ends)?;
    Ok(())
}

/// Legend entries for the start and goal markers that [`finish`] draws after the legend (so
/// no series carries them): the same circles, labelled.
pub(super) fn end_keys<'c, 'b: 'c>(chart: &mut Chart<'c, 'b>) -> Drawn {
    for (label, r, c) in [("start", 7, GREEN), ("goal", 5, RED)] {
        (chart.draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?)
            .label(label)
            .legend(move |(x, y)| Circle::new((x + 8, y), r, c.filled()));
    }
    Ok(())
}

/// Legend keys: a short line, and a filled swatch.
pub(super) fn line_key(style: ShapeStyle) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], style)
}

pub(super) fn box_key(color: RGBColor) -> impl Fn((i32, i32)) -> Rectangle<(i32, i32)> {
    move |(x, y)| Rectangle::new([(x, y - 5), (x + 16, y + 5)], color.filled())
}
