//! The surveillance figure (the second paper's figures 2-4): the fleet's ground tracks over the
//! no-fly zones with the target's track, and the coverage timeline (which UAV sees the target
//! when, any of them, and the 30 s moving-average coverage), drawn with plotters' SVG backend.

use std::iter::once;
use std::path::Path;

use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::PlotError;
use super::common::{
    Area, Drawn, chart, draw_error, legend, line_key, map_chart, mesh, quiet_corner, span,
    write_figure,
};
use crate::surveil::{RECORD_DT, Run, Zone};

/// Figure size in pixels: a title line over the map and the timeline.
const SIZE: (u32, u32) = (1200, 1400);
/// Most samples drawn per track; longer runs are thinned evenly (the last sample is kept).
const MAX_POINTS: usize = 5000;
/// Width of the moving-average window, seconds (the closed loop's judgement).
const WINDOW_S: f64 = 30.0;
/// One colour per UAV, cycled.
const COLORS: [RGBColor; 6] = [
    RGBColor(0, 90, 200),
    RGBColor(220, 110, 0),
    RGBColor(20, 150, 60),
    RGBColor(180, 30, 160),
    RGBColor(0, 160, 170),
    RGBColor(140, 90, 40),
];
const ANY: RGBColor = RGBColor(25, 25, 25);
const ZONE: RGBColor = RGBColor(210, 30, 30);

/// Colour of UAV `i`.
fn color(i: usize) -> RGBColor {
    COLORS[i % COLORS.len()]
}

/// Writes the figure of `run` (with the no-fly `zones`) to `path` as one SVG: the ground tracks
/// at equal scale (thicker where that UAV sees the target) above the coverage timeline.
/// Non-finite positions are skipped; an empty run gives empty (but labelled) panels.
pub fn write_surveil_svg(path: &Path, run: &Run, zones: &[Zone]) -> Result<(), PlotError> {
    let mut text = String::new();
    draw_surveil(
        path,
        run,
        zones,
        SVGBackend::with_string(&mut text, SIZE).into_drawing_area(),
    )?;
    write_figure(path, &text)
}

/// Draws the figure on `root` (in memory: only [`write_figure`] touches the file system).
fn draw_surveil(path: &Path, run: &Run, zones: &[Zone], root: Area<'_>) -> Result<(), PlotError> {
    let err = draw_error(path);
    root.fill(&WHITE).map_err(err)?;
    let s = &run.summary;
    let m = run.trajectory.first().map_or(0, |s| s.vehicles.len());
    let title = format!(
        "surveillance: coverage {:.1}% (30 s moving average min {:.1}%), {m} UAV{}, {:.0} s",
        100.0 * s.coverage,
        100.0 * s.coverage_30s.min,
        if m == 1 { "" } else { "s" },
        s.duration,
    );
    let body = root.titled(&title, ("sans-serif", 24)).map_err(err)?;
    let (top, bottom) = body.split_vertically(SIZE.1 * 62 / 100);
    let rows = 45 * (m as u32 + 1) + 90;
    let (bars, average) = bottom.split_vertically(rows.min(bottom.dim_in_pixel().1 / 2));
    ground_tracks(&top, run, m, zones).map_err(err)?;
    let t = span(run.trajectory.iter().map(|s| s.t), 0.01);
    let seen: Vec<Vec<bool>> = (0..m)
        .map(|i| {
            run.trajectory
                .iter()
                .map(|s| s.vehicles.get(i).is_some_and(|v| v.in_view))
                .collect()
        })
        .collect();
    let any: Vec<bool> = run
        .trajectory
        .iter()
        .map(|s| s.vehicles.iter().any(|v| v.in_view))
        .collect();
    timeline(&bars, run, t, &seen, &any).map_err(err)?;
    moving_average(&average, run, t, &any).map_err(err)?;
    root.present().map_err(err)
}

/// Every `ceil(n / MAX_POINTS)`-th index of `0..n`, and the last one.
fn thinned(n: usize) -> Vec<usize> {
    let step = n.div_ceil(MAX_POINTS).max(1);
    let mut v: Vec<usize> = (0..n).step_by(step).collect();
    v.extend(n.checked_sub(1).filter(|last| last % step != 0));
    v
}

