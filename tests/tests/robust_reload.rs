//! The libraries survive 50 dlopen/dlclose cycles each, for every FMU of the suite (issue 5):
//! every cycle gives the reference result, a state serialized before a dlclose replays after the
//! next dlopen, and the process does not grow without bound. Its own test binary, so that no
//! other test keeps a library loaded meanwhile.

use std::sync::Arc;

use fmu_tests::robust::{fresh_replay, replay, resident_bytes, SUBJECTS};
use fmu_tests::Status;

const CYCLES: usize = 50;
const STEP: f64 = 0.01;
const STEPS: usize = 20;

#[test]
fn fifty_dlopen_dlclose_cycles_per_fmu() {
    for subject in SUBJECTS {
        let reference = fresh_replay(&subject.open(), "reference", STEP, 2 * STEPS);
        let mut carried: Option<Vec<u8>> = None;
        let mut resident_after_first = 0;
        for cycle in 0..CYCLES {
            let fmu = subject.open();
            let mut instance = fmu.instantiate(&format!("cycle {cycle}"));
            instance.initialize(None);
            if let Some(bytes) = carried.take() {
                // The state saved at half-time in the previous cycle, by the previous dlopen.
                let (status, mut state) = instance.deserialize(&bytes);
                assert_eq!(status, Status::Ok, "{}", instance.log().dump());
                assert_eq!(instance.set_fmu_state(state), Status::Ok);
                assert_eq!(instance.free_fmu_state(&mut state), Status::Ok);
                let second_half = replay(&mut instance, STEP, STEPS, STEPS);
                assert!(
                    second_half == reference[STEPS..],
                    "{}: cycle {cycle}: carried state",
                    subject.name()
                );
                assert_eq!(instance.reset(), Status::Ok);
                instance.initialize(None);
            }
            let first_half = replay(&mut instance, STEP, 0, STEPS);
            assert!(
                first_half == reference[..STEPS],
                "{}: cycle {cycle}",
                subject.name()
            );
            let (_, mut state) = instance.get_fmu_state();
            carried = Some(instance.serialize(state));
            assert_eq!(instance.free_fmu_state(&mut state), Status::Ok);
            drop(instance);
            assert_eq!(Arc::strong_count(&fmu), 1, "the library is closed below");
            drop(fmu);
            if cycle == 0 {
                resident_after_first = resident_bytes();
            }
        }
        let growth = resident_bytes().saturating_sub(resident_after_first);
        eprintln!(
            "{}: resident memory grew {growth} bytes over {CYCLES} cycles",
            subject.name()
        );
        // The variable tables are freed by each library's finalizer (`TableCell`): about 0.2 MB
        // over the 50 cycles was measured against 10.6 MB for the chassis while they leaked.
        assert!(
            growth < 2 << 20,
            "{}: {growth} bytes more after {CYCLES} dlopen/dlclose cycles",
            subject.name()
        );
    }
}
