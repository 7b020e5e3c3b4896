//! Outputs of issue 3 (SI), and the total mechanical energy (for tests and diagnostics).

use nalgebra::{Matrix3, Vector2, Vector3};
use serde::{Deserialize, Serialize};

use super::dynamics::Evaluation;
use super::model::{Chassis, LEG_COUNT, WHEEL_COUNT};
use super::state::{ChassisInputs, ChassisState};
use super::ChassisError;
use crate::model::comfort::MeterValues;
use crate::model::leg::cylinder_forces;
use crate::model::scalar::Spatial;
use crate::model::spatial::{constant3, yaw_pitch_roll, Motion, RigidBodyInertia};

/// Barycentre and attitude of one frame.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct FrameOutputs<T: Spatial = f64> {
    /// World position of the centre of mass (m).
    pub x: T,
    pub y: T,
    pub z: T,
    /// z̈ of the centre of mass, gravity not included (m/s²).
    pub az: T,
    /// ż of the centre of mass (m/s).
    pub vz: T,
    /// z-y-x Euler angles (rad): roll positive left side up, pitch positive nose down.
    pub roll: T,
    pub pitch: T,
    pub yaw: T,
}

/// One wheel-leg's cylinders.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct LegOutputs {
    pub lift_length: f64,
    pub drop_length: f64,
    /// Cylinder forces (N, push > 0) from the tyre load and the leg's weight (MODEL.md §4.4);
    /// with force-driven legs the forces that hold the leg still relative to the rear frame
    /// (`Chassis::holding_forces`).
    pub lift_force: f64,
    pub drop_force: f64,
    /// L̇1, L̇2 (m/s).
    #[serde(default)]
    pub lift_rate: f64,
    #[serde(default)]
    pub drop_rate: f64,
}

/// One wheel's contact.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct WheelOutputs {
    /// Sum of the normal forces of the wheel's contacts (N).
    pub normal_force: f64,
    /// Whether the wheel carries load.
    pub contact: bool,
    /// World position of the wheel centre (m).
    pub centre: Vector3<f64>,
    /// Torque the drive applies to the wheel (N·m): what the ideal speed control needs, or
    /// the `wheel[i].driveTorque` input with the torque drive.
    pub drive_torque: f64,
    /// The wheel's spin relative to its carrier (rad/s; `drive.mode` = torque, else 0).
    #[serde(default)]
    pub angular_velocity: f64,
    /// Height of the surface (every layer and the obstacle) directly below the wheel centre (m).
    pub ground_height: f64,
}

/// Every output of issue 3.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ChassisOutputs {
    pub front_frame: FrameOutputs,
    pub rear_frame: FrameOutputs,
    /// Articulation joint angles (rad); `joint_pitch` = −ψ of MODEL.md §5.3.
    pub joint_yaw: f64,
    pub joint_pitch: f64,
    pub joint_roll: f64,
    /// Forward speed of J along the rear frame's heading (m/s).
    pub speed: f64,
    /// Legs in leg order (front-left, front-right, rear-left, rear-right).
    pub legs: [LegOutputs; LEG_COUNT],
    /// Wheels: front-left, front-right, then the legs' wheels in leg order.
    pub wheels: [WheelOutputs; WHEEL_COUNT],
    /// Distance travelled by J (m) and the leg schedule's clock (s).
    pub distance: f64,
    pub schedule_time: f64,
    /// Whole-body vibration since the start (ISO 2631-1): the seat's axes, then the front and
    /// the rear frame's barycentre along their z axes (see [`Chassis::comfort_input`]).
    pub comfort: MeterValues,
    /// World position (m) and velocity (m/s) of the crane mount.
    #[serde(default)]
    pub crane_mount_position: Vector3<f64>,
    #[serde(default)]
    pub crane_mount_velocity: Vector3<f64>,
    /// (ΣN_left − ΣN_right)/ΣN over the six tyres, left = wheels 1, 3, 5 (issue 13); 0 while no
    /// tyre touches.
    pub lateral_load_transfer: f64,
}

/// (ΣN_left − ΣN_right)/ΣN, the left wheels being the even indices (front-left, legs 1 and 3).
pub(crate) fn lateral_load_transfer<T: Spatial>(normal_forces: &[T; WHEEL_COUNT]) -> T {
    let (mut left, mut right) = (T::zero(), T::zero());
    for pair in normal_forces.chunks_exact(2) {
        if let [l, r] = pair {
            left += *l;
            right += *r;
        }
    }
    let total = left + right;
    if total > 0.0 {
        (left - right) / total
    } else {
        T::zero()
    }
}

