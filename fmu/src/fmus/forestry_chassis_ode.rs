//! The chassis' ODE form (FMI 2.0 Model Exchange): the model side is
//! [`crate::model::chassis`]'s `ode` (states, derivative, event indicators, event update; see its
//! documentation and docs/chassis-model.md, "Model Exchange"); this file declares the states
//! (one row each: the state variable, its derivative, nominal and dependencies) and maps the
//! shell's calls onto the model.
//!
//! The state vector is the Co-Simulation integrator's own (the packed configuration) and the yaw
//! joint angle: 49 states in every mode (a block a mode does not move has a zero derivative).
//! The importer's quaternion is kept as given until the next event (`raw_orientation`), so that
//! fmi2GetContinuousStates returns what was set; the model reads its direction. The event
//! update puts it back on the unit sphere and the cylinders on their strokes
//! (`valuesOfContinuousStatesChanged`), which the Co-Simulation integrator does after every
//! sub-step.
//!
//! The vibration meter (ISO 2631-1, `comfort.*`) reads every step the importer's integrator
//! completes (fmi2CompletedIntegratorStep), linear in between, as it reads every accepted
//! sub-step in Co-Simulation; it restarts its piece after each event (docs/chassis-model.md,
//! "Model Exchange").

use super::{report_stops, ForestryChassis};
use crate::fmi2::ode::{ContinuousState, EventUpdate, OdeModel};
use crate::fmi2::variables::{depends_on, real_unset, RealAttributesExt, VariableTable};
use crate::fmi2::{Diagnostics, ModelError};
use crate::model::chassis::{
    ChassisError, Configuration, MeterFeed, ODE_EVENT_INDICATORS, ODE_STATES,
};
use modeldescription::Dependencies;

/// The quaternion's components in the state vector (w, x, y, z).
const ORIENTATION: std::ops::Range<usize> = 3..7;

/// One continuous state: its variable and its derivative.
struct StateRow {
    state: ContinuousState,
    description: &'static str,
    unit: &'static str,
}

const fn row(
    name: &'static str,
    description: &'static str,
    unit: &'static str,
    derivative_description: &'static str,
    derivative_unit: &'static str,
    nominal: f64,
    dependencies: &'static [&'static str],
) -> StateRow {
    StateRow {
        state: ContinuousState {
            name,
            derivative_description,
            derivative_unit,
            nominal,
            dependencies,
        },
        description,
        unit,
    }
}

/// What the position and the distance rates depend on: the orientation and J's velocity.
const KINEMATIC: [&str; 7] = [
    "state.rearFrame.orientation.w",
    "state.rearFrame.orientation.x",
    "state.rearFrame.orientation.y",
    "state.rearFrame.orientation.z",
    "state.joint.velocity.x",
    "state.joint.velocity.y",
    "state.joint.velocity.z",
];

/// What the quaternion's rate depends on: the quaternion and the angular velocity.
const ROTATION: [&str; 7] = [
    "state.rearFrame.orientation.w",
    "state.rearFrame.orientation.x",
    "state.rearFrame.orientation.y",
    "state.rearFrame.orientation.z",
    "state.rearFrame.angularVelocity.x",
    "state.rearFrame.angularVelocity.y",
    "state.rearFrame.angularVelocity.z",
];

/// Every state and every input, by name: what an acceleration depends on.
const EVERYTHING: [&str; 79] = [
    "state.joint.x",
    "state.joint.y",
    "state.joint.z",
    "state.rearFrame.orientation.w",
    "state.rearFrame.orientation.x",
    "state.rearFrame.orientation.y",
    "state.rearFrame.orientation.z",
    "state.joint.pitch",
    "state.joint.roll",
    "state.rearFrame.angularVelocity.x",
    "state.rearFrame.angularVelocity.y",
    "state.rearFrame.angularVelocity.z",
    "state.joint.velocity.x",
    "state.joint.velocity.y",
    "state.joint.velocity.z",
    "state.joint.pitchRate",
    "state.joint.rollRate",
    "state.leg[1].liftCylinder.length",
    "state.leg[1].dropCylinder.length",
    "state.leg[2].liftCylinder.length",
    "state.leg[2].dropCylinder.length",
    "state.leg[3].liftCylinder.length",
    "state.leg[3].dropCylinder.length",
    "state.leg[4].liftCylinder.length",
    "state.leg[4].dropCylinder.length",
    "state.distance",
    "state.wheel[1].spin",
    "state.wheel[2].spin",
    "state.wheel[3].spin",
    "state.wheel[4].spin",
    "state.wheel[5].spin",
    "state.wheel[6].spin",
    "state.leg[1].theta1",
    "state.leg[1].phi",
    "state.leg[1].theta1Rate",
    "state.leg[1].phiRate",
    "state.leg[2].theta1",
    "state.leg[2].phi",
    "state.leg[2].theta1Rate",
    "state.leg[2].phiRate",
    "state.leg[3].theta1",
    "state.leg[3].phi",
    "state.leg[3].theta1Rate",
    "state.leg[3].phiRate",
    "state.leg[4].theta1",
    "state.leg[4].phi",
    "state.leg[4].theta1Rate",
    "state.leg[4].phiRate",
    "state.joint.yaw",
    "drive.speed",
    "steering.angle",
    "leg[1].liftCylinder.velocity",
    "leg[1].dropCylinder.velocity",
    "leg[2].liftCylinder.velocity",
    "leg[2].dropCylinder.velocity",
    "leg[3].liftCylinder.velocity",
    "leg[3].dropCylinder.velocity",
    "leg[4].liftCylinder.velocity",
    "leg[4].dropCylinder.velocity",
    "crane.force.x",
    "crane.force.y",
    "crane.force.z",
    "crane.torque.x",
    "crane.torque.y",
    "crane.torque.z",
    "wheel[1].driveTorque",
    "wheel[2].driveTorque",
    "wheel[3].driveTorque",
    "wheel[4].driveTorque",
    "wheel[5].driveTorque",
    "wheel[6].driveTorque",
    "leg[1].liftCylinder.appliedForce",
    "leg[1].dropCylinder.appliedForce",
    "leg[2].liftCylinder.appliedForce",
    "leg[2].dropCylinder.appliedForce",
    "leg[3].liftCylinder.appliedForce",
    "leg[3].dropCylinder.appliedForce",
    "leg[4].liftCylinder.appliedForce",
    "leg[4].dropCylinder.appliedForce",
];

