//! The FMI 2.0 shell (Co-Simulation, and Model Exchange for models with an ODE form), generic
//! over [`FmuModel`].
//!
//! * [`state`]: the standard's calling-sequence tables, as data;
//! * [`ode`]: the optional ODE form of a model (Model Exchange);
//! * [`partials`]: fmi2GetDirectionalDerivative's checks, for a model with exact partials;
//! * [`instance`]: one instance's behaviour in safe Rust;
//! * [`capi`]: C arguments to Rust values, `catch_unwind` at the boundary;
//! * [`export`](crate::export_fmu): the macro that emits the `fmi2*` symbols for one model;
//! * [`description`]: the model description (and GUID) derived from the model's declarations.
pub mod capi;
pub mod description;
mod export;
pub mod ffi;
pub mod instance;
pub mod logging;
pub mod model;
pub mod ode;
pub mod partials;
pub mod simulation;
pub mod snapshot;
pub mod state;
pub mod uri;
pub mod variables;

pub use model::{Diagnostics, FmuModel, ModelError, Severity};
pub use ode::{ContinuousState, EventUpdate, ModelExchange, OdeModel};
pub use variables::{Access, OutputDependencies, Variable, VariableTable};
