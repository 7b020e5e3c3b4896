//! Why a model's declarations cannot become a valid FMI 2.0 model description.

use std::fmt;

use crate::decl::{Causality, Initial, Variability};

/// Error of [`crate::build()`]: the first rule the declarations break, naming what breaks it.
#[derive(Debug, Clone, PartialEq)]
pub enum DescriptionError {
    /// The variable `name` breaks a rule.
    Variable {
        name: String,
        problem: VariableProblem,
    },
    /// The enumeration type `name` of [`crate::ModelInfo::enumeration_types`] breaks a rule.
    EnumerationType { name: String, problem: TypeProblem },
    /// A model-level fact ([`crate::ModelInfo`]) breaks a rule.
    Model(ModelProblem),
    /// Writing the XML failed.
    Xml(XmlError),
}

impl DescriptionError {
    /// The variable the error is about, if it is about one.
    pub fn variable(&self) -> Option<&str> {
        match self {
            DescriptionError::Variable { name, .. } => Some(name),
            _ => None,
        }
    }

    /// The variable problem, if the error is about a variable.
    pub fn variable_problem(&self) -> Option<&VariableProblem> {
        match self {
            DescriptionError::Variable { problem, .. } => Some(problem),
            _ => None,
        }
    }

    pub(crate) fn variable_error(name: &str, problem: VariableProblem) -> Self {
        DescriptionError::Variable {
            name: name.to_owned(),
            problem,
        }
    }
}

/// What is wrong with one variable.
#[derive(Debug, Clone, PartialEq)]
pub enum VariableProblem {
    EmptyName,
    DuplicateName,
    /// The name does not follow `variableNamingConvention="structured"` (FMI 2.0, 2.2.9).
    NotStructuredName,
    /// Another variable of the same value-reference space (Real / Integer+Enumeration / Boolean /
    /// String) already uses this value reference.
    DuplicateValueReference {
        value_reference: u32,
        other: String,
    },
    /// The FMI 2.0 table of section 2.2.7 forbids this causality with this variability.
    ForbiddenCombination {
        causality: Causality,
        variability: Variability,
    },
    /// `initial` is not one the combination allows (or the combination allows no `initial`).
    InitialNotAllowed {
        causality: Causality,
        variability: Variability,
        initial: Initial,
    },
    /// Only Real variables may be continuous.
    ContinuousNotReal,
    /// A second variable with causality="independent"; `first` is the first one.
    SecondIndependent {
        first: String,
    },
    /// The independent variable must be Real.
    IndependentNotReal,
    /// A start value is given where the standard forbids one.
    StartForbidden {
        because: &'static str,
    },
    /// A start value is missing where the standard requires one.
    StartMissing {
        because: &'static str,
    },
    /// A Real attribute is NaN or infinite.
    NotFinite {
        attribute: &'static str,
        value: f64,
    },
    /// `min > max`.
    MinAboveMax {
        min: String,
        max: String,
    },
    /// `start` outside `[min, max]`.
    StartOutOfRange {
        start: String,
        min: Option<String>,
        max: Option<String>,
    },
    /// `nominal` must be > 0.
    NominalNotPositive {
        nominal: f64,
    },
    UnknownUnit {
        unit: String,
    },
    UnknownDisplayUnit {
        unit: String,
        display_unit: String,
    },
    DisplayUnitWithoutUnit {
        display_unit: String,
    },
    UnknownEnumerationType {
        declared_type: String,
    },
    EnumerationStartNotAnItem {
        declared_type: String,
        start: i32,
    },
    /// A name in [`crate::Dependencies::On`] is no variable.
    UnknownDependency {
        dependency: String,
    },
    /// A name in [`crate::Dependencies::On`] is a variable, but not a legal known for `list`.
    DependencyNotAKnown {
        dependency: String,
        list: &'static str,
    },
    /// A text attribute holds a control character (XML would not keep it, or forbids it).
    ControlCharacter {
        attribute: &'static str,
    },
    /// A state derivative names a state that is no continuous Real variable (or is itself a
    /// derivative, or the derivative is not continuous Real).
    NotAContinuousState {
        state: String,
    },
}

/// What is wrong with one enumeration type.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TypeProblem {
    EmptyName,
    DuplicateName,
    /// A type name must differ from every variable name.
    ClashesWithVariable,
    NoItems,
    DuplicateItemName {
        item: String,
    },
    DuplicateItemValue {
        value: i32,
    },
    ControlCharacter {
        attribute: &'static str,
    },
}

/// What is wrong with the model-level information.
#[derive(Debug, Clone, PartialEq)]
pub enum ModelProblem {
    EmptyModelName,
    /// `modelIdentifier` names the shared library and prefixes C functions: a C identifier.
    InvalidModelIdentifier {
        model_identifier: String,
    },
    /// `<ModelVariables>` needs at least one variable.
    NoVariables,
    DuplicateLogCategory {
        name: String,
    },
    /// A `<DefaultExperiment>` value is not finite or not positive where it must be.
    InvalidDefaultExperiment {
        attribute: &'static str,
        value: f64,
    },
    /// `stopTime <= startTime`.
    StopNotAfterStart {
        start_time: f64,
        stop_time: f64,
    },
    ControlCharacter {
        attribute: &'static str,
    },
}

/// The XML could not be written or read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct XmlError(pub String);

