//! Adapters: each turns one physics model into an FMU by declaring its variables and implementing
//! [`crate::fmi2::FmuModel`].

pub mod forestry_chassis;
mod info;
pub mod leveling_controller;
pub mod luffing_wheel_leg;

#[cfg(test)]
mod shell_tests;
