//! Fleet surveillance (the second paper): fixed-wing UAVs with a fixed side camera keep a
//! ground target in view, taking turns, avoiding no-fly zones. A receding-horizon optimiser
//! whose segment dynamics and in-view objective are small neural networks plans the controls;
//! an orbit-following law is the baseline; the closed loop judges both with the exact model.
//!
//! May import: `mpc` and the model crate; never the daemon, whose surveil task adapts it.

mod activation;
pub mod airframe;
mod baseline;
mod closed_loop;
mod descent;
mod guidance;
mod horizon;
mod models;
mod network;
mod optimizer;
pub mod rollout;
mod scenario;
mod train;
mod weights;

pub use activation::{TANH_MAX_ERROR, tanh_approx};
pub use airframe::{MIN_TRACK_SPEED, airframe_limit, airframe_profile, fw_state};
pub use baseline::{OrbitBaseline, camera_shortfall};
pub use closed_loop::{
    MinMean, PlanTime, RECORD_DT, Run, Step, Stopwatch, Summary, VehicleSample, fly, fly_compared,
    no_clock,
};
pub use descent::descend;
pub use guidance::Guidance;
pub use horizon::{Objective, Problem, Workspace, evaluate};
pub use models::{ExactSegment, ExactView, Networks, SegmentModel, ViewModel};
pub use network::{Mlp, NetworkError};
pub use optimizer::{Backend, FleetPlanner, PlannerConfig, PlannerError};
pub use rollout::{Reference, rollout};
pub use scenario::{DEFAULT_ALTITUDE, MIN_SEPARATION, Scenario, Zone, zones_at};
pub use train::{Fit, TrainConfig, segment_output_names, train_segment, train_view};
pub use weights::Weights;
