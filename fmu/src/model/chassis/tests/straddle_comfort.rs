//! A deserialized state (no evaluation cache) going on from a straddling sub-step: the step
//! evaluates its first stage anew (step.rs) so that the evaluation the vibration meter reads at
//! the start is the start's. `across_steps.rs` compares the configurations of such a run, which
//! the reused derivative alone keeps identical; this compares the seat's vibration meter too.

use super::scenarios::scenario;
use super::*;

#[test]
fn a_state_without_its_cache_inside_a_straddle_goes_on_with_the_same_comfort() {
    let chassis = build(&scenario(
        0.42,
        LegMode::ScheduleWheel,
        0.1,
        DEFAULT_MAX_STEP,
    ));
    let inputs = ChassisInputs::driving(0.42);
    let step = 0.0005;
    let mut state = settle(&chassis, &inputs);
    for _ in 0..7 {
        chassis
            .advance(&mut state, &inputs, step)
            .unwrap_or_else(|e| panic!("{e}"));
    }
    assert!(
        state.straddle.is_some(),
        "inside a longer sub-step after 3.5 ms"
    );
    let go_on = |mut state: ChassisState| {
        let mut trace = Vec::new();
        for _ in 0..40 {
            chassis
                .advance(&mut state, &inputs, step)
                .unwrap_or_else(|e| panic!("{e}"));
            trace.push((state.configuration, *state.comfort()));
        }
        trace
    };
    let reference = go_on(state);
    let mut without_cache = state;
    without_cache.cache = None;
    assert!(
        go_on(without_cache) == reference,
        "the state without its cache"
    );
}
