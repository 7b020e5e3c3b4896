//! The chassis and the controller coupled in plain Rust, with the same fixed-step schemes as the
//! Python master (tools/python/closed_loop.py): per communication step h, the chassis advances
//! with the commands held, then the controller samples the chassis outputs at the end of the step
//! and computes the commands for the next one ([`MasterOrder::GaussSeidel`]), or for the one after
//! ([`MasterOrder::Jacobi`], a parallel master: the chassis holds the commands computed from its
//! state one step earlier).
//!
//! It is the quick way to tune and test the law (no FMI in the loop) and the entry point for
//! the closed-loop runs of the reports.

use super::law::{Commands, LevelingController, Measurements};
use super::parameters::LevelingParameters;
use crate::model::chassis::{
    Chassis, ChassisInputs, ChassisOutputs, ChassisParameters, Cylinders, LegMode, Scan,
    ScannerParameters, LEG_COUNT,
};

/// The chassis outputs the controller reads.
pub fn measurements(outputs: &ChassisOutputs, scan: &Scan) -> Measurements {
    Measurements {
        rear_pitch: outputs.rear_frame.pitch,
        rear_roll: outputs.rear_frame.roll,
        rear_vz: outputs.rear_frame.vz,
        joint_pitch: outputs.joint_pitch,
        joint_roll: outputs.joint_roll,
        cylinders: std::array::from_fn(|leg| {
            outputs
                .legs
                .get(leg)
                .map_or_else(Cylinders::default, |l| Cylinders {
                    lift: l.lift_length,
                    drop: l.drop_length,
                })
        }),
        distance: outputs.distance,
        speed: outputs.speed,
        scan_left: scan.left,
        scan_right: scan.right,
    }
}

/// How the master passes the commands on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MasterOrder {
    /// Chassis, then controller, then the controller's outputs (from the chassis state at t_k+1)
    /// to the chassis: the commands act from the state they were computed from.
    GaussSeidel,
    /// Both step on the last exchange, then all outputs are exchanged at once: the commands the
    /// chassis holds over [t_k+1, t_k+2] were computed from its state at t_k.
    Jacobi,
}

/// One communication point of a closed-loop run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    pub time: f64,
    pub outputs: ChassisOutputs,
    /// The commands computed at this point (applied over the next step by a Gauss–Seidel
    /// master, over the one after by a Jacobi master).
    pub commands: Commands,
    /// The cylinder velocities the chassis holds over the step from this point.
    pub held: [Cylinders; LEG_COUNT],
}

/// A whole run, from t = 0 to the stop time.
#[derive(Debug, Clone, PartialEq)]
pub struct ClosedLoopRun {
    pub samples: Vec<Sample>,
}

impl ClosedLoopRun {
    /// Peak joint pitch: max over the communication points of |ψ(t) − ψ(0)| (rad).
    pub fn peak_joint_pitch(&self) -> f64 {
        let initial = self.samples.first().map_or(0.0, |s| s.outputs.joint_pitch);
        self.samples
            .iter()
            .map(|s| (s.outputs.joint_pitch - initial).abs())
            .fold(0.0, f64::max)
    }

    /// Peak |rear-frame pitch − its initial value| (rad).
    pub fn peak_rear_pitch(&self) -> f64 {
        let initial = self
            .samples
            .first()
            .map_or(0.0, |s| s.outputs.rear_frame.pitch);
        self.samples
            .iter()
            .map(|s| (s.outputs.rear_frame.pitch - initial).abs())
            .fold(0.0, f64::max)
    }

