//! The chassis' physical ports (issue 14): the crane mount (an external wrench and a payload on
//! the rear frame) and the wheel-torque drive (`drive.mode` = torque: a spin degree of freedom
//! per wheel driven by an input torque that reacts on the carrier frame). Every block here acts
//! only when its port is used, so the default modes evaluate exactly as before.
//!
//! The wheel's spin (docs/chassis-model.md, "Ports"): each wheel is a rotor of spin inertia J_w
//! about its axle a (the carrier's y axis) whose mass and transverse inertia are part of its
//! carrier's. The state ω is the absolute spin rate about a (ω·r is the circumferential speed
//! the Fiala slip compares with the wheel centre's, MODEL.md §6.2). Free body of the rotor: the
//! ground wrench (the contact forces F at p, the rolling-resistance moment M_rr·a), the bearing
//! (a force and a moment normal to a from the carrier) and the drive torque T·a from a motor
//! whose stator sits on the carrier. Its axial equation (Euler's, exact for a rotor symmetric
//! about a) is J_w·ω̇ = T + ((p − c) × F)·a + M_rr; the carrier then receives F at p minus the
//! axial part ((p − c) × F)·a·a of the ground moment, the reaction −T·a, and the gyroscopic
//! moment −J_w·ω·(ω_c × a) of the spin's angular momentum J_w·ω·a turning with the carrier
//! (normal to ω_c, so it does no work; without it the angular momentum drifts, test
//! `in_free_flight_the_ports_change_the_momenta_by_their_impulses`). The frame inertias
//! (MODEL.md A5) hold the wheels as rigid parts; the rotor's axial inertia comes on top of them
//! (0.4 of the rear frame's 330 kg·m² pitch inertia, 0.1 %).

use nalgebra::Vector3;

use super::dynamics::Evaluation;
use super::kinematics::{Carrier, Frames, Wheel};
use super::model::{Chassis, LEG_COUNT, WHEEL_COUNT};
use super::parameters::{EndStop, LegMode};
use super::state::{ChassisInputs, ChassisState, Configuration};
use super::ChassisError;
use crate::model::scalar::Spatial;
use crate::model::spatial::{constant3, Force};
use crate::model::terrain::SEGMENTS;
use crate::model::tyre::{contact_force, soft_sign, Drive};

/// The power flows of the model at one instant (W), for the power-consistency test and
/// diagnostics: what the ports put in, and what the tyres and the joint stops dissipate.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PowerFlows {
    /// F·v of the crane force at the mount plus τ·ω of the crane torque on the rear frame.
    pub crane: f64,
    /// Σ T_i·(ω_i − a_i·ω_carrier): the drive torques times the wheels' spin relative to their
    /// carriers (`drive.mode` = torque).
    pub drives: f64,
    /// Power the kinematic legs put in: minus the ground force times the wheel centre's
    /// velocity relative to the rear frame (zero while the legs rest).
    pub legs: f64,
    /// What the tyres dissipate (damping, slip, rolling resistance): minus the power of every
    /// ground force on the bodies and rotors, minus the rate of the tyre springs' energy.
    pub tyre_dissipation: f64,
    /// What the joint end stops' dampers dissipate.
    pub stop_dissipation: f64,
}

/// The axle a (world) and angular velocity (world) of a wheel's carrier.
fn carrier_axis_and_rate<T: Spatial>(
    frames: &Frames<T>,
    carrier: Carrier,
) -> (Vector3<T>, Vector3<T>) {
    match carrier {
        Carrier::Front => (
            frames.front_rotation.column(1).into_owned(),
            frames.front_rotation * frames.front_velocity.angular,
        ),
        Carrier::Rear => (
            frames.rear_rotation.column(1).into_owned(),
            frames.rear_rotation * frames.rear_velocity.angular,
        ),
    }
}

/// Spring energy (J) and damper dissipation (W) of an end stop at `angle`, `rate`.
fn end_stop_energy_and_dissipation(stop: &EndStop, angle: f64, rate: f64) -> (f64, f64) {
    if !stop.enabled || angle.abs() <= stop.limit {
        return (0.0, 0.0);
    }
    let excess = angle - stop.limit.copysign(angle);
    (
        0.5 * stop.stiffness * excess * excess,
        stop.damping * rate * rate,
    )
}