/// The map: east across, north up at equal scale, zones, tracks, starts and the target.
fn ground_tracks(area: &Area, run: &Run, m: usize, zones: &[Zone]) -> Drawn {
    let area = area.titled("ground tracks", ("sans-serif", 18))?;
    let ok = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite();
    let keep = thinned(run.trajectory.len());
    let at = |k: usize, i: usize| {
        let v = run.trajectory[k].vehicles.get(i)?;
        Some(((v.pos[1], v.pos[0]), v.in_view))
    };
    let tracks: Vec<Vec<((f64, f64), bool)>> = (0..m)
        .map(|i| {
            keep.iter()
                .filter_map(|&k| at(k, i))
                .filter(|(p, _)| ok(p))
                .collect()
        })
        .collect();
    let target = keep.iter().map(|&k| run.trajectory[k].target);
    let target: Vec<(f64, f64)> = target.map(|p| (p[1], p[0])).filter(ok).collect();
    let corners = zones
        .iter()
        .flat_map(|z| [(z.min[1], z.min[0]), (z.max[1], z.max[0])])
        .filter(ok);
    let pts = tracks
        .iter()
        .flatten()
        .map(|p| p.0)
        .chain(target.iter().copied());
    let pts: Vec<(f64, f64)> = pts.chain(corners).collect();
    let e = span(pts.iter().map(|p| p.0), 0.05);
    let n = span(pts.iter().map(|p| p.1), 0.05);
    let mut chart = map_chart(&area, e, n)?;
    if !zones.is_empty() {
        let fills = zones.iter().map(|z| {
            Rectangle::new(
                [(z.min[1], z.min[0]), (z.max[1], z.max[0])],
                ZONE.mix(0.2).filled(),
            )
        });
        let key = |(x, y): (i32, i32)| {
            Rectangle::new([(x, y - 5), (x + 16, y + 5)], ZONE.mix(0.2).filled())
        };
        (chart.draw_series(fills)?).label("no-fly zone").legend(key);
        let edges = zones.iter().map(|z| {
            Rectangle::new(
                [(z.min[1], z.min[0]), (z.max[1], z.max[0])],
                ZONE.stroke_width(1),
            )
        });
        chart.draw_series(edges)?;
    }
    for (i, track) in tracks.iter().enumerate() {
        let c = color(i);
        let cov = run
            .summary
            .coverage_by_vehicle
            .get(i)
            .copied()
            .unwrap_or(f64::NAN);
        let label = format!("UAV {} (sees the target {:.1}%)", i + 1, 100.0 * cov);
        let line = track.iter().map(|p| p.0);
        (chart.draw_series(LineSeries::new(line, c.stroke_width(1)))?)
            .label(label)
            .legend(line_key(c.stroke_width(2)));
        // Thicker over each stretch where this UAV sees the target.
        let mut runs: Vec<Vec<(f64, f64)>> = Vec::new();
        for (k, (p, seen)) in track.iter().enumerate() {
            if !seen {
                continue;
            }
            match runs.last_mut() {
                Some(r) if k > 0 && track[k - 1].1 => r.push(*p),
                _ => runs.push(vec![*p]),
            }
        }
        chart.draw_series(
            runs.into_iter()
                .map(|r| PathElement::new(r, c.mix(0.6).stroke_width(4))),
        )?;
    }
    if tracks.iter().any(|t| !t.is_empty()) {
        let key = line_key(ANY.mix(0.6).stroke_width(4));
        let none = std::iter::empty::<PathElement<(f64, f64)>>();
        (chart.draw_series(none)?)
            .label("thick: target in view")
            .legend(key);
    }
    let moving = target
        .windows(2)
        .any(|w| (w[0].0 - w[1].0).hypot(w[0].1 - w[1].1) > 1e-9);
    if moving {
        chart.draw_series(once(DashedPathElement::new(
            target.clone(),
            6,
            4,
            ANY.stroke_width(2),
        )))?;
    }
    let style = ANY.stroke_width(3);
    let marker = target.first().map(|p| Cross::new(*p, 8, style));
    let what = if moving {
        "target (x = start)"
    } else {
        "target"
    };
    (chart.draw_series(marker)?)
        .label(what)
        .legend(move |(x, y)| Cross::new((x + 8, y), 5, style));
    let corner = quiet_corner(&chart, pts.iter().copied());
    legend(&mut chart, corner)?;
    let starts = tracks.iter().enumerate().filter_map(|(i, t)| {
        let p = t.first()?.0;
        Some(Circle::new(p, 6, color(i).filled()))
    });
    chart.draw_series(starts)?;
    Ok(())
}

/// One row of bars per UAV (UAV 1 on top) and one for "any", spanning the recorded samples
/// where it sees the target.
fn timeline(area: &Area, run: &Run, t: (f64, f64), seen: &[Vec<bool>], any: &[bool]) -> Drawn {
    let area = area.titled("target in view", ("sans-serif", 18))?;
    let rows = seen.len() + 1;
    let names: Vec<String> = (1..=seen.len())
        .map(|i| format!("UAV {i}"))
        .chain(once("any".into()))
        .collect();
    let mut chart = chart(&area, t, (-0.5, rows as f64 - 0.5))?;
    let label = |y: &f64| {
        let r = y.round();
        let idx = (rows as f64 - 1.0 - r) as usize;
        let name = names.get(idx).filter(|_| (y - r).abs() < 1e-6 && r >= 0.0);
        name.cloned().unwrap_or_default()
    };
    (chart.configure_mesh())
        .x_desc("time t [s]")
        .y_labels(rows)
        .y_label_formatter(&label)
        .max_light_lines(0)
        .light_line_style(WHITE)
        .draw()?;
    let rows_of = seen
        .iter()
        .enumerate()
        .map(|(i, s)| (s, color(i), rows - 1 - i));
    for (flags, c, row) in rows_of.chain(once((&any.to_vec(), ANY, 0))) {
        let y = row as f64;
        let bars = stretches(flags).into_iter().map(|(a, b)| {
            let t0 = run.trajectory[a].t;
            let t1 = run
                .trajectory
                .get(b + 1)
                .map_or(run.trajectory[b].t + RECORD_DT, |s| s.t);
            Rectangle::new([(t0, y - 0.32), (t1, y + 0.32)], c.filled())
        });
        chart.draw_series(bars)?;
    }
    Ok(())
}

