//! Equations of motion M(q)·ν̇ = Q(t, q, ν) − C(q, ν) of the two-body tree.
//!
//! With both body frames at J, the body Jacobians are J_R = [1₆ | 0] and
//! J_F = [X_FR | S_pitch | S_roll] (X_FR the pure rotation rear → front, S the joint axes in front
//! coordinates). Then M = J_Rᵀ·I_R·J_R + J_Fᵀ·I_F·J_F (the composite-rigid-body result for this
//! tree) and the generalized force is the projection of each body's net wrench
//! (external − Newton–Euler bias, Featherstone's RNEA with ν̇ = 0). M is solved by a fixed-size
//! Cholesky factorization.

use nalgebra::{Quaternion, SVector, UnitQuaternion, Vector3};

use super::force_legs::{ForceLegScalar, LegDynamics};
use super::kinematics::{frames, Carrier, Frames, Wheel};
use super::legs::LegMotion;
use super::model::{Chassis, LEG_COUNT, WHEEL_COUNT};
use super::parameters::{EndStop, LegMode};
use super::state::{assemble, ChassisInputs, ChassisState, Configuration, Cylinders};
use super::ChassisError;
use crate::model::leg::{LegJacobian, LegPose};
use crate::model::scalar::Dual64;
use crate::model::scalar::{constant, Spatial};
use crate::model::spatial::{constant3, Force};
use crate::model::terrain::{GroundScalar, SEGMENTS};
use crate::model::tyre::contact_force;

pub(crate) type Velocities<T = f64> = SVector<T, 8>;

/// The scalar the chassis evaluation runs on: `f64` for the simulation, `Dual64` for its exact
/// partial derivatives. Its items are where the two differ: the `f64` evaluation keeps its pose
/// cache and its nalgebra calls bit for bit; the dual one computes every pose. (The force-driven
/// legs are the same generic code for both; where they differ, their linear solves, is
/// `ForceLegScalar`, `force_legs/solve.rs`.)
pub(crate) trait ChassisScalar: GroundScalar + ForceLegScalar {
    /// A leg at rest in the neutral pose.
    fn neutral_leg_motion(chassis: &Chassis) -> LegMotion<Self>;
    /// The leg's pose and Jacobian for cylinder lengths.
    fn leg_pose(chassis: &Chassis, lengths: Cylinders<Self>) -> (LegPose<Self>, LegJacobian<Self>);
    /// The terrain-following leg `leg` at distance `distance` and speed `speed`.
    fn terrain_following(
        chassis: &Chassis,
        leg: usize,
        distance: Self,
        speed: Self,
        motion: &mut LegMotion<Self>,
        reuse: bool,
    );
    /// q̇ = q ⊗ (0, ω)/2 for the rear frame's body angular velocity ω.
    fn quaternion_rate(q: &UnitQuaternion<Self>, omega: &Vector3<Self>) -> Quaternion<Self>;
}

impl ChassisScalar for f64 {
    #[inline(always)]
    fn neutral_leg_motion(chassis: &Chassis) -> LegMotion {
        chassis.neutral_leg_motion()
    }
    #[inline(always)]
    fn leg_pose(chassis: &Chassis, lengths: Cylinders) -> (LegPose, LegJacobian) {
        chassis.leg_pose(lengths)
    }
    #[inline(always)]
    fn terrain_following(
        chassis: &Chassis,
        leg: usize,
        distance: f64,
        speed: f64,
        motion: &mut LegMotion,
        reuse: bool,
    ) {
        chassis.terrain_following(leg, distance, speed, motion, reuse);
    }
    #[inline(always)]
    fn quaternion_rate(q: &UnitQuaternion<f64>, omega: &Vector3<f64>) -> Quaternion<f64> {
        (q.quaternion() * Quaternion::from_imag(*omega)) * 0.5
    }
}

