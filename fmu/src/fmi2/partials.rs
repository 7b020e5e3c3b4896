//! fmi2GetDirectionalDerivative (FMI 2.0.4 section 2.1.9): the checks of the shell, and what
//! it hands a model that provides exact partial derivatives ([`OdeModel::directional_derivative`]).
//!
//! The function computes `dv_unknown = (∂unknown/∂known)·dv_known` for the listed unknowns and
//! knowns. Which variables are unknowns and knowns depends on the interface and the state
//! (section 2.2.8, `<ModelStructure>`):
//! * **Model Exchange** (section 3.2.2): the unknowns are the state derivatives (`<Derivatives>`)
//!   and the outputs (`<Outputs>`); the knowns are the continuous states and the inputs.
//! * **Co-Simulation** (section 4.2.1): the unknowns are the outputs, the knowns the inputs (the
//!   derivative at the communication point, with the state held).
//! * **Initialization Mode** (either interface): the unknowns are the outputs and (Model
//!   Exchange) the continuous states and state derivatives among the `<InitialUnknowns>`, at
//!   the provisionally initialized model; the knowns are the inputs. A model whose start depends
//!   on the inputs answers the total derivative, through its start (ForestryChassis: its
//!   equilibrium, by the implicit function theorem; docs/chassis-model.md, "Partial
//!   derivatives"). Derivatives with respect to parameters and start values (also initial
//!   knowns) are not provided: such a known is refused with a message that says so.
//!
//! Any other variable, a non-Real one, an unknown value reference, a NULL array or a seed that is
//! not finite is refused with fmi2Error and a message naming it. The model then answers for the
//! checked lists ([`Seed`], [`Unknown`]); its answer is exact (dual numbers or hand-derived
//! Jacobians), never a finite difference; an answer that is not finite (NaN, ±∞) is refused with
//! fmi2Error naming the unknown, whichever model gave it.
//!
//! [`OdeModel::directional_derivative`]: super::ode::OdeModel::directional_derivative

use modeldescription::{Causality, Initial, ScalarType, Variability};

use super::ffi::fmi2Status;
use super::instance::Instance;
use super::model::{FmuModel, ModelError};
use super::ode::derivative_name;
use super::state::{Call, Interface, State};
use super::variables::Variable;

/// The direction in the knowns: the seed value of each known, by its declared name.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Seed {
    entries: Vec<(&'static str, f64)>,
    /// Whether the call comes in Initialization Mode (the model is the provisional start).
    initializing: bool,
}

impl Seed {
    /// A seed from `(known name, seed value)` pairs (a name given twice counts twice: the
    /// directional derivative is linear in the seed).
    pub fn new(entries: Vec<(&'static str, f64)>) -> Self {
        Self {
            entries,
            initializing: false,
        }
    }

    /// The same seed, asked for in Initialization Mode (`initializing`) or not.
    pub fn in_initialization_mode(self, initializing: bool) -> Self {
        Self {
            initializing,
            ..self
        }
    }

    /// Whether the call comes in Initialization Mode: the unknowns are then those of the
    /// provisionally initialized model, whose start may itself depend on the inputs.
    pub fn initializing(&self) -> bool {
        self.initializing
    }

    /// The seed of the known `name` (0 where it is not listed).
    pub fn of(&self, name: &str) -> f64 {
        self.entries
            .iter()
            .filter(|(known, _)| *known == name)
            .map(|(_, value)| value)
            .sum()
    }
}

/// One unknown whose directional derivative is asked for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unknown {
    /// The derivative of the continuous state of this index (in `OdeModel::STATES`).
    Derivative(usize),
    /// The continuous state of this index itself (Initialization Mode only: an initial unknown
    /// there, a known elsewhere).
    State(usize),
    /// The output of this name.
    Output(&'static str),
}

/// Why a variable is not an unknown or a known here: the rule of the standard, for messages.
fn rule(interface: Interface, state: State) -> &'static str {
    match (interface, state) {
        (_, State::InitializationMode) => {
            "in Initialization Mode the unknowns are the outputs, states and state derivatives \
             among the InitialUnknowns and the knowns are the inputs (derivatives with respect \
             to parameters are not provided) (FMI 2.0 sections 2.1.9, 2.2.8)"
        }
        (Interface::ModelExchange, _) => {
            "in Model Exchange the unknowns are the state derivatives and the outputs and the \
             knowns are the continuous states and the inputs (FMI 2.0 sections 2.1.9, 3.2.2)"
        }
        (Interface::CoSimulation, _) => {
            "in Co-Simulation the unknowns are the outputs and the knowns are the inputs (FMI \
             2.0 sections 2.1.9, 4.2.1)"
        }
    }
}

