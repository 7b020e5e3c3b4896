//! The chassis' continuous outputs in dual numbers: the same formulas as `Chassis::outputs`
//! (outputs.rs, whose frame, acceleration and load-transfer helpers are generic and shared),
//! evaluated with the steering joint at rest as the outputs are, so that the derivative parts
//! are the outputs' directional derivatives along the seed of the states and inputs.
//!
//! Not here: the vibration measures (`comfort.*`), which read the meter's history and no
//! present state or input (their partial derivatives are exactly 0), and the scanner's
//! samples, which the FMU takes from these outputs (`forestry_chassis_partials`).

use nalgebra::{Vector2, Vector3};

use super::super::dynamics::Evaluation;
use super::super::model::{Chassis, LEG_COUNT, WHEEL_COUNT};
use super::super::outputs::{frame_accelerations, frame_outputs, lateral_load_transfer};
use super::super::state::{ChassisInputs, Configuration};
use super::super::ChassisError;
use crate::model::chassis::FrameOutputs;
use crate::model::leg::LengthSpaceDynamics;
use crate::model::scalar::Dual64;
use crate::model::spatial::constant3;

type D = Dual64;

/// One leg's outputs (`LegOutputs`) in dual numbers.
#[derive(Debug, Clone, Copy)]
pub struct DualLegOutputs {
    pub lift_length: D,
    pub drop_length: D,
    pub lift_force: D,
    pub drop_force: D,
    pub lift_rate: D,
    pub drop_rate: D,
}

/// One wheel's continuous outputs (`WheelOutputs`) in dual numbers.
#[derive(Debug, Clone, Copy)]
pub struct DualWheelOutputs {
    /// World position of the wheel centre (m).
    pub centre: Vector3<D>,
    pub normal_force: D,
    pub angular_velocity: D,
    pub ground_height: D,
}

/// The continuous outputs of `ChassisOutputs` but the vibration measures, in dual numbers.
#[derive(Debug, Clone, Copy)]
pub struct DualOutputs {
    pub front_frame: FrameOutputs<D>,
    pub rear_frame: FrameOutputs<D>,
    pub joint_yaw: D,
    pub joint_pitch: D,
    pub joint_roll: D,
    pub speed: D,
    pub distance: D,
    pub schedule_time: D,
    pub legs: [DualLegOutputs; LEG_COUNT],
    pub wheels: [DualWheelOutputs; WHEEL_COUNT],
    pub crane_mount_position: Vector3<D>,
    pub crane_mount_velocity: Vector3<D>,
    pub lateral_load_transfer: D,
}

impl Chassis {
    /// The outputs at `configuration` with `inputs` in dual numbers (module documentation).
    pub fn dual_outputs(
        &self,
        configuration: &Configuration<D>,
        inputs: &ChassisInputs<D>,
    ) -> Result<DualOutputs, ChassisError> {
        if let Some(reason) = self.partials_refusal() {
            return Err(ChassisError::invalid(configuration.time, reason));
        }
        let mut evaluation = Evaluation::blank(self);
        self.evaluate(configuration, D::from(0.0), inputs, &mut evaluation)?;
        let frames = &evaluation.frames;
        let (rear_acceleration, front_acceleration) = frame_accelerations(&evaluation);
        let p = &self.parameters;
        let gravity_rear = frames
            .rear_rotation
            .tr_mul(&constant3(&Vector3::new(0.0, 0.0, -p.gravity)));
        let zero = D::from(0.0);
        // Force-driven legs report the holding forces (`Chassis::outputs`).
        let force_legs = p.leg_mode == super::super::parameters::LegMode::Force;
        let holding = self.evaluated_holding_forces(&evaluation);
        let legs = std::array::from_fn(|leg| {
            let motion = evaluation.legs.get(leg).copied();
            let (Some(mount), Some(motion)) = (self.legs.get(leg), motion) else {
                return DualLegOutputs {
                    lift_length: zero,
                    drop_length: zero,
                    lift_force: zero,
                    drop_force: zero,
                    lift_rate: zero,
                    drop_rate: zero,
                };
            };
            if force_legs {
                let nan = D::from(f64::NAN);
                let force = holding
                    .and_then(|forces| forces.get(leg).copied())
                    .unwrap_or(Vector2::new(nan, nan));
                return DualLegOutputs {
                    lift_length: motion.lengths.lift,
                    drop_length: motion.lengths.drop,
                    lift_force: force.x,
                    drop_force: force.y,
                    lift_rate: motion.rates.lift,
                    drop_rate: motion.rates.drop,
                };
            }
            let ground = evaluation
                .ground_forces
                .get(leg + 2)
                .copied()
                .unwrap_or(Vector3::from_element(zero));
            let lengths = Vector2::new(motion.lengths.lift, motion.lengths.drop);
            let rates = Vector2::new(motion.rates.lift, motion.rates.drop);
            let forces = LengthSpaceDynamics::new(
                &p.leg_geometry,
                &p.leg_inertia,
                &motion.pose,
                lengths,
                rates,
                mount.to_leg_vector(&frames.rear_rotation.tr_mul(&ground)),
                mount.to_leg_vector(&gravity_rear),
            )
            .forces_for(Vector2::from_element(zero));
            DualLegOutputs {
                lift_length: motion.lengths.lift,
                drop_length: motion.lengths.drop,
                lift_force: forces.x,
                drop_force: forces.y,
                lift_rate: motion.rates.lift,
                drop_rate: motion.rates.drop,
            }
        });
        let spins = self.relative_wheel_spins(configuration, frames, &evaluation.wheels);
        let wheels = std::array::from_fn(|wheel| {
            let centre = evaluation
                .wheels
                .get(wheel)
                .map_or(Vector3::from_element(zero), |w| w.centre);
            DualWheelOutputs {
                centre,
                normal_force: evaluation.normal_forces.get(wheel).copied().unwrap_or(zero),
                angular_velocity: spins.get(wheel).copied().unwrap_or(zero),
                ground_height: self.terrain.height_on(&self.ground, centre.x, centre.y),
            }
        });
        let (crane_mount_position, crane_mount_velocity) =
            self.crane_mount_motion(configuration, frames);
        let (schedule_time, _) =
            self.schedule_clock(configuration.time, configuration.distance, evaluation.speed);
        Ok(DualOutputs {
            rear_frame: frame_outputs(
                &configuration.joint_position,
                &frames.rear_rotation,
                &self.rear_inertia,
                &frames.rear_velocity,
                &rear_acceleration,
            ),
            front_frame: frame_outputs(
                &configuration.joint_position,
                &frames.front_rotation,
                &self.front_inertia,
                &frames.front_velocity,
                &front_acceleration,
            ),
            joint_yaw: configuration.joint_yaw,
            joint_pitch: configuration.joint_pitch,
            joint_roll: configuration.joint_roll,
            speed: evaluation.speed,
            distance: configuration.distance,
            schedule_time,
            legs,
            wheels,
            crane_mount_position,
            crane_mount_velocity,
            lateral_load_transfer: lateral_load_transfer(&evaluation.normal_forces),
        })
    }
}
