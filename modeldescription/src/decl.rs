//! Declarations: what a model states about each of its variables, before any XML exists.
//!
//! A model lists its variables once as [`VariableDecl`]s (plus the model-level [`ModelInfo`]); the
//! builder [`crate::build()`] checks them against the rules of FMI 2.0 and derives the whole
//! `modelDescription.xml` from them (units, type definitions, model structure, GUID).

use serde::{Deserialize, Serialize};

/// FMI 2.0 `causality` (section 2.2.7 of the standard).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub enum Causality {
    Parameter,
    CalculatedParameter,
    Input,
    Output,
    Local,
    Independent,
}

/// FMI 2.0 `variability`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub enum Variability {
    Constant,
    Fixed,
    Tunable,
    Discrete,
    Continuous,
}

/// FMI 2.0 `initial`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub enum Initial {
    Exact,
    Approx,
    Calculated,
}

/// Attributes of a `<Real>` variable. `unit` names a unit known to [`crate::units`];
/// `display_unit` one of that unit's display units (e.g. "mm" for "m", "deg" for "rad").
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RealAttributes {
    pub start: Option<f64>,
    pub unit: Option<String>,
    pub display_unit: Option<String>,
    pub min: Option<f64>,
    pub max: Option<f64>,
    pub nominal: Option<f64>,
}

/// Attributes of an `<Integer>` variable.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct IntegerAttributes {
    pub start: Option<i32>,
    pub min: Option<i32>,
    pub max: Option<i32>,
}

/// Attributes of a `<Boolean>` variable.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct BooleanAttributes {
    pub start: Option<bool>,
}

/// Attributes of a `<String>` variable.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct StringAttributes {
    pub start: Option<String>,
}

/// Attributes of an `<Enumeration>` variable; `declared_type` names an [`EnumerationType`] of the
/// model's [`ModelInfo::enumeration_types`]. Its values are read and written with fmi2Get/SetInteger.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct EnumerationAttributes {
    pub declared_type: String,
    pub start: Option<i32>,
}

/// The type of a scalar variable with its type-specific attributes.
#[derive(Debug, Clone, PartialEq)]
pub enum ScalarType {
    Real(RealAttributes),
    Integer(IntegerAttributes),
    Boolean(BooleanAttributes),
    String(StringAttributes),
    Enumeration(EnumerationAttributes),
}

impl ScalarType {
    /// Whether a start value is given.
    pub fn has_start(&self) -> bool {
        match self {
            ScalarType::Real(a) => a.start.is_some(),
            ScalarType::Integer(a) => a.start.is_some(),
            ScalarType::Boolean(a) => a.start.is_some(),
            ScalarType::String(a) => a.start.is_some(),
            ScalarType::Enumeration(a) => a.start.is_some(),
        }
    }
}

/// What an output (or other unknown) depends on at run time.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Dependencies {
    /// Not declared: the `dependencies` attribute is omitted (the unknown may depend on every known).
    Unknown,
    /// Depends directly on exactly these variables (by name: inputs for outputs). Empty = on none.
    On(Vec<String>),
    /// Depends on every known of its list except these (by name; each must be such a known).
    /// Written as the explicit list; it keeps a declaration short where an unknown depends on
    /// nearly everything (a model initialized by solving for its whole state).
    AllExcept(Vec<String>),
}

/// One scalar variable as the model declares it.
#[derive(Debug, Clone, PartialEq)]
pub struct VariableDecl {
    pub name: String,
    pub value_reference: u32,
    pub description: String,
    pub causality: Causality,
    pub variability: Variability,
    /// `None` = the attribute is absent (the standard's default for the combination applies).
    pub initial: Option<Initial>,
    pub ty: ScalarType,
    /// Direct dependencies of an output at communication points (`<Outputs>`): the inputs (or
    /// the independent variable) whose change changes the output without a step in between.
    /// Ignored for other causalities (see [`crate::structure`]).
    pub dependencies: Dependencies,
    /// Dependencies of an initial unknown (an output with `initial` = approx/calculated, or a
    /// calculated parameter) in Initialization Mode (`<InitialUnknowns>`): the initial knowns
    /// (inputs, `initial="exact"` variables, the independent variable) its value at the end of
    /// initialization is computed from. Independent of `dependencies`: the hidden state is set up
    /// from parameters during initialization, so an output that reads only the state at run time
    /// still depends on parameters initially. Ignored for variables that are no initial unknown.
    pub initial_dependencies: Dependencies,
    /// For a state derivative (Model Exchange): the name of the continuous state it is the
    /// derivative of (written as the `derivative` attribute, the state's index). Such a variable
    /// is listed in `<Derivatives>` with [`Self::dependencies`] naming the states and inputs it
    /// depends on; its state becomes a known of `<Outputs>` and `<Derivatives>`.
    pub derivative_of: Option<String>,
}

/// One item of an enumeration type.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EnumerationItem {
    pub name: String,
    pub value: i32,
    pub description: String,
}

/// A `<SimpleType>` holding an `<Enumeration>`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EnumerationType {
    pub name: String,
    pub description: String,
    pub items: Vec<EnumerationItem>,
}

/// A log category the FMU understands (`<LogCategories>`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogCategoryDecl {
    pub name: String,
    pub description: String,
}

/// `<DefaultExperiment>`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DefaultExperimentDecl {
    pub start_time: Option<f64>,
    pub stop_time: Option<f64>,
    pub tolerance: Option<f64>,
    pub step_size: Option<f64>,
}

/// The capability flags of `<CoSimulation>`. Each flag must be true only if the FMU really provides it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CoSimulationCapabilities {
    pub needs_execution_tool: bool,
    pub can_handle_variable_communication_step_size: bool,
    pub can_interpolate_inputs: bool,
    pub max_output_derivative_order: u32,
    pub can_run_asynchronuously: bool,
    pub can_be_instantiated_only_once_per_process: bool,
    pub can_not_use_memory_management_functions: bool,
    pub can_get_and_set_fmu_state: bool,
    pub can_serialize_fmu_state: bool,
    pub provides_directional_derivative: bool,
}

/// The `<ModelExchange>` element of a model that offers Model Exchange: its capability flags
/// (FMI 2.0 section 3.3) and the number of event indicators.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ModelExchangeDecl {
    pub needs_execution_tool: bool,
    pub completed_integrator_step_not_needed: bool,
    pub can_be_instantiated_only_once_per_process: bool,
    pub can_not_use_memory_management_functions: bool,
    pub can_get_and_set_fmu_state: bool,
    pub can_serialize_fmu_state: bool,
    pub provides_directional_derivative: bool,
    /// `numberOfEventIndicators` of the model description.
    pub number_of_event_indicators: u32,
}

/// Everything about a model that is not a variable.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelInfo {
    pub model_name: String,
    pub model_identifier: String,
    pub description: String,
    pub author: String,
    pub version: String,
    pub copyright: String,
    pub license: String,
    pub generation_tool: String,
    pub capabilities: CoSimulationCapabilities,
    /// `Some` for a model that also offers Model Exchange (then the XML has both elements).
    pub model_exchange: Option<ModelExchangeDecl>,
    pub log_categories: Vec<LogCategoryDecl>,
    pub default_experiment: Option<DefaultExperimentDecl>,
    pub enumeration_types: Vec<EnumerationType>,
}
