//! skylane's shared model, used by the daemon and by the SITL: 3-D geometry, the world file
//! (buildings and no-fly zones), the double-integrator vehicle and its profiles, the surveillance
//! fixed-wing with its camera, the comma-separated number parser of the command lines and PX4's
//! custom-mode encoding. A crate of its
//! own so that the simulator can depend on it and the `skylane` binary on the simulator.

pub mod fixed_wing;
pub mod geometry;
pub mod parse;
pub mod px4;
pub mod vehicle;
pub mod world;
