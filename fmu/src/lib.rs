//! The FC-3DOF&LW forestry chassis as FMI 2.0 Co-Simulation FMUs.
//!
//! * [`model`]: the physics as plain Rust (wheel-leg kinematics and dynamics, chassis multibody
//!   dynamics, tyres, terrain). It knows nothing of FMI.
//! * [`fmi2`]: the FMI 2.0 Co-Simulation shell, generic over [`fmi2::FmuModel`]; it knows nothing
//!   of forestry.
//! * [`fmus`]: the adapters that turn a physics model into an FMU: each declares the variable table
//!   and implements [`fmi2::FmuModel`]. The cdylib crates under `fmu/` export one adapter each.
#![cfg_attr(not(test), deny(clippy::indexing_slicing))]

/// `file:` URIs and percent-escapes, shared by the shell and the terrain (neither FMI nor physics).
pub mod file_uri;
pub mod fmi2;
/// Re-exported so that model crates use the same declaration types as the shell.
pub use modeldescription;
pub mod fmus;
pub mod model;
