//! Equations of motion M(q)·ν̇ = Q(t, q, ν) − C(q, ν) of the two-body tree.
//!
//! With both body frames at J, the body Jacobians are J_R = [1₆ | 0] and
//! J_F = [X_FR | S_pitch | S_roll] (X_FR the pure rotation rear → front, S the joint axes in front
//! coordinates). Then M = J_Rᵀ·I_R·J_R + J_Fᵀ·I_F·J_F (the composite-rigid-body result for this
//! tree) and the generalized force is the projection of each body's net wrench
//! (external − Newton–Euler bias, Featherstone's RNEA with ν̇ = 0). M is solved by a fixed-size
//! Cholesky factorization.

use nalgebra::{SVector, Vector3};

use super::force_legs::LegDynamics;
use super::kinematics::{frames, Carrier, Frames, Wheel};
use super::legs::LegMotion;
use super::model::{Chassis, LEG_COUNT, WHEEL_COUNT};
use super::parameters::{EndStop, LegMode};
use super::state::{assemble, ChassisInputs, ChassisState, Configuration, Packed};
use super::ChassisError;
use crate::model::spatial::Force;
use crate::model::terrain::SEGMENTS;
use crate::model::tyre::contact_force;

pub(crate) type Velocities = SVector<f64, 8>;

/// Everything computed at one instant: kinematics, contacts, forces and accelerations. It is
/// a workspace written in place by [`Chassis::evaluate`]; its leg motions double as the pose cache
/// of the next evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Evaluation {
    pub frames: Frames,
    pub legs: [LegMotion; LEG_COUNT],
    /// Whether `legs[i].pose` and `.jacobian` belong to `legs[i].lengths`.
    pub poses_valid: bool,
    pub wheels: [Wheel; WHEEL_COUNT],
    /// Σ ½·k·δ² over every contact (J).
    pub spring_energy: f64,
    /// Per wheel, the gap of every terrain segment (m, negative while it penetrates): the
    /// switching functions of touchdown and lift-off (the step locates touchdowns, and
    /// lift-offs of an undamped tyre).
    pub gaps: [[f64; SEGMENTS]; WHEEL_COUNT],
    /// Sum of the contacts' normal forces per wheel (N).
    pub normal_forces: [f64; WHEEL_COUNT],
    /// Total ground force on each wheel (world, N).
    pub ground_forces: [Vector3<f64>; WHEEL_COUNT],
    /// Torque each wheel's drive applies (N·m).
    pub drive_torques: [f64; WHEEL_COUNT],
    /// Moment of each wheel's ground forces about its centre (world, N·m; `drive.mode` =
    /// torque only, zero otherwise): its axial part drives the wheel's spin.
    pub tyre_moments: [Vector3<f64>; WHEEL_COUNT],
    /// ω̇ of each wheel's spin (rad/s², `drive.mode` = torque; 0 otherwise).
    pub spin_accelerations: [f64; WHEEL_COUNT],
    /// Q − C: the generalized forces (external, joint stops, minus velocity terms).
    pub generalized_forces: Velocities,
    /// ν̇.
    pub accelerations: Velocities,
    /// The force-driven legs' dynamics (`legs.mode` = force; default otherwise).
    pub leg_dynamics: [LegDynamics; LEG_COUNT],
    /// Forward speed of J along the rear frame's heading (m/s).
    pub speed: f64,
}

impl Evaluation {
    /// A workspace before the first evaluation (legs in the neutral pose, no cached poses).
    pub(crate) fn blank(chassis: &Chassis) -> Self {
        Self {
            frames: Frames::default(),
            legs: [chassis.neutral_leg_motion(); LEG_COUNT],
            poses_valid: false,
            wheels: [Wheel::default(); WHEEL_COUNT],
            spring_energy: 0.0,
            gaps: [[f64::INFINITY; SEGMENTS]; WHEEL_COUNT],
            normal_forces: [0.0; WHEEL_COUNT],
            ground_forces: [Vector3::zeros(); WHEEL_COUNT],
            drive_torques: [0.0; WHEEL_COUNT],
            tyre_moments: [Vector3::zeros(); WHEEL_COUNT],
            spin_accelerations: [0.0; WHEEL_COUNT],
            generalized_forces: Velocities::zeros(),
            accelerations: Velocities::zeros(),
            leg_dynamics: [LegDynamics::default(); LEG_COUNT],
            speed: 0.0,
        }
    }
}

/// Torque of an end stop at `angle`, `rate` (zero while inside the limits).
fn end_stop_torque(stop: &EndStop, angle: f64, rate: f64) -> f64 {
    if !stop.enabled || angle.abs() <= stop.limit {
        return 0.0;
    }
    let excess = angle - stop.limit.copysign(angle);
    -stop.stiffness * excess - stop.damping * rate
}