impl ChassisScalar for Dual64 {
    fn neutral_leg_motion(chassis: &Chassis) -> LegMotion<Dual64> {
        let p = &chassis.parameters;
        let lengths = Cylinders {
            lift: Dual64::from(p.neutral_lift_length),
            drop: Dual64::from(p.neutral_drop_length),
        };
        let (pose, jacobian) = Self::leg_pose(chassis, lengths);
        let zero = Dual64::from(0.0);
        LegMotion {
            lengths,
            rates: Cylinders {
                lift: zero,
                drop: zero,
            },
            pose,
            jacobian,
            pushing_stop: (false, false),
        }
    }
    fn leg_pose(
        chassis: &Chassis,
        lengths: Cylinders<Dual64>,
    ) -> (LegPose<Dual64>, LegJacobian<Dual64>) {
        chassis
            .leg_kinematics
            .pose_and_jacobian(lengths.lift, lengths.drop)
    }
    fn terrain_following(
        chassis: &Chassis,
        leg: usize,
        distance: Dual64,
        speed: Dual64,
        motion: &mut LegMotion<Dual64>,
        _reuse: bool,
    ) {
        chassis.terrain_following_dual(leg, distance, speed, motion);
    }
    fn quaternion_rate(q: &UnitQuaternion<Dual64>, omega: &Vector3<Dual64>) -> Quaternion<Dual64> {
        // (w, v) ⊗ (0, ω) = (−v·ω, w·ω + v × ω).
        let c = &q.as_ref().coords;
        let (w, v) = (c.w, Vector3::new(c.x, c.y, c.z));
        let half = Dual64::from(0.5);
        let imaginary = (omega * w + v.cross(omega)) * half;
        Quaternion::new(-v.dot(omega) * half, imaginary.x, imaginary.y, imaginary.z)
    }
}

/// Everything computed at one instant: kinematics, contacts, forces and accelerations. It is
/// a workspace written in place by [`Chassis::evaluate`]; its leg motions double as the pose cache
/// of the next evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Evaluation<T: Spatial = f64> {
    pub frames: Frames<T>,
    pub legs: [LegMotion<T>; LEG_COUNT],
    /// Whether `legs[i].pose` and `.jacobian` belong to `legs[i].lengths`.
    pub poses_valid: bool,
    pub wheels: [Wheel<T>; WHEEL_COUNT],
    /// Σ ½·k·δ² over every contact (J).
    pub spring_energy: T,
    /// Per wheel, the gap of every terrain segment (m, negative while it penetrates): the
    /// switching functions of touchdown and lift-off (the step locates touchdowns, and
    /// lift-offs of an undamped tyre).
    pub gaps: [[f64; SEGMENTS]; WHEEL_COUNT],
    /// Sum of the contacts' normal forces per wheel (N).
    pub normal_forces: [T; WHEEL_COUNT],
    /// Total ground force on each wheel (world, N).
    pub ground_forces: [Vector3<T>; WHEEL_COUNT],
    /// Torque each wheel's drive applies (N·m).
    pub drive_torques: [T; WHEEL_COUNT],
    /// Moment of each wheel's ground forces about its centre (world, N·m; `drive.mode` =
    /// torque only, zero otherwise): its axial part drives the wheel's spin.
    pub tyre_moments: [Vector3<T>; WHEEL_COUNT],
    /// ω̇ of each wheel's spin (rad/s², `drive.mode` = torque; 0 otherwise).
    pub spin_accelerations: [T; WHEEL_COUNT],
    /// Q − C: the generalized forces (external, joint stops, minus velocity terms).
    pub generalized_forces: Velocities<T>,
    /// ν̇.
    pub accelerations: Velocities<T>,
    /// The force-driven legs' dynamics (`legs.mode` = force; zero otherwise).
    pub leg_dynamics: [LegDynamics<T>; LEG_COUNT],
    /// Forward speed of J along the rear frame's heading (m/s).
    pub speed: T,
}

