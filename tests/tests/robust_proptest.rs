//! A bounded stateful property test of the shell (issue 5): random sequences of FMI calls with
//! random arguments, straight through `fmu::fmi2::capi::*::<M>`, for the probe and every
//! packaged model, checked call by call against the model of `fmu_tests::robust_calls` (legal
//! statuses, refusals of illegal calls and invalid arguments, messages, finite outputs). The same
//! driver runs unbounded under the coverage-guided fuzzer in `fuzz/`.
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
}