impl Chassis {
    /// Evaluates the model at `state` with the prescribed yaw rate `yaw_rate` into `work`. Fails
    /// when the state has left the model's validity (non-finite, flipped, a wheel deeper than its
    /// radius); `work` then holds a partial evaluation (its pose cache stays consistent).
    pub(crate) fn evaluate(
        &self,
        state: &Configuration,
        yaw_rate: f64,
        inputs: &ChassisInputs,
        work: &mut Evaluation,
    ) -> Result<(), ChassisError> {
        let p = &self.parameters;
        work.frames = frames(state, yaw_rate);
        let frames = &work.frames;
        if frames.rear_rotation.m33 <= 0.0 || frames.front_rotation.m33 <= 0.0 {
            return Err(ChassisError::invalid(
                state.time,
                "a frame has flipped over",
            ));
        }
        let rear_heading =
            super::kinematics::horizontal_heading(&frames.rear_rotation.column(0).into_owned());
        let joint_world_velocity = frames.rear_rotation * state.joint_velocity;
        let speed =
            joint_world_velocity.x * rear_heading.x + joint_world_velocity.y * rear_heading.y;
        self.update_leg_motions(state, speed, inputs, &mut work.legs, &mut work.poses_valid);
        self.wheels(state, frames, &rear_heading, &work.legs, &mut work.wheels);

        let gravity = Vector3::new(0.0, 0.0, -p.gravity);
        let rear_world_to_body = frames.rear_rotation.transpose();
        let front_world_to_body = frames.front_rotation.transpose();
        // Tyre wrenches about J in world coordinates per carrier (front, rear), rotated into
        // body coordinates once.
        let mut world_wrenches = [Force::default(); 2];
        // With force-driven legs, each leg wheel's wrench acts on its leg body instead.
        let force_legs = p.leg_mode == LegMode::Force;
        let mut leg_world_wrenches = [Force::default(); LEG_COUNT];
        let mut spring_energy = 0.0;
        let radius = p.tyre.radius;
        let mut too_deep = false;
        // Each wheel's circumferential speed: the drive speed, or its own spin (torque drive).
        let drive_speeds = self.drive_speeds(state, inputs);
        let spinning_wheels = p.drive == crate::model::tyre::Drive::Torque;
        for (
            index,
            (((wheel, gaps), ((normal_sum, ground_sum), torque_sum)), (moment_sum, drive_speed)),
        ) in work
            .wheels
            .iter()
            .zip(work.gaps.iter_mut())
            .zip(
                work.normal_forces
                    .iter_mut()
                    .zip(work.ground_forces.iter_mut())
                    .zip(work.drive_torques.iter_mut()),
            )
            .zip(work.tyre_moments.iter_mut().zip(drive_speeds))
            .enumerate()
        {
            // On flat ground the obstacle's height alone, inlined as before issue 13 (through
            // `height_on`, called out of line, it cost 3.5 % of P3's instructions).
            let surface = if self.ground.is_flat() {
                self.terrain.height(wheel.centre.x, wheel.centre.y)
            } else {
                self.terrain
                    .height_on(&self.ground, wheel.centre.x, wheel.centre.y)
            };
            let clearance = wheel.centre.z - surface;
            if clearance.is_nan() || clearance <= 0.0 {
                return Err(ChassisError::invalid(
                    state.time,
                    "a wheel centre has sunk below the terrain surface",
                ));
            }
            let [front, rear] = &mut world_wrenches;
            let leg_slot = if force_legs {
                index
                    .checked_sub(2)
                    .and_then(|leg| leg_world_wrenches.get_mut(leg))
            } else {
                None
            };
            let wrench = match (leg_slot, wheel.carrier) {
                (Some(slot), _) => slot,
                (None, Carrier::Front) => front,
                (None, Carrier::Rear) => rear,
            };
            *normal_sum = 0.0;
            *ground_sum = Vector3::zeros();
            *torque_sum = 0.0;
            *moment_sum = Vector3::zeros();
            self.terrain.for_each_contact_on(
                &self.ground,
                &wheel.centre,
                &wheel.heading,
                &wheel.axle,
                radius,
                gaps,
                |contact| {
                    too_deep |= contact.depth >= radius;
                    spring_energy +=
                        0.5 * p.tyre.vertical_stiffness * contact.depth * contact.depth;
                    let tyre =
                        contact_force(&p.tyre, p.drive, contact, &wheel.velocity, drive_speed);
                    *normal_sum += tyre.normal_force;
                    *ground_sum += tyre.force;
                    *torque_sum += tyre.drive_torque;
                    if spinning_wheels {
                        *moment_sum += (contact.point - wheel.centre).cross(&tyre.force);
                    }
                    wrench.moment += (contact.point - state.joint_position).cross(&tyre.force);
                    wrench.force += tyre.force;
                },
            );
            if too_deep {
                return Err(ChassisError::invalid(
                    state.time,
                    "a wheel penetrates deeper than its radius",
                ));
            }
        }
        // The torque drive: the wheels' spin accelerations and their reactions on the carriers.
        let leg_drive_wrenches = if force_legs {
            Some(&mut leg_world_wrenches)
        } else {
            None
        };
        if let Some((spins, torques)) =
            self.wheel_drives(state, inputs, work, &mut world_wrenches, leg_drive_wrenches)
        {
            work.spin_accelerations = spins;
            work.drive_torques = torques;
        }
        let [front_tyres, rear_tyres] = world_wrenches;
        // The rear frame's own body (without the leg bodies with force-driven legs; the same
        // numbers as `rear_inertia` otherwise).
        let rear_inertia = &self.rear_body_inertia;
        let mut rear_wrench = Force::at_point(
            &rear_inertia.com,
            &(rear_world_to_body * gravity * rear_inertia.mass),
        ) + Force::new(
            rear_world_to_body * rear_tyres.moment,
            rear_world_to_body * rear_tyres.force,
        );
        if let Some(crane) = self.crane_wrench(frames, inputs) {
            rear_wrench += crane;
        }
        let front_wrench = Force::at_point(
            &self.front_inertia.com,
            &(front_world_to_body * gravity * self.front_inertia.mass),
        ) + Force::new(
            front_world_to_body * front_tyres.moment,
            front_world_to_body * front_tyres.force,
        );

        // Net wrenches minus the Newton–Euler velocity terms.
        let rear_net = rear_wrench
            - frames
                .rear_velocity
                .cross_force(&rear_inertia.momentum(&frames.rear_velocity));
        let front_net = front_wrench
            - self
                .front_inertia
                .newton_euler(&frames.front_bias_acceleration, &frames.front_velocity);
        let joint = &frames.joint_rotation;
        let base_moment = rear_net.moment + joint * front_net.moment;
        let base_force = rear_net.force + joint * front_net.force;
        let pitch_torque = frames.pitch_axis.dot(&front_net.moment)
            + end_stop_torque(&p.pitch_stop, state.joint_pitch, state.joint_pitch_rate);
        let roll_torque = front_net.moment.x
            + end_stop_torque(&p.roll_stop, state.joint_roll, state.joint_roll_rate);
        let mut generalized = Velocities::from([
            base_moment.x,
            base_moment.y,
            base_moment.z,
            base_force.x,
            base_force.y,
            base_force.z,
            pitch_torque,
            roll_torque,
        ]);

        let solved = if force_legs {
            let leg_wrenches = leg_world_wrenches.map(|wrench| {
                Force::new(
                    rear_world_to_body * wrench.moment,
                    rear_world_to_body * wrench.force,
                )
            });
            self.force_leg_dynamics(
                state,
                frames,
                &(rear_world_to_body * gravity),
                &inputs.cylinder_forces,
                &leg_wrenches,
                &mut work.legs,
                &mut work.leg_dynamics,
                &mut generalized,
            )
        } else {
            self.solve_accelerations(frames, &generalized)
        };
        let accelerations = solved.ok_or_else(|| {
            ChassisError::invalid(state.time, "the mass matrix is not positive definite")
        })?;
        if !accelerations.iter().all(|a| a.is_finite()) {
            return Err(ChassisError::invalid(
                state.time,
                "non-finite accelerations",
            ));
        }
        work.spring_energy = spring_energy;
        work.generalized_forces = generalized;
        work.accelerations = accelerations;
        work.speed = speed;
        Ok(())
    }

