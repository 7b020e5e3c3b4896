//! Short communication steps of the chassis (issue 16): served from the integrator's own
//! sub-steps, they replay bit for bit through FMU states (copy and serialization), fmi2Reset,
//! and whether or not the outputs are read after every step (they are computed when read).

use std::sync::Arc;

use fmu_tests::description::VariableType;
use fmu_tests::{Fmu, Instance, Status};

const CHASSIS: &str = "ForestryChassis";
/// 1 ms: far below the 7.5 ms sub-steps, so most points lie inside a straddling sub-step.
const STEP: f64 = 0.001;
const BEFORE: usize = 3803;
const AFTER: usize = 300;

fn real_outputs(fmu: &Fmu) -> Vec<u32> {
    fmu.description
        .variables
        .iter()
        .filter(|v| v.causality == "output" && matches!(v.ty, VariableType::Real))
        .map(|v| v.value_reference)
        .collect()
}

/// Steps `first..first + count` of 1 ms, the Real outputs' bits after every `read_every`-th.
fn steps(instance: &mut Instance, first: usize, count: usize, read_every: usize) -> Vec<Vec<u64>> {
    let vrs = real_outputs(instance.fmu());
    let mut trace = Vec::new();
    for index in first..first + count {
        let status = instance.do_step(index as f64 * STEP, STEP);
        assert_eq!(status, Status::Ok, "{}", instance.log().dump());
        if (index + 1) % read_every == 0 {
            let (status, values) = instance.get_real(&vrs);
            assert_eq!(status, Status::Ok);
            trace.push(values.iter().map(|v| v.to_bits()).collect());
        }
    }
    trace
}

fn fresh(fmu: &Arc<Fmu>, name: &str) -> Instance {
    let mut instance = fmu.instantiate(name);
    instance.initialize(None);
    instance
}

#[test]
fn fine_steps_replay_bit_for_bit_through_fmu_states_and_reset() {
    let fmu = Fmu::open(CHASSIS);
    let mut instance = fresh(&fmu, "fine");
    // Up to 3.803 s: the front wheels are on the obstacle's ramp.
    let before = steps(&mut instance, 0, BEFORE, 1);
    let (status, mut state) = instance.get_fmu_state();
    assert_eq!(status, Status::Ok, "{}", instance.log().dump());
    let bytes = instance.serialize(state);
    let after = steps(&mut instance, BEFORE, AFTER, 1);

    assert_eq!(instance.set_fmu_state(state), Status::Ok);
    assert_eq!(
        steps(&mut instance, BEFORE, AFTER, 1),
        after,
        "after fmi2SetFMUstate"
    );

    let mut restored = fresh(&fmu, "restored");
    let (status, mut copy) = restored.deserialize(&bytes);
    assert_eq!(status, Status::Ok, "{}", restored.log().dump());
    assert_eq!(restored.set_fmu_state(copy), Status::Ok);
    assert_eq!(restored.free_fmu_state(&mut copy), Status::Ok);
    assert_eq!(
        steps(&mut restored, BEFORE, AFTER, 1),
        after,
        "in a fresh instance after fmi2DeSerializeFMUstate"
    );
    restored.free();

    assert_eq!(instance.free_fmu_state(&mut state), Status::Ok);
    assert_eq!(instance.reset(), Status::Ok);
    instance.initialize(None);
    let mut again = steps(&mut instance, 0, BEFORE, 1);
    again.extend(steps(&mut instance, BEFORE, AFTER, 1));
    let mut first = before;
    first.extend(after);
    assert_eq!(again, first, "after fmi2Reset");
    instance.free();
}

#[test]
fn reading_the_outputs_or_not_changes_nothing() {
    let fmu = Fmu::open(CHASSIS);
    let mut every = fresh(&fmu, "every step");
    let mut sparse = fresh(&fmu, "every tenth step");
    let all = steps(&mut every, 0, 2000, 1);
    let tenth = steps(&mut sparse, 0, 2000, 10);
    let sampled: Vec<Vec<u64>> = all.into_iter().skip(9).step_by(10).collect();
    assert_eq!(sampled, tenth);
    every.free();
    sparse.free();
}
