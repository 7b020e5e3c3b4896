//! Whole-body vibration as ISO 2631-1:1997 measures it (issue 13), plain Rust, no FMI: the
//! frequency weightings Wk and Wd with their band limiting ([`Weighting`], Annex A), discretized
//! exactly at a fixed sample rate (`filter`), the overall r.m.s., VDV and MTVV (`measures`), and
//! a meter that is fed the accelerations at the ends of an integrator's sub-steps
//! ([`VibrationMeter`]). See docs/chassis-model.md, "Ride comfort (ISO 2631-1)".

mod filter;
mod measures;
mod meter;
mod weighting;

#[cfg(test)]
mod tests;

pub use filter::{SAMPLE_INTERVAL, SAMPLE_RATE};
pub use measures::{ChannelValues, RUNNING_RMS_TIME_CONSTANT};
pub use meter::{MeterInput, MeterValues, VibrationMeter, VECTOR_SUM_FACTORS, VERTICAL_POINTS};
pub use weighting::{Weighting, HIGH_PASS_HZ, LOW_PASS_HZ, MAX_MODES};