impl fmt::Display for XmlError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "modelDescription.xml: {}", self.0)
    }
}

impl std::error::Error for XmlError {}

impl From<XmlError> for DescriptionError {
    fn from(error: XmlError) -> Self {
        DescriptionError::Xml(error)
    }
}

impl fmt::Display for DescriptionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DescriptionError::Variable { name, problem } => {
                write!(f, "variable `{name}`: {problem}")
            }
            DescriptionError::EnumerationType { name, problem } => {
                write!(f, "enumeration type `{name}`: {problem}")
            }
            DescriptionError::Model(problem) => write!(f, "model: {problem}"),
            DescriptionError::Xml(error) => error.fmt(f),
        }
    }
}

impl std::error::Error for DescriptionError {}

fn optional(value: &Option<String>) -> &str {
    value.as_deref().unwrap_or("-inf/inf")
}

impl fmt::Display for VariableProblem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use VariableProblem as P;
        match self {
            P::EmptyName => write!(f, "the name is empty"),
            P::DuplicateName => write!(f, "the name is used by an earlier variable"),
            P::NotStructuredName => write!(
                f,
                "the name does not follow the structured naming convention (FMI 2.0, 2.2.9)"
            ),
            P::DuplicateValueReference { value_reference, other } => write!(
                f,
                "value reference {value_reference} is already used by `{other}` of the same type"
            ),
            P::ForbiddenCombination { causality, variability } => write!(
                f,
                "causality {causality:?} with variability {variability:?} is forbidden (FMI 2.0, 2.2.7)"
            ),
            P::InitialNotAllowed { causality, variability, initial } => write!(
                f,
                "initial {initial:?} is not allowed for causality {causality:?} with variability {variability:?}"
            ),
            P::ContinuousNotReal => write!(f, "only Real variables may have variability continuous"),
            P::SecondIndependent { first } => {
                write!(f, "`{first}` is already the independent variable (at most one)")
            }
            P::IndependentNotReal => write!(f, "the independent variable must be Real"),
            P::StartForbidden { because } => write!(f, "a start value is forbidden ({because})"),
            P::StartMissing { because } => write!(f, "a start value is required ({because})"),
            P::NotFinite { attribute, value } => write!(f, "{attribute} = {value} is not finite"),
            P::MinAboveMax { min, max } => write!(f, "min {min} > max {max}"),
            P::StartOutOfRange { start, min, max } => write!(
                f,
                "start {start} is outside [{}, {}]",
                optional(min),
                optional(max)
            ),
            P::NominalNotPositive { nominal } => write!(f, "nominal {nominal} is not > 0"),
            P::UnknownUnit { unit } => write!(f, "unit `{unit}` is not in the unit registry"),
            P::UnknownDisplayUnit { unit, display_unit } => {
                write!(f, "`{display_unit}` is not a display unit of `{unit}`")
            }
            P::DisplayUnitWithoutUnit { display_unit } => {
                write!(f, "display unit `{display_unit}` given without a unit")
            }
            P::UnknownEnumerationType { declared_type } => {
                write!(f, "enumeration type `{declared_type}` is not declared")
            }
            P::EnumerationStartNotAnItem { declared_type, start } => {
                write!(f, "start {start} is no item value of `{declared_type}`")
            }
            P::UnknownDependency { dependency } => {
                write!(f, "dependency `{dependency}` is not a variable")
            }
            P::DependencyNotAKnown { dependency, list } => {
                write!(f, "dependency `{dependency}` is not a legal known for <{list}>")
            }
            P::NotAContinuousState { state } => write!(
                f,
                "the derivative of `{state}`: both must be continuous Real variables, and \
                 `{state}` must be a variable that is no derivative itself"
            ),
            P::ControlCharacter { attribute } => {
                write!(f, "{attribute} contains a control character")
            }
        }
    }
}

impl fmt::Display for TypeProblem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use TypeProblem as P;
        match self {
            P::EmptyName => write!(f, "the name is empty"),
            P::DuplicateName => write!(f, "the name is used by an earlier type"),
            P::ClashesWithVariable => write!(f, "a variable has the same name"),
            P::NoItems => write!(f, "an enumeration needs at least one item"),
            P::DuplicateItemName { item } => write!(f, "item name `{item}` is used twice"),
            P::DuplicateItemValue { value } => write!(f, "item value {value} is used twice"),
            P::ControlCharacter { attribute } => {
                write!(f, "{attribute} contains a control character")
            }
        }
    }
}

impl fmt::Display for ModelProblem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use ModelProblem as P;
        match self {
            P::EmptyModelName => write!(f, "modelName is empty"),
            P::InvalidModelIdentifier { model_identifier } => {
                write!(
                    f,
                    "modelIdentifier `{model_identifier}` is not a C identifier"
                )
            }
            P::NoVariables => write!(f, "there are no variables"),
            P::DuplicateLogCategory { name } => {
                write!(f, "log category `{name}` is declared twice")
            }
            P::InvalidDefaultExperiment { attribute, value } => {
                write!(f, "DefaultExperiment {attribute} = {value} is invalid")
            }
            P::StopNotAfterStart {
                start_time,
                stop_time,
            } => write!(
                f,
                "DefaultExperiment stopTime {stop_time} is not after startTime {start_time}"
            ),
            P::ControlCharacter { attribute } => {
                write!(f, "{attribute} contains a control character")
            }
        }
    }
}