    /// Communication steps in which some cylinder starts within `at_stop` (m) of a stroke end of
    /// `controller`'s strokes and the velocity held over the step drives it further out at more
    /// than `push_speed` (m/s): the chassis would have to hold it on its stop.
    pub fn stroke_pushes(
        &self,
        controller: &LevelingParameters,
        at_stop: f64,
        push_speed: f64,
    ) -> usize {
        let lift = controller.lift_stroke();
        let drop = controller.drop_stroke();
        let pushes = |length: f64, rate: f64, min: f64, max: f64| {
            (length <= min + at_stop && rate < -push_speed)
                || (length >= max - at_stop && rate > push_speed)
        };
        self.samples
            .iter()
            .filter(|s| {
                s.outputs.legs.iter().zip(&s.held).any(|(leg, held)| {
                    pushes(leg.lift_length, held.lift, lift.min, lift.max)
                        || pushes(leg.drop_length, held.drop, drop.min, drop.max)
                })
            })
            .count()
    }

    /// Fastest cylinder speed commanded (m/s).
    pub fn fastest_command(&self) -> f64 {
        self.samples
            .iter()
            .flat_map(|s| s.commands.cylinder_velocities)
            .map(|c| c.lift.abs().max(c.drop.abs()))
            .fold(0.0, f64::max)
    }
}

/// Runs the chassis (`parameters`, switched to external legs) at `drive_speed` with the
/// controller for `stop_time` seconds in communication steps of `step`, Gauss–Seidel.
pub fn run(
    parameters: &ChassisParameters,
    controller: &LevelingParameters,
    drive_speed: f64,
    stop_time: f64,
    step: f64,
) -> Result<ClosedLoopRun, String> {
    run_in_order(
        parameters,
        controller,
        drive_speed,
        stop_time,
        step,
        MasterOrder::GaussSeidel,
    )
}

/// [`run`] with the master order `order`.
pub fn run_in_order(
    parameters: &ChassisParameters,
    controller: &LevelingParameters,
    drive_speed: f64,
    stop_time: f64,
    step: f64,
    order: MasterOrder,
) -> Result<ClosedLoopRun, String> {
    let parameters = ChassisParameters {
        leg_mode: LegMode::External,
        ..*parameters
    };
    let chassis = Chassis::new(&parameters).map_err(|e| e.to_string())?;
    let mut inputs = ChassisInputs::driving(drive_speed);
    let mut state = chassis.equilibrium(&inputs).map_err(|e| e.to_string())?;
    let mut law = LevelingController::new(*controller).map_err(|e| e.to_string())?;
    // The chassis' scanner as the controller expects it (exact heights).
    let scanner = ScannerParameters {
        range: controller.preview.scanner_range,
        ..ScannerParameters::default()
    };
    let steps = (stop_time / step).round() as usize;
    let mut samples = Vec::with_capacity(steps + 1);
    let outputs = chassis
        .outputs(&state, &inputs)
        .map_err(|e| e.to_string())?;
    // Nothing is exchanged before the first step: the legs start at rest.
    let mut held = [Cylinders::default(); LEG_COUNT];
    samples.push(Sample {
        time: 0.0,
        outputs,
        commands: *law.commands(),
        held,
    });
    for k in 0..steps {
        inputs.cylinder_velocities = held;
        chassis
            .advance(&mut state, &inputs, step)
            .map_err(|e| e.to_string())?;
        let outputs = chassis
            .outputs(&state, &inputs)
            .map_err(|e| e.to_string())?;
        let scan = chassis.scan(&outputs, state.configuration.time, &scanner);
        let previous = law.commands().cylinder_velocities;
        let commands = law.step(&measurements(&outputs, &scan), step);
        held = match order {
            MasterOrder::GaussSeidel => commands.cylinder_velocities,
            MasterOrder::Jacobi => previous,
        };
        samples.push(Sample {
            time: (k + 1) as f64 * step,
            outputs,
            commands,
            held,
        });
    }
    Ok(ClosedLoopRun { samples })
}

/// The legs' commands are zero while nothing disturbs the vehicle.
pub fn is_at_rest(commands: &Commands) -> bool {
    commands
        .cylinder_velocities
        .iter()
        .take(LEG_COUNT)
        .all(|c| c.lift == 0.0 && c.drop == 0.0)
}
