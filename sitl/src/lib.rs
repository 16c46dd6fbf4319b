//! skylane-sitl: a software-in-the-loop vehicle for skylane's tests and for users without an
//! aircraft. Double-integrator or fixed-wing physics at a fixed internal rate, PX4's offboard
//! rules and messages over MAVLink 2 on UDP, and the independent judge of collisions against
//! the raw buildings of a world file. It shares only the vehicle models and world types with
//! skylane.
//!
//! The modules form layers, each importing only those below it (no import circle; every
//! module's opening comment says what it may import):
//!
//! 1. leaves: `gps_loss`, then `air` (and its flags, `weather_args`), `clock`, `codec`, `earth`, `faults`, `setpoint`, `link`;
//! 2. the airframes: `fixed_wing`, then `vehicle`; the messages: `telemetry`;
//! 3. the personalities: `stack` (PX4, ArduPilot behind one `Personality` interface);
//! 4. what a stack holds: `params`, `fence`, then `mission`; the pacing and the recording:
//!    `pace`, `record`;
//! 5. what the SITL is started with: `config`;
//! 6. `core` (the deterministic simulation), then `run` (its I/O shell).

pub mod air;
pub mod clock;
pub mod codec;
pub mod config;
pub mod core;
pub mod earth;
pub mod faults;
pub mod fence;
pub mod fixed_wing;
pub mod gps_loss;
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
pub mod weather_args;

pub use config::{SitlConfig, SitlConfigError, VehicleModel};
pub use run::{RunError, Sitl, run};
