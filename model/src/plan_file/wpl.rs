//! `QGC WPL 110` text: a header line, then one line per item of 12 fields (seq, current,
//! frame, command, param1 to param7, autocontinue). Line 0 is the home (Mission Planner's and
//! ArduPilot's convention; QGroundControl's `_loadTextMissionFile` takes it as the planned
//! home). QGroundControl splits on tabs, pymavlink's `mavwp` on any whitespace: the writer
//! uses tabs, the reader accepts both. `#` lines (mavwp's comments) and blank lines are
//! skipped. Latitude and longitude are written with 8 decimals (about 1 mm, finer than the
//! 1e-7 degrees of MISSION_ITEM_INT), other numbers with 6 at least.

use super::{
    FRAME_GLOBAL, Fault, MAX_ITEMS, MissionFileItem, NAV_WAYPOINT, PlanFile, PlanFileError,
    check_item, check_lat_lon, is_global_frame,
};
use crate::geo::GeoPoint;

const HEADER: &str = "QGC WPL 110";
const FIELDS: [&str; 12] = [
    "seq",
    "current",
    "frame",
    "command",
    "param1",
    "param2",
    "param3",
    "param4",
    "param5",
    "param6",
    "param7",
    "autocontinue",
];

pub(super) fn parse(text: &str, source: &str) -> Result<PlanFile, PlanFileError> {
    let bad = |line: usize, fault| PlanFileError::Invalid {
        path: source.to_string(),
        at: format!("line {line}"),
        fault,
    };
    let mut lines = text.lines().enumerate();
    let header = lines.next().map(|(_, l)| l.trim()).unwrap_or("");
    if header != HEADER {
        return Err(bad(
            1,
            Fault::Unsupported {
                what: format!(
                    "the first line is '{}', not '{HEADER}' (QGC WPL 100 and 120 are not read)",
                    header.chars().take(40).collect::<String>()
                ),
            },
        ));
    }
    let mut plan = PlanFile::default();
    let mut seq = 0u64;
    for (n, line) in lines {
        let number = n + 1;
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        if plan.items.len() >= MAX_ITEMS {
            return Err(bad(
                number,
                Fault::TooMany {
                    count: MAX_ITEMS + 1,
                    limit: MAX_ITEMS,
                },
            ));
        }
        let (found, item) = parse_line(line).map_err(|f| bad(number, f))?;
        if found != seq {
            return Err(bad(
                number,
                Fault::Sequence {
                    found,
                    expected: seq,
                },
            ));
        }
        if seq == 0 {
            let [lat, lon, alt] = [item.params[4], item.params[5], item.params[6]];
            check_lat_lon(lat, lon).map_err(|f| bad(number, f))?;
            if !alt.is_finite() {
                return Err(bad(
                    number,
                    Fault::NotFinite {
                        key: "param7 (home altitude)",
                    },
                ));
            }
            plan.home = Some(GeoPoint { lat, lon, alt });
        } else {
            check_item(&item).map_err(|f| bad(number, f))?;
            plan.items.push(item);
        }
        seq += 1;
    }
    let n = plan.items.len() as f64;
    for (i, it) in plan.items.iter().enumerate() {
        let t = it.params[0];
        if it.command == super::DO_JUMP && !(t >= 1.0 && t <= n && t.fract() == 0.0) {
            return Err(PlanFileError::Invalid {
                path: source.to_string(),
                at: format!("item {}", i + 1),
                fault: Fault::JumpTarget { target: t },
            });
        }
    }
    Ok(plan)
}

fn parse_line(line: &str) -> Result<(u64, MissionFileItem), Fault> {
    let f: Vec<&str> = line.split_whitespace().collect();
    if f.len() != 12 {
        return Err(Fault::FieldCount { found: f.len() });
    }
    let int = |k: usize, max: u64| -> Result<u64, Fault> {
        f[k].parse::<u64>()
            .ok()
            .filter(|v| *v <= max)
            .ok_or_else(|| Fault::NotANumber {
                field: FIELDS[k],
                text: f[k].chars().take(40).collect(),
                expected: "a whole number in range",
            })
    };
    let seq = int(0, u16::MAX as u64)?;
    int(1, 1)?;
    let frame = int(2, u8::MAX as u64)? as u8;
    let command = int(3, u16::MAX as u64)? as u16;
    let autocontinue = int(11, 1)? == 1;
    let mut params = [0.0; 7];
    for (k, p) in params.iter_mut().enumerate() {
        let text = f[4 + k];
        *p = text.parse::<f64>().map_err(|_| Fault::NotANumber {
            field: FIELDS[4 + k],
            text: text.chars().take(40).collect(),
            expected: "a number",
        })?;
    }
    Ok((
        seq,
        MissionFileItem {
            command,
            frame,
            params,
            autocontinue,
        },
    ))
}

/// The plan as a WPL 110 file; line 0 is the home (the planned home, else the first global
/// item's position at altitude 0, else 0, 0, 0), frame GLOBAL, as Mission Planner writes it.
pub(super) fn to_text(plan: &PlanFile) -> String {
    let home = plan.home.unwrap_or_else(|| {
        plan.items
            .iter()
            .find(|it| is_global_frame(it.frame))
            .map_or(
                GeoPoint {
                    lat: 0.0,
                    lon: 0.0,
                    alt: 0.0,
                },
                |it| GeoPoint {
                    lat: it.params[4],
                    lon: it.params[5],
                    alt: 0.0,
                },
            )
    });
    let mut out = String::from(HEADER);
    out.push('\n');
    let home_item = MissionFileItem {
        command: NAV_WAYPOINT,
        frame: FRAME_GLOBAL,
        params: [0.0, 0.0, 0.0, 0.0, home.lat, home.lon, home.alt],
        autocontinue: true,
    };
    line(&mut out, 0, true, &home_item);
    for (i, it) in plan.items.iter().enumerate() {
        line(&mut out, i + 1, false, it);
    }
    out
}

fn line(out: &mut String, seq: usize, current: bool, it: &MissionFileItem) {
    use std::fmt::Write;
    let _ = write!(
        out,
        "{seq}\t{}\t{}\t{}",
        u8::from(current),
        it.frame,
        it.command
    );
    for (k, p) in it.params.iter().enumerate() {
        let global = is_global_frame(it.frame) && (k == 4 || k == 5);
        let _ = write!(out, "\t{}", number(*p, if global { 8 } else { 6 }));
    }
    let _ = writeln!(out, "\t{}", u8::from(it.autocontinue));
}

/// `v` with `digits` decimals, or as many as it needs to read back the same f64 when that is
/// more; NaN (a `.plan`'s "unset", null) as 0, as Mission Planner writes it (the reader still
/// takes `nan`, which pymavlink's `mavwp` writes).
fn number(v: f64, digits: usize) -> String {
    if v.is_nan() {
        return number(0.0, digits);
    }
    let fixed = format!("{v:.digits$}");
    if fixed.parse::<f64>().ok() == Some(v) || digits >= 8 {
        fixed
    } else {
        format!("{v}")
    }
}
