//! skylane-sitl: a software-in-the-loop vehicle for skylane's tests and for users without an
//! aircraft. Double-integrator or fixed-wing physics at a fixed internal rate, PX4's offboard
//! rules and messages over MAVLink 2 on UDP, and the independent judge of collisions against
//! the raw buildings of a world file. It shares only the vehicle models and world types with
//! skylane.

pub mod clock;
pub mod codec;
pub mod config;
pub mod core;
pub mod earth;
pub mod faults;
pub mod fence;
pub mod fixed_wing;
pub mod link;
pub mod mission;
pub mod pace;
pub mod params;
pub mod record;
pub mod run;
pub mod setpoint;
pub mod stack;
pub mod telemetry;
pub mod vehicle;

pub use config::{SitlConfig, SitlConfigError, VehicleModel};
pub use run::{Sitl, run};
