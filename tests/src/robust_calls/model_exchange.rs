//! The Model Exchange calls of the random-sequence driver (issue 15): the ten functions of FMI
//! 2.0.4 section 3.2 with valid and invalid arguments, on instances of either `fmuType` (on a
//! Co-Simulation instance, and on a model without an ODE form, every one is refused), and the
//! ordinary progress of a Model Exchange instance: the event iteration, then explicit Euler steps
//! of the importer's kind (derivatives, fmi2SetTime, fmi2SetContinuousStates,
//! fmi2CompletedIntegratorStep, event indicators, fmi2EnterEventMode at a sign change).

use std::ptr::null_mut;

use fmu::fmi2::capi;
use fmu::fmi2::ffi::*;
use fmu::fmi2::state::{Call, Interface, State};
use fmu::fmi2::FmuModel;

use super::{Bytes, Driver, Shadow, EVENT_ROUNDS};

/// Where an instance goes at the end of initialization (FMI 2.0.4 sections 3.2.3 and 4.2.4).
pub(super) fn after_initialization(interface: Interface) -> State {
    match interface {
        Interface::CoSimulation => State::StepComplete,
        Interface::ModelExchange => State::EventMode,
    }
}

/// The four vector getters of Model Exchange.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Vector {
    Derivatives,
    EventIndicators,
    States,
    Nominals,
}

impl Vector {
    fn call(self) -> Call {
        match self {
            Vector::Derivatives => Call::GetDerivatives,
            Vector::EventIndicators => Call::GetEventIndicators,
            Vector::States => Call::GetContinuousStates,
            Vector::Nominals => Call::GetNominalsOfContinuousStates,
        }
    }
}

/// What a valid read of a vector returns, when it was accepted.
pub(super) struct Read {
    status: fmi2Status,
    values: Vec<f64>,
}

/// The number of continuous states of `M` (0 without an ODE form).
fn state_count<M: FmuModel>() -> usize {
    M::model_exchange().map_or(0, |ode| ode.states.len())
}

/// The number of event indicators of `M` (0 without an ODE form).
fn indicator_count<M: FmuModel>() -> usize {
    M::model_exchange().map_or(0, |ode| ode.event_indicators)
}

fn expected_length<M: FmuModel>(vector: Vector) -> usize {
    match vector {
        Vector::EventIndicators => indicator_count::<M>(),
        _ => state_count::<M>(),
    }
}

impl<M: FmuModel> Driver<M> {
    /// Mostly the model's own length, sometimes one more, one less or none.
    pub(super) fn length_choice(&self, vector: Vector, bytes: &mut Bytes) -> usize {
        let right = expected_length::<M>(vector);
        match bytes.below(8) {
            0 => right + 1,
            1 => right.saturating_sub(1),
            2 => 0,
            _ => right,
        }
    }

    /// One of the four getters with `length` values (NULL when `null_values`), checked; the
    /// values when it was accepted. Accepted values are finite, nominals positive.
    pub(super) fn read_vector(
        &mut self,
        index: usize,
        vector: Vector,
        length: usize,
        null_values: bool,
    ) -> Option<Read> {
        let noted = self.note(index);
        let c = self.component(index);
        let mut values = vec![0.0; length];
        let pointer = if null_values {
            null_mut()
        } else {
            values.as_mut_ptr()
        };
        // SAFETY: a live instance (or NULL), and NULL or an array of `length` values.
        let status = unsafe {
            match vector {
                Vector::Derivatives => capi::get_derivatives::<M>(c, pointer, length),
                Vector::EventIndicators => capi::get_event_indicators::<M>(c, pointer, length),
                Vector::States => capi::get_continuous_states::<M>(c, pointer, length),
                Vector::Nominals => {
                    capi::get_nominals_of_continuous_states::<M>(c, pointer, length)
                }
            }
        };
        let right = expected_length::<M>(vector);
        let must_fail = length != right || (null_values && length > 0);
        // Derivatives and indicators depend on the model's domain (an Error or a Discard is an
        // answer); the states and nominals are always there.
        let must_succeed = matches!(vector, Vector::States | Vector::Nominals);
        let call = vector.call();
        if !self.check(index, call, noted, status, must_fail, must_succeed) {
            return None;
        }
        if status == fmi2Status::Discard {
            return Some(Read { status, values });
        }
        for (i, value) in values.iter().enumerate() {
            assert!(value.is_finite(), "{}: value {i} = {value}", call.name());
            if vector == Vector::Nominals {
                assert!(*value > 0.0, "{}: nominal {i} = {value}", call.name());
            }
        }
        Some(Read { status, values })
    }