/// `variable` is the table's (which lives as long as the library), so its name is `'static`.
fn describe<M>(variable: &Variable<M>) -> String {
    format!(
        "`{}` (value reference {})",
        variable.decl.name, variable.decl.value_reference
    )
}

/// A model's answer is only one if every value is finite: a NaN or an infinity (an evaluation
/// that broke down) is refused, naming the first such unknown, for every model alike.
fn finite_answer<M: FmuModel>(unknown_refs: &[u32], dv_unknown: &[f64]) -> Result<(), ModelError> {
    let Some((vr, value)) = unknown_refs
        .iter()
        .zip(dv_unknown)
        .find(|(_, value)| !value.is_finite())
    else {
        return Ok(());
    };
    let unknown = M::variables()
        .get(*vr)
        .map_or_else(|| format!("value reference {vr}"), describe);
    Err(ModelError::Invalid(format!(
        "the partial derivative of {unknown} is {value} there: no finite answer"
    )))
}

impl<M: FmuModel> Instance<M> {
    /// fmi2GetDirectionalDerivative, its arrays read (equal lengths by construction: the C
    /// counts); see the module documentation for what is checked.
    pub fn get_directional_derivative(
        &mut self,
        unknown_refs: &[u32],
        known_refs: &[u32],
        dv_known: &[f64],
        dv_unknown: &mut [f64],
    ) -> fmi2Status {
        let call = Call::GetDirectionalDerivative;
        let ode = M::model_exchange();
        let states = ode.as_ref().map(|ode| ode.states).unwrap_or(&[]);
        let Some(partials) = ode.as_ref().and_then(|ode| ode.directional_derivative) else {
            let message = format!(
                "not provided by this FMU (providesDirectionalDerivative=\"false\"): {} has no \
                 exact partial derivatives",
                M::info().model_identifier
            );
            return self.fail(call, &message);
        };
        let interface = self.simulation.interface;
        let state = self.simulation.state;
        let initializing = state == State::InitializationMode;
        let mut unknowns = Vec::with_capacity(unknown_refs.len());
        for vr in unknown_refs {
            let Some(variable) = M::variables().get(*vr) else {
                return self.fail(
                    call,
                    &format!("unknown value reference {vr} in vUnknown_ref"),
                );
            };
            let name = variable.decl.name.as_str();
            let derivative = states
                .iter()
                .position(|s| derivative_name(s.name) == name)
                .filter(|_| interface == Interface::ModelExchange);
            // A state is an initial unknown where its start is computed (initial="approx" or
            // "calculated", section 2.2.8); one with initial="exact" is an initial known.
            let state_index = states
                .iter()
                .position(|s| s.name == name)
                .filter(|_| interface == Interface::ModelExchange && initializing)
                .filter(|_| variable.decl.initial != Some(Initial::Exact));
            let unknown = match (derivative, variable.decl.causality, state_index) {
                (Some(index), _, _) => Unknown::Derivative(index),
                (None, Causality::Output, _) => Unknown::Output(name),
                (None, _, Some(index)) => Unknown::State(index),
                _ => {
                    let message = format!(
                        "{} is not an unknown: {}",
                        describe(variable),
                        rule(interface, state)
                    );
                    return self.fail(call, &message);
                }
            };
            if !matches!(variable.decl.ty, ScalarType::Real(_)) {
                let message = format!("{} is not a Real variable", describe(variable));
                return self.fail(call, &message);
            }
            unknowns.push(unknown);
        }
        let mut seeds = Vec::with_capacity(known_refs.len());
        for (vr, value) in known_refs.iter().zip(dv_known) {
            let Some(variable) = M::variables().get(*vr) else {
                return self.fail(call, &format!("unknown value reference {vr} in vKnown_ref"));
            };
            let decl = &variable.decl;
            let is_state = interface == Interface::ModelExchange
                && !initializing
                && states.iter().any(|s| s.name == decl.name);
            let is_input = decl.causality == Causality::Input
                && decl.variability == Variability::Continuous
                && matches!(decl.ty, ScalarType::Real(_));
            if !(is_state || is_input) {
                let message = format!(
                    "{} is not a known: {}",
                    describe(variable),
                    rule(interface, state)
                );
                return self.fail(call, &message);
            }
            if !value.is_finite() {
                let message = format!(
                    "dvKnown for {} is {value}: the seed must be finite",
                    describe(variable)
                );
                return self.fail(call, &message);
            }
            seeds.push((decl.name.as_str(), *value));
        }
        self.refresh_outputs();
        let answer = partials(
            self.readable_model(),
            &Seed::new(seeds).in_initialization_mode(initializing),
            &unknowns,
            dv_unknown,
        )
        .and_then(|()| finite_answer::<M>(unknown_refs, dv_unknown));
        self.model_answer(call, answer)
    }
}
