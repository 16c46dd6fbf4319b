//! The city-scale bench's printed tables (Markdown, so they paste into the README): per size
//! and kind of flight, the world loads, and the random-city figures of the same run.

use std::fmt::Write;

use super::Summary;
use super::city::{Reference, SizeFigures};

/// A random-city figure of the same run for the table: label, plan times (µs), the issue's
/// bound on its p99 (ms) if it has one.
pub type RandomFigure<'a> = (&'a str, &'a Summary, Option<f64>);

/// `n` with thousands separators.
fn count(n: f64) -> String {
    let digits = format!("{:.0}", n.max(0.0));
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i) % 3 == 0 {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// Milliseconds with about three significant digits.
fn millis(v: f64) -> String {
    if v < 10.0 {
        format!("{v:.2} ms")
    } else if v < 100.0 {
        format!("{v:.1} ms")
    } else {
        format!("{v:.0} ms")
    }
}

fn megabytes(bytes: f64) -> String {
    format!("{:.1} MB", bytes / 1e6)
}

/// The tables of a city-scale run.
pub fn city_table(sizes: &[SizeFigures], random: &[RandomFigure]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| buildings | flight | flights | plan median | plan p99 | network's walk flown | roadmap vertices / edges (median) | peak heap median / max | length / full roadmap, max (flights) |"
    );
    let _ = writeln!(s, "| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for size in sizes {
        for k in &size.kinds {
            let flights = match (k.failed, k.budget_stopped) {
                (0, false) => count(k.flights as f64),
                (f, stopped) => format!(
                    "{}{}{}",
                    count(k.flights as f64),
                    if f > 0 {
                        format!(" ({f} failed)")
                    } else {
                        String::new()
                    },
                    if stopped { " (time budget)" } else { "" }
                ),
            };
            let heap = match &k.peak_heap_bytes {
                Some(h) => format!("{} / {}", megabytes(h.median), megabytes(h.max)),
                None => "not counted".into(),
            };
            let reference = match &k.full_roadmap {
                Reference::Measured { flights: 0, .. } => "none planned".into(),
                Reference::Measured {
                    flights,
                    length_ratio,
                    ..
                } => format!("{:.4} ({flights})", length_ratio.max),
                Reference::Skipped(why) => (*why).into(),
            };
            let _ = writeln!(
                s,
                "| {} | {} | {flights} | {} | {} | {} | {} / {} | {heap} | {reference} |",
                count(size.buildings as f64),
                k.kind.name(),
                millis(k.plan_ms.median),
                millis(k.plan_ms.p99),
                count(k.walk_flown as f64),
                count(k.roadmap_vertices.median),
                count(k.roadmap_edges.median),
            );
        }
    }
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "| buildings | diagonal | world YAML | parse + validate | index | load total | planner heap |"
    );
    let _ = writeln!(s, "| --- | --- | --- | --- | --- | --- | --- |");
    for size in sizes {
        let l = &size.world_load;
        let _ = writeln!(
            s,
            "| {} | {:.1} km | {} | {} | {} | {} | {} |",
            count(size.buildings as f64),
            size.diagonal_m / 1e3,
            megabytes(l.yaml_bytes as f64),
            millis(l.parse_validate_ms),
            millis(l.index_ms),
            millis(l.total_ms),
            l.planner_heap_bytes
                .map_or("not counted".into(), |b| megabytes(b as f64)),
        );
    }
    if !random.is_empty() {
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "| random city (same run, index build included) | plans | median | p99 | issue bound on p99 |"
        );
        let _ = writeln!(s, "| --- | --- | --- | --- | --- |");
        for (label, t, bound) in random {
            let _ = writeln!(
                s,
                "| {label} | {} | {} | {} | {} |",
                t.n,
                millis(t.median / 1e3),
                millis(t.p99 / 1e3),
                bound.map_or("-".into(), millis),
            );
        }
    }
    s
}