    /// fmi2NewDiscreteStates (with a NULL fmi2EventInfo when `null_info`); the event info when
    /// accepted, checked: its booleans are fmi2True or fmi2False, no termination is asked for,
    /// and a next event time is not before the present time.
    pub(super) fn new_discrete_states(
        &mut self,
        index: usize,
        null_info: bool,
    ) -> Option<fmi2EventInfo> {
        let noted = self.note(index);
        let mut info = fmi2EventInfo {
            new_discrete_states_needed: 7,
            terminate_simulation: 7,
            nominals_of_continuous_states_changed: 7,
            values_of_continuous_states_changed: 7,
            next_event_time_defined: 7,
            next_event_time: f64::NAN,
        };
        let pointer: *mut fmi2EventInfo = if null_info { null_mut() } else { &mut info };
        // SAFETY: a live instance; NULL or a writable fmi2EventInfo.
        let status = unsafe { capi::new_discrete_states::<M>(self.component(index), pointer) };
        if !self.check(
            index,
            Call::NewDiscreteStates,
            noted,
            status,
            null_info,
            false,
        ) {
            return None;
        }
        let booleans = [
            info.new_discrete_states_needed,
            info.terminate_simulation,
            info.nominals_of_continuous_states_changed,
            info.values_of_continuous_states_changed,
            info.next_event_time_defined,
        ];
        assert!(
            booleans.iter().all(|b| *b == FMI2_TRUE || *b == FMI2_FALSE),
            "fmi2NewDiscreteStates: event info {info:?}"
        );
        assert_eq!(info.terminate_simulation, FMI2_FALSE, "{info:?}");
        if info.next_event_time_defined == FMI2_TRUE {
            let time = noted.shadow.time;
            assert!(
                info.next_event_time.is_finite() && info.next_event_time >= time,
                "fmi2NewDiscreteStates at t = {time}: next event at {}",
                info.next_event_time
            );
        }
        Some(info)
    }

    /// fmi2CompletedIntegratorStep; `null_pointer` 0 makes enterEventMode NULL, 1 makes
    /// terminateSimulation NULL. When accepted: both answers are fmi2True or fmi2False, no
    /// termination is asked for; returns whether a step event asks for Event Mode.
    pub(super) fn completed_integrator_step(&mut self, index: usize, null_pointer: usize) -> bool {
        let noted = self.note(index);
        let mut enter = 7;
        let mut terminate = 7;
        let enter_pointer: *mut fmi2Boolean = if null_pointer == 0 {
            null_mut()
        } else {
            &mut enter
        };
        let terminate_pointer: *mut fmi2Boolean = if null_pointer == 1 {
            null_mut()
        } else {
            &mut terminate
        };
        // SAFETY: a live instance; NULL or writable out-pointers.
        let status = unsafe {
            capi::completed_integrator_step::<M>(
                self.component(index),
                FMI2_TRUE,
                enter_pointer,
                terminate_pointer,
            )
        };
        if !self.check(
            index,
            Call::CompletedIntegratorStep,
            noted,
            status,
            null_pointer < 2,
            true,
        ) {
            return false;
        }
        assert!(
            enter == FMI2_TRUE || enter == FMI2_FALSE,
            "fmi2CompletedIntegratorStep: enterEventMode = {enter}"
        );
        assert_eq!(
            terminate, FMI2_FALSE,
            "fmi2CompletedIntegratorStep: terminateSimulation"
        );
        enter == FMI2_TRUE
    }

    /// fmi2SetTime; a non-finite time is refused.
    pub(super) fn set_time(&mut self, index: usize, time: f64) -> bool {
        let noted = self.note(index);
        // SAFETY: a live instance.
        let status = unsafe { capi::set_time::<M>(self.component(index), time) };
        let invalid = !time.is_finite();
        let accepted = self.check(index, Call::SetTime, noted, status, invalid, !invalid);
        if accepted {
            self.set_shadow(
                index,
                Shadow {
                    time,
                    ..noted.shadow
                },
            );
        }
        accepted
    }

    /// fmi2SetContinuousStates with `x`; a wrong length, a NULL array (`null_values`) and a
    /// non-finite value are refused.
    fn put_states(&mut self, index: usize, x: &[f64], null_values: bool) -> bool {
        let noted = self.note(index);
        let pointer = if null_values {
            std::ptr::null()
        } else {
            x.as_ptr()
        };
        // SAFETY: a live instance; NULL or `x.len()` values.
        let status =
            unsafe { capi::set_continuous_states::<M>(self.component(index), pointer, x.len()) };
        let invalid = x.len() != state_count::<M>()
            || (null_values && !x.is_empty())
            || x.iter().any(|v| !v.is_finite());
        self.check(
            index,
            Call::SetContinuousStates,
            noted,
            status,
            invalid,
            !invalid,
        )
    }