/// The rows of the state table, in the order of the state vector (`model::chassis::ode`).
const ROWS: [StateRow; ODE_STATES] = [
    row("state.joint.x", "World x of the articulation joint J (Model Exchange state)", "m", "World velocity of J along x: the rear frame's rotation applied to state.joint.velocity", "m/s", 1.0, &KINEMATIC),
    row("state.joint.y", "World y of the articulation joint J (Model Exchange state)", "m", "World velocity of J along y: the rear frame's rotation applied to state.joint.velocity", "m/s", 1.0, &KINEMATIC),
    row("state.joint.z", "World z of the articulation joint J (Model Exchange state)", "m", "World velocity of J along z: the rear frame's rotation applied to state.joint.velocity", "m/s", 1.0, &KINEMATIC),
    row("state.rearFrame.orientation.w", "Component w of the rear frame's orientation quaternion (rear frame to world; Model Exchange state, renormalized at events)", "1", "Rate of the quaternion component w: half the quaternion times the rear frame's angular velocity", "1/s", 1.0, &ROTATION),
    row("state.rearFrame.orientation.x", "Component x of the rear frame's orientation quaternion (rear frame to world; Model Exchange state, renormalized at events)", "1", "Rate of the quaternion component x: half the quaternion times the rear frame's angular velocity", "1/s", 1.0, &ROTATION),
    row("state.rearFrame.orientation.y", "Component y of the rear frame's orientation quaternion (rear frame to world; Model Exchange state, renormalized at events)", "1", "Rate of the quaternion component y: half the quaternion times the rear frame's angular velocity", "1/s", 1.0, &ROTATION),
    row("state.rearFrame.orientation.z", "Component z of the rear frame's orientation quaternion (rear frame to world; Model Exchange state, renormalized at events)", "1", "Rate of the quaternion component z: half the quaternion times the rear frame's angular velocity", "1/s", 1.0, &ROTATION),
    row("state.joint.pitch", "Passive pitch joint angle (Model Exchange state; joint.pitch)", "rad", "Pitch joint rate (state.joint.pitchRate)", "rad/s", 0.1, &["state.joint.pitchRate"]),
    row("state.joint.roll", "Passive roll joint angle (Model Exchange state; joint.roll)", "rad", "Roll joint rate (state.joint.rollRate)", "rad/s", 0.1, &["state.joint.rollRate"]),
    row("state.rearFrame.angularVelocity.x", "Rear frame's angular velocity, rear-frame x axis (Model Exchange state)", "rad/s", "Angular acceleration of the rear frame about its x axis, from the equations of motion M(q)·dν/dt = Q − C", "rad/s2", 0.1, &EVERYTHING),
    row("state.rearFrame.angularVelocity.y", "Rear frame's angular velocity, rear-frame y axis (Model Exchange state)", "rad/s", "Angular acceleration of the rear frame about its y axis, from the equations of motion M(q)·dν/dt = Q − C", "rad/s2", 0.1, &EVERYTHING),
    row("state.rearFrame.angularVelocity.z", "Rear frame's angular velocity, rear-frame z axis (Model Exchange state)", "rad/s", "Angular acceleration of the rear frame about its z axis, from the equations of motion M(q)·dν/dt = Q − C", "rad/s2", 0.1, &EVERYTHING),
    row("state.joint.velocity.x", "Velocity of the articulation joint J, rear-frame x axis (Model Exchange state)", "m/s", "Acceleration of J along the rear frame's x axis (body-fixed), from the equations of motion", "m/s2", 1.0, &EVERYTHING),
    row("state.joint.velocity.y", "Velocity of the articulation joint J, rear-frame y axis (Model Exchange state)", "m/s", "Acceleration of J along the rear frame's y axis (body-fixed), from the equations of motion", "m/s2", 1.0, &EVERYTHING),
    row("state.joint.velocity.z", "Velocity of the articulation joint J, rear-frame z axis (Model Exchange state)", "m/s", "Acceleration of J along the rear frame's z axis (body-fixed), from the equations of motion", "m/s2", 1.0, &EVERYTHING),
    row("state.joint.pitchRate", "Pitch joint rate (Model Exchange state)", "rad/s", "Pitch joint acceleration, from the equations of motion", "rad/s2", 0.1, &EVERYTHING),
    row("state.joint.rollRate", "Roll joint rate (Model Exchange state)", "rad/s", "Roll joint acceleration, from the equations of motion", "rad/s2", 0.1, &EVERYTHING),
    row("state.leg[1].liftCylinder.length", "Integrated length L1 of the lifting cylinder of leg 1 (Model Exchange state; clamped to its stroke at events)", "m", "Rate of L1 of leg 1: its legs.mode's command (0 while held beyond a stop), or the force-driven leg's rate", "m/s", 0.1, &EVERYTHING),
    row("state.leg[1].dropCylinder.length", "Integrated length L2 of the droping cylinder of leg 1 (Model Exchange state; clamped to its stroke at events)", "m", "Rate of L2 of leg 1: its legs.mode's command (0 while held beyond a stop), or the force-driven leg's rate", "m/s", 0.1, &EVERYTHING),
    row("state.leg[2].liftCylinder.length", "Integrated length L1 of the lifting cylinder of leg 2 (Model Exchange state; clamped to its stroke at events)", "m", "Rate of L1 of leg 2: its legs.mode's command (0 while held beyond a stop), or the force-driven leg's rate", "m/s", 0.1, &EVERYTHING),
    row("state.leg[2].dropCylinder.length", "Integrated length L2 of the droping cylinder of leg 2 (Model Exchange state; clamped to its stroke at events)", "m", "Rate of L2 of leg 2: its legs.mode's command (0 while held beyond a stop), or the force-driven leg's rate", "m/s", 0.1, &EVERYTHING),
    row("state.leg[3].liftCylinder.length", "Integrated length L1 of the lifting cylinder of leg 3 (Model Exchange state; clamped to its stroke at events)", "m", "Rate of L1 of leg 3: its legs.mode's command (0 while held beyond a stop), or the force-driven leg's rate", "m/s", 0.1, &EVERYTHING),
    row("state.leg[3].dropCylinder.length", "Integrated length L2 of the droping cylinder of leg 3 (Model Exchange state; clamped to its stroke at events)", "m", "Rate of L2 of leg 3: its legs.mode's command (0 while held beyond a stop), or the force-driven leg's rate", "m/s", 0.1, &EVERYTHING),
    row("state.leg[4].liftCylinder.length", "Integrated length L1 of the lifting cylinder of leg 4 (Model Exchange state; clamped to its stroke at events)", "m", "Rate of L1 of leg 4: its legs.mode's command (0 while held beyond a stop), or the force-driven leg's rate", "m/s", 0.1, &EVERYTHING),
    row("state.leg[4].dropCylinder.length", "Integrated length L2 of the droping cylinder of leg 4 (Model Exchange state; clamped to its stroke at events)", "m", "Rate of L2 of leg 4: its legs.mode's command (0 while held beyond a stop), or the force-driven leg's rate", "m/s", 0.1, &EVERYTHING),
    row("state.distance", "Distance s travelled by J along the rear frame's heading (Model Exchange state; distance)", "m", "Forward speed of J along the rear frame's heading", "m/s", 1.0, &KINEMATIC),
    row("state.wheel[1].spin", "Spin rate of wheel 1 about its axle (Model Exchange state; moves with drive.mode = torque)", "rad/s", "Spin acceleration of wheel 1 (drive.mode = torque; 0 otherwise)", "rad/s2", 1.0, &EVERYTHING),
    row("state.wheel[2].spin", "Spin rate of wheel 2 about its axle (Model Exchange state; moves with drive.mode = torque)", "rad/s", "Spin acceleration of wheel 2 (drive.mode = torque; 0 otherwise)", "rad/s2", 1.0, &EVERYTHING),
    row("state.wheel[3].spin", "Spin rate of wheel 3 about its axle (Model Exchange state; moves with drive.mode = torque)", "rad/s", "Spin acceleration of wheel 3 (drive.mode = torque; 0 otherwise)", "rad/s2", 1.0, &EVERYTHING),
    row("state.wheel[4].spin", "Spin rate of wheel 4 about its axle (Model Exchange state; moves with drive.mode = torque)", "rad/s", "Spin acceleration of wheel 4 (drive.mode = torque; 0 otherwise)", "rad/s2", 1.0, &EVERYTHING),
    row("state.wheel[5].spin", "Spin rate of wheel 5 about its axle (Model Exchange state; moves with drive.mode = torque)", "rad/s", "Spin acceleration of wheel 5 (drive.mode = torque; 0 otherwise)", "rad/s2", 1.0, &EVERYTHING),
    row("state.wheel[6].spin", "Spin rate of wheel 6 about its axle (Model Exchange state; moves with drive.mode = torque)", "rad/s", "Spin acceleration of wheel 6 (drive.mode = torque; 0 otherwise)", "rad/s2", 1.0, &EVERYTHING),
    row("state.leg[1].theta1", "Angle θ1 of leg 1's rotary structure (Model Exchange state; moves with legs.mode = 5)", "rad", "Rate of θ1 of leg 1 (state.leg[1].theta1Rate)", "rad/s", 1.0, &["state.leg[1].theta1Rate"]),
    row("state.leg[1].phi", "Polar angle φ of leg 1 (Model Exchange state; moves with legs.mode = 5)", "rad", "Rate of φ of leg 1 (state.leg[1].phiRate)", "rad/s", 1.0, &["state.leg[1].phiRate"]),
    row("state.leg[1].theta1Rate", "Rate of θ1 of leg 1 (Model Exchange state)", "rad/s", "Acceleration of θ1 of leg 1 from the force-driven leg dynamics (0 in the other leg modes)", "rad/s2", 1.0, &EVERYTHING),
    row("state.leg[1].phiRate", "Rate of φ of leg 1 (Model Exchange state)", "rad/s", "Acceleration of φ of leg 1 from the force-driven leg dynamics (0 in the other leg modes)", "rad/s2", 1.0, &EVERYTHING),
    row("state.leg[2].theta1", "Angle θ1 of leg 2's rotary structure (Model Exchange state; moves with legs.mode = 5)", "rad", "Rate of θ1 of leg 2 (state.leg[2].theta1Rate)", "rad/s", 1.0, &["state.leg[2].theta1Rate"]),
    row("state.leg[2].phi", "Polar angle φ of leg 2 (Model Exchange state; moves with legs.mode = 5)", "rad", "Rate of φ of leg 2 (state.leg[2].phiRate)", "rad/s", 1.0, &["state.leg[2].phiRate"]),
    row("state.leg[2].theta1Rate", "Rate of θ1 of leg 2 (Model Exchange state)", "rad/s", "Acceleration of θ1 of leg 2 from the force-driven leg dynamics (0 in the other leg modes)", "rad/s2", 1.0, &EVERYTHING),
    row("state.leg[2].phiRate", "Rate of φ of leg 2 (Model Exchange state)", "rad/s", "Acceleration of φ of leg 2 from the force-driven leg dynamics (0 in the other leg modes)", "rad/s2", 1.0, &EVERYTHING),
    row("state.leg[3].theta1", "Angle θ1 of leg 3's rotary structure (Model Exchange state; moves with legs.mode = 5)", "rad", "Rate of θ1 of leg 3 (state.leg[3].theta1Rate)", "rad/s", 1.0, &["state.leg[3].theta1Rate"]),
    row("state.leg[3].phi", "Polar angle φ of leg 3 (Model Exchange state; moves with legs.mode = 5)", "rad", "Rate of φ of leg 3 (state.leg[3].phiRate)", "rad/s", 1.0, &["state.leg[3].phiRate"]),
    row("state.leg[3].theta1Rate", "Rate of θ1 of leg 3 (Model Exchange state)", "rad/s", "Acceleration of θ1 of leg 3 from the force-driven leg dynamics (0 in the other leg modes)", "rad/s2", 1.0, &EVERYTHING),
    row("state.leg[3].phiRate", "Rate of φ of leg 3 (Model Exchange state)", "rad/s", "Acceleration of φ of leg 3 from the force-driven leg dynamics (0 in the other leg modes)", "rad/s2", 1.0, &EVERYTHING),
    row("state.leg[4].theta1", "Angle θ1 of leg 4's rotary structure (Model Exchange state; moves with legs.mode = 5)", "rad", "Rate of θ1 of leg 4 (state.leg[4].theta1Rate)", "rad/s", 1.0, &["state.leg[4].theta1Rate"]),
    row("state.leg[4].phi", "Polar angle φ of leg 4 (Model Exchange state; moves with legs.mode = 5)", "rad", "Rate of φ of leg 4 (state.leg[4].phiRate)", "rad/s", 1.0, &["state.leg[4].phiRate"]),
    row("state.leg[4].theta1Rate", "Rate of θ1 of leg 4 (Model Exchange state)", "rad/s", "Acceleration of θ1 of leg 4 from the force-driven leg dynamics (0 in the other leg modes)", "rad/s2", 1.0, &EVERYTHING),
    row("state.leg[4].phiRate", "Rate of φ of leg 4 (Model Exchange state)", "rad/s", "Acceleration of φ of leg 4 from the force-driven leg dynamics (0 in the other leg modes)", "rad/s2", 1.0, &EVERYTHING),
    row("state.joint.yaw", "Yaw (steering) joint angle (Model Exchange state; joint.yaw)", "rad", "Yaw joint rate: (steering.angle − yaw)/0.0075 s, limited to steering.maxRate", "rad/s", 0.1, &["state.joint.yaw", "steering.angle"]),
];

