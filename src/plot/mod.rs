//! SVG figures (plotters' SVG backend).
//!
//! May import: `surveil` (the fleet's figure) and the model crate.

mod common;
mod error;
pub mod plan_svg;
mod surveil_svg;
pub mod trajectory_svg;

pub use error::PlotError;
pub use plan_svg::{PlanFigure, write_plan_svg};
pub use surveil_svg::write_surveil_svg;
pub use trajectory_svg::{TrajectoryFigure, write_trajectory_svg};