    /// A random fmi2SetContinuousStates: mostly the present states moved by up to a few percent
    /// of their nominals (read first with fmi2GetContinuousStates where that is legal), else any
    /// values of the fuzzer's list.
    pub(super) fn set_continuous_states(&mut self, index: usize, bytes: &mut Bytes) {
        let length = self.length_choice(Vector::States, bytes);
        let null_values = bytes.u8() == 13;
        let near = bytes.below(4) != 0;
        let shadow = self.shadow(index);
        let readable = shadow.interface == Interface::ModelExchange
            && matches!(
                shadow.state,
                State::EventMode | State::ContinuousTimeMode | State::InitializationMode
            );
        let present = if near && readable {
            self.read_vector(index, Vector::States, state_count::<M>(), false)
                .map(|read| read.values)
        } else {
            None
        };
        let nominals: Vec<f64> = M::model_exchange()
            .map(|ode| ode.states.iter().map(|s| s.nominal).collect())
            .unwrap_or_default();
        let x: Vec<f64> = (0..length)
            .map(|i| match (&present, nominals.get(i)) {
                (Some(present), Some(nominal)) => {
                    let fraction = (f64::from(bytes.u8()) - 127.5) / 127.5 * 0.05;
                    present.get(i).copied().unwrap_or(0.0) + fraction * nominal
                }
                _ => bytes.real(),
            })
            .collect();
        self.put_states(index, &x, null_values);
    }

    /// The ordinary event iteration of an importer: fmi2NewDiscreteStates until no new discrete
    /// states are needed (within [`EVENT_ROUNDS`] calls), then fmi2EnterContinuousTimeMode.
    pub(super) fn event_iteration(&mut self, index: usize) {
        for _ in 0..EVENT_ROUNDS {
            let Some(info) = self.new_discrete_states(index, false) else {
                return;
            };
            if info.new_discrete_states_needed == FMI2_FALSE {
                self.enter_continuous_time_mode(index);
                return;
            }
        }
        panic!("the event iteration did not end within {EVENT_ROUNDS} fmi2NewDiscreteStates calls");
    }

    /// One explicit Euler step of `step` seconds as a Model Exchange importer makes it; a sign
    /// change of an event indicator enters Event Mode.
    pub(super) fn integrator_step(&mut self, index: usize, step: f64) {
        let before = self.shadow(index);
        let nx = state_count::<M>();
        let ni = indicator_count::<M>();
        let Some(start) = self.read_vector(index, Vector::EventIndicators, ni, false) else {
            return;
        };
        let Some(x) = self.read_vector(index, Vector::States, nx, false) else {
            return;
        };
        let Some(dx) = self.read_vector(index, Vector::Derivatives, nx, false) else {
            return;
        };
        if start.status == fmi2Status::Discard || dx.status == fmi2Status::Discard {
            return;
        }
        if !self.set_time(index, before.time + step) {
            return;
        }
        let next: Vec<f64> = x
            .values
            .iter()
            .zip(&dx.values)
            .map(|(x, dx)| x + step * dx)
            .collect();
        if !self.put_states(index, &next, false) {
            return;
        }
        let step_event = self.completed_integrator_step(index, 2);
        let Some(end) = self.read_vector(index, Vector::EventIndicators, ni, false) else {
            return;
        };
        let crossed = start
            .values
            .iter()
            .zip(&end.values)
            .any(|(a, b)| (*a > 0.0) != (*b > 0.0));
        if (crossed || step_event) && end.status == fmi2Status::OK {
            self.enter_event_mode(index);
        }
    }

    /// fmi2EnterEventMode, which must succeed where it is legal.
    pub(super) fn enter_event_mode(&mut self, index: usize) {
        self.transition(
            index,
            Call::EnterEventMode,
            true,
            // SAFETY: a live instance (or NULL).
            |c| unsafe { capi::enter_event_mode::<M>(c) },
            |before| Shadow {
                state: State::EventMode,
                ..before
            },
        );
    }

    /// fmi2EnterContinuousTimeMode, which must succeed where it is legal.
    pub(super) fn enter_continuous_time_mode(&mut self, index: usize) {
        self.transition(
            index,
            Call::EnterContinuousTimeMode,
            true,
            // SAFETY: a live instance (or NULL).
            |c| unsafe { capi::enter_continuous_time_mode::<M>(c) },
            |before| Shadow {
                state: State::ContinuousTimeMode,
                ..before
            },
        );
    }
}
