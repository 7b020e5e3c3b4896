//! The optional ODE form of a model, for FMI 2.0 Model Exchange (section 3).
//!
//! A model that offers Model Exchange implements [`OdeModel`] beside [`FmuModel`] and returns
//! [`ModelExchange::of`] from [`FmuModel::model_exchange`]. It states once
//! * its continuous states ([`OdeModel::STATES`]: which declared variable each state is, its
//!   nominal value, its derivative's unit and dependencies), from which the shell derives the
//!   `der(…)` variables, `<Derivatives>` and `<ModelExchange>` ([`declare_derivatives`]);
//! * the state vector and its derivative ([`OdeModel::continuous_states`],
//!   [`OdeModel::derivatives`]): a pure function of the states, inputs, parameters and the
//!   discrete state, so that the importer's integrator may call it at any trial state;
//! * its event indicators (state events where one changes sign, FMI 2.0 section 3.1) and its
//!   event update, where every switch of the model happens: a stop engaging or releasing, a state
//!   put back onto its constraint (`valuesOfContinuousStatesChanged`), the next time event.
//!
//! A model that also knows its exact partial derivatives says so with
//! [`OdeModel::PROVIDES_DIRECTIONAL_DERIVATIVE`] and answers [`OdeModel::directional_derivative`]
//! (fmi2GetDirectionalDerivative in both interfaces, `providesDirectionalDerivative="true"`;
//! see `partials` and docs/fmi-shell.md "Partial derivatives").
//!
//! The shell owns the state machine, the argument checks and the calling sequence. Adding a
//! degree of freedom is a local change: one more [`ContinuousState`] entry and the model's own
//! state and derivative code. The states are in the order of [`OdeModel::STATES`], which is
//! also the order of the `der(…)` variables and so of the state vector (FMI 2.0 section 2.2.8).

use super::model::{Diagnostics, FmuModel, ModelError};
use super::partials::{Seed, Unknown};
use super::variables::{depends_on, real_unset, RealAttributesExt, VariableTable};

/// One continuous state, declared once.
#[derive(Debug, Clone, Copy)]
pub struct ContinuousState {
    /// The declared variable that holds the state (an output or a local of the table).
    pub name: &'static str,
    /// What the state's derivative is, for the `der(…)` variable's description.
    pub derivative_description: &'static str,
    /// The unit of the derivative (the state's unit per second).
    pub derivative_unit: &'static str,
    /// The typical magnitude of the state (fmi2GetNominalsOfContinuousStates and the `nominal`
    /// attribute): the importer's error control scales by it.
    pub nominal: f64,
    /// The states and inputs the derivative depends on (`<Derivatives>`), by name.
    pub dependencies: &'static [&'static str],
}

/// What an event update decided (the fields of `fmi2EventInfo` the model can set).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EventUpdate {
    /// The update changed a continuous state (a stop clamped a length, an impact changed a
    /// rate): the importer must read the states again.
    pub values_of_continuous_states_changed: bool,
    /// Another round of the event iteration is needed at the same time instant.
    pub new_discrete_states_needed: bool,
    /// The next time event, if the model has one.
    pub next_event_time: Option<f64>,
}

/// The ODE form of a model.
pub trait OdeModel: FmuModel {
    /// The continuous states, in the order of the state vector.
    const STATES: &'static [ContinuousState];
    /// The number of event indicators.
    const EVENT_INDICATORS: usize;

    /// Whether the model's present parameters have an ODE form; checked when a Model Exchange
    /// instance leaves Initialization Mode (`Err` with the reason: answered fmi2Error).
    fn model_exchange_available(&self) -> Result<(), String> {
        Ok(())
    }

    /// The state vector (`x.len() == STATES.len()`, checked by the shell).
    fn continuous_states(&self, x: &mut [f64]);

    /// Take the importer's state vector (finite, of the right length; checked by the shell).
    fn set_continuous_states(&mut self, x: &[f64]);

    /// The time of the importer's integrator (fmi2SetTime); an autonomous model ignores it.
    fn set_time(&mut self, _time: f64) {}

    /// The state derivatives at the present states, inputs and discrete state. Pure: no switch
    /// happens here (switches happen in [`Self::event_update`]).
    fn derivatives(&self, dx: &mut [f64]) -> Result<(), ModelError>;

    /// The event indicators (`z.len() == EVENT_INDICATORS`): a state event happens where one
    /// changes between z > 0 and z ≤ 0.
    fn event_indicators(&self, z: &mut [f64]) -> Result<(), ModelError>;

    /// Event Mode (fmi2NewDiscreteStates, and at the end of initialization): apply every switch
    /// the present states and inputs call for, at `time`.
    fn event_update(
        &mut self,
        time: f64,
        diagnostics: &mut dyn Diagnostics,
    ) -> Result<EventUpdate, ModelError>;

    /// Whether [`Self::completed_integrator_step`] does anything (the model description's
    /// `completedIntegratorStepNotNeeded` is its negation).
    const COMPLETED_STEP_NEEDED: bool = false;

