//! A deserialized state (no evaluation cache) going on from a straddling sub-step: the step
//! evaluates its first stage anew (step.rs) so that the evaluation the vibration meter reads at
//! the start is the start's. `across_steps.rs` compares the configurations of such a run, which
//! the reused derivative alone keeps identical; this compares the seat's vibration meter too.

use super::*;

#[test]
fn a_state_without_its_cache_inside_a_straddle_goes_on_with_the_same_comfort() {
    let (chassis, inputs, state, step) = inside_a_straddle();
    // The run takes its start by reference and copies it: a closure that takes a large state by
    // value and steps it in place was miscompiled by rustc 1.95 at opt-level 3 (the caller's
    // variable passed by pointer without the copy, so a second call went on from where the first
    // ended: rust-lang/rust#155241; docs/performance.md, "A copied state").
    let go_on = |start: &ChassisState| {
        let mut state = *start;
        let mut trace = Vec::new();
        for _ in 0..40 {
            chassis
                .advance(&mut state, &inputs, step)
                .unwrap_or_else(|e| panic!("{e}"));
            trace.push((state.configuration, *state.comfort()));
        }
        trace
    };
    let reference = go_on(&state);
    let mut without_cache = state;
    without_cache.cache = None;
    assert!(
        go_on(&without_cache) == reference,
        "the state without its cache"
    );
}
