//! The physics, as plain Rust: no FMI, no FFI.

pub mod chassis;
pub mod comfort;
pub mod controller;
pub mod leg;
pub mod scalar;
pub mod spatial;
pub mod terrain;
pub mod tyre;