impl Chassis {
    /// The axle and the carrier's angular velocity (world) of wheel `index`: its frame's, and
    /// with force-driven legs a leg wheel's leg body, which turns by φ̇ about the rear frame's
    /// lateral axis on top of it.
    fn wheel_carrier<T: Spatial>(
        &self,
        configuration: &Configuration<T>,
        frames: &Frames<T>,
        index: usize,
        carrier: Carrier,
    ) -> (Vector3<T>, Vector3<T>) {
        let (axle, rate) = carrier_axis_and_rate(frames, carrier);
        if self.parameters.leg_mode != LegMode::Force {
            return (axle, rate);
        }
        let leg = index.checked_sub(2);
        match (
            leg.and_then(|leg| self.legs.get(leg)),
            leg.and_then(|leg| configuration.leg_coordinates.get(leg)),
        ) {
            (Some(mount), Some(coordinates)) => {
                let axis = mount
                    .to_frame_vector(&nalgebra::Vector2::new(T::one(), T::zero()))
                    .cross(&mount.to_frame_vector(&nalgebra::Vector2::new(T::zero(), T::one())));
                (
                    axle,
                    rate + frames.rear_rotation * axis * coordinates.phi_rate,
                )
            }
            _ => (axle, rate),
        }
    }

    /// Each wheel's circumferential speed ω·r for the Fiala slip: the `drive.speed` input, or,
    /// with the torque drive, the wheel's own spin times the unloaded radius.
    pub(crate) fn drive_speeds<T: Spatial>(
        &self,
        state: &Configuration<T>,
        inputs: &ChassisInputs<T>,
    ) -> [T; WHEEL_COUNT] {
        match self.parameters.drive {
            Drive::Torque => state
                .wheel_spins
                .map(|spin| spin * self.parameters.tyre.radius),
            Drive::SpeedControlled | Drive::FreeRolling => [inputs.drive_speed; WHEEL_COUNT],
        }
    }

    /// The wheel spins at the start: slip-free rolling at the drive speed with the torque drive
    /// (the equilibrium moves at `drive.speed`), zero otherwise (unused there).
    pub(crate) fn initial_wheel_spins<T: Spatial>(
        &self,
        inputs: &ChassisInputs<T>,
    ) -> [T; WHEEL_COUNT] {
        match self.parameters.drive {
            Drive::Torque => [inputs.drive_speed / self.parameters.tyre.radius; WHEEL_COUNT],
            Drive::SpeedControlled | Drive::FreeRolling => [T::zero(); WHEEL_COUNT],
        }
    }

    /// The rolling-resistance moment on a spinning wheel (N·m about its axle, A17): the arm
    /// times the normal force against the spin (linear within the slip velocity floor).
    fn rolling_moment<T: Spatial>(&self, spin: T, normal_force: T) -> T {
        let tyre = &self.parameters.tyre;
        normal_force
            * -tyre.rolling_resistance
            * soft_sign(spin * tyre.radius, tyre.slip_velocity_floor)
    }

    /// With the torque drive: on each carrier's wrench about J (world, `carrier_wrenches` =
    /// [front, rear]) the reaction −T·a and the removal of the ground moment's axial part, which
    /// the rotor takes (module docs); returns every wheel's spin acceleration and drive torque.
    /// `None` (and nothing changed) in the other drive modes.
    pub(crate) fn wheel_drives<T: Spatial>(
        &self,
        state: &Configuration<T>,
        inputs: &ChassisInputs<T>,
        work: &Evaluation<T>,
        carrier_wrenches: &mut [Force<T>; 2],
        mut leg_wrenches: Option<&mut [Force<T>; LEG_COUNT]>,
    ) -> Option<([T; WHEEL_COUNT], [T; WHEEL_COUNT])> {
        if self.parameters.drive != Drive::Torque {
            return None;
        }
        let frames = &work.frames;
        let inertia = self.parameters.wheel_spin_inertia;
        let mut accelerations = [T::zero(); WHEEL_COUNT];
        let mut torques = [T::zero(); WHEEL_COUNT];
        for index in 0..WHEEL_COUNT {
            let (Some(wheel), Some(moment), Some(torque), Some(spin), Some(normal)) = (
                work.wheels.get(index),
                work.tyre_moments.get(index),
                inputs.drive_torques.get(index),
                state.wheel_spins.get(index),
                work.normal_forces.get(index),
            ) else {
                continue;
            };
            let (axle, carrier_rate) = carrier_axis_and_rate(frames, wheel.carrier);
            let axial = moment.dot(&axle);
            let acceleration = (*torque + axial + self.rolling_moment(*spin, *normal)) / inertia;
            let [front, rear] = &mut *carrier_wrenches;
            // A force-driven leg's wheel turns on the leg body: the reaction acts there.
            let leg_slot = leg_wrenches
                .as_deref_mut()
                .and_then(|legs| index.checked_sub(2).and_then(|leg| legs.get_mut(leg)));
            let wrench = match (leg_slot, wheel.carrier) {
                (Some(slot), _) => slot,
                (None, Carrier::Front) => front,
                (None, Carrier::Rear) => rear,
            };
            wrench.moment -=
                axle * (axial + *torque) + carrier_rate.cross(&axle) * (*spin * inertia);
            if let (Some(a), Some(t)) = (accelerations.get_mut(index), torques.get_mut(index)) {
                *a = acceleration;
                *t = *torque;
            }
        }
        Some((accelerations, torques))
    }

