//! Initialization: the design pose with the front axle at x = 0, settled into static equilibrium
//! on the terrain by Newton's method on z_J and the rear frame's roll and pitch and the joint's
//! pitch and roll (x, y and heading kept), then moving forward at the drive speed.

use nalgebra::{SMatrix, SVector, UnitQuaternion, Vector3};

use super::dynamics::Evaluation;
use super::model::{Chassis, LEG_COUNT};
use super::state::{ChassisInputs, ChassisState, Configuration, Cylinders};
use super::ChassisError;

type Unknowns = SVector<f64, 5>;

const MAX_ITERATIONS: usize = 100;
/// Convergence: residual forces below this (N, N·m).
const TOLERANCE: f64 = 1e-8;
/// The largest change of z_J in one Newton step (m); 50 of them reach 1 m below the first guess.
/// The default vehicle settles in 5 steps, the shortest neutral cylinders of the strokes in ≈ 10.
const MAX_HEIGHT_STEP: f64 = 0.02;

impl Chassis {
    /// The state at rest on the terrain for unknowns (z_J, rear roll, rear pitch, joint pitch,
    /// joint roll), moving forward horizontally at the drive speed.
    fn pose_state(&self, inputs: &ChassisInputs, unknowns: &Unknowns) -> ChassisState {
        let p = &self.parameters;
        let [z, roll, pitch, joint_pitch, joint_roll]: [f64; 5] = (*unknowns).into();
        let orientation = UnitQuaternion::from_euler_angles(roll, pitch, 0.0);
        let world_velocity = Vector3::new(inputs.drive_speed, 0.0, 0.0);
        ChassisState::at(Configuration {
            time: 0.0,
            joint_position: Vector3::new(self.initial_joint_x, 0.0, z),
            rear_orientation: orientation,
            joint_yaw: inputs.steering_angle,
            joint_pitch,
            joint_roll,
            rear_angular_velocity: Vector3::zeros(),
            joint_velocity: orientation.inverse_transform_vector(&world_velocity),
            joint_pitch_rate: 0.0,
            joint_roll_rate: 0.0,
            cylinders: [Cylinders {
                lift: p.neutral_lift_length,
                drop: p.neutral_drop_length,
            }; LEG_COUNT],
            distance: 0.0,
            wheel_spins: self.initial_wheel_spins(inputs),
        })
    }

    /// Vertical force, roll and pitch moments about J (world axes) and the joint torques.
    fn residual(
        &self,
        inputs: &ChassisInputs,
        unknowns: &Unknowns,
    ) -> Result<Unknowns, ChassisError> {
        let state = self.pose_state(inputs, unknowns);
        let mut evaluation = Evaluation::blank(self);
        self.evaluate(&state.configuration, 0.0, inputs, &mut evaluation)?;
        let q = &evaluation.generalized_forces;
        let rotation = &evaluation.frames.rear_rotation;
        let moment = rotation * q.fixed_rows::<3>(0);
        let force = rotation * q.fixed_rows::<3>(3);
        let [_, _, _, _, _, _, pitch_torque, roll_torque]: [f64; 8] = (*q).into();
        Ok(Unknowns::new(
            force.z,
            moment.x,
            moment.y,
            pitch_torque,
            roll_torque,
        ))
    }

    /// The initial state: static equilibrium of the design pose (MODEL.md §0, §10.6).
    pub fn equilibrium(&self, inputs: &ChassisInputs) -> Result<ChassisState, ChassisError> {
        let p = &self.parameters;
        // Start a little below the design height so that every tyre carries load.
        let mut unknowns = Unknowns::new(p.joint_design_height - 0.005, 0.0, 0.0, 0.0, 0.0);
        // Where the legs reach lower than the design's (a longer dropping cylinder, a lower
        // design height), that can sink a wheel centre below the ground, where no tyre force is
        // defined: raise the first guess until every wheel centre is above the ground.
        let mut first = self.residual(inputs, &unknowns);
        for _ in 0..MAX_ITERATIONS {
            if first.is_ok() {
                break;
            }
            unknowns.x += MAX_HEIGHT_STEP;
            first = self.residual(inputs, &unknowns);
        }
        let mut residual = first?;
        for _ in 0..MAX_ITERATIONS {
            if residual.amax() < TOLERANCE {
                return Ok(self.pose_state(inputs, &unknowns));
            }
            let mut jacobian = SMatrix::<f64, 5, 5>::zeros();
            for column in 0..5 {
                let step = 1e-7;
                let mut plus = unknowns;
                let mut minus = unknowns;
                if let (Some(up), Some(down)) = (plus.get_mut(column), minus.get_mut(column)) {
                    *up += step;
                    *down -= step;
                }
                let derivative =
                    (self.residual(inputs, &plus)? - self.residual(inputs, &minus)?) / (2.0 * step);
                jacobian.set_column(column, &derivative);
            }
            match jacobian.lu().solve(&residual) {
                Some(correction) if correction.iter().all(|c| c.is_finite()) => {
                    // Damped update: never move z by more than 2 cm or an angle by more than
                    // 0.05 rad.
                    let largest = (correction.x.abs() / MAX_HEIGHT_STEP)
                        .max(correction.fixed_rows::<4>(1).amax() / 0.05)
                        .max(1.0);
                    unknowns -= correction / largest;
                }
                // Singular: some wheels carry nothing, so the moments do not change with the
                // angles they would set (a lifting cylinder shorter than the design's raises its
                // wheel clear of the ground at the first guess; with no tyre touching, nothing
                // changes at all). Lower the vehicle by the largest step until they touch.
                _ => unknowns.x -= MAX_HEIGHT_STEP,
            }
            residual = self.residual(inputs, &unknowns)?;
        }
        if residual.amax() < TOLERANCE {
            return Ok(self.pose_state(inputs, &unknowns));
        }
        Err(ChassisError::Equilibrium(format!(
            "Newton did not converge: residual {:.3e} N (or N·m)",
            residual.amax()
        )))
    }
}