/// The states of `rows`, in their order (evaluated at compile time: an index out of range would
/// fail the build, so the indexing cannot panic at run time).
#[allow(clippy::indexing_slicing)]
const fn states_of(rows: &[StateRow; ODE_STATES]) -> [ContinuousState; ODE_STATES] {
    let mut states = [rows[0].state; ODE_STATES];
    let mut index = 0;
    while index < ODE_STATES {
        states[index] = rows[index].state;
        index += 1;
    }
    states
}

const STATES: [ContinuousState; ODE_STATES] = states_of(&ROWS);

/// Declare the state variables (locals reading the state vector) and their `der(…)` variables;
/// `initial` is what the equilibrium they start from depends on.
pub(super) fn declare_states(table: &mut VariableTable<ForestryChassis>, initial: &Dependencies) {
    for (index, row) in ROWS.iter().enumerate() {
        let initial = if row.state.name == "state.joint.yaw" {
            // The equilibrium starts the joint at the steering angle.
            depends_on(&["steering.angle"])
        } else {
            initial.clone()
        };
        table.real_local(
            row.state.name,
            row.description,
            real_unset().unit_only(row.unit),
            initial,
            move |m: &ForestryChassis| {
                // Before initialization there is no configuration yet: the states read 0, as
                // the outputs do (FMI 2.0 allows reading them then for debugging only).
                let mut x = [0.0; ODE_STATES];
                m.continuous_states(&mut x);
                x.get(index).copied().unwrap_or(f64::NAN)
            },
        );
    }
    crate::fmi2::ode::declare_derivatives(table);
}

