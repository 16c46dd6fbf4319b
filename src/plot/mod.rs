//! SVG figures (plotters' SVG backend).

pub mod plan_svg;

pub use plan_svg::{PlanFigure, write_plan_svg};
