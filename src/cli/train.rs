//! `skylane train`: train the surveillance networks from the exact model and write them as
//! JSON (what ships under `config/models/` is this command's output with the defaults).

use std::path::PathBuf;

use anyhow::Context;
use serde_json::json;
use skylane_model::fixed_wing::{Camera, FwLimits};

use crate::surveil::{TrainConfig, segment_output_names, train_segment, train_view};

/// `skylane train` arguments.
#[derive(Debug, clap::Args)]
pub struct TrainArgs {
    /// Directory to write `segment.json` and `view.json` into.
    #[arg(long, default_value = "config/models")]
    pub out: PathBuf,
    /// Seed of the training data and the initial weights.
    #[arg(long, allow_negative_numbers = true, default_value_t = 1)]
    pub seed: u64,
    /// Passes over the training data.
    #[arg(long, default_value_t = 60,
          value_parser = clap::value_parser!(u32).range(1..=100_000))]
    pub epochs: u32,
    /// Segment length the dynamics network predicts, seconds (horizon / (nodes - 1)).
    #[arg(long, allow_negative_numbers = true, default_value_t = 2.0, value_parser = parse_segment)]
    pub segment: f64,
}

fn parse_segment(s: &str) -> anyhow::Result<f64> {
    match s.parse::<f64>() {
        Ok(v) if (0.25..=10.0).contains(&v) => Ok(v),
        _ => anyhow::bail!("'{s}' is not a segment length in [0.25, 10] seconds"),
    }
}

/// Runs `skylane train`.
pub fn run(a: &TrainArgs) -> anyhow::Result<()> {
    let cfg = TrainConfig {
        seed: a.seed,
        epochs: a.epochs as usize,
        segment_s: a.segment,
        ..TrainConfig::default()
    };
    let limits = FwLimits::default();
    let camera = Camera::default();
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("cannot create '{}'", a.out.display()))?;
    let (seg, seg_fit) = train_segment(&cfg, &limits);
    let names = segment_output_names();
    let worst = |fit: &crate::surveil::Fit, pick: &dyn Fn(&str) -> bool| {
        names
            .iter()
            .zip(&fit.rms)
            .filter(|(n, _)| pick(n))
            .map(|(_, r)| *r)
            .fold(0.0f64, f64::max)
    };
    println!(
        "segment network: {} samples, held-out rms position {:.3} m, heading {:.4} rad, bank {:.4} rad, speed {:.3} m/s",
        cfg.segment_samples,
        worst(&seg_fit, &|n| n.starts_with("forward")
            || n.starts_with("right")),
        worst(&seg_fit, &|n| n.starts_with("dpsi")),
        worst(&seg_fit, &|n| n.starts_with("phi")),
        worst(&seg_fit, &|n| n == "v_end"),
    );
    let meta = json!({
        "segment_s": cfg.segment_s, "seed": cfg.seed, "epochs": cfg.epochs,
        "samples": cfg.segment_samples, "limits": limits,
        "outputs": names, "fit": seg_fit,
        "inputs": ["v", "phi0", "u_a", "phi_u"],
    });
    write(&a.out, "segment.json", &seg.to_json("segment", meta))?;
    let (view, view_fit) = train_view(&cfg, &camera, &limits);
    println!(
        "view network: {} samples, held-out rms in-view score {:.4} (max {:.3}), wide score {:.4}",
        cfg.view_samples, view_fit.rms[0], view_fit.max[0], view_fit.rms[1]
    );
    let meta = json!({
        "height": cfg.height, "range": cfg.view_range, "seed": cfg.seed,
        "epochs": cfg.epochs, "samples": cfg.view_samples, "camera": camera,
        "inputs": ["forward", "right", "phi"], "outputs": ["in_view", "wide"],
        "fit": view_fit,
    });
    write(&a.out, "view.json", &view.to_json("view", meta))?;
    Ok(())
}

fn write(dir: &std::path::Path, name: &str, v: &serde_json::Value) -> anyhow::Result<()> {
    let path = dir.join(name);
    let text = serde_json::to_string_pretty(v)? + "\n";
    std::fs::write(&path, text).with_context(|| format!("cannot write '{}'", path.display()))?;
    println!("wrote {}", path.display());
    Ok(())
}
