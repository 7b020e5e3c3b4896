//! The scanner preview (issue 18) on the plain-Rust closed loop: the ground the chassis' terrain
//! scanner measures, mapped against distance, gives at least the cuts of the obstacle-parameter
//! preview (P1 −91 %, V1 −50 % of peak joint pitch against locked legs), in both master orders.

use super::closed_loop::{self, MasterOrder};
use super::{LevelingParameters, PreviewSource};
use crate::model::chassis::{Chassis, ChassisInputs, ChassisParameters, LegMode};

const H: f64 = 0.0075;

/// MODEL.md §6.3's placement: the front wheel meets the obstacle at 3.8 s.
fn chassis_at(speed: f64) -> ChassisParameters {
    let mut chassis = ChassisParameters::default();
    chassis.obstacle.start_x = speed * 3.8 + 0.0478;
    chassis
}

fn locked_peak(chassis: &ChassisParameters, speed: f64) -> f64 {
    let parameters = ChassisParameters {
        leg_mode: LegMode::Locked,
        ..*chassis
    };
    let model = Chassis::new(&parameters).unwrap_or_else(|e| panic!("{e}"));
    let inputs = ChassisInputs::driving(speed);
    let mut state = model.equilibrium(&inputs).unwrap_or_else(|e| panic!("{e}"));
    let pitch = |state: &_| {
        model
            .outputs(state, &inputs)
            .unwrap_or_else(|e| panic!("{e}"))
            .joint_pitch
    };
    let initial = pitch(&state);
    let mut peak: f64 = 0.0;
    for _ in 0..(15.0 / H).round() as usize {
        model
            .advance(&mut state, &inputs, H)
            .unwrap_or_else(|e| panic!("{e}"));
        peak = peak.max((pitch(&state) - initial).abs());
    }
    peak
}

fn cut(speed: f64, source: Option<PreviewSource>, order: MasterOrder) -> f64 {
    let chassis = chassis_at(speed);
    let mut controller = LevelingParameters::default();
    if let Some(source) = source {
        controller.preview.enabled = true;
        controller.preview.source = source;
        controller.preview.obstacle = chassis.obstacle;
    }
    let run = closed_loop::run_in_order(&chassis, &controller, speed, 15.0, H, order)
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(run.stroke_pushes(&controller, 1e-6, 1e-3), 0);
    100.0 * (1.0 - run.peak_joint_pitch() / locked_peak(&chassis, speed))
}

#[test]
fn the_scanner_preview_cuts_p1_and_v1_at_least_as_much_as_the_obstacle_parameters() {
    for order in [MasterOrder::GaussSeidel, MasterOrder::Jacobi] {
        let p1 = cut(0.42, Some(PreviewSource::Scanner), order);
        let v1 = cut(2.0, Some(PreviewSource::Scanner), order);
        let p1_obstacle = cut(0.42, Some(PreviewSource::Obstacle), order);
        let v1_obstacle = cut(2.0, Some(PreviewSource::Obstacle), order);
        println!(
            "{order:?}: scanner P1 {p1:.2} % V1 {v1:.2} %, obstacle parameters P1 {p1_obstacle:.2} % V1 {v1_obstacle:.2} %"
        );
        // Today's obstacle-parameter cuts (docs/controller.md), rounded down: P1 91.4 / 89.5 %,
        // V1 49.9 / 48.5 % (Gauss–Seidel / Jacobi).
        let (p1_goal, v1_goal) = match order {
            MasterOrder::GaussSeidel => (91.0, 50.0),
            MasterOrder::Jacobi => (89.0, 48.0),
        };
        assert!(p1 >= p1_goal, "{order:?} P1 {p1}");
        assert!(v1 >= v1_goal, "{order:?} V1 {v1}");
    }
}