/// The state variables' names, in the order of the state vector.
pub(super) fn state_names() -> Vec<String> {
    ROWS.iter().map(|row| row.state.name.to_owned()).collect()
}

#[path = "forestry_chassis_partials.rs"]
mod partials;

fn discard(error: ChassisError) -> ModelError {
    match error {
        // The shell's message names the time already ("at t = … s: …").
        ChassisError::Invalid { message, .. } => ModelError::Discard(message.to_owned()),
        other => ModelError::Invalid(other.to_string()),
    }
}

fn not_initialized() -> ModelError {
    ModelError::Invalid("the chassis was not initialized".to_owned())
}

impl OdeModel for ForestryChassis {
    const STATES: &'static [ContinuousState] = &STATES;
    const EVENT_INDICATORS: usize = ODE_EVENT_INDICATORS;

    fn continuous_states(&self, x: &mut [f64]) {
        let Some(state) = &self.state else {
            return;
        };
        let mut values = state.configuration.ode_states();
        if let (Some(raw), Some(slots)) = (&self.raw_orientation, values.get_mut(ORIENTATION)) {
            slots.copy_from_slice(raw);
        }
        for (slot, value) in x.iter_mut().zip(values) {
            *slot = value;
        }
    }

    fn set_continuous_states(&mut self, x: &[f64]) {
        let Some(state) = self.state.as_mut() else {
            return;
        };
        let current = state.configuration.ode_states();
        let Some(mut next) = Configuration::from_ode_states(x, state.configuration.time) else {
            return;
        };
        let (Some(given), Some(held)) = (x.get(ORIENTATION), current.get(ORIENTATION)) else {
            return;
        };
        let same_bits =
            |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(a, b)| a.to_bits() == b.to_bits());
        if same_bits(given, held) {
            // The quaternion the configuration holds (not normalized once more).
            next.rear_orientation = state.configuration.rear_orientation;
            self.raw_orientation = None;
        } else {
            let normalized = next.ode_states();
            self.raw_orientation = match (normalized.get(ORIENTATION), <[f64; 4]>::try_from(given))
            {
                (Some(normalized), Ok(raw)) if !same_bits(normalized, &raw) => Some(raw),
                _ => None,
            };
        }
        state.configuration = next;
    }

    fn set_time(&mut self, time: f64) {
        if let Some(state) = self.state.as_mut() {
            state.configuration.time = time;
        }
    }

    const PROVIDES_DIRECTIONAL_DERIVATIVE: bool = true;

    fn directional_derivative(
        &self,
        seed: &crate::fmi2::partials::Seed,
        unknowns: &[crate::fmi2::partials::Unknown],
        out: &mut [f64],
    ) -> Result<(), ModelError> {
        self.exact_directional_derivative(seed, unknowns, out)
    }

    fn derivatives(&self, dx: &mut [f64]) -> Result<(), ModelError> {
        let (Some(chassis), Some(state)) = (&self.chassis, &self.state) else {
            return Err(not_initialized());
        };
        chassis
            .ode_derivatives(&state.configuration, &self.inputs, dx)
            .map_err(discard)
    }

    fn event_indicators(&self, z: &mut [f64]) -> Result<(), ModelError> {
        let (Some(chassis), Some(state)) = (&self.chassis, &self.state) else {
            return Err(not_initialized());
        };
        let norm = self
            .raw_orientation
            .map_or(1.0, |q| q.iter().map(|c| c * c).sum::<f64>().sqrt());
        chassis
            .ode_event_indicators(&state.configuration, &state.stops, norm, &self.inputs, z)
            .map_err(discard)
    }

    fn event_update(
        &mut self,
        time: f64,
        diagnostics: &mut dyn Diagnostics,
    ) -> Result<EventUpdate, ModelError> {
        let (Some(chassis), Some(state)) = (&self.chassis, &mut self.state) else {
            return Err(not_initialized());
        };
        state.configuration.time = time;
        let before = state.configuration.cylinders;
        let new_stops = chassis
            .settle_ode_state(state, &self.inputs)
            .map_err(discard)?;
        // The quaternion is normalized in the configuration already: dropping the importer's
        // copy puts it on the unit sphere.
        let renormalized = self.raw_orientation.take().is_some();
        let clamped = state.configuration.cylinders != before;
        if new_stops.any() {
            report_stops(
                diagnostics,
                &new_stops,
                state,
                time,
                chassis.parameters().leg_mode,
            );
        }
        // The meter's next piece starts after the event (states or inputs may have jumped).
        chassis
            .feed_ode_meter(state, &self.inputs, MeterFeed::AfterEvent)
            .map_err(discard)?;
        Ok(EventUpdate {
            values_of_continuous_states_changed: renormalized || clamped,
            new_discrete_states_needed: false,
            next_event_time: chassis.next_schedule_event(time),
        })
    }

    const COMPLETED_STEP_NEEDED: bool = true;

    /// The vibration meter reads every accepted step of the importer's integrator, linear in
    /// between (docs/chassis-model.md, "Model Exchange": its accuracy depends on the step).
    fn completed_integrator_step(&mut self, time: f64) {
        if let (Some(chassis), Some(state)) = (&self.chassis, &mut self.state) {
            state.configuration.time = time;
            // A state outside the model's validity was refused by fmi2GetDerivatives already;
            // the meter then keeps its last sample.
            let _ = chassis.feed_ode_meter(state, &self.inputs, MeterFeed::CompletedStep);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmi2::instance::fresh_model;
    use crate::fmi2::{FmuModel, Severity};
    use crate::model::chassis::{
        LegClock, OdeStates, SolverMode, ORIENTATION_DRIFT, TYRE_INDICATORS, YAW_STATE,
    };

    type M = ForestryChassis;

    #[derive(Default)]
    struct Notices(Vec<String>);

    impl Diagnostics for Notices {
        fn report(&mut self, _severity: Severity, message: &str) {
            self.0.push(message.to_owned());
        }
    }

    /// The default FMU (P3: schedule on the distance clock) in `solver.mode` = fixed step with
    /// sub-steps of `h`, initialized and after the first event update.
    fn initialized(h: f64, configure: impl FnOnce(&mut M)) -> M {
        let mut model: M = fresh_model();
        model.parameters.solver_mode = SolverMode::FixedStep;
        model.parameters.max_step = h;
        configure(&mut model);
        assert_eq!(model.initialize(&mut Notices::default()), Ok(()));
        let update = model.event_update(0.0, &mut Notices::default());
        assert!(update.is_ok(), "{update:?}");
        model
    }

    fn states(model: &M) -> OdeStates {
        let mut x = [f64::NAN; ODE_STATES];
        model.continuous_states(&mut x);
        x
    }

    fn derivatives(model: &mut M, time: f64, x: &OdeStates) -> OdeStates {
        model.set_time(time);
        model.set_continuous_states(x);
        let mut dx = [f64::NAN; ODE_STATES];
        assert_eq!(model.derivatives(&mut dx), Ok(()));
        dx
    }

    fn indicators(model: &M) -> Vec<f64> {
        let mut z = vec![f64::NAN; ODE_EVENT_INDICATORS];
        assert_eq!(model.event_indicators(&mut z), Ok(()));
        z
    }

    /// One classical RK4 step over the ODE form, written as the Co-Simulation sub-step sums
    /// (so that equal derivatives give equal bits).
    fn rk4(model: &mut M, time: f64, h: f64) {
        let x0 = states(model);
        let stage = |k: &OdeStates, factor: f64| -> OdeStates {
            std::array::from_fn(|i| x0[i] + factor * h * k[i])
        };
        let k1 = derivatives(model, time, &x0);
        let k2 = derivatives(model, time + 0.5 * h, &stage(&k1, 0.5));
        let k3 = derivatives(model, time + 0.5 * h, &stage(&k2, 0.5));
        let k4 = derivatives(model, time + h, &stage(&k3, 1.0));
        let sixth = h / 6.0;
        let x1: OdeStates =
            std::array::from_fn(|i| x0[i] + sixth * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]));
        model.set_time(time + h);
        model.set_continuous_states(&x1);
    }

    fn configuration_bits(model: &M) -> Vec<u64> {
        let Some(state) = &model.state else {
            panic!("not initialized");
        };
        let mut bits: Vec<u64> = state
            .configuration
            .ode_states()
            .iter()
            .map(|v| v.to_bits())
            .collect();
        bits.push(state.configuration.time.to_bits());
        bits
    }

    #[test]
    fn rk4_over_the_ode_reproduces_the_co_simulation_sub_steps_bit_for_bit() {
        // P3 in fixed steps: one RK4 sub-step per 7.5 ms step, through the first contact with
        // the obstacle and the schedule's first segments (the drop cylinders extend from 3.8 s
        // on the distance clock). The event update after each step is the Co-Simulation
        // sub-step's clamp and renormalization.
        let h = 0.0075;
        let mut stepped = initialized(h, |_| {});
        let mut exchanged = stepped.clone();
        let mut time = 0.0;
        let mut touched = false;
        for step in 0..700 {
            assert_eq!(stepped.advance(time, h, &mut Notices::default()), Ok(()));
            rk4(&mut exchanged, time, h);
            time = stepped
                .state
                .as_ref()
                .map_or(f64::NAN, |s| s.configuration.time);
            // An importer reports the accepted step, then handles the event.
            exchanged.completed_integrator_step(time);
            let update = exchanged.event_update(time, &mut Notices::default());
            assert!(update.is_ok(), "{update:?}");
            assert_eq!(
                configuration_bits(&stepped),
                configuration_bits(&exchanged),
                "step {step}"
            );
            touched |= indicators(&exchanged)[..TYRE_INDICATORS]
                .iter()
                .filter(|gap| **gap <= 0.0)
                .count()
                > 6;
        }
        assert!(touched, "a tyre touched the obstacle on a second segment");
        // The vibration meter read the same sub-steps: the same values, but for the step ends
        // where a stroke clamp moved a cylinder by at most 1 nm (Model Exchange samples the
        // accepted step before its event).
        let meter = |m: &M| m.state.as_ref().map(|s| s.comfort.values());
        let (a, b) = (meter(&stepped), meter(&exchanged));
        let (Some(a), Some(b)) = (a, b) else {
            panic!("no meters");
        };
        assert!(a.seat[2].rms > 0.01, "the meter measured the ride: {a:?}");
        for (a, b) in a
            .seat
            .iter()
            .chain(&a.vertical)
            .zip(b.seat.iter().chain(&b.vertical))
        {
            assert!((a.rms - b.rms).abs() <= 1e-9 * a.rms, "{a:?} {b:?}");
            assert!((a.vdv - b.vdv).abs() <= 1e-9 * a.vdv, "{a:?} {b:?}");
        }
        let cylinders = exchanged.state.as_ref().map(|s| s.configuration.cylinders);
        let neutral = stepped.parameters.neutral_drop_length;
        assert!(
            cylinders.is_some_and(|c| c[0].drop > neutral + 0.01),
            "the schedule moved the drop cylinders: {cylinders:?}"
        );
    }

    #[test]
    fn the_event_update_normalizes_the_quaternion_once_and_the_iteration_ends() {
        let mut model = initialized(0.0075, |_| {});
        let mut x = states(&model);
        let before = indicators(&model);
        // The importer's integration lets the norm drift (here w grows by 3 drift bounds).
        x[ORIENTATION.start] *= 1.0 + 3.0 * ORIENTATION_DRIFT;
        model.set_continuous_states(&x);
        assert_eq!(states(&model), x, "the importer's states read back as set");
        let after = indicators(&model);
        let index = ODE_EVENT_INDICATORS - 2;
        assert!(
            before[index] > 0.0 && after[index] <= 0.0,
            "{before:?} {after:?}"
        );
        let update = model.event_update(0.0, &mut Notices::default());
        assert_eq!(
            update.map(|u| u.values_of_continuous_states_changed),
            Ok(true)
        );
        let q = &states(&model)[ORIENTATION];
        let norm = q.iter().map(|c| c * c).sum::<f64>().sqrt();
        assert!((norm - 1.0).abs() < 1e-15, "{norm}");
        assert!(indicators(&model)[index] > 0.0);
        let again = model.event_update(0.0, &mut Notices::default());
        assert_eq!(
            again,
            Ok(EventUpdate {
                values_of_continuous_states_changed: false,
                new_discrete_states_needed: false,
                next_event_time: None,
            })
        );
    }

    #[test]
    fn the_time_clock_schedule_gives_time_events_and_the_distance_clock_state_events() {
        let mut model = initialized(0.0075, |m| m.parameters.leg_clock = LegClock::Time);
        let update = model.event_update(0.0, &mut Notices::default());
        assert_eq!(update.map(|u| u.next_event_time), Ok(Some(3.8)));
        let update = model.event_update(3.8, &mut Notices::default());
        assert_eq!(update.map(|u| u.next_event_time), Ok(Some(4.3)));
        let schedule = ODE_EVENT_INDICATORS - 2 - 12..ODE_EVENT_INDICATORS - 2;
        assert!(indicators(&model)[schedule.clone()]
            .iter()
            .all(|z| *z == 1.0));
        // Distance clock: the schedule time's distance to each boundary, negative before it.
        let model = initialized(0.0075, |_| {});
        let z = indicators(&model);
        assert!(z[schedule].iter().all(|z| *z < 0.0), "{z:?}");
    }

    #[test]
    fn the_yaw_joint_follows_the_steering_input_at_its_rate_limit() {
        let mut model = initialized(0.0075, |_| {});
        model.inputs.steering_angle = 0.3;
        let x = states(&model);
        let dx = derivatives(&mut model, 0.0, &x);
        assert_eq!(dx[YAW_STATE], model.parameters.steering_max_rate);
        let z = indicators(&model);
        assert!(z[ODE_EVENT_INDICATORS - 1] < 0.0, "saturated");
    }

    #[test]
    fn the_force_legs_and_the_torque_drive_move_their_own_blocks() {
        // legs.mode = 5 with no applied forces: the legs start moving (θ̈1, φ̈ ≠ 0); the torque
        // drive without torques: rolling resistance slows the wheels (ω̇ ≠ 0). In P3 both
        // blocks rest (zero derivative).
        let block_moves = |model: &mut M, block: std::ops::Range<usize>| {
            let x = states(model);
            let dx = derivatives(model, 0.0, &x);
            assert!(dx.iter().all(|d| d.is_finite()), "{dx:?}");
            dx[block].iter().any(|d| *d != 0.0)
        };
        let spins = 26..32;
        let legs = 32..48;
        let mut p3 = initialized(0.0075, |_| {});
        assert!(!block_moves(&mut p3, spins.clone()) && !block_moves(&mut p3, legs.clone()));
        let mut force = initialized(0.0003, |m| {
            m.parameters.leg_mode = crate::model::chassis::LegMode::Force;
        });
        assert!(block_moves(&mut force, legs));
        let mut torque = initialized(0.0075, |m| {
            m.parameters.drive = crate::model::tyre::Drive::Torque
        });
        assert!(block_moves(&mut torque, spins));
    }

    #[test]
    fn the_model_description_declares_the_states_derivatives_and_indicators() {
        let description = crate::fmi2::description::model_description::<M>();
        let description = description.unwrap_or_else(|e| panic!("{e}"));
        assert!(description
            .model_exchange
            .as_ref()
            .is_some_and(|me| me.model_identifier == "ForestryChassis"));
        assert_eq!(
            description.number_of_event_indicators,
            Some(ODE_EVENT_INDICATORS as u32)
        );
        let derivatives = description.model_structure.derivatives.unwrap_or_default();
        assert_eq!(derivatives.unknowns.len(), ODE_STATES);
        let variables = &description.model_variables.variables;
        for (unknown, state) in derivatives.unknowns.iter().zip(M::STATES) {
            let derivative = &variables[unknown.index as usize - 1];
            assert_eq!(derivative.name, format!("der({})", state.name));
        }
        // Every dependency names a state or an input: the inputs of EVERYTHING are the FMU's.
        let inputs =
            M::variables().names_where(|decl| decl.causality == modeldescription::Causality::Input);
        let listed: Vec<&str> = EVERYTHING[ODE_STATES..].to_vec();
        assert_eq!(listed.len(), inputs.len());
        assert!(inputs.iter().all(|name| listed.contains(&name.as_str())));
    }

    #[test]
    fn the_outputs_that_read_the_configuration_name_the_states() {
        // FMI 2.0 section 2.2.8: the knowns of <Outputs> are the inputs and the continuous
        // states. In Model Exchange the pose outputs are functions of the states (an empty list
        // would declare them constant); the comfort measures read the meter's history only.
        let description = crate::fmi2::description::model_description::<M>();
        let description = description.unwrap_or_else(|e| panic!("{e}"));
        let variables = &description.model_variables.variables;
        let index_of = |name: &str| {
            variables
                .iter()
                .position(|v| v.name == name)
                .map(|i| i as u32 + 1)
        };
        let outputs = description.model_structure.outputs.unwrap_or_default();
        let dependencies_of = |name: &str| -> Vec<u32> {
            outputs
                .unknowns
                .iter()
                .find(|u| Some(u.index) == index_of(name))
                .and_then(|u| u.dependencies.clone())
                .map(|list| list.0)
                .unwrap_or_else(|| panic!("{name}: no dependencies listed"))
        };
        for (output, state) in [
            ("joint.pitch", "state.joint.pitch"),
            ("frontFrame.z", "state.joint.z"),
            ("joint.yaw", "state.joint.yaw"),
            ("distance", "state.distance"),
            ("wheel[3].normalForce", "state.leg[1].dropCylinder.length"),
            ("frontFrame.az", "state.rearFrame.angularVelocity.y"),
        ] {
            let state = index_of(state).unwrap_or_else(|| panic!("{state}"));
            assert!(dependencies_of(output).contains(&state), "{output}");
        }
        // frontFrame.az reads the crane load at once (an acceleration).
        let crane = index_of("crane.force.z").unwrap_or_default();
        assert!(dependencies_of("frontFrame.az").contains(&crane));
        assert_eq!(dependencies_of("comfort.seat.awz"), Vec::<u32>::new());
        assert_eq!(dependencies_of("wheel[1].holdingTorque"), Vec::<u32>::new());
    }
}
