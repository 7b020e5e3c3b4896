//! The state machines of FMI 2.0.4 as data: Co-Simulation (section 4.2.4) and Model Exchange
//! (section 3.2.3).
//!
//! Every exported function first asks [`is_legal`] whether it may be called in the instance's
//! current state; the answer comes from [`LEGALITY`] (Co-Simulation instances) or
//! [`ME_LEGALITY`] (Model Exchange instances), transcriptions of the standard's tables. A
//! function of the other interface is in neither row set of an instance's table and so is never
//! legal there. Per-variable conditions of the tables' footnotes (which variables may be set in
//! which state) are in [`may_set`].

use modeldescription::{Causality, Initial, Variability, VariableDecl};
use serde::{Deserialize, Serialize};

/// Which interface an instance was instantiated for (`fmuType` of fmi2Instantiate).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Interface {
    ModelExchange,
    CoSimulation,
}

impl Interface {
    pub fn name(self) -> &'static str {
        match self {
            Interface::ModelExchange => "Model Exchange",
            Interface::CoSimulation => "Co-Simulation",
        }
    }
}

/// The states of an instance (the standard's "start/end" state has no instance and is not here).
/// Co-Simulation instances use the `Step*` states, Model Exchange instances `EventMode` and
/// `ContinuousTimeMode`; the others are common.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum State {
    Instantiated,
    InitializationMode,
    /// Model Exchange: discrete equations active, time frozen (after initialization and
    /// fmi2EnterEventMode).
    EventMode,
    /// Model Exchange: the importer integrates the continuous states.
    ContinuousTimeMode,
    StepComplete,
    /// Only reachable by asynchronous steps, which this shell does not offer.
    StepInProgress,
    StepFailed,
    /// Only reachable by fmi2CancelStep of an asynchronous step.
    StepCanceled,
    Terminated,
    Error,
    /// A panic was caught inside this instance: its memory can only be freed.
    Fatal,
}

impl State {
    /// The states of a Co-Simulation instance, in the order of [`LEGALITY`]'s columns.
    pub const ALL: [State; 9] = [
        State::Instantiated,
        State::InitializationMode,
        State::StepComplete,
        State::StepInProgress,
        State::StepFailed,
        State::StepCanceled,
        State::Terminated,
        State::Error,
        State::Fatal,
    ];

    /// The states of a Model Exchange instance, in the order of [`ME_LEGALITY`]'s columns.
    pub const MODEL_EXCHANGE: [State; 7] = [
        State::Instantiated,
        State::InitializationMode,
        State::EventMode,
        State::ContinuousTimeMode,
        State::Terminated,
        State::Error,
        State::Fatal,
    ];

    /// This state's bit in a [`SettableStates`] (the enum is fieldless, 11 variants).
    fn bit(self) -> u16 {
        1 << (self as u16)
    }

    pub fn name(self) -> &'static str {
        match self {
            State::Instantiated => "Instantiated",
            State::InitializationMode => "InitializationMode",
            State::EventMode => "EventMode",
            State::ContinuousTimeMode => "ContinuousTimeMode",
            State::StepComplete => "StepComplete",
            State::StepInProgress => "StepInProgress",
            State::StepFailed => "StepFailed",
            State::StepCanceled => "StepCanceled",
            State::Terminated => "Terminated",
            State::Error => "Error",
            State::Fatal => "Fatal",
        }
    }

    /// The state's column in `interface`'s table (`None`: not a state of that interface).
    fn column(self, interface: Interface) -> Option<usize> {
        // A match rather than a search of `ALL` / `MODEL_EXCHANGE`: every call asks (the unit
        // tests check the two agree).
        match (interface, self) {
            (_, State::Instantiated) => Some(0),
            (_, State::InitializationMode) => Some(1),
            (Interface::CoSimulation, State::StepComplete) => Some(2),
            (Interface::CoSimulation, State::StepInProgress) => Some(3),
            (Interface::CoSimulation, State::StepFailed) => Some(4),
            (Interface::CoSimulation, State::StepCanceled) => Some(5),
            (Interface::CoSimulation, State::Terminated) => Some(6),
            (Interface::CoSimulation, State::Error) => Some(7),
            (Interface::CoSimulation, State::Fatal) => Some(8),
            (Interface::ModelExchange, State::EventMode) => Some(2),
            (Interface::ModelExchange, State::ContinuousTimeMode) => Some(3),
            (Interface::ModelExchange, State::Terminated) => Some(4),
            (Interface::ModelExchange, State::Error) => Some(5),
            (Interface::ModelExchange, State::Fatal) => Some(6),
            _ => None,
        }
    }
}

