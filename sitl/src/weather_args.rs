//! The weather flags (`--wind`, `--gust`, `--drag`, `--lag`, `--position-noise`, `--glitch`,
//! `--gps-loss`)
//! as one set of command-line arguments, so `skylane-sitl` and `skylane demo` take the same
//! words for the same air ([`WeatherArgs::air`]).
//!
//! May import: `air` and the model crate.

use skylane_model::geometry::Vec3;

use crate::air::{AirConfig, GUST_TAU_S, Glitch};
use crate::gps_loss::GpsLoss;

/// The air a SITL vehicle flies in, from the command line (default: still air, an ideal
/// airframe, exact telemetry).
#[derive(Debug, Clone, Default, clap::Args)]
pub struct WeatherArgs {
    /// Mean wind N,E[,D], m/s: the air's velocity in NED (`--wind 0,-8` blows toward the
    /// west) [default: still air].
    #[arg(long, value_parser = parse_wind, allow_hyphen_values = true)]
    pub wind: Option<Vec3>,
    /// Gusts RMS[,TAU]: rms m/s per horizontal axis (vertical 0.3 of it), correlation time TAU
    /// seconds [default: 3]; seeded by --seed.
    #[arg(long, value_parser = parse_gust, allow_hyphen_values = true)]
    pub gust: Option<(f64, f64)>,
    /// Linear drag against the air, 1/s (the acceleration -K (v - wind)).
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0)]
    pub drag: f64,
    /// First-order lag of the achieved acceleration behind the commanded one, seconds.
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0)]
    pub lag: f64,
    /// The reported position's slow wander, rms metres per horizontal axis, with white
    /// velocity noise of 0.1 (m/s)/m; collisions are judged on the true position.
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0)]
    pub position_noise: f64,
    /// A step T,N,E in the reported position at simulated second T (N, E metres), as after a
    /// GPS glitch or an EKF reset.
    #[arg(long, value_parser = parse_glitch, allow_hyphen_values = true)]
    pub glitch: Option<Glitch>,
    /// GPS lost T,D: from simulated second T for D seconds the estimate dead-reckons (its
    /// error drifts 0.3 m/s, the horizontal deviation it reports grows 0.5 m/s), then steps
    /// back onto GPS (one reset).
    #[arg(long, value_parser = parse_gps_loss)]
    pub gps_loss: Option<GpsLoss>,
}

impl WeatherArgs {
    /// The air these flags describe (unchecked: [`AirConfig::check`] says what is out of
    /// range).
    pub fn air(&self) -> AirConfig {
        AirConfig {
            wind: self.wind.unwrap_or_else(Vec3::zeros),
            gust_rms: self.gust.map_or(0.0, |g| g.0),
            gust_tau_s: self.gust.map_or(0.0, |g| g.1),
            drag: self.drag,
            lag_s: self.lag,
            position_noise_m: self.position_noise,
            glitch: self.glitch,
            gps_loss: self.gps_loss,
        }
    }
}

/// The flag that sets an [`AirConfig`] field as [`crate::air::AirConfigError`] names it
/// (`drag` is `--drag`, `gust_tau` the TAU of `--gust`).
pub fn flag_of(field: &str) -> &'static str {
    match field {
        "wind" => "--wind",
        "gust" => "--gust",
        "gust_tau" => "--gust (its TAU)",
        "drag" => "--drag",
        "lag" => "--lag",
        "position_noise" => "--position-noise",
        "glitch" => "--glitch",
        "gps_loss" => "--gps-loss",
        _ => "a weather flag",
    }
}

/// Parses `--wind N,E[,D]` (NED, m/s) into the local frame (z up).
fn parse_wind(s: &str) -> anyhow::Result<Vec3> {
    let [n, e, d] = match s.split(',').count() {
        2 => {
            let [n, e] =
                skylane_model::parse::numbers::<2>(s, "N,E").map_err(anyhow::Error::msg)?;
            [n, e, 0.0]
        }
        _ => skylane_model::parse::numbers::<3>(s, "N,E,D").map_err(anyhow::Error::msg)?,
    };
    Ok(Vec3::new(n, e, -d))
}

/// Parses `--gust RMS[,TAU]`.
fn parse_gust(s: &str) -> anyhow::Result<(f64, f64)> {
    if s.contains(',') {
        let [rms, tau] =
            skylane_model::parse::numbers::<2>(s, "RMS,TAU").map_err(anyhow::Error::msg)?;
        Ok((rms, tau))
    } else {
        let [rms] = skylane_model::parse::numbers::<1>(s, "RMS").map_err(anyhow::Error::msg)?;
        Ok((rms, GUST_TAU_S))
    }
}

/// Parses `--glitch T,N,E`.
fn parse_glitch(s: &str) -> anyhow::Result<Glitch> {
    let [at_s, north, east] =
        skylane_model::parse::numbers::<3>(s, "T,N,E").map_err(anyhow::Error::msg)?;
    Ok(Glitch { at_s, north, east })
}

/// Parses `--gps-loss T,D`.
fn parse_gps_loss(s: &str) -> anyhow::Result<GpsLoss> {
    let [at_s, for_s] = skylane_model::parse::numbers::<2>(s, "T,D").map_err(anyhow::Error::msg)?;
    Ok(GpsLoss { at_s, for_s })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_wind_is_read_in_ned_and_kept_z_up() {
        assert_eq!(parse_wind("3,-4").ok(), Some(Vec3::new(3.0, -4.0, 0.0)));
        assert_eq!(parse_wind("3,-4,1").ok(), Some(Vec3::new(3.0, -4.0, -1.0)));
        assert!(parse_wind("3").is_err());
        assert!(parse_wind("nan,1").is_err());
    }

    #[test]
    fn a_gust_without_a_time_takes_the_default_correlation_time() {
        assert_eq!(parse_gust("2").ok(), Some((2.0, GUST_TAU_S)));
        assert_eq!(parse_gust("2,5").ok(), Some((2.0, 5.0)));
        assert!(parse_gust("2,x").is_err());
    }
}
