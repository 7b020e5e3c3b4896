//! Declarations → checked [`FmiModelDescription`].

use crate::decl::{CoSimulationCapabilities, ModelExchangeDecl, ModelInfo, VariableDecl};
use crate::error::DescriptionError;
use crate::guid::guid_of;
use crate::schema::{
    Category, CoSimulation, DefaultExperiment, FmiModelDescription, LogCategories, ModelExchange,
    VariableNamingConvention,
};
use crate::variables::{model_variables, non_empty, type_definitions};
use crate::xml::to_xml;
use crate::{rules, structure, units};

/// The model description of `info` and `variables` (in `<ModelVariables>` order), after checking
/// every rule of [`crate::rules`]. Deterministic: the GUID is a hash of the rest (see
/// [`crate::guid`](mod@crate::guid)), and nothing depends on the clock.
pub fn build(
    info: &ModelInfo,
    variables: &[VariableDecl],
) -> Result<FmiModelDescription, DescriptionError> {
    let initials = rules::check(info, variables)?;
    let model_structure = structure::model_structure(variables, &initials)?;
    let mut description = FmiModelDescription {
        fmi_version: "2.0".to_owned(),
        model_name: info.model_name.clone(),
        guid: String::new(),
        description: non_empty(&info.description),
        author: non_empty(&info.author),
        version: non_empty(&info.version),
        copyright: non_empty(&info.copyright),
        license: non_empty(&info.license),
        generation_tool: non_empty(&info.generation_tool),
        variable_naming_convention: Some(VariableNamingConvention::Structured),
        number_of_event_indicators: Some(
            info.model_exchange
                .map_or(0, |me| me.number_of_event_indicators),
        ),
        model_exchange: info
            .model_exchange
            .map(|me| model_exchange(&info.model_identifier, &me)),
        co_simulation: co_simulation(&info.model_identifier, &info.capabilities),
        unit_definitions: units::unit_definitions(variables),
        type_definitions: type_definitions(&info.enumeration_types),
        log_categories: log_categories(info),
        default_experiment: info.default_experiment.map(|experiment| DefaultExperiment {
            start_time: experiment.start_time,
            stop_time: experiment.stop_time,
            tolerance: experiment.tolerance,
            step_size: experiment.step_size,
        }),
        model_variables: model_variables(variables, &initials),
        model_structure,
    };
    description.guid = guid_of(&description)?;
    Ok(description)
}

/// The GUID [`build`] gives these declarations.
pub fn guid(info: &ModelInfo, variables: &[VariableDecl]) -> Result<String, DescriptionError> {
    Ok(build(info, variables)?.guid)
}

/// [`build`] then [`to_xml`]: the text of `modelDescription.xml`.
pub fn build_xml(info: &ModelInfo, variables: &[VariableDecl]) -> Result<String, DescriptionError> {
    Ok(to_xml(&build(info, variables)?)?)
}

fn co_simulation(model_identifier: &str, capabilities: &CoSimulationCapabilities) -> CoSimulation {
    CoSimulation {
        model_identifier: model_identifier.to_owned(),
        needs_execution_tool: capabilities.needs_execution_tool,
        can_handle_variable_communication_step_size: capabilities
            .can_handle_variable_communication_step_size,
        can_interpolate_inputs: capabilities.can_interpolate_inputs,
        max_output_derivative_order: capabilities.max_output_derivative_order,
        can_run_asynchronuously: capabilities.can_run_asynchronuously,
        can_be_instantiated_only_once_per_process: capabilities
            .can_be_instantiated_only_once_per_process,
        can_not_use_memory_management_functions: capabilities
            .can_not_use_memory_management_functions,
        can_get_and_set_fmu_state: capabilities.can_get_and_set_fmu_state,
        can_serialize_fmu_state: capabilities.can_serialize_fmu_state,
        provides_directional_derivative: capabilities.provides_directional_derivative,
        source_files: None,
    }
}

fn model_exchange(model_identifier: &str, declared: &ModelExchangeDecl) -> ModelExchange {
    ModelExchange {
        model_identifier: model_identifier.to_owned(),
        needs_execution_tool: declared.needs_execution_tool,
        completed_integrator_step_not_needed: declared.completed_integrator_step_not_needed,
        can_be_instantiated_only_once_per_process: declared
            .can_be_instantiated_only_once_per_process,
        can_not_use_memory_management_functions: declared.can_not_use_memory_management_functions,
        can_get_and_set_fmu_state: declared.can_get_and_set_fmu_state,
        can_serialize_fmu_state: declared.can_serialize_fmu_state,
        provides_directional_derivative: declared.provides_directional_derivative,
        source_files: None,
    }
}

fn log_categories(info: &ModelInfo) -> Option<LogCategories> {
    let categories: Vec<Category> = info
        .log_categories
        .iter()
        .map(|category| Category {
            name: category.name.clone(),
            description: non_empty(&category.description),
        })
        .collect();
    (!categories.is_empty()).then_some(LogCategories { categories })
}