    /// fmi2CompletedIntegratorStep: the importer accepted an integrator step ending at the
    /// present states and `time`. For what samples the solution without acting on it (a
    /// measurement); never a switch of the dynamics (those are events).
    fn completed_integrator_step(&mut self, _time: f64) {}

    /// Whether [`Self::directional_derivative`] is implemented, exactly (never by finite
    /// differences): `providesDirectionalDerivative` in `<ModelExchange>` and `<CoSimulation>`.
    const PROVIDES_DIRECTIONAL_DERIVATIVE: bool = false;

    /// fmi2GetDirectionalDerivative (FMI 2.0 section 2.1.9): for the direction `seed` in the
    /// knowns (continuous states and inputs), write into `out[i]` the directional derivative
    /// of `unknowns[i]` (a state derivative or an output) at the present states, inputs and
    /// discrete state. The shell has checked every argument (which variables are unknowns and
    /// knowns in the instance's interface and state, lengths, finite seeds). Like
    /// [`Self::derivatives`], pure. The default (for a model with
    /// `PROVIDES_DIRECTIONAL_DERIVATIVE = false`) is never called.
    fn directional_derivative(
        &self,
        _seed: &Seed,
        _unknowns: &[Unknown],
        _out: &mut [f64],
    ) -> Result<(), ModelError> {
        Err(ModelError::Invalid(
            "this model provides no directional derivatives".to_owned(),
        ))
    }
}

type ModelCheck<M> = fn(&M) -> Result<(), String>;
type ModelRead<M> = fn(&M, &mut [f64]) -> Result<(), ModelError>;
type ModelUpdate<M> = fn(&mut M, f64, &mut dyn Diagnostics) -> Result<EventUpdate, ModelError>;
pub type ModelPartials<M> = fn(&M, &Seed, &[Unknown], &mut [f64]) -> Result<(), ModelError>;

/// How the shell reaches a model's ODE form: the [`OdeModel`] functions of `M`, gathered by
/// [`ModelExchange::of`] (the shell is generic over [`FmuModel`] only, and Rust has no
/// specialization to ask whether `M` also implements [`OdeModel`]).
pub struct ModelExchange<M> {
    pub states: &'static [ContinuousState],
    pub event_indicators: usize,
    pub available: ModelCheck<M>,
    pub get_states: fn(&M, &mut [f64]),
    pub set_states: fn(&mut M, &[f64]),
    pub set_time: fn(&mut M, f64),
    pub derivatives: ModelRead<M>,
    pub indicators: ModelRead<M>,
    pub event_update: ModelUpdate<M>,
    pub completed_step_needed: bool,
    pub completed_step: fn(&mut M, f64),
    /// [`OdeModel::directional_derivative`], `None` where the model does not provide it.
    pub directional_derivative: Option<ModelPartials<M>>,
}

impl<M: OdeModel> ModelExchange<M> {
    pub fn of() -> Self {
        Self {
            states: M::STATES,
            event_indicators: M::EVENT_INDICATORS,
            available: M::model_exchange_available,
            get_states: M::continuous_states,
            set_states: M::set_continuous_states,
            set_time: M::set_time,
            derivatives: M::derivatives,
            indicators: M::event_indicators,
            event_update: M::event_update,
            completed_step_needed: M::COMPLETED_STEP_NEEDED,
            completed_step: M::completed_integrator_step,
            directional_derivative: M::PROVIDES_DIRECTIONAL_DERIVATIVE
                .then_some(M::directional_derivative as ModelPartials<M>),
        }
    }
}

/// The name of the derivative variable of `state` (structured naming, FMI 2.0 section 2.2.9).
pub fn derivative_name(state: &str) -> String {
    format!("der({state})")
}

/// Declare the `der(…)` variable of every state of `M` (continuous calculated locals), each
/// reading its component of [`OdeModel::derivatives`] (NaN where the model cannot evaluate it),
/// and write each state's nominal into its declaration. Called at the end of `M`'s table, after
/// the states themselves; the derivatives' initial values depend on every initial known.
pub fn declare_derivatives<M: OdeModel>(table: &mut VariableTable<M>) {
    let count = M::STATES.len();
    for (index, state) in M::STATES.iter().enumerate() {
        table.set_nominal(state.name, state.nominal);
        table.real_derivative(
            &derivative_name(state.name),
            state.derivative_description,
            real_unset().unit_only(state.derivative_unit),
            state.name,
            depends_on(state.dependencies),
            move |model: &M| {
                // A getter of one derivative: the whole vector is computed (the model's ODE is
                // one function); importers read them through fmi2GetDerivatives.
                let mut dx = vec![f64::NAN; count];
                match model.derivatives(&mut dx) {
                    Ok(()) => dx.get(index).copied().unwrap_or(f64::NAN),
                    Err(_) => f64::NAN,
                }
            },
        );
    }
}
