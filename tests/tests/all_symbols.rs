//! Every FMU library resolves every function of FMI 2.0's `fmi2Functions.h` (issue 15): some
//! importers bind the whole API and fail on a library that lacks one (fmuloader: `undefined
//! symbol: fmi2EnterEventMode`), whichever interface they use. The list is transcribed here from
//! the standard (sections 2.1, 3.2 and 4.2), independently of the importer crate's lists.

use fmu_tests::fmi2::{CO_SIMULATION_FUNCTIONS, MODEL_EXCHANGE_FUNCTIONS};
use fmu_tests::robust::SUBJECTS;

const FMI2_FUNCTIONS: [&str; 44] = [
    // Common to both interfaces (section 2.1)
    "fmi2GetTypesPlatform",
    "fmi2GetVersion",
    "fmi2SetDebugLogging",
    "fmi2Instantiate",
    "fmi2FreeInstance",
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Terminate",
    "fmi2Reset",
    "fmi2GetReal",
    "fmi2GetInteger",
    "fmi2GetBoolean",
    "fmi2GetString",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2SetString",
    "fmi2GetFMUstate",
    "fmi2SetFMUstate",
    "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize",
    "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative",
    // Model Exchange (section 3.2)
    "fmi2EnterEventMode",
    "fmi2NewDiscreteStates",
    "fmi2EnterContinuousTimeMode",
    "fmi2CompletedIntegratorStep",
    "fmi2SetTime",
    "fmi2SetContinuousStates",
    "fmi2GetEventIndicators",
    "fmi2GetContinuousStates",
    "fmi2GetDerivatives",
    "fmi2GetNominalsOfContinuousStates",
    // Co-Simulation (section 4.2)
    "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives",
    "fmi2DoStep",
    "fmi2CancelStep",
    "fmi2GetStatus",
    "fmi2GetRealStatus",
    "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus",
    "fmi2GetStringStatus",
];

#[test]
fn every_library_resolves_every_fmi2_function() {
    for subject in SUBJECTS {
        let fmu = subject.open();
        let path = fmu.library_path();
        // SAFETY: loading one of this project's libraries runs no initialisers with effects
        // (it is loaded already; dlopen only counts a reference).
        let library = unsafe { libloading::Library::new(path) }
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let missing: Vec<&str> = FMI2_FUNCTIONS
            .iter()
            .copied()
            .filter(|name| {
                // SAFETY: only the symbol's address is looked up, never called.
                unsafe { library.get::<*const ()>(name.as_bytes()) }.is_err()
            })
            .collect();
        assert!(
            missing.is_empty(),
            "{}: missing {missing:?}",
            subject.name()
        );
        assert!(fmu.library.model_exchange.is_some(), "{}", subject.name());
    }
}

#[test]
fn the_importers_lists_are_the_standards() {
    let mut listed: Vec<&str> = CO_SIMULATION_FUNCTIONS
        .iter()
        .chain(MODEL_EXCHANGE_FUNCTIONS.iter())
        .copied()
        .collect();
    listed.sort_unstable();
    let mut standard = FMI2_FUNCTIONS.to_vec();
    standard.sort_unstable();
    assert_eq!(listed, standard);
}
