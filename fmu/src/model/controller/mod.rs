//! A closed-loop leveling controller for the four luffing wheel-legs (issue 7), plain Rust.
//!
//! It reads the rear frame's attitude and vertical velocity, the joint pitch and the cylinder
//! lengths (optionally the distance travelled and a known obstacle), and commands the eight
//! cylinder speeds so that the rear frame stays level and parallel to the front frame. See
//! [`law`] for the control law and docs/controller.md for the design, the tuning and the results.
//!
//! * [`LevelingParameters`]: gains, filter, limits, layout, preview; `validate()` names the FMU
//!   variable of a bad value.
//! * [`LevelingController::step`]: one sample (measurements → [`Commands`]).
//! * [`closed_loop::run`]: the controller on the chassis model, Gauss–Seidel, fixed step.

pub mod allocation;
pub mod closed_loop;
pub mod filter;
pub mod law;
pub mod parameters;
pub mod preview;
pub mod scan_map;
pub mod trail;

#[cfg(test)]
mod scanner_tests;
#[cfg(test)]
mod tests;

pub use law::{Commands, LevelingController, Measurements, Targets};
pub use parameters::{
    InvalidParameter, LevelingParameters, ModeGains, PreviewParameters, PreviewSource,
    VehicleLayout,
};
