//! The model description of an FMU, derived from its model's declarations.
//!
//! The capability flags and log categories are facts about this shell, not about a model, so they
//! are set here for every FMU; everything else comes from [`FmuModel::info`] and the variable table.
//! The cdylib's build script calls [`guid`] and compiles the result in; `tools build` writes
//! [`model_description_xml`]. Both come from the same function, so they cannot disagree.

use modeldescription::{
    CoSimulationCapabilities, FmiModelDescription, ModelExchangeDecl, ModelInfo,
};

use super::logging::Category;
use super::model::FmuModel;

/// What this shell really provides (see `capi`): each flag is backed by a tested function
/// (`providesDirectionalDerivative` is set per model, by [`model_info`]).
pub const CAPABILITIES: CoSimulationCapabilities = CoSimulationCapabilities {
    needs_execution_tool: false,
    can_handle_variable_communication_step_size: true,
    can_interpolate_inputs: false,
    max_output_derivative_order: 0,
    can_run_asynchronuously: false,
    can_be_instantiated_only_once_per_process: false,
    can_not_use_memory_management_functions: true,
    can_get_and_set_fmu_state: true,
    can_serialize_fmu_state: true,
    provides_directional_derivative: false,
};

/// The Model Exchange flags of this shell, for a model with an ODE form. No model projects its
/// states between steps (stops are handled in Event Mode), so fmi2CompletedIntegratorStep is
/// not needed unless the model samples the accepted steps (`OdeModel::COMPLETED_STEP_NEEDED`).
pub const MODEL_EXCHANGE_CAPABILITIES: ModelExchangeDecl = ModelExchangeDecl {
    needs_execution_tool: false,
    completed_integrator_step_not_needed: true,
    can_be_instantiated_only_once_per_process: false,
    can_not_use_memory_management_functions: true,
    can_get_and_set_fmu_state: true,
    can_serialize_fmu_state: true,
    provides_directional_derivative: false,
    number_of_event_indicators: 0,
};

/// The model's info with the shell's capability flags and log categories, and the
/// `<ModelExchange>` element for a model with an ODE form.
pub fn model_info<M: FmuModel>() -> ModelInfo {
    let mut info = M::info();
    let ode = M::model_exchange();
    // fmi2GetDirectionalDerivative serves both interfaces from the same exact partials.
    let partials = ode
        .as_ref()
        .is_some_and(|ode| ode.directional_derivative.is_some());
    info.capabilities = CoSimulationCapabilities {
        provides_directional_derivative: partials,
        ..CAPABILITIES
    };
    info.model_exchange = ode.map(|ode| ModelExchangeDecl {
        number_of_event_indicators: ode.event_indicators as u32,
        completed_integrator_step_not_needed: !ode.completed_step_needed,
        provides_directional_derivative: partials,
        ..MODEL_EXCHANGE_CAPABILITIES
    });
    info.log_categories = Category::declarations();
    info
}

/// The complete model description (GUID included).
pub fn model_description<M: FmuModel>() -> Result<FmiModelDescription, String> {
    modeldescription::build(&model_info::<M>(), &M::variables().declarations())
        .map_err(|e| format!("{}: {e}", M::info().model_identifier))
}

/// `modelDescription.xml` as written into the FMU.
pub fn model_description_xml<M: FmuModel>() -> Result<String, String> {
    let description = model_description::<M>()?;
    modeldescription::to_xml(&description).map_err(|e| e.to_string())
}

/// The GUID: a hash of the description written without GUID and date.
pub fn guid<M: FmuModel>() -> Result<String, String> {
    modeldescription::guid(&model_info::<M>(), &M::variables().declarations())
        .map_err(|e| format!("{}: {e}", M::info().model_identifier))
}

/// For a cdylib's build script: write `$OUT_DIR/guid.rs` holding `pub const GUID: &str`, the GUID
/// of `M`'s model description, which the crate then `include!`s and passes to `export_fmu!`.
/// A build script calls it as `fmu::fmi2::description::build_script::<Model>()`.
pub fn build_script<M: FmuModel>() {
    let result = guid::<M>().and_then(|guid| {
        let out = std::env::var("OUT_DIR").map_err(|e| format!("OUT_DIR: {e}"))?;
        let code = format!(
            "/// The GUID of this FMU's model description.\npub const GUID: &str = {guid:?};\n"
        );
        std::fs::write(std::path::Path::new(&out).join("guid.rs"), code)
            .map_err(|e| format!("cannot write guid.rs: {e}"))
    });
    if let Err(error) = result {
        eprintln!("{error}");
        std::process::exit(1);
    }
}