/// Every function of the API that takes an instance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Call {
    SetDebugLogging,
    FreeInstance,
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    GetReal,
    GetInteger,
    GetBoolean,
    GetString,
    SetReal,
    SetInteger,
    SetBoolean,
    SetString,
    GetFmuState,
    SetFmuState,
    FreeFmuState,
    SerializedFmuStateSize,
    SerializeFmuState,
    DeSerializeFmuState,
    GetDirectionalDerivative,
    SetRealInputDerivatives,
    GetRealOutputDerivatives,
    DoStep,
    CancelStep,
    GetStatus,
    GetRealStatus,
    GetIntegerStatus,
    GetBooleanStatus,
    GetStringStatus,
    // Model Exchange (FMI 2.0.4 section 3.2.1)
    EnterEventMode,
    NewDiscreteStates,
    EnterContinuousTimeMode,
    CompletedIntegratorStep,
    SetTime,
    SetContinuousStates,
    GetDerivatives,
    GetEventIndicators,
    GetContinuousStates,
    GetNominalsOfContinuousStates,
}

impl Call {
    /// The number of calls (their discriminants are 0, 1, …, `COUNT` − 1: the enum is fieldless
    /// and declares no values; the last variant is the last one declared).
    pub const COUNT: usize = Call::GetNominalsOfContinuousStates as usize + 1;

    /// The C name of the function.
    pub fn name(self) -> &'static str {
        match self {
            Call::SetDebugLogging => "fmi2SetDebugLogging",
            Call::FreeInstance => "fmi2FreeInstance",
            Call::SetupExperiment => "fmi2SetupExperiment",
            Call::EnterInitializationMode => "fmi2EnterInitializationMode",
            Call::ExitInitializationMode => "fmi2ExitInitializationMode",
            Call::Terminate => "fmi2Terminate",
            Call::Reset => "fmi2Reset",
            Call::GetReal => "fmi2GetReal",
            Call::GetInteger => "fmi2GetInteger",
            Call::GetBoolean => "fmi2GetBoolean",
            Call::GetString => "fmi2GetString",
            Call::SetReal => "fmi2SetReal",
            Call::SetInteger => "fmi2SetInteger",
            Call::SetBoolean => "fmi2SetBoolean",
            Call::SetString => "fmi2SetString",
            Call::GetFmuState => "fmi2GetFMUstate",
            Call::SetFmuState => "fmi2SetFMUstate",
            Call::FreeFmuState => "fmi2FreeFMUstate",
            Call::SerializedFmuStateSize => "fmi2SerializedFMUstateSize",
            Call::SerializeFmuState => "fmi2SerializeFMUstate",
            Call::DeSerializeFmuState => "fmi2DeSerializeFMUstate",
            Call::GetDirectionalDerivative => "fmi2GetDirectionalDerivative",
            Call::SetRealInputDerivatives => "fmi2SetRealInputDerivatives",
            Call::GetRealOutputDerivatives => "fmi2GetRealOutputDerivatives",
            Call::DoStep => "fmi2DoStep",
            Call::CancelStep => "fmi2CancelStep",
            Call::GetStatus => "fmi2GetStatus",
            Call::GetRealStatus => "fmi2GetRealStatus",
            Call::GetIntegerStatus => "fmi2GetIntegerStatus",
            Call::GetBooleanStatus => "fmi2GetBooleanStatus",
            Call::GetStringStatus => "fmi2GetStringStatus",
            Call::EnterEventMode => "fmi2EnterEventMode",
            Call::NewDiscreteStates => "fmi2NewDiscreteStates",
            Call::EnterContinuousTimeMode => "fmi2EnterContinuousTimeMode",
            Call::CompletedIntegratorStep => "fmi2CompletedIntegratorStep",
            Call::SetTime => "fmi2SetTime",
            Call::SetContinuousStates => "fmi2SetContinuousStates",
            Call::GetDerivatives => "fmi2GetDerivatives",
            Call::GetEventIndicators => "fmi2GetEventIndicators",
            Call::GetContinuousStates => "fmi2GetContinuousStates",
            Call::GetNominalsOfContinuousStates => "fmi2GetNominalsOfContinuousStates",
        }
    }

    /// The interface a function belongs to, `None` for the functions common to both.
    pub fn interface(self) -> Option<Interface> {
        if ME_LEGALITY.iter().all(|(c, _)| *c != self) {
            Some(Interface::CoSimulation)
        } else if LEGALITY.iter().all(|(c, _)| *c != self) {
            Some(Interface::ModelExchange)
        } else {
            None
        }
    }
}