impl<T: ChassisScalar> Evaluation<T> {
    /// A workspace before the first evaluation (legs in the neutral pose, no cached poses).
    pub(crate) fn blank(chassis: &Chassis) -> Self {
        let zero = T::zero();
        let zero3 = Vector3::from_element(zero);
        let still = crate::model::spatial::Motion::new(zero3, zero3);
        Self {
            frames: Frames {
                rear_rotation: nalgebra::Matrix3::from_element(zero),
                joint_rotation: nalgebra::Matrix3::from_element(zero),
                front_rotation: nalgebra::Matrix3::from_element(zero),
                rear_velocity: still,
                front_velocity: still,
                front_bias_acceleration: still,
                pitch_axis: zero3,
            },
            legs: [T::neutral_leg_motion(chassis); LEG_COUNT],
            poses_valid: false,
            wheels: [Wheel {
                carrier: Default::default(),
                centre: zero3,
                velocity: zero3,
                heading: nalgebra::Vector2::from_element(zero),
                axle: zero3,
            }; WHEEL_COUNT],
            spring_energy: zero,
            gaps: [[f64::INFINITY; SEGMENTS]; WHEEL_COUNT],
            normal_forces: [zero; WHEEL_COUNT],
            ground_forces: [zero3; WHEEL_COUNT],
            drive_torques: [zero; WHEEL_COUNT],
            tyre_moments: [zero3; WHEEL_COUNT],
            spin_accelerations: [zero; WHEEL_COUNT],
            generalized_forces: Velocities::from_element(zero),
            accelerations: Velocities::from_element(zero),
            leg_dynamics: [LegDynamics::default(); LEG_COUNT],
            speed: zero,
        }
    }
}

/// Torque of an end stop at `angle`, `rate` (zero while inside the limits).
fn end_stop_torque<T: Spatial>(stop: &EndStop, angle: T, rate: T) -> T {
    if !stop.enabled || angle.abs() <= stop.limit {
        return T::zero();
    }
    let excess = angle - stop.limit.copysign(angle.value());
    excess * -stop.stiffness - rate * stop.damping
}

