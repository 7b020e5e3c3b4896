//! The integration tests' importer: on the shared `fmi2-importer` crate (the C types, the
//! `dlopen`ed library with every `fmi2*` function, the per-instance log buffer), an FMU opened
//! from its unpacked tree with its model description, instances driven call by call, the
//! shared test vectors, the robustness suite's call table, and the declared `<ModelStructure>`
//! with the algebraic-loop check of coupled FMUs.

pub mod cross_platform;
pub mod dependencies;
pub mod description;
pub mod fmu;
pub mod instance;
pub mod locate;
pub mod model_exchange;
pub mod oracle;
pub mod robust;
pub mod robust_calls;
pub mod run;

pub use fmi2_importer::{fmi2, library, logger};

pub use fmi2::Status;
pub use fmu::{Callbacks, Fmu, InstantiateArgs};
pub use instance::{Instance, StateHandle};

/// The model identifier of the luffing wheel-leg FMU.
pub const LUFFING_WHEEL_LEG: &str = "LuffingWheelLeg";
