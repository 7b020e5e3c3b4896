//! Everything the packager and the documentation generator need to know about one FMU, taken
//! from its adapter type once, so that the rest of the tools are plain functions of data.

use fmu::fmi2::FmuModel;
use modeldescription::{ModelInfo, VariableDecl};

/// What one FMU declares, plus its final model description.
#[derive(Debug, Clone)]
pub struct FmuDescription {
    pub info: ModelInfo,
    /// In value-reference order.
    pub variables: Vec<VariableDecl>,
    /// The adapter's HTML fragment (equations, references).
    pub documentation: String,
    /// The `modelDescription.xml` text, identical to the one compiled into the `.so`.
    pub model_description_xml: String,
    pub guid: String,
}

/// Collect the description of adapter `M`.
pub fn describe<M: FmuModel>() -> Result<FmuDescription, String> {
    // The model's info completed by the shell (its capability flags and log categories).
    let info = fmu::fmi2::description::model_info::<M>();
    let model_description_xml = fmu::fmi2::description::model_description_xml::<M>()
        .map_err(|e| format!("the model description cannot be built: {e}"))?;
    let guid = guid_of(&model_description_xml)?;
    Ok(FmuDescription {
        variables: M::variables().iter().map(|v| v.decl.clone()).collect(),
        documentation: M::documentation().to_owned(),
        info,
        model_description_xml,
        guid,
    })
}

/// The `guid` attribute of the root element of a model description.
pub fn guid_of(xml: &str) -> Result<String, String> {
    let description = modeldescription::from_xml(xml)
        .map_err(|e| format!("the generated modelDescription.xml does not parse: {e}"))?;
    Ok(description.guid)
}

/// A small hand-made description for the tools' own unit tests.
#[cfg(test)]
pub fn sample() -> FmuDescription {
    use modeldescription::*;
    let variable = |name: &str, vr: u32, causality, variability, initial, ty| VariableDecl {
        name: name.to_owned(),
        value_reference: vr,
        description: format!("{name} <&> \"quoted\" | piped"),
        causality,
        variability,
        initial,
        ty,
        dependencies: Dependencies::Unknown,
        initial_dependencies: Dependencies::Unknown,
        derivative_of: None,
    };
    FmuDescription {
        info: ModelInfo {
            model_name: "Sample <Model>".to_owned(),
            model_identifier: "Sample".to_owned(),
            description: "A & B".to_owned(),
            author: "tests".to_owned(),
            version: "0.1".to_owned(),
            copyright: String::new(),
            license: "MIT".to_owned(),
            generation_tool: "tools".to_owned(),
            capabilities: CoSimulationCapabilities {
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
            },
            model_exchange: None,
            log_categories: vec![LogCategoryDecl {
                name: "logAll".to_owned(),
                description: "everything".to_owned(),
            }],
            default_experiment: Some(DefaultExperimentDecl {
                start_time: Some(0.0),
                stop_time: Some(15.0),
                tolerance: None,
                step_size: Some(0.0075),
            }),
            enumeration_types: vec![EnumerationType {
                name: "Mode".to_owned(),
                description: "how".to_owned(),
                items: vec![
                    EnumerationItem {
                        name: "velocity".to_owned(),
                        value: 0,
                        description: "v".to_owned(),
                    },
                    EnumerationItem {
                        name: "force".to_owned(),
                        value: 1,
                        description: "f".to_owned(),
                    },
                ],
            }],
        },
        variables: vec![
            variable(
                "length0",
                0,
                Causality::Parameter,
                Variability::Fixed,
                Some(Initial::Exact),
                ScalarType::Real(RealAttributes {
                    start: Some(0.25),
                    unit: Some("m".to_owned()),
                    display_unit: Some("mm".to_owned()),
                    min: Some(0.15),
                    max: Some(0.25),
                    nominal: None,
                }),
            ),
            variable(
                "mode",
                1,
                Causality::Parameter,
                Variability::Fixed,
                Some(Initial::Exact),
                ScalarType::Enumeration(EnumerationAttributes {
                    declared_type: "Mode".to_owned(),
                    start: Some(1),
                }),
            ),
            variable(
                "length",
                2,
                Causality::Output,
                Variability::Continuous,
                Some(Initial::Calculated),
                ScalarType::Real(RealAttributes {
                    unit: Some("m".to_owned()),
                    ..RealAttributes::default()
                }),
            ),
        ],
        documentation: "<p>x&sup2; <em>raw</em></p>".to_owned(),
        model_description_xml: "<?xml version=\"1.0\"?><fmiModelDescription/>".to_owned(),
        guid: "{0000}".to_owned(),
    }
}