/// The acceleration of the body point `point` (body axes, from the body origin J) in body axes,
/// gravity not included: v̇ + ω×v + α×r + ω×(ω×r) from the body's spatial velocity (ω, v) and
/// acceleration (α, v̇) in body coordinates.
pub(crate) fn point_acceleration<T: Spatial>(
    velocity: &Motion<T>,
    acceleration: &Motion<T>,
    point: &Vector3<T>,
) -> Vector3<T> {
    let omega = &velocity.angular;
    acceleration.linear
        + omega.cross(&velocity.linear)
        + acceleration.angular.cross(point)
        + omega.cross(&omega.cross(point))
}

/// The spatial accelerations of the rear and the front frame (each in its own coordinates)
/// from an evaluation's ν̇.
pub(crate) fn frame_accelerations<T: Spatial>(
    evaluation: &Evaluation<T>,
) -> (Motion<T>, Motion<T>) {
    let frames = &evaluation.frames;
    let nu_dot = &evaluation.accelerations;
    let rear_acceleration = Motion::new(
        nu_dot.fixed_rows::<3>(0).into_owned(),
        nu_dot.fixed_rows::<3>(3).into_owned(),
    );
    let [_, _, _, _, _, _, pitch_acceleration, roll_acceleration]: [T; 8] = (*nu_dot).into();
    let joint_acceleration = Motion::new(
        frames.pitch_axis * pitch_acceleration + Vector3::x() * roll_acceleration,
        Vector3::zeros(),
    );
    let front_acceleration = rear_acceleration.in_rotated_frame(&frames.joint_rotation)
        + joint_acceleration
        + frames.front_bias_acceleration;
    (rear_acceleration, front_acceleration)
}

pub(crate) fn frame_outputs<T: Spatial>(
    position: &Vector3<T>,
    rotation: &Matrix3<T>,
    inertia: &RigidBodyInertia,
    velocity: &Motion<T>,
    acceleration: &Motion<T>,
) -> FrameOutputs<T> {
    let c = &constant3::<T>(&inertia.com);
    let centre = position + rotation * c;
    let omega = &velocity.angular;
    let local = point_acceleration(velocity, acceleration, c);
    let (yaw, pitch, roll) = yaw_pitch_roll(rotation);
    FrameOutputs {
        x: centre.x,
        y: centre.y,
        z: centre.z,
        az: (rotation * local).z,
        vz: (rotation * (velocity.linear + omega.cross(c))).z,
        roll,
        pitch,
        yaw,
    }
}

impl Chassis {
    /// The outputs at `state` (the steering joint assumed at rest). The evaluation a step left
    /// in the state's cache is reused when it belongs to this state, these inputs and a joint
    /// at rest; otherwise the model is evaluated.
    pub fn outputs(
        &self,
        state: &ChassisState,
        inputs: &ChassisInputs,
    ) -> Result<ChassisOutputs, ChassisError> {
        self.with_evaluation(state, inputs, |evaluation| {
            self.outputs_from(state, evaluation)
        })
    }

    /// [`Self::outputs`] written into `outputs` (a caller that keeps them saves the moves of
    /// ≈ 1 kB through the `Result`); on error `outputs` is unchanged.
    pub fn outputs_into(
        &self,
        state: &ChassisState,
        inputs: &ChassisInputs,
        outputs: &mut ChassisOutputs,
    ) -> Result<(), ChassisError> {
        self.with_evaluation(state, inputs, |evaluation| {
            *outputs = self.outputs_from(state, evaluation);
        })
    }

    /// Runs `use_it` on the evaluation at `state` with the steering joint at rest: the cached
    /// one when it matches, else a new one.
    pub(super) fn with_evaluation<T>(
        &self,
        state: &ChassisState,
        inputs: &ChassisInputs,
        use_it: impl FnOnce(&Evaluation) -> T,
    ) -> Result<T, ChassisError> {
        match &state.cache {
            Some(cache) if cache.matches(state, 0.0, inputs) => Ok(use_it(&cache.evaluation)),
            cached => {
                // One copy of the cached evaluation (its leg poses seed this one), not of the
                // whole cache first.
                let mut work = match cached {
                    Some(cache) => cache.evaluation,
                    None => Evaluation::blank(self),
                };
                self.evaluate(&state.configuration, 0.0, inputs, &mut work)?;
                Ok(use_it(&work))
            }
        }
    }

