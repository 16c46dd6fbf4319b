//! skylane: a real-time flight-companion daemon. Plans obstacle-free 3-D paths through a city
//! with a Grossberg neural network on a visibility graph, and flies them with MPC over MAVLink.
//!
//! Pure cores: [`geometry`], [`world`], [`planner`]. The command line lives in [`cli`].

pub mod bench;
pub mod cli;
pub mod config;
pub mod control;
pub mod daemon;
pub mod export;
pub mod flight;
pub mod import;
pub mod mission;
pub mod mpc;
pub mod planner;
pub mod plot;
pub mod sim;
pub mod surveil;
pub mod tlog;

pub use skylane_model::{geometry, vehicle, world};

/// The default demo city (`config/worlds/city.yaml`), compiled in so it runs from anywhere.
pub const DEFAULT_CITY: &str = include_str!("../config/worlds/city.yaml");