const X: bool = true;
const O: bool = false;

/// The table of FMI 2.0.4 section 4.2.4: which function may be called in which state.
///
/// Columns: Instantiated, InitializationMode, StepComplete, StepInProgress, StepFailed,
/// StepCanceled, Terminated, Error, Fatal. Where the standard allows a call "for debugging only"
/// (footnotes 7 and 8) the call is allowed. Two readings of this project, stated in docs/fmi-shell.md:
/// in Error only fmi2FreeInstance, fmi2Reset, fmi2SetFMUstate, fmi2FreeFMUstate,
/// fmi2DeSerializeFMUstate (which do not touch the failed computation), the getters (debugging) and
/// the status getters are accepted; in Fatal only fmi2FreeInstance.
pub const LEGALITY: [(Call, [bool; 9]); 31] = [
    //                                 Inst InitM StepC InPrg Faild Cancl Termd Error Fatal
    (Call::SetDebugLogging, [X, X, X, X, X, X, X, X, O]),
    (Call::FreeInstance, [X, X, X, O, X, X, X, X, X]),
    (Call::SetupExperiment, [X, O, O, O, O, O, O, O, O]),
    (Call::EnterInitializationMode, [X, O, O, O, O, O, O, O, O]),
    (Call::ExitInitializationMode, [O, X, O, O, O, O, O, O, O]),
    (Call::Terminate, [O, O, X, O, X, X, O, O, O]),
    (Call::Reset, [X, X, X, O, X, X, X, X, O]),
    (Call::GetReal, [O, X, X, O, X, X, X, X, O]),
    (Call::GetInteger, [O, X, X, O, X, X, X, X, O]),
    (Call::GetBoolean, [O, X, X, O, X, X, X, X, O]),
    (Call::GetString, [O, X, X, O, X, X, X, X, O]),
    (Call::SetReal, [X, X, X, O, O, O, O, O, O]),
    (Call::SetInteger, [X, X, X, O, O, O, O, O, O]),
    (Call::SetBoolean, [X, X, X, O, O, O, O, O, O]),
    (Call::SetString, [X, X, X, O, O, O, O, O, O]),
    (Call::GetFmuState, [X, X, X, O, X, X, X, O, O]),
    (Call::SetFmuState, [X, X, X, O, X, X, X, X, O]),
    (Call::FreeFmuState, [X, X, X, O, X, X, X, X, O]),
    (Call::SerializedFmuStateSize, [X, X, X, O, X, X, X, O, O]),
    (Call::SerializeFmuState, [X, X, X, O, X, X, X, O, O]),
    (Call::DeSerializeFmuState, [X, X, X, O, X, X, X, X, O]),
    (Call::GetDirectionalDerivative, [O, X, X, O, X, X, X, O, O]),
    (Call::SetRealInputDerivatives, [X, X, X, O, O, O, O, O, O]),
    (Call::GetRealOutputDerivatives, [O, O, X, O, X, X, X, O, O]),
    (Call::DoStep, [O, O, X, O, O, O, O, O, O]),
    (Call::CancelStep, [O, O, O, X, O, O, O, O, O]),
    (Call::GetStatus, [O, O, X, X, X, X, X, X, O]),
    (Call::GetRealStatus, [O, O, X, X, X, X, X, X, O]),
    (Call::GetIntegerStatus, [O, O, X, X, X, X, X, X, O]),
    (Call::GetBooleanStatus, [O, O, X, X, X, X, X, X, O]),
    (Call::GetStringStatus, [O, O, X, X, X, X, X, X, O]),
];

