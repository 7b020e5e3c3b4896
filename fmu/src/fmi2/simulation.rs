//! The part of an instance that is an FMU state: what `fmi2GetFMUstate` copies and
//! `fmi2SerializeFMUstate` writes. Everything that influences the future of a run is here.

use serde::{Deserialize, Serialize};

use super::state::{Interface, State};

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Simulation<M> {
    /// The interface the instance was instantiated for; it selects the state machine.
    pub interface: Interface,
    /// The state-machine state.
    pub state: State,
    /// The instance's current communication point (s); in Model Exchange the time of the last
    /// fmi2SetTime (or the start time).
    pub time: f64,
    /// From fmi2SetupExperiment; a step must not end past it.
    pub stop_time: Option<f64>,
    /// The end of the last completed sub-step (fmi2LastSuccessfulTime).
    pub last_successful_time: f64,
    /// The model cannot go on (fmi2Terminated status after a discarded step).
    pub wants_termination: bool,
    /// A setter ran since the outputs were last computed.
    pub outputs_stale: bool,
    pub model: M,
}

impl<M> Simulation<M> {
    /// A fresh simulation: Instantiated at t = 0 with the model holding its start values.
    pub fn new(interface: Interface, model: M) -> Self {
        Self {
            interface,
            state: State::Instantiated,
            time: 0.0,
            stop_time: None,
            last_successful_time: 0.0,
            wants_termination: false,
            outputs_stale: true,
            model,
        }
    }
}
