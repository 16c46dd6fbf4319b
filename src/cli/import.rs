//! `skylane import-geojson`: building footprints (GeoJSON, lon/lat) to a world file. The
//! arguments are checked here; the conversion and its report are `crate::import`'s.

use std::path::PathBuf;

use anyhow::Context;

use crate::import::{ImportOptions, MAX_HEIGHT_M, MAX_ORIGIN_LAT, Projection, import_file};
use crate::world::{GeoOrigin, MAX_ORIGIN_ALT, World};

/// `skylane import-geojson` arguments.
#[derive(Debug, clap::Args)]
pub struct ImportGeojsonArgs {
    /// GeoJSON FeatureCollection of building footprints (Polygon, MultiPolygon; lon/lat WGS84).
    pub file: PathBuf,
    /// Origin of the local frame, LAT,LON in degrees (the autopilot's home / EKF origin).
    #[arg(long, value_parser = parse_origin, allow_hyphen_values = true)]
    pub origin: Projection,
    /// Metres above mean sea level of the ground at the origin (world z = 0): written as the
    /// world's `origin` with --origin; without it the world has no origin.
    #[arg(long, allow_negative_numbers = true, value_parser = parse_origin_alt)]
    pub origin_alt: Option<f64>,
    /// Height (m) of buildings with neither `height` nor `building:levels`.
    #[arg(long, allow_negative_numbers = true, default_value_t = 10.0, value_parser = parse_height)]
    pub default_height: f64,
    /// The world file's buffer zone (m added to every face before planning).
    #[arg(long, allow_negative_numbers = true, default_value_t = 20.0, value_parser = parse_buffer)]
    pub buffer: f64,
    /// Output world file (YAML); standard output when absent.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

fn parse_origin(s: &str) -> anyhow::Result<Projection> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let [lat, lon] = parts.as_slice() else {
        anyhow::bail!("'{s}' is not LAT,LON (two comma-separated degrees)");
    };
    let num = |p: &str| {
        p.parse::<f64>()
            .map_err(|_| anyhow::anyhow!("'{p}' in '{s}' is not a number"))
    };
    let (lat, lon) = (num(lat)?, num(lon)?);
    Projection::new(lat, lon).ok_or_else(|| {
        anyhow::anyhow!(
            "'{s}' is not an origin: latitude within ±{MAX_ORIGIN_LAT}°, longitude within ±180°"
        )
    })
}

fn parse_origin_alt(s: &str) -> anyhow::Result<f64> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v.abs() <= MAX_ORIGIN_ALT => Ok(v),
        _ => anyhow::bail!("'{s}' is not an altitude within ±{MAX_ORIGIN_ALT} m AMSL"),
    }
}

fn parse_height(s: &str) -> anyhow::Result<f64> {
    match s.parse::<f64>() {
        Ok(v) if v > 0.0 && v <= MAX_HEIGHT_M => Ok(v),
        _ => anyhow::bail!("'{s}' is not a height in (0, {MAX_HEIGHT_M}] m"),
    }
}

fn parse_buffer(s: &str) -> anyhow::Result<f64> {
    match s.parse::<f64>() {
        Ok(v) if (0.0..=1000.0).contains(&v) => Ok(v),
        _ => anyhow::bail!("'{s}' is not a buffer in [0, 1000] m"),
    }
}

/// Runs `skylane import-geojson`: the world to `--out` (or stdout), the report to stderr.
pub fn run(a: &ImportGeojsonArgs) -> anyhow::Result<()> {
    super::outputs::refuse_writing_onto_inputs(
        &[("--out", a.out.as_deref())],
        &[("the GeoJSON file it imports", Some(&a.file))],
    )?;
    let opts = ImportOptions {
        projection: a.origin,
        default_height: a.default_height,
        buffer: a.buffer,
    };
    let mut imported = import_file(&a.file, &opts)?;
    let (lat, lon) = a.origin.origin();
    imported.world.origin = a.origin_alt.map(|alt| GeoOrigin { lat, lon, alt });
    if a.origin_alt.is_none() {
        eprintln!(
            "note: no --origin-alt, so the world gets no `origin`: skylane will take it to be \
             in the autopilot's local frame"
        );
    }
    let text = format!(
        "# Imported from '{}' by skylane import-geojson: origin {lat}, {lon} (x north, y east, z up, metres;\n\
         # equirectangular around the origin). One box per footprint polygon, rounded outwards to the cm.\n{}",
        a.file.display().to_string().replace(['\n', '\r'], " "),
        imported.world.to_yaml()
    );
    // The loader is the contract: what we write must load, byte for byte the same world.
    let name = a
        .out
        .as_ref()
        .map_or("<stdout>".into(), |p| p.display().to_string());
    let back = World::from_yaml(&text, &name)
        .context("internal error: the imported world does not load")?;
    anyhow::ensure!(
        back == imported.world,
        "internal error: the imported world does not round-trip"
    );
    match &a.out {
        Some(path) => std::fs::write(path, &text)
            .with_context(|| format!("cannot write '{}'", path.display()))?,
        None => print!("{text}"),
    }
    eprintln!("{}", imported.report);
    if let Some(path) = &a.out {
        eprintln!(
            "wrote {} ({} buildings)",
            path.display(),
            imported.world.obstacles.len()
        );
    }
    Ok(())
}