    /// The crane's wrench on the rear frame about J in rear-frame coordinates, or `None` while
    /// both inputs are zero (so the default adds nothing, not even a zero).
    pub(crate) fn crane_wrench<T: Spatial>(
        &self,
        frames: &Frames<T>,
        inputs: &ChassisInputs<T>,
    ) -> Option<Force<T>> {
        // A dual input of value 0 still has its derivative: only an exact zero (value and
        // derivative) adds nothing.
        let zero = |v: &Vector3<T>| v.iter().all(|c| c.is_exact_zero());
        if zero(&inputs.crane_force) && zero(&inputs.crane_torque) {
            return None;
        }
        let to_body = frames.rear_rotation.transpose();
        let force = to_body * inputs.crane_force;
        Some(Force::new(
            constant3::<T>(&self.parameters.crane.position).cross(&force)
                + to_body * inputs.crane_torque,
            force,
        ))
    }

    /// World position and velocity of the crane mount.
    pub(crate) fn crane_mount_motion<T: Spatial>(
        &self,
        configuration: &Configuration<T>,
        frames: &Frames<T>,
    ) -> (Vector3<T>, Vector3<T>) {
        let mount = &constant3::<T>(&self.parameters.crane.position);
        let velocity = &frames.rear_velocity;
        (
            configuration.joint_position + frames.rear_rotation * mount,
            frames.rear_rotation * (velocity.linear + velocity.angular.cross(mount)),
        )
    }

    /// Each wheel's spin relative to its carrier (rad/s): what a hub motor or driveline
    /// measures, the rate conjugate to `wheel[i].driveTorque` (zero unless the torque drive).
    pub(crate) fn relative_wheel_spins<T: Spatial>(
        &self,
        configuration: &Configuration<T>,
        frames: &Frames<T>,
        wheels: &[Wheel<T>; WHEEL_COUNT],
    ) -> [T; WHEEL_COUNT] {
        if self.parameters.drive != Drive::Torque {
            return [T::zero(); WHEEL_COUNT];
        }
        std::array::from_fn(|index| {
            let (Some(wheel), Some(spin)) =
                (wheels.get(index), configuration.wheel_spins.get(index))
            else {
                return T::zero();
            };
            let (axle, rate) = self.wheel_carrier(configuration, frames, index, wheel.carrier);
            *spin - axle.dot(&rate)
        })
    }

    /// Kinetic energy of the wheel spins and spring energy of engaged joint stops (J): the parts
    /// of the mechanical energy the ports and stops add.
    pub(crate) fn port_and_stop_energy(&self, configuration: &Configuration) -> f64 {
        let p = &self.parameters;
        let spin = if p.drive == Drive::Torque {
            0.5 * p.wheel_spin_inertia
                * configuration.wheel_spins.iter().map(|w| w * w).sum::<f64>()
        } else {
            0.0
        };
        let (pitch, _) = end_stop_energy_and_dissipation(
            &p.pitch_stop,
            configuration.joint_pitch,
            configuration.joint_pitch_rate,
        );
        let (roll, _) = end_stop_energy_and_dissipation(
            &p.roll_stop,
            configuration.joint_roll,
            configuration.joint_roll_rate,
        );
        spin + pitch + roll
    }

    /// The power flows at `state` with `inputs` (steering joint at rest), from the evaluation
    /// the last step cached when it matches. Their integral over a run balances the change of
    /// [`Chassis::mechanical_energy`]: crane + drives + legs = dE/dt + tyre and stop
    /// dissipation (test `chassis::tests::energy`).
    pub fn power_flows(
        &self,
        state: &ChassisState,
        inputs: &ChassisInputs,
    ) -> Result<PowerFlows, ChassisError> {
        self.with_evaluation(state, inputs, |evaluation| {
            self.power_flows_from(&state.configuration, inputs, evaluation)
        })
    }

