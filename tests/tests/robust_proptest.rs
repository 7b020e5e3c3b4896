//! A bounded stateful property test of the shell (issue 5): random sequences of FMI calls with
//! random arguments, straight through `fmu::fmi2::capi::*::<M>`, for the probe and every
//! packaged model, checked call by call against the model of `fmu_tests::robust_calls` (legal
//! statuses, refusals of illegal calls and invalid arguments, messages, finite outputs). The same
//! driver runs unbounded under the coverage-guided fuzzer in `fuzz/`. Since issue 15 the
//! sequences instantiate both `fmuType`s (Model Exchange half of the ordinary instances of a
//! model that offers it) and call the ten Model Exchange functions on either.
//!
//! A new FMU: one more test with its `check_model::<…>` line below.

use fmu_tests::robust_calls::{Driver, Limits};
use proptest::prelude::*;

const CASES: u32 = 200;

fn check_model<M: fmu::fmi2::FmuModel>(data: &[u8]) {
    fmu_tests::robust_calls::quiet_deliberate_panics();
    Driver::<M>::run(data, Limits::PROPTEST);
}

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: CASES,
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn random_call_sequences_against_the_probe(data in proptest::collection::vec(any::<u8>(), 0..768)) {
        check_model::<probe_fmu::model::Probe>(&data);
    }

    #[test]
    fn random_call_sequences_against_the_forestry_chassis(data in proptest::collection::vec(any::<u8>(), 0..768)) {
        check_model::<fmu::fmus::forestry_chassis::ForestryChassis>(&data);
    }

    #[test]
    fn random_call_sequences_against_the_luffing_wheel_leg(data in proptest::collection::vec(any::<u8>(), 0..768)) {
        check_model::<fmu::fmus::luffing_wheel_leg::LuffingWheelLeg>(&data);
    }

    #[test]
    fn random_call_sequences_against_the_leveling_controller(data in proptest::collection::vec(any::<u8>(), 0..768)) {
        check_model::<fmu::fmus::leveling_controller::LevelingController>(&data);
    }
}

/// A hand-written sequence: instantiate (slot 0, ordinary arguments, logging off), setup, enter,
/// exit, and a 0.01 s step at the current time: five calls, each answered as the oracle expects.
const ORDINARY_RUN: [u8; 18] = [0, 0, 0, 0, 2, 0, 0, 0, 0, 3, 0, 4, 0, 7, 0, 0, 4, 0];

#[test]
fn a_known_sequence_makes_the_expected_calls() {
    let calls = Driver::<probe_fmu::model::Probe>::run(&ORDINARY_RUN, Limits::PROPTEST);
    assert_eq!(calls, 5);
}

/// Instantiate a Model Exchange instance of a model that offers it: slot 0, ordinary arguments,
/// fmuType Model Exchange, logging off.
const MODEL_EXCHANGE_INSTANCE: [u8; 5] = [0, 0, 0, 1, 0];
/// The next ordinary call on instance 0 (`progress`).
const PROGRESS: [u8; 2] = [200, 0];

/// The ordinary Model Exchange sequence on the leg: instantiate, enter and exit initialization,
/// the event iteration (one fmi2NewDiscreteStates, fmi2EnterContinuousTimeMode) and one explicit
/// Euler step (indicators, states, derivatives, fmi2SetTime, fmi2SetContinuousStates,
/// fmi2CompletedIntegratorStep, indicators): 12 calls, each answered as the oracle expects.
#[test]
fn a_known_model_exchange_sequence_makes_the_expected_calls() {
    let mut data = MODEL_EXCHANGE_INSTANCE.to_vec();
    for _ in 0..4 {
        data.extend(PROGRESS);
    }
    data.push(0); // the Euler step of 1 ms
    let calls =
        Driver::<fmu::fmus::luffing_wheel_leg::LuffingWheelLeg>::run(&data, Limits::PROPTEST);
    assert_eq!(calls, 12);
}

/// The oracle can fail on Model Exchange: derivatives that are NaN are caught by the first
/// fmi2GetDerivatives (op 32, instance 0, the right length, a real array) in Initialization Mode.
#[test]
#[should_panic(expected = "fmi2GetDerivatives: value 0 = NaN")]
fn the_oracle_catches_nan_derivatives() {
    let mut data = MODEL_EXCHANGE_INSTANCE.to_vec();
    data.extend([3, 0, 32, 0, 3, 0]);
    Driver::<broken::BrokenOde>::run(&data, Limits::PROPTEST);
}

/// The oracle can fail on an event iteration that never ends (fmi2NewDiscreteStates always
/// asking for another round), reached by the ordinary progress after initialization.
#[test]
#[should_panic(expected = "the event iteration did not end")]
fn the_oracle_catches_an_endless_event_iteration() {
    let mut data = MODEL_EXCHANGE_INSTANCE.to_vec();
    for _ in 0..3 {
        data.extend(PROGRESS);
    }
    Driver::<broken::BrokenOde>::run(&data, Limits::PROPTEST);
}

