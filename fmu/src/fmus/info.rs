//! What every FMU of this project declares alike in its model description: author, version,
//! licence, generating tool and capabilities come from here, so the adapters state only their
//! name, description, default experiment and enumeration types.

use modeldescription::{DefaultExperimentDecl, EnumerationItem, EnumerationType, ModelInfo};

use crate::fmi2::description::CAPABILITIES;

/// The model-level facts of one of this project's FMUs (`modelName` = `modelIdentifier`), with a
/// default experiment from 0 to `stop_time` in communication steps of `step_size`.
pub(crate) fn project_model_info(
    model_identifier: &str,
    description: &str,
    stop_time: f64,
    step_size: f64,
    enumeration_types: Vec<EnumerationType>,
) -> ModelInfo {
    ModelInfo {
        model_name: model_identifier.to_owned(),
        model_identifier: model_identifier.to_owned(),
        description: description.to_owned(),
        author: "FC-3DOF&LW FMU developers".to_owned(),
        version: env!("CARGO_PKG_VERSION").to_owned(),
        copyright: String::new(),
        license: env!("CARGO_PKG_LICENSE").to_owned(),
        generation_tool: format!("fmu {} (Rust)", env!("CARGO_PKG_VERSION")),
        capabilities: CAPABILITIES,
        model_exchange: None,
        log_categories: Vec::new(),
        default_experiment: Some(DefaultExperimentDecl {
            start_time: Some(0.0),
            stop_time: Some(stop_time),
            tolerance: None,
            step_size: Some(step_size),
        }),
        enumeration_types,
    }
}

/// An enumeration type whose items, given as (name, description), take the values 0, 1, 2, …
pub(crate) fn enumeration(
    name: &str,
    description: &str,
    items: &[(&str, &str)],
) -> EnumerationType {
    EnumerationType {
        name: name.to_owned(),
        description: description.to_owned(),
        items: items
            .iter()
            .zip(0..)
            .map(|((item, text), value)| EnumerationItem {
                name: (*item).to_owned(),
                value,
                description: (*text).to_owned(),
            })
            .collect(),
    }
}