/// The table of FMI 2.0.4 section 3.2.3 (Model Exchange): which function may be called in
/// which state. The functions of the Co-Simulation interface are not in it.
///
/// Columns: Instantiated, InitializationMode, EventMode, ContinuousTimeMode, Terminated, Error,
/// Fatal. The project's readings of the Error and Fatal columns are those of [`LEGALITY`]: in
/// Error the getters (debugging, footnote 7; the four state getters of Model Exchange are
/// getters too), fmi2SetDebugLogging, fmi2FreeInstance, fmi2Reset and the restoring FMU-state
/// functions are accepted; in Fatal only fmi2FreeInstance.
pub const ME_LEGALITY: [(Call, [bool; 7]); 32] = [
    //                                 Inst InitM Event Cont Termd Error Fatal
    (Call::SetDebugLogging, [X, X, X, X, X, X, O]),
    (Call::FreeInstance, [X, X, X, X, X, X, X]),
    (Call::SetupExperiment, [X, O, O, O, O, O, O]),
    (Call::EnterInitializationMode, [X, O, O, O, O, O, O]),
    (Call::ExitInitializationMode, [O, X, O, O, O, O, O]),
    (Call::Terminate, [O, O, X, X, O, O, O]),
    (Call::Reset, [X, X, X, X, X, X, O]),
    (Call::GetReal, [O, X, X, X, X, X, O]),
    (Call::GetInteger, [O, X, X, X, X, X, O]),
    (Call::GetBoolean, [O, X, X, X, X, X, O]),
    (Call::GetString, [O, X, X, X, X, X, O]),
    (Call::SetReal, [X, X, X, X, O, O, O]),
    (Call::SetInteger, [X, X, X, O, O, O, O]),
    (Call::SetBoolean, [X, X, X, O, O, O, O]),
    (Call::SetString, [X, X, X, O, O, O, O]),
    (Call::GetFmuState, [X, X, X, X, X, O, O]),
    (Call::SetFmuState, [X, X, X, X, X, X, O]),
    (Call::FreeFmuState, [X, X, X, X, X, X, O]),
    (Call::SerializedFmuStateSize, [X, X, X, X, X, O, O]),
    (Call::SerializeFmuState, [X, X, X, X, X, O, O]),
    (Call::DeSerializeFmuState, [X, X, X, X, X, X, O]),
    (Call::GetDirectionalDerivative, [O, X, X, X, X, O, O]),
    (Call::EnterEventMode, [O, O, X, X, O, O, O]),
    (Call::NewDiscreteStates, [O, O, X, O, O, O, O]),
    (Call::EnterContinuousTimeMode, [O, O, X, O, O, O, O]),
    (Call::CompletedIntegratorStep, [O, O, O, X, O, O, O]),
    (Call::SetTime, [O, O, X, X, O, O, O]),
    (Call::SetContinuousStates, [O, O, O, X, O, O, O]),
    (Call::GetDerivatives, [O, X, X, X, X, X, O]),
    (Call::GetEventIndicators, [O, X, X, X, X, X, O]),
    (Call::GetContinuousStates, [O, X, X, X, X, X, O]),
    (Call::GetNominalsOfContinuousStates, [X, O, X, X, X, X, O]),
];

/// One bit per column of a legality row (bit `c` set: legal in the state of column `c`).
type Columns = u16;

/// A table's rows as bit masks indexed by the call's discriminant (0 for a call without a row:
/// never legal), made at compile time from the transcription above, so that the check every
/// function makes first is one load and one bit test instead of a search of the rows.
/// Evaluated only for the two constants below, at compile time: an index out of range there is
/// a compile error, never a run-time panic (hence the indexing, which `slice::get` cannot
/// replace in a `const fn`).
#[allow(clippy::indexing_slicing)]
const fn row_masks<const ROWS: usize, const STATES: usize>(
    table: &[(Call, [bool; STATES]); ROWS],
) -> [Columns; Call::COUNT] {
    let mut masks = [0; Call::COUNT];
    let mut row = 0;
    while row < ROWS {
        let (call, columns) = table[row];
        let mut mask = 0;
        let mut column = 0;
        while column < STATES {
            if columns[column] {
                mask |= 1 << column;
            }
            column += 1;
        }
        masks[call as usize] = mask;
        row += 1;
    }
    masks
}

const CO_SIMULATION_MASKS: [Columns; Call::COUNT] = row_masks(&LEGALITY);
const MODEL_EXCHANGE_MASKS: [Columns; Call::COUNT] = row_masks(&ME_LEGALITY);