    fn power_flows_from(
        &self,
        configuration: &Configuration,
        inputs: &ChassisInputs,
        evaluation: &Evaluation,
    ) -> PowerFlows {
        let p = &self.parameters;
        let frames = &evaluation.frames;
        let (_, mount_velocity) = self.crane_mount_motion(configuration, frames);
        let rear_rate = frames.rear_rotation * frames.rear_velocity.angular;
        let crane = inputs.crane_force.dot(&mount_velocity) + inputs.crane_torque.dot(&rear_rate);
        let torque_drive = p.drive == Drive::Torque;
        // Force-driven legs: the leg wheels' ground forces act on the leg bodies (their work is
        // in the energy); the legs' port is the applied cylinder forces' power F·L̇.
        let force_legs = p.leg_mode == LegMode::Force;
        let relative = self.relative_wheel_spins(configuration, frames, &evaluation.wheels);
        let mut flows = PowerFlows {
            crane,
            ..PowerFlows::default()
        };
        let drive_speeds = self.drive_speeds(configuration, inputs);
        let mut ground_power = 0.0;
        let mut spring_power = 0.0;
        for index in 0..WHEEL_COUNT {
            let (Some(wheel), Some(force), Some(relative), Some(spin), Some(normal), Some(speed)) = (
                evaluation.wheels.get(index),
                evaluation.ground_forces.get(index),
                relative.get(index),
                configuration.wheel_spins.get(index),
                evaluation.normal_forces.get(index),
                drive_speeds.get(index),
            ) else {
                continue;
            };
            let (axle, carrier_rate) =
                self.wheel_carrier(configuration, frames, index, wheel.carrier);
            // The contacts again (a diagnostic, off the step path): each one's moment about the
            // centre and the rate k·δ·δ̇ of its spring's energy. The disk lies in its wheel
            // plane, which turns with the carrier: δ = r·|n − (n·a)·a| − n·(W − P) gives
            // δ̇ = −n·(Ẇ + ω_c × (P − W)) (the second term vanishes for an upright disk on flat
            // ground, MODEL.md §6.1's δ̇ = −Ẇ·n).
            let mut moment = Vector3::zeros();
            let mut gaps = [f64::INFINITY; SEGMENTS];
            self.terrain.for_each_contact_on(
                &self.ground,
                &wheel.centre,
                &wheel.heading,
                &wheel.axle,
                p.tyre.radius,
                &mut gaps,
                |contact| {
                    let tyre = contact_force(&p.tyre, p.drive, contact, &wheel.velocity, *speed);
                    moment += (contact.point - wheel.centre).cross(&tyre.force);
                    let point_rate =
                        wheel.velocity + carrier_rate.cross(&(contact.point - wheel.centre));
                    spring_power -=
                        p.tyre.vertical_stiffness * contact.depth * point_rate.dot(&contact.normal);
                },
            );
            // The carrier's own velocity at the wheel centre (without the legs' motion).
            let (rotation, body) = match wheel.carrier {
                Carrier::Front => (&frames.front_rotation, &frames.front_velocity),
                Carrier::Rear => (&frames.rear_rotation, &frames.rear_velocity),
            };
            let local = rotation.tr_mul(&(wheel.centre - configuration.joint_position));
            let carrier_velocity = rotation * (body.linear + body.angular.cross(&local));
            if !force_legs {
                flows.legs -= force.dot(&(wheel.velocity - carrier_velocity));
            }
            // The ground wrench on the wheel: its force at the centre, its moment on the
            // carrier's rotation plus, with the torque drive, the rotor's spin about the axle.
            let wheel_rate = carrier_rate + axle * *relative;
            ground_power += force.dot(&wheel.velocity) + moment.dot(&wheel_rate);
            if torque_drive {
                ground_power += self.rolling_moment(*spin, *normal) * spin;
                flows.drives += inputs.drive_torques.get(index).copied().unwrap_or(0.0) * relative;
            }
        }
        flows.tyre_dissipation = -ground_power - spring_power;
        let (_, pitch) = end_stop_energy_and_dissipation(
            &p.pitch_stop,
            configuration.joint_pitch,
            configuration.joint_pitch_rate,
        );
        let (_, roll) = end_stop_energy_and_dissipation(
            &p.roll_stop,
            configuration.joint_roll,
            configuration.joint_roll_rate,
        );
        flows.stop_dissipation = pitch + roll;
        if force_legs {
            let geometry = &p.leg_geometry;
            for (motion, applied) in evaluation.legs.iter().zip(&inputs.cylinder_forces) {
                flows.legs += applied.lift * motion.rates.lift + applied.drop * motion.rates.drop;
                let stops = &p.cylinder_stops;
                let (_, lift) = super::force_legs::end_stop_energy_and_dissipation(
                    stops,
                    &geometry.lift_stroke,
                    motion.lengths.lift,
                    motion.rates.lift,
                );
                let (_, drop) = super::force_legs::end_stop_energy_and_dissipation(
                    stops,
                    &geometry.drop_stroke,
                    motion.lengths.drop,
                    motion.rates.drop,
                );
                flows.stop_dissipation += lift + drop;
            }
        }
        flows
    }
}