    fn outputs_from(&self, state: &ChassisState, evaluation: &Evaluation) -> ChassisOutputs {
        let p = &self.parameters;
        let configuration = &state.configuration;
        let frames = &evaluation.frames;
        let (rear_acceleration, front_acceleration) = frame_accelerations(evaluation);
        let rear_frame = frame_outputs(
            &configuration.joint_position,
            &frames.rear_rotation,
            &self.rear_inertia,
            &frames.rear_velocity,
            &rear_acceleration,
        );
        let front_frame = frame_outputs(
            &configuration.joint_position,
            &frames.front_rotation,
            &self.front_inertia,
            &frames.front_velocity,
            &front_acceleration,
        );
        let geometry = &p.leg_geometry;
        let gravity_world = Vector3::new(0.0, 0.0, -p.gravity);
        let gravity_rear = frames.rear_rotation.tr_mul(&gravity_world);
        let holding = self.evaluated_holding_forces(evaluation);
        let legs = std::array::from_fn(|leg| {
            let (Some(mount), Some(motion)) = (self.legs.get(leg), evaluation.legs.get(leg)) else {
                return LegOutputs::default();
            };
            if p.leg_mode == super::parameters::LegMode::Force {
                let force = holding
                    .and_then(|forces| forces.get(leg).copied())
                    .unwrap_or_else(|| Vector2::new(f64::NAN, f64::NAN));
                return LegOutputs {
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
                .unwrap_or_default();
            let wheel_force = mount.to_leg_vector(&frames.rear_rotation.tr_mul(&ground));
            let gravity = mount.to_leg_vector(&gravity_rear);
            let lengths = Vector2::new(motion.lengths.lift, motion.lengths.drop);
            let rates = Vector2::new(motion.rates.lift, motion.rates.drop);
            let (lift_force, drop_force) = cylinder_forces(
                geometry,
                &p.leg_inertia,
                &motion.pose,
                lengths,
                rates,
                Vector2::zeros(),
                wheel_force,
                gravity,
            );
            LegOutputs {
                lift_length: motion.lengths.lift,
                drop_length: motion.lengths.drop,
                lift_force,
                drop_force,
                lift_rate: motion.rates.lift,
                drop_rate: motion.rates.drop,
            }
        });
        let spins = self.relative_wheel_spins(configuration, frames, &evaluation.wheels);
        let wheels = std::array::from_fn(|wheel| {
            let normal_force = evaluation.normal_forces.get(wheel).copied().unwrap_or(0.0);
            let centre = evaluation
                .wheels
                .get(wheel)
                .map_or_else(Vector3::zeros, |w| w.centre);
            WheelOutputs {
                normal_force,
                contact: normal_force > 0.0,
                centre,
                drive_torque: evaluation.drive_torques.get(wheel).copied().unwrap_or(0.0),
                angular_velocity: spins.get(wheel).copied().unwrap_or(0.0),
                ground_height: self.terrain.height_on(&self.ground, centre.x, centre.y),
            }
        });
        let (crane_mount_position, crane_mount_velocity) =
            self.crane_mount_motion(configuration, frames);
        let (schedule_time, _) =
            self.schedule_clock(configuration.time, configuration.distance, evaluation.speed);
        ChassisOutputs {
            front_frame,
            rear_frame,
            joint_yaw: configuration.joint_yaw,
            joint_pitch: configuration.joint_pitch,
            joint_roll: configuration.joint_roll,
            speed: evaluation.speed,
            legs,
            wheels,
            distance: configuration.distance,
            schedule_time,
            comfort: state.comfort.values(),
            crane_mount_position,
            crane_mount_velocity,
            lateral_load_transfer: lateral_load_transfer(&evaluation.normal_forces),
        }
    }

    /// Total mechanical energy (J): kinetic energy of both frames (and of the wheel spins with
    /// the torque drive), gravity (z = 0 reference), the tyre springs ½·k·δ² of every contact
    /// and the springs of engaged joint stops. Kinematic leg motion is prescribed and massless,
    /// so it does no work only when the legs are locked; force-driven legs add their bodies'
    /// kinetic and potential energy and their end-stop springs.
    pub fn mechanical_energy(
        &self,
        state: &ChassisState,
        inputs: &ChassisInputs,
    ) -> Result<f64, ChassisError> {
        let p = &self.parameters;
        self.with_evaluation(state, inputs, |evaluation| {
            let frames = &evaluation.frames;
            // The rear frame's own body: without the leg bodies with force-driven legs, whose
            // energy is added below (the same numbers as `rear_inertia` otherwise).
            let rear = &self.rear_body_inertia;
            let kinetic = rear.kinetic_energy(&frames.rear_velocity)
                + self.front_inertia.kinetic_energy(&frames.front_velocity);
            let height = |rotation: &Matrix3<f64>, inertia: &RigidBodyInertia| {
                (state.configuration.joint_position + rotation * inertia.com).z
            };
            let potential = p.gravity
                * (rear.mass * height(&frames.rear_rotation, rear)
                    + self.front_inertia.mass
                        * height(&frames.front_rotation, &self.front_inertia));
            let legs = if p.leg_mode == super::parameters::LegMode::Force {
                self.force_leg_energy(&state.configuration, frames, &evaluation.legs)
            } else {
                0.0
            };
            kinetic
                + potential
                + evaluation.spring_energy
                + self.port_and_stop_energy(&state.configuration)
                + legs
        })
    }
}