/// The oracle can fail: a model whose output is NaN after a step is caught by the first
/// fmi2GetReal of it (`9, 0, 0, 1, 0, 0`: GetReal of one value reference, vr 0).
#[test]
#[should_panic(expected = "fmi2GetReal: `broken` = NaN")]
fn the_oracle_catches_a_model_that_puts_out_nan() {
    let mut data = ORDINARY_RUN.to_vec();
    data.extend([9, 0, 0, 1, 0, 0]);
    Driver::<broken::Broken>::run(&data, Limits::PROPTEST);
}

mod broken {
    use fmu::fmi2::description::CAPABILITIES;
    use fmu::fmi2::ode::{ContinuousState, EventUpdate, ModelExchange, OdeModel};
    use fmu::fmi2::variables::{depends_on, real_unset};
    use fmu::fmi2::{Diagnostics, FmuModel, ModelError, VariableTable};
    use fmu::modeldescription::ModelInfo;
    use serde::{Deserialize, Serialize};

    /// One output that becomes NaN with the first step.
    #[derive(Debug, Clone, Serialize, Deserialize)]
    pub struct Broken {
        output: f64,
    }

    impl FmuModel for Broken {
        fn info() -> ModelInfo {
            ModelInfo {
                model_name: "Broken".to_owned(),
                model_identifier: "Broken".to_owned(),
                description: "Oracle self-test".to_owned(),
                author: String::new(),
                version: "1".to_owned(),
                copyright: String::new(),
                license: String::new(),
                generation_tool: "tests".to_owned(),
                capabilities: CAPABILITIES,
                model_exchange: None,
                log_categories: Vec::new(),
                default_experiment: None,
                enumeration_types: Vec::new(),
            }
        }

        fn variables() -> &'static VariableTable<Self> {
            static TABLE: std::sync::OnceLock<VariableTable<Broken>> = std::sync::OnceLock::new();
            TABLE.get_or_init(|| {
                let mut table = VariableTable::new();
                table.real_output(
                    "broken",
                    "NaN after a step",
                    real_unset(),
                    depends_on(&[]),
                    |m: &Broken| m.output,
                );
                table
            })
        }

        fn new() -> Self {
            Self { output: 0.0 }
        }

        fn initialize(&mut self, _: &mut dyn Diagnostics) -> Result<(), ModelError> {
            Ok(())
        }

        fn max_substep(&self) -> f64 {
            f64::INFINITY
        }

        fn advance(&mut self, _: f64, _: f64, _: &mut dyn Diagnostics) -> Result<(), ModelError> {
            self.output = f64::NAN;
            Ok(())
        }
    }

    /// A Model Exchange model with NaN derivatives and an event iteration that never ends.
    #[derive(Debug, Clone, Serialize, Deserialize)]
    pub struct BrokenOde {
        state: f64,
    }

    impl FmuModel for BrokenOde {
        fn info() -> ModelInfo {
            ModelInfo {
                model_name: "BrokenOde".to_owned(),
                model_identifier: "BrokenOde".to_owned(),
                ..Broken::info()
            }
        }

        fn variables() -> &'static VariableTable<Self> {
            static TABLE: std::sync::OnceLock<VariableTable<BrokenOde>> =
                std::sync::OnceLock::new();
            TABLE.get_or_init(|| {
                let mut table = VariableTable::new();
                table.real_output(
                    "x",
                    "The state",
                    real_unset(),
                    depends_on(&[]),
                    |m: &BrokenOde| m.state,
                );
                table
            })
        }

        fn new() -> Self {
            Self { state: 0.0 }
        }

        fn initialize(&mut self, _: &mut dyn Diagnostics) -> Result<(), ModelError> {
            Ok(())
        }

        fn max_substep(&self) -> f64 {
            f64::INFINITY
        }

        fn advance(&mut self, _: f64, _: f64, _: &mut dyn Diagnostics) -> Result<(), ModelError> {
            Ok(())
        }

        fn model_exchange() -> Option<ModelExchange<Self>> {
            Some(ModelExchange::of())
        }
    }

    impl OdeModel for BrokenOde {
        const STATES: &'static [ContinuousState] = &[ContinuousState {
            name: "x",
            derivative_description: "NaN",
            derivative_unit: "1/s",
            nominal: 1.0,
            dependencies: &[],
        }];
        const EVENT_INDICATORS: usize = 0;

        fn continuous_states(&self, x: &mut [f64]) {
            x.fill(self.state);
        }

        fn set_continuous_states(&mut self, x: &[f64]) {
            self.state = x.first().copied().unwrap_or(0.0);
        }

        fn derivatives(&self, dx: &mut [f64]) -> Result<(), ModelError> {
            dx.fill(f64::NAN);
            Ok(())
        }

        fn event_indicators(&self, _: &mut [f64]) -> Result<(), ModelError> {
            Ok(())
        }

        fn event_update(
            &mut self,
            _: f64,
            _: &mut dyn Diagnostics,
        ) -> Result<EventUpdate, ModelError> {
            Ok(EventUpdate {
                new_discrete_states_needed: true,
                ..EventUpdate::default()
            })
        }
    }
}
