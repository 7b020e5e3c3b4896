//! The one trait a model implements to become an FMU.
//!
//! The shell (everything else in [`crate::fmi2`]) owns the FMI state machine, argument checks,
//! logging, time keeping, sub-stepping and FMU-state handling; a model only says what its variables
//! are and how to advance in time. Models know nothing of FMI's C types.

use modeldescription::ModelInfo;
use serde::{de::DeserializeOwned, Serialize};

use super::ode::ModelExchange;
use super::variables::VariableTable;

/// Severity of a message a model reports; the shell maps it onto an FMI status and log category
/// (the rule, and every message with its status: docs/fmi-shell.md, "Statuses").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Severity {
    /// Something worth knowing (category `logEvents`, follows `loggingOn`); the call answers
    /// `fmi2OK`.
    Event,
    /// A condition the model handles as designed that the user should still hear of (a cylinder
    /// held on its stroke stop, an input the chosen mode ignores, a setting the model does not
    /// use): category `logNotices`, on by default even with `loggingOn = false`; the call answers
    /// `fmi2OK`, so strict masters (which fail on anything else) go on.
    Notice,
    /// A result of the call may be wrong and the user must look (category `logStatusWarning`,
    /// on by default); the call answers `fmi2Warning`.
    Warning,
}

/// Where a model sends its messages. The shell implements it; models only call it.
pub trait Diagnostics {
    fn report(&mut self, severity: Severity, message: &str);
    fn event(&mut self, message: &str) {
        self.report(Severity::Event, message);
    }
    fn notice(&mut self, message: &str) {
        self.report(Severity::Notice, message);
    }
    fn warning(&mut self, message: &str) {
        self.report(Severity::Warning, message);
    }
}

/// Why a model could not do what was asked.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ModelError {
    /// The request is wrong (bad parameter, start value out of range, ...): answered with `fmi2Error`.
    Invalid(String),
    /// The model cannot complete the step (left its domain of validity): answered with `fmi2Discard`.
    /// The model must leave itself exactly as it was before the failed sub-step.
    Discard(String),
}

/// A model that the FMI 2.0 Co-Simulation shell can export.
///
/// The whole instance state (parameters, inputs, physical state, caches) lives in `Self`; it is
/// cloned for `fmi2GetFMUstate` and serialized with serde for `fmi2SerializeFMUstate`, so it must hold
/// everything that influences the future of a run (and nothing shared between instances).
pub trait FmuModel: Clone + Send + Serialize + DeserializeOwned + 'static {
    /// Model name, identifier, capabilities, default experiment, enumeration types, log categories.
    fn info() -> ModelInfo;

    /// An HTML fragment for `documentation/index.html`: the equations in brief and the references.
    /// The variable table is added by the generator.
    fn documentation() -> &'static str {
        ""
    }

    /// The single declaration of every variable, with its accessors (built once per process).
    fn variables() -> &'static VariableTable<Self>;

    /// A model holding the declared start values of all its variables (before any setter is called).
    fn new() -> Self;

    /// `fmi2ExitInitializationMode`: check parameters and start values, compute calculated
    /// parameters and the consistent initial state. `Err(Invalid)` names the offending variable.
    fn initialize(&mut self, diagnostics: &mut dyn Diagnostics) -> Result<(), ModelError>;

    /// The longest internal time step (s); the shell cuts each communication step into equal
    /// sub-steps no longer than this. `f64::INFINITY` = one sub-step per communication step.
    fn max_substep(&self) -> f64;

    /// Advance the model by one sub-step `dt` from time `time`. On `Err` the model must be unchanged.
    fn advance(
        &mut self,
        time: f64,
        dt: f64,
        diagnostics: &mut dyn Diagnostics,
    ) -> Result<(), ModelError>;

    /// `fmi2SetupExperiment`: the importer's relative tolerance (`None` when `toleranceDefined =
    /// fmi2False`; finite and > 0, checked by the shell), before `initialize`. A model with
    /// error-controlled integration decides how to use it (`None`: its default); either way it
    /// accepts it (strict masters always pass one and fail on any status but `fmi2OK`) and says
    /// in a notice what it does with a tolerance. The value must become part of `Self` if it
    /// changes the run (FMU states and `fmi2Reset`).
    fn use_tolerance(&mut self, tolerance: Option<f64>, diagnostics: &mut dyn Diagnostics) {
        if let Some(tolerance) = tolerance {
            diagnostics.notice(&format!(
                "tolerance = {tolerance:e} is accepted and not used: this model has no \
                 error-controlled integration (see its documentation)"
            ));
        }
    }

    /// Whether `update_outputs` only computes outputs (no effect on the model's future), so that
    /// the shell may defer it after a step to the first getter (issue 16: an output nobody reads
    /// costs nothing). A model whose `update_outputs` also prepares the next step keeps the
    /// default (outputs after every step), or, as the leveling controller does, prepares it in
    /// its next `advance` if no getter came.
    const OUTPUTS_WHEN_READ: bool = false;

    /// The FMU's `resources` folder from `fmuResourceLocation` (`None` when the importer gave
    /// none or an unusable one), handed to the model before every `initialize` (also after
    /// `fmi2Reset`). A model that reads files from it keeps it; the default ignores it.
    fn use_resources(&mut self, _folder: Option<&std::path::Path>) {}

    /// Called once the shell has applied every start value through the setters (at
    /// instantiation and at fmi2Reset): setter calls from now on come from the master. A model
    /// that tracks which inputs a master set starts tracking here; the default does nothing.
    fn start_values_applied(&mut self) {}

    /// Frees the variable table when the library is unloaded: `export_fmu!` registers a
    /// finalizer that calls it at dlclose (ELF targets). A model whose table lives in a
    /// [`super::variables::TableCell`] releases it there, so that repeated loading and unloading
    /// does not leak a table per cycle; the default keeps the table (for a table in a `OnceLock`).
    ///
    /// # Safety
    /// No reference returned by [`Self::variables`] is used afterwards, and no other call into
    /// the library runs meanwhile.
    unsafe fn release_variables() {}

    /// After a serialized FMU state was decoded by an instance whose resources folder is
    /// `folder` (`None` when its importer gave none): a model whose state refers to files in a
    /// resources folder finds them again there, since the state may have been saved by an
    /// instance unzipped elsewhere, maybe into a folder since deleted. An error makes
    /// fmi2DeSerializeFMUstate fail with it. The default keeps the state as decoded.
    fn after_deserialize(&mut self, _folder: Option<&std::path::Path>) -> Result<(), String> {
        Ok(())
    }

    /// The model's ODE form for Model Exchange: `Some(ModelExchange::of())` for a model that
    /// implements [`super::ode::OdeModel`]; `None` (the default) for a Co-Simulation-only model,
    /// whose library still exports every Model Exchange function and answers them with
    /// fmi2Error and a message (fmi2Instantiate refuses `fmi2ModelExchange` for it).
    fn model_exchange() -> Option<ModelExchange<Self>> {
        None
    }

    /// Why the model offers Co-Simulation only (for the refusal messages); models that offer
    /// Model Exchange need not say anything.
    fn co_simulation_only_reason() -> &'static str {
        "this model has no Model Exchange form"
    }

    /// Recompute outputs that depend directly on inputs or tunable parameters. The shell calls it
    /// before a getter reads, whenever a setter ran since the last update, and after each step
    /// (when the first getter after it reads, if [`Self::OUTPUTS_WHEN_READ`]).
    fn update_outputs(&mut self) {}
}
