//! Scenario tests of the whole chassis.

mod across_steps;
mod comfort;
mod crane_on_slope;
mod energy;
mod equilibrium;
mod errors;
mod finite;
mod fixed_step;
mod force_legs;
mod layers;
mod ports;
mod roll;
pub(super) mod rough;
mod roughness_checks;
mod scenarios;
mod slopes;
mod steps;
mod stop_events;
mod straddle_comfort;

use super::*;
use crate::model::terrain::Obstacle;

/// Flat ground: an obstacle of zero height.
pub(super) fn flat() -> Obstacle {
    Obstacle {
        height: 0.0,
        ..Obstacle::default()
    }
}

/// The chassis for `parameters`; `CHASSIS_STUDY_TOLERANCE` replaces the step-size control's
/// tolerance (the convergence and energy studies of docs/chassis-model.md vary it).
pub(super) fn build(parameters: &ChassisParameters) -> Chassis {
    let mut chassis = Chassis::new(parameters).unwrap_or_else(|e| panic!("{e}"));
    if let Some(tolerance) = std::env::var("CHASSIS_STUDY_TOLERANCE")
        .ok()
        .and_then(|s| s.parse().ok())
    {
        chassis.tolerance = tolerance;
    }
    chassis
}

pub(super) fn settle(chassis: &Chassis, inputs: &ChassisInputs) -> ChassisState {
    chassis
        .equilibrium(inputs)
        .unwrap_or_else(|e| panic!("{e}"))
}

/// P3's chassis (0.42 m/s, wheel-schedule legs) with its inputs, a state after 7 steps of
/// 0.5 ms (3.5 ms: inside a longer sub-step, which straddles the state's time) and that step
/// length: the start of the straddle tests (`across_steps.rs`, `straddle_comfort.rs`).
pub(super) fn inside_a_straddle() -> (Chassis, ChassisInputs, ChassisState, f64) {
    let chassis = build(&scenarios::scenario(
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
        "after 3.5 ms the integrator should be inside a longer sub-step"
    );
    (chassis, inputs, state, step)
}

pub(super) fn outputs(
    chassis: &Chassis,
    state: &ChassisState,
    inputs: &ChassisInputs,
) -> ChassisOutputs {
    chassis
        .outputs(state, inputs)
        .unwrap_or_else(|e| panic!("{e}"))
}