impl Chassis {
    /// Evaluates the model at `state` with the prescribed yaw rate `yaw_rate` into `work`. Fails
    /// when the state has left the model's validity (non-finite, flipped, a wheel deeper than its
    /// radius); `work` then holds a partial evaluation (its pose cache stays consistent).
    pub(crate) fn evaluate<T: ChassisScalar>(
        &self,
        state: &Configuration<T>,
        yaw_rate: T,
        inputs: &ChassisInputs<T>,
        work: &mut Evaluation<T>,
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

        // g = (0, 0, −g) in each frame's coordinates: Rᵀ·g is −g times R's third row (the
        // products with g's zeros left out; the same numbers up to the sign of a zero).
        let minus_g = constant::<T>(-p.gravity);
        let gravity_in = |rotation: &nalgebra::Matrix3<T>| {
            Vector3::new(rotation.m31, rotation.m32, rotation.m33) * minus_g
        };
        let (rear_gravity, front_gravity) = (
            gravity_in(&work.frames.rear_rotation),
            gravity_in(&work.frames.front_rotation),
        );
        let rear_world_to_body = frames.rear_rotation.transpose();
        let front_world_to_body = frames.front_rotation.transpose();
        // Tyre wrenches about J in world coordinates per carrier (front, rear), rotated into
        // body coordinates once.
        let mut world_wrenches = [Force::zero(); 2];
        // With force-driven legs, each leg wheel's wrench acts on its leg body instead.
        let force_legs = p.leg_mode == LegMode::Force;
        let mut leg_world_wrenches = [Force::zero(); LEG_COUNT];
        // The ground's kind and the drive are fixed per run: one loop for each pair, without
        // their tests at every wheel and contact.
        let tyres = (&mut world_wrenches, &mut leg_world_wrenches);
        let spring_energy = match (
            self.ground.is_flat(),
            p.drive == crate::model::tyre::Drive::Torque,
        ) {
            (true, false) => self.tyre_wrenches::<T, true, false>(state, inputs, work, tyres),
            (true, true) => self.tyre_wrenches::<T, true, true>(state, inputs, work, tyres),
            (false, false) => self.tyre_wrenches::<T, false, false>(state, inputs, work, tyres),
            (false, true) => self.tyre_wrenches::<T, false, true>(state, inputs, work, tyres),
        }?;
        let frames = &work.frames;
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
            &constant3(&rear_inertia.com),
            &(rear_gravity * constant::<T>(rear_inertia.mass)),
        ) + Force::new(
            rear_world_to_body * rear_tyres.moment,
            rear_world_to_body * rear_tyres.force,
        );
        if let Some(crane) = self.crane_wrench(frames, inputs) {
            rear_wrench += crane;
        }
        let front_wrench = Force::at_point(
            &constant3(&self.front_inertia.com),
            &(front_gravity * constant::<T>(self.front_inertia.mass)),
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
                &rear_gravity,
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
        if !accelerations.iter().all(|a| a.is_all_finite()) {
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

    /// The six wheels' contacts and tyre forces (MODEL.md §6): per wheel the normal force, the
    /// ground force, the drive torque and (`SPINNING`: the torque drive) the ground moment about
    /// its centre, into `work`; each wheel's wrench about J (world) added to its carrier's
    /// (`tyres.0` = [front, rear]) or, with force-driven legs, to its leg's (`tyres.1`). `FLAT`:
    /// the paper's flat ground (the planar contact, bit for bit the same as through
    /// `for_each_contact_on`). Returns Σ ½·k·δ² over the contacts.
    #[inline(always)]
    fn tyre_wrenches<T: ChassisScalar, const FLAT: bool, const SPINNING: bool>(
        &self,
        state: &Configuration<T>,
        inputs: &ChassisInputs<T>,
        work: &mut Evaluation<T>,
        tyres: (&mut [Force<T>; 2], &mut [Force<T>; LEG_COUNT]),
    ) -> Result<T, ChassisError> {
        let p = &self.parameters;
        let (world_wrenches, leg_world_wrenches) = tyres;
        let force_legs = p.leg_mode == LegMode::Force;
        let mut spring_energy = T::zero();
        let radius = p.tyre.radius;
        let half_stiffness = 0.5 * p.tyre.vertical_stiffness;
        let mut too_deep = false;
        // Each wheel's circumferential speed: the drive speed, or its own spin (torque drive).
        let drive_speeds = self.drive_speeds(state, inputs);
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
            .zip(work.tyre_moments.iter_mut().zip(drive_speeds.iter()))
            .enumerate()
        {
            // On flat ground the obstacle's height alone, inlined as before issue 13 (through
            // `height_on`, called out of line, it cost 3.5 % of P3's instructions).
            let (centre_x, centre_y) = (wheel.centre.x.value(), wheel.centre.y.value());
            let surface = if FLAT {
                self.terrain.height(centre_x, centre_y)
            } else {
                self.terrain.height_on(&self.ground, centre_x, centre_y)
            };
            let clearance = wheel.centre.z.value() - surface;
            if clearance.is_nan() || clearance <= 0.0 {
                return Err(ChassisError::invalid(
                    state.time,
                    "a wheel centre has sunk below the terrain surface",
                ));
            }
            let [front, rear] = &mut *world_wrenches;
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
            *normal_sum = T::zero();
            *ground_sum = Vector3::zeros();
            *torque_sum = T::zero();
            *moment_sum = Vector3::zeros();
            let visit = |contact: &crate::model::terrain::Contact<T>| {
                too_deep |= contact.depth >= radius;
                spring_energy += contact.depth * half_stiffness * contact.depth;
                let tyre = contact_force(&p.tyre, p.drive, contact, &wheel.velocity, *drive_speed);
                *normal_sum += tyre.normal_force;
                *ground_sum += tyre.force;
                *torque_sum += tyre.drive_torque;
                if SPINNING {
                    *moment_sum += (contact.point - wheel.centre).cross(&tyre.force);
                }
                wrench.moment += (contact.point - state.joint_position).cross(&tyre.force);
                wrench.force += tyre.force;
            };
            if FLAT {
                self.terrain.for_each_contact_with_gaps(
                    &wheel.centre,
                    &wheel.heading,
                    radius,
                    gaps,
                    visit,
                );
            } else {
                self.terrain.for_each_contact_on(
                    &self.ground,
                    &wheel.centre,
                    &wheel.heading,
                    &wheel.axle,
                    radius,
                    gaps,
                    visit,
                );
            }
            if too_deep {
                return Err(ChassisError::invalid(
                    state.time,
                    "a wheel penetrates deeper than its radius",
                ));
            }
        }
        Ok(spring_energy)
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
    pub(crate) fn packed_derivative<T: ChassisScalar>(
        state: &Configuration<T>,
        evaluation: &Evaluation<T>,
    ) -> [T; super::state::PACKED] {
        let quaternion_rate =
            T::quaternion_rate(&state.rear_orientation, &state.rear_angular_velocity);
        let rates = evaluation.legs.map(|motion| motion.rates);
        let zero = T::zero();
        let leg_rates = std::array::from_fn(|leg| {
            let (Some(coordinates), Some(dynamics)) = (
                state.leg_coordinates.get(leg),
                evaluation.leg_dynamics.get(leg),
            ) else {
                return super::state::LegCoordinates {
                    theta1: zero,
                    phi: zero,
                    theta1_rate: zero,
                    phi_rate: zero,
                };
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

#[cfg(test)]
mod trace_tests {
    use super::super::parameters::{ChassisParameters, LegClock, LegMode};
    use super::super::state::ChassisInputs;
    use super::Chassis;
    use crate::model::terrain::Obstacle;
    use std::hash::{DefaultHasher, Hash, Hasher};

    /// Every output's hash (bit for bit, through their shortest round-trip decimal form) at
    /// every 7.5 ms point of 15 s at 0.42 m/s over the paper's obstacle with legs `leg_mode`,
    /// and the pitch peak.
    fn output_trace(leg_mode: LegMode) -> (u64, f64) {
        let speed = 0.42;
        let parameters = ChassisParameters {
            obstacle: Obstacle {
                height: 0.1,
                start_x: speed * 3.8 + 0.0478,
                ..Obstacle::default()
            },
            leg_mode,
            leg_clock: LegClock::Distance,
            ..ChassisParameters::default()
        };
        let chassis = Chassis::new(&parameters).unwrap_or_else(|e| panic!("{e}"));
        let inputs = ChassisInputs::driving(speed);
        let mut state = chassis
            .equilibrium(&inputs)
            .unwrap_or_else(|e| panic!("{e}"));
        let mut hasher = DefaultHasher::new();
        let first = chassis
            .outputs(&state, &inputs)
            .unwrap_or_else(|e| panic!("{e}"));
        let mut peak: f64 = 0.0;
        for _ in 0..2000 {
            chassis
                .advance(&mut state, &inputs, 0.0075)
                .unwrap_or_else(|e| panic!("{e}"));
            let out = chassis
                .outputs(&state, &inputs)
                .unwrap_or_else(|e| panic!("{e}"));
            format!("{out:?}").hash(&mut hasher);
            peak = peak.max((out.joint_pitch - first.joint_pitch).abs());
        }
        (hasher.finish(), peak)
    }

    /// A measurement, not a check: P3's output trace hash and pitch peak (wheel-schedule legs on
    /// the distance clock), and the same run with terrain-following legs (legs.mode = 4), to
    /// compare a build before and after a refactor that must keep the results bit-identical.
    /// Run: `cargo test --release -p fmu --lib p3_output_trace_hash -- --ignored --nocapture`.
    #[test]
    #[ignore = "a measurement: prints P3's output trace hash"]
    fn p3_output_trace_hash() {
        for (name, mode) in [
            ("P3", LegMode::ScheduleWheel),
            ("terrain-following", LegMode::TerrainFollowing),
        ] {
            let (hash, peak) = output_trace(mode);
            println!(
                "{name} trace hash {hash:016x}, peak pitch {:.6} deg",
                peak.to_degrees()
            );
        }
    }
}