/// Whether `call` may be made in `state` of an instance of `interface`: the answer of
/// [`LEGALITY`] or [`ME_LEGALITY`], read from their bit masks.
#[inline]
pub fn is_legal_for(interface: Interface, call: Call, state: State) -> bool {
    let Some(column) = state.column(interface) else {
        return false;
    };
    let masks = match interface {
        Interface::CoSimulation => &CO_SIMULATION_MASKS,
        Interface::ModelExchange => &MODEL_EXCHANGE_MASKS,
    };
    masks
        .get(call as usize)
        .is_some_and(|mask| mask & (1 << column) != 0)
}

/// Whether `call` may be made in `state` of a Co-Simulation instance (its row of [`LEGALITY`]).
pub fn is_legal(call: Call, state: State) -> bool {
    is_legal_for(Interface::CoSimulation, call, state)
}

/// Whether the variable `decl` may be set in `state` (footnotes 1, 3 and 6 of the table):
/// * Instantiated: variables with variability ≠ constant and initial exact or approx, and inputs;
/// * InitializationMode: variables with variability ≠ constant and initial exact, and inputs;
/// * StepComplete and EventMode: inputs and tunable parameters;
/// * ContinuousTimeMode: continuous-time inputs (Model Exchange table, footnote 4).
pub fn may_set(decl: &VariableDecl, state: State) -> bool {
    let is_input = decl.causality == Causality::Input;
    let not_constant = decl.variability != Variability::Constant;
    match state {
        State::Instantiated => {
            is_input
                || (not_constant && matches!(decl.initial, Some(Initial::Exact | Initial::Approx)))
        }
        State::InitializationMode => {
            is_input || (not_constant && decl.initial == Some(Initial::Exact))
        }
        State::ContinuousTimeMode => is_input && decl.variability == Variability::Continuous,
        State::StepComplete | State::EventMode => {
            is_input
                || (decl.causality == Causality::Parameter
                    && decl.variability == Variability::Tunable)
        }
        _ => false,
    }
}

/// The states in which one variable may be set, [`may_set`] worked out once per variable when
/// its model's table is built (one bit per state), so that a setter checks each value with one
/// bit test instead of the footnotes' comparisons.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SettableStates(u16);

impl SettableStates {
    /// Where `decl` may be set.
    pub fn of(decl: &VariableDecl) -> Self {
        // Both interfaces' states (the common ones twice: the same bit).
        Self(
            State::ALL
                .iter()
                .chain(State::MODEL_EXCHANGE.iter())
                .filter(|state| may_set(decl, **state))
                .fold(0, |bits, state| bits | state.bit()),
        )
    }

    /// No state (a variable without a setter).
    pub const NONE: Self = Self(0);