    /// ν̇ = (ω̇_R, v̇_J, θ̈_pitch, θ̈_roll) at `state` with the steering joint at rest. Always one
    /// model evaluation (the unit of the integrator's cost; the leg poses cached in the state
    /// are reused), so benchmarks use it.
    pub fn evaluate_accelerations(
        &self,
        state: &ChassisState,
        inputs: &ChassisInputs,
    ) -> Result<[f64; 8], ChassisError> {
        let mut work = state
            .cache
            .map_or_else(|| Evaluation::blank(self), |cache| cache.evaluation);
        self.evaluate(&state.configuration, 0.0, inputs, &mut work)?;
        Ok(work.accelerations.into())
    }

    /// dy/dt of the packed state, from an evaluation at that state.
    pub(crate) fn packed_derivative(state: &Configuration, evaluation: &Evaluation) -> Packed {
        let omega = nalgebra::Quaternion::from_imag(state.rear_angular_velocity);
        let quaternion_rate = (state.rear_orientation.quaternion() * omega) * 0.5;
        let rates = evaluation.legs.map(|motion| motion.rates);
        let leg_rates = std::array::from_fn(|leg| {
            let (Some(coordinates), Some(dynamics)) = (
                state.leg_coordinates.get(leg),
                evaluation.leg_dynamics.get(leg),
            ) else {
                return Default::default();
            };
            super::state::LegCoordinates {
                theta1: coordinates.theta1_rate,
                phi: coordinates.phi_rate,
                theta1_rate: dynamics.accelerations.x,
                phi_rate: dynamics.accelerations.y,
            }
        });
        assemble(
            &(evaluation.frames.rear_rotation * state.joint_velocity),
            &quaternion_rate,
            [state.joint_pitch_rate, state.joint_roll_rate],
            evaluation.accelerations.into(),
            &rates,
            evaluation.speed,
            &evaluation.spin_accelerations,
            &leg_rates,
        )
    }
}
