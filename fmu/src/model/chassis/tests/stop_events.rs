//! Stroke-stop events with communication steps shorter than the sub-steps: a stop reached inside
//! the sub-step that straddles a communication point is reported by the step that passes it
//! (step.rs, the straddle's `new_stops`), once, like with whole sub-steps (`steps.rs`).

use super::*;

#[test]
fn a_stop_inside_a_straddling_sub_step_is_reported_once() {
    let chassis = build(&ChassisParameters {
        obstacle: flat(),
        leg_mode: LegMode::External,
        ..ChassisParameters::default()
    });
    let mut inputs = ChassisInputs::driving(0.42);
    let mut state = settle(&chassis, &inputs);
    inputs.cylinder_velocities[0].lift = -0.5;
    inputs.cylinder_velocities[2].drop = 0.5;
    let (mut lift_events, mut drop_events) = (0, 0);
    // 1 ms communication steps against sub-steps of up to 7.5 ms (`solver.maxStep`).
    for _ in 0..300 {
        let report = chassis
            .advance(&mut state, &inputs, 0.001)
            .unwrap_or_else(|e| panic!("{e}"));
        lift_events += usize::from(report.new_stops.lift[0]);
        drop_events += usize::from(report.new_stops.drop[2]);
        assert!(!report.new_stops.lift[1] && !report.new_stops.drop[0]);
    }
    assert_eq!((lift_events, drop_events), (1, 1));
    assert!(state.stops.lift[0] && state.stops.drop[2]);
}