    /// Whether the variable may be set in `state`.
    #[inline]
    pub fn contains(self, state: State) -> bool {
        self.0 & state.bit() != 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmi2::FmuModel;

    #[test]
    fn settable_states_are_may_set_for_every_kind_of_variable() {
        use Causality as C;
        use Variability as V;
        let causalities = [
            C::Parameter,
            C::CalculatedParameter,
            C::Input,
            C::Output,
            C::Local,
            C::Independent,
        ];
        let variabilities = [
            V::Constant,
            V::Fixed,
            V::Tunable,
            V::Discrete,
            V::Continuous,
        ];
        let initials = [
            None,
            Some(Initial::Exact),
            Some(Initial::Approx),
            Some(Initial::Calculated),
        ];
        // Any declaration: only the three fields `may_set` reads are varied.
        let template = crate::fmus::luffing_wheel_leg::LuffingWheelLeg::variables()
            .iter()
            .map(|variable| variable.decl.clone())
            .next()
            .unwrap_or_else(|| panic!("the leg declares variables"));
        for causality in causalities {
            for variability in variabilities {
                for initial in initials {
                    let decl = VariableDecl {
                        causality,
                        variability,
                        initial,
                        ..template.clone()
                    };
                    let settable = SettableStates::of(&decl);
                    for state in State::ALL.iter().chain(State::MODEL_EXCHANGE.iter()) {
                        let state = *state;
                        assert_eq!(
                            settable.contains(state),
                            may_set(&decl, state),
                            "{causality:?} {variability:?} {initial:?} in {state:?}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn every_call_has_exactly_one_row() {
        for (call, _) in LEGALITY.iter() {
            assert_eq!(
                LEGALITY.iter().filter(|(c, _)| c == call).count(),
                1,
                "{call:?}"
            );
        }
    }

    #[test]
    fn fatal_accepts_only_free_instance() {
        for (call, _) in LEGALITY.iter() {
            assert_eq!(
                is_legal(*call, State::Fatal),
                *call == Call::FreeInstance,
                "{call:?}"
            );
        }
    }

    #[test]
    fn the_columns_are_the_positions_in_the_state_lists() {
        for (interface, states) in [
            (Interface::CoSimulation, &State::ALL[..]),
            (Interface::ModelExchange, &State::MODEL_EXCHANGE[..]),
        ] {
            for state in State::ALL.iter().chain(State::MODEL_EXCHANGE.iter()) {
                let position = states.iter().position(|s| s == state);
                assert_eq!(state.column(interface), position, "{interface:?} {state:?}");
            }
        }
    }

    #[test]
    fn every_model_exchange_call_has_exactly_one_row() {
        for (call, _) in ME_LEGALITY.iter() {
            assert_eq!(
                ME_LEGALITY.iter().filter(|(c, _)| c == call).count(),
                1,
                "{call:?}"
            );
        }
    }

    #[test]
    fn the_interfaces_share_the_common_functions_only() {
        // 22 functions that take an instance are common (FMI 2.0.4 section 2.1), 9 are of
        // Co-Simulation only (section 4.2), 10 of Model Exchange only (section 3.2).
        let common = LEGALITY
            .iter()
            .filter(|(c, _)| c.interface().is_none())
            .count();
        assert_eq!(common, 22);
        assert_eq!(
            ME_LEGALITY
                .iter()
                .filter(|(c, _)| c.interface() == Some(Interface::ModelExchange))
                .count(),
            10
        );
        for state in State::ALL {
            assert!(!is_legal(Call::GetDerivatives, state), "{state:?}");
        }
        for state in State::MODEL_EXCHANGE {
            assert!(!is_legal_for(Interface::ModelExchange, Call::DoStep, state));
        }
    }

    #[test]
    fn model_exchange_fatal_accepts_only_free_instance() {
        for (call, _) in ME_LEGALITY.iter() {
            assert_eq!(
                is_legal_for(Interface::ModelExchange, *call, State::Fatal),
                *call == Call::FreeInstance,
                "{call:?}"
            );
        }
    }

    /// The row of `call` in `table` by a search of the transcription: what the masks must say.
    fn searched<const STATES: usize>(
        table: &[(Call, [bool; STATES])],
        call: Call,
        column: Option<usize>,
    ) -> bool {
        let row = table.iter().find(|(c, _)| *c == call).map(|(_, row)| row);
        match (row, column) {
            (Some(row), Some(column)) => row.get(column).copied().unwrap_or(false),
            _ => false,
        }
    }

    #[test]
    fn the_masks_answer_what_the_tables_say() {
        let every_call: Vec<Call> = LEGALITY
            .iter()
            .map(|(c, _)| *c)
            .chain(ME_LEGALITY.iter().map(|(c, _)| *c))
            .collect();
        for call in &every_call {
            assert!(
                (*call as usize) < Call::COUNT,
                "{call:?} beyond Call::COUNT"
            );
        }
        for call in every_call {
            for state in State::ALL.iter().chain(State::MODEL_EXCHANGE.iter()) {
                let co_simulation = state.column(Interface::CoSimulation);
                let model_exchange = state.column(Interface::ModelExchange);
                assert_eq!(
                    is_legal_for(Interface::CoSimulation, call, *state),
                    searched(&LEGALITY, call, co_simulation),
                    "{call:?} in {state:?} (Co-Simulation)"
                );
                assert_eq!(
                    is_legal_for(Interface::ModelExchange, call, *state),
                    searched(&ME_LEGALITY, call, model_exchange),
                    "{call:?} in {state:?} (Model Exchange)"
                );
            }
        }
    }

    #[test]
    fn do_step_only_after_initialization() {
        for state in State::ALL {
            assert_eq!(is_legal(Call::DoStep, state), state == State::StepComplete);
        }
    }
}