/// `(first, last)` index of every stretch of `true` in `flags`.
fn stretches(flags: &[bool]) -> Vec<(usize, usize)> {
    let mut out: Vec<(usize, usize)> = Vec::new();
    for (k, &f) in flags.iter().enumerate() {
        match out.last_mut() {
            Some(s) if f && s.1 + 1 == k => s.1 = k,
            _ if f => out.push((k, k)),
            _ => {}
        }
    }
    out
}

/// The trailing 30 s moving average of "any UAV sees the target" (full windows only), with the
/// run's overall coverage dashed.
fn moving_average(area: &Area, run: &Run, t: (f64, f64), any: &[bool]) -> Drawn {
    let area = area.titled("coverage, 30 s moving average", ("sans-serif", 18))?;
    let mut chart = chart(&area, t, (0.0, 1.05))?;
    mesh(&mut chart, "time t [s]", "coverage")?;
    let w = (WINDOW_S / RECORD_DT).round() as usize;
    let mut pts = Vec::new();
    let mut inside = 0usize;
    for (k, &f) in any.iter().enumerate() {
        inside += usize::from(f);
        if k >= w {
            inside -= usize::from(any[k - w]);
        }
        if k + 1 >= w {
            pts.push((run.trajectory[k].t, inside as f64 / w as f64));
        }
    }
    let keep = thinned(pts.len());
    let pts: Vec<(f64, f64)> = keep
        .into_iter()
        .map(|k| pts[k])
        .filter(|p| p.0.is_finite())
        .collect();
    let style = ANY.stroke_width(2);
    let corner = quiet_corner(&chart, pts.iter().copied());
    (chart.draw_series(LineSeries::new(pts, style))?)
        .label("30 s moving average")
        .legend(line_key(style));
    let c = run.summary.coverage;
    if c.is_finite() && !run.trajectory.is_empty() {
        let style = COLORS[0].stroke_width(1);
        let line = DashedPathElement::new(vec![(t.0, c), (t.1, c)], 8, 5, style);
        (chart.draw_series(once(line))?)
            .label(format!("coverage {:.1}%", 100.0 * c))
            .legend(line_key(style));
    }
    legend(&mut chart, corner)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surveil::{Guidance, Scenario, fly};
    use crate::world::World;
    use skylane_model::fixed_wing::{FwControl, FwState};

    /// Holds the same bank on every UAV.
    struct Bank(f64);
    impl Guidance for Bank {
        fn period(&self) -> f64 {
            1.0
        }
        fn controls(&mut self, _: f64, f: &[FwState], _: &Scenario) -> Vec<FwControl> {
            vec![
                FwControl {
                    accel: 0.3,
                    bank: self.0
                };
                f.len()
            ]
        }
    }

    #[test]
    fn a_small_run_draws_a_track_per_uav() {
        let world = World::from_boxes(0.0, []);
        let mut sc = Scenario::new(2, [-500.0, 0.0], [1.0, 2.0], &world);
        sc.zones = vec![Zone {
            min: [-400.0, -100.0],
            max: [-300.0, 100.0],
        }];
        let run = fly(
            &sc,
            &mut Bank(20f64.to_radians()),
            80.0,
            &crate::surveil::no_clock,
        );
        let dir = std::env::temp_dir().join(format!("skylane_surveil_svg_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("run.svg");
        write_surveil_svg(&out, &run, &sc.zones).unwrap();
        let text = std::fs::read_to_string(&out).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        assert!(text.contains("<svg"));
        for i in 0..2 {
            let RGBColor(r, g, b) = color(i);
            let stroke = format!("stroke=\"#{r:02X}{g:02X}{b:02X}\"");
            let lines = text
                .lines()
                .filter(|l| l.contains("<polyline") || l.contains("<path"));
            assert!(
                lines.filter(|l| l.contains(&stroke)).count() >= 1,
                "no track for UAV {i}"
            );
            assert!(text.contains(&format!("UAV {}", i + 1)));
        }
        assert!(text.contains("coverage") && text.contains("no-fly zone"));
        assert!(!text.contains("NaN"));
        let empty = crate::surveil::Run {
            trajectory: Vec::new(),
            ..run
        };
        std::fs::create_dir_all(&dir).unwrap();
        write_surveil_svg(&out, &empty, &[]).unwrap();
        assert!(std::fs::read_to_string(&out).unwrap().contains("<svg"));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
