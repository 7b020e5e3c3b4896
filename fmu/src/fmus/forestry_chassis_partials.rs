//! The chassis' exact partial derivatives (fmi2GetDirectionalDerivative, both interfaces): one
//! evaluation of the same generic physics the simulation runs in `f64` (`model::chassis`, its
//! `evaluate`), in forward-mode dual numbers whose derivative parts are the seed
//! (`crate::model::scalar`); docs/chassis-model.md, "Partial derivatives".
//!
//! The knowns are the 49 continuous states (as the importer set them: the quaternion before
//! its normalization, which the model reads through q/|q|) and the continuous inputs; each
//! becomes a dual number with its seed as derivative, parameters stay constants. The state
//! derivatives are `Chassis::ode_directional_derivative`. At a state on a switching surface (a
//! contact touching down, a stop, a schedule boundary, the steering rate limit) the derivative
//! is that of the branch the value takes, as everywhere in the model.
//!
//! In Initialization Mode the knowns are the inputs alone and the state is the start, itself a
//! function of the inputs (an equilibrium that Newton solves at them): the configuration is
//! then `Chassis::start_tangent`'s, the start with its derivative along the inputs' seed by the
//! implicit function theorem, and the same evaluation gives the initial unknowns' total
//! derivatives; the states (initial unknowns too) are its derivative parts.

use super::ForestryChassis;
use crate::fmi2::ode::OdeModel;
use crate::fmi2::partials::{Seed, Unknown};
use crate::fmi2::ModelError;
use crate::model::chassis::{
    scanner_offset, Chassis, ChassisError, ChassisInputs, Configuration, Cylinders, DualOutputs,
    FrameOutputs, ScannerParameters, ODE_STATES, SCANNER_POINTS, WHEEL_COUNT,
};
use crate::model::scalar::{seeded, Dual64, DualNum};

type D = Dual64;

/// The three axes of the crane's inputs.
const AXES: [&str; 3] = ["x", "y", "z"];

/// The inputs as dual numbers seeded with `seed` (by their declared names, `declare_inputs`
/// and `ports::declare_port_inputs`).
fn seeded_inputs(inputs: &ChassisInputs, seed: &Seed) -> ChassisInputs<D> {
    let dual = |value: f64, name: &str| seeded(value, seed.of(name));
    let cylinders = |values: &[Cylinders; 4], quantity: &str| {
        std::array::from_fn(|leg| {
            let value = values.get(leg).copied().unwrap_or_default();
            let index = leg + 1;
            Cylinders {
                lift: dual(value.lift, &format!("leg[{index}].liftCylinder.{quantity}")),
                drop: dual(value.drop, &format!("leg[{index}].dropCylinder.{quantity}")),
            }
        })
    };
    let vector = |value: &nalgebra::Vector3<f64>, kind: &str| {
        nalgebra::Vector3::from_fn(|axis, _| {
            let name = AXES
                .get(axis)
                .map_or(String::new(), |a| format!("crane.{kind}.{a}"));
            dual(value.get(axis).copied().unwrap_or(0.0), &name)
        })
    };
    ChassisInputs {
        drive_speed: dual(inputs.drive_speed, "drive.speed"),
        steering_angle: dual(inputs.steering_angle, "steering.angle"),
        cylinder_velocities: cylinders(&inputs.cylinder_velocities, "velocity"),
        crane_force: vector(&inputs.crane_force, "force"),
        crane_torque: vector(&inputs.crane_torque, "torque"),
        drive_torques: std::array::from_fn(|wheel| {
            let value = inputs.drive_torques.get(wheel).copied().unwrap_or(0.0);
            dual(value, &format!("wheel[{}].driveTorque", wheel + 1))
        }),
        cylinder_forces: cylinders(&inputs.cylinder_forces, "appliedForce"),
    }
}

impl ForestryChassis {
    /// The configuration (from the continuous states as the importer holds them) and the
    /// inputs as dual numbers seeded with `seed`.
    fn seeded_configuration(&self, seed: &Seed, time: f64) -> Configuration<D> {
        let mut x = [0.0; ODE_STATES];
        self.continuous_states(&mut x);
        let states = <Self as OdeModel>::STATES;
        let x: [D; ODE_STATES] = std::array::from_fn(|index| {
            let value = x.get(index).copied().unwrap_or(0.0);
            let direction = states.get(index).map_or(0.0, |state| seed.of(state.name));
            seeded(value, direction)
        });
        Configuration::from_ode_states_of(&x, time)
    }

    /// `OdeModel::directional_derivative`: one dual evaluation for the seed's direction.
    pub(super) fn exact_directional_derivative(
        &self,
        seed: &Seed,
        unknowns: &[Unknown],
        out: &mut [f64],
    ) -> Result<(), ModelError> {
        if unknowns.is_empty() {
            // Nothing asked: a valid call wherever the function is legal.
            return Ok(());
        }
        let (Some(chassis), Some(state)) = (&self.chassis, &self.state) else {
            return Err(ModelError::Invalid(
                "the chassis was not initialized".to_owned(),
            ));
        };
        if let Some(reason) = chassis.partials_refusal() {
            return Err(ModelError::Invalid(format!(
                "no exact partial derivatives {reason} (docs/chassis-model.md, \"Partial \
                 derivatives\")"
            )));
        }
        let inputs = seeded_inputs(&self.inputs, seed);
        let discard = |error: ChassisError| ModelError::Discard(error.to_string());
        let configuration = if seed.initializing() {
            let Some(start) = self.start else {
                return Err(ModelError::Invalid(
                    "the chassis' start was not computed".to_owned(),
                ));
            };
            chassis
                .start_tangent(state, start, &inputs)
                .map_err(|error| ModelError::Invalid(error.to_string()))?
        } else {
            self.seeded_configuration(seed, state.configuration.time)
        };
        let wants_derivatives = unknowns.iter().any(|u| matches!(u, Unknown::Derivative(_)));
        let derivatives = if wants_derivatives {
            let derivatives = chassis.ode_directional_derivative(&configuration, &inputs);
            Some(derivatives.map_err(discard)?)
        } else {
            None
        };
        let wants_outputs = unknowns.iter().any(|u| matches!(u, Unknown::Output(_)));
        let outputs = if wants_outputs {
            Some(
                chassis
                    .dual_outputs(&configuration, &inputs)
                    .map_err(discard)?,
            )
        } else {
            None
        };
        let states = configuration.dual_ode_states();
        // The holding torques are fixed by the start: constant after it, a function of the
        // inputs through it in Initialization Mode.
        let holding = if seed.initializing() {
            Some(
                chassis
                    .dual_holding_torques(&configuration, &inputs)
                    .map_err(discard)?,
            )
        } else {
            None
        };
        for (slot, unknown) in out.iter_mut().zip(unknowns) {
            let value = match unknown {
                Unknown::State(index) => states.get(*index).copied(),
                Unknown::Derivative(index) => derivatives.and_then(|d| d.get(*index).copied()),
                Unknown::Output(name) => match outputs
                    .as_ref()
                    .map(|o| dual_output(chassis, &self.scanner, o, holding.as_ref(), name))
                {
                    Some(DualOutput::Value(value)) => Some(value),
                    Some(DualOutput::Constant) => Some(D::from(0.0)),
                    Some(DualOutput::NotProvided(reason)) => {
                        return Err(ModelError::Invalid(format!(
                            "no partial derivatives of `{name}`: {reason}"
                        )))
                    }
                    None => None,
                },
            };
            let Some(value) = value else {
                return Err(ModelError::Invalid(format!(
                    "no partial derivatives of {unknown:?} in this model"
                )));
            };
            // A derivative that is not finite is refused by the shell (`fmi2::partials`).
            *slot = value.eps;
        }
        Ok(())
    }
}

/// `scanner.left.height[k]` / `scanner.right.height[k]` (`sample`: "left.height[k]", ...): the
/// surface height at the point `scanner_offset(range, k − 1)` ahead of the front wheel's centre
/// along the front frame's horizontal heading (`Chassis::scan`); its noise depends on the
/// time, the seed and the point only, so it adds nothing to the derivative.
fn scanned_height(
    chassis: &Chassis,
    outputs: &DualOutputs,
    scanner: &ScannerParameters,
    sample: &str,
) -> Option<D> {
    let (line, rest) = sample.split_once(".height[")?;
    let wheel = ["left", "right"].iter().position(|side| *side == line)?;
    let point = rest
        .strip_suffix(']')?
        .parse::<usize>()
        .ok()?
        .checked_sub(1)?;
    if point >= SCANNER_POINTS {
        return None;
    }
    let start = outputs.wheels.get(wheel)?.centre;
    let (sin_yaw, cos_yaw) = outputs.front_frame.yaw.sin_cos();
    let ahead = scanner_offset(scanner.range, point);
    let x = start.x + cos_yaw * ahead;
    let y = start.y + sin_yaw * ahead;
    Some(chassis.terrain().height_on(chassis.ground(), x, y))
}

/// What an output's directional derivative is.
enum DualOutput {
    /// A function of the present states and inputs, in dual numbers.
    Value(D),
    /// Independent of the present states and inputs: exactly 0 (the vibration measures read
    /// the meter's history, fed at completed steps; after initialization the holding torques
    /// are fixed at the start).
    Constant,
    /// Not differentiated, and why.
    NotProvided(&'static str),
}

/// The output `name` in dual numbers: the same field as its getter in the variable table (the
/// unit test `dual_outputs_are_the_outputs` holds the two together). `holding`: in
/// Initialization Mode, the holding torques of the start in dual numbers.
fn dual_output(
    chassis: &Chassis,
    scanner: &ScannerParameters,
    outputs: &DualOutputs,
    holding: Option<&[D; WHEEL_COUNT]>,
    name: &str,
) -> DualOutput {
    let frame = |frame: &FrameOutputs<D>, quantity: &str| match quantity {
        "x" => Some(frame.x),
        "y" => Some(frame.y),
        "z" => Some(frame.z),
        "az" => Some(frame.az),
        "vz" => Some(frame.vz),
        "roll" => Some(frame.roll),
        "pitch" => Some(frame.pitch),
        "yaw" => Some(frame.yaw),
        _ => None,
    };
    // "leg[i].rest" / "wheel[i].rest" → (i − 1, rest).
    let indexed = |prefix: &str| {
        let rest = name.strip_prefix(prefix)?;
        let (index, rest) = rest.split_once("].")?;
        let index: usize = index.parse().ok()?;
        Some((index.checked_sub(1)?, rest))
    };
    let value = if let Some(quantity) = name.strip_prefix("frontFrame.") {
        frame(&outputs.front_frame, quantity)
    } else if let Some(quantity) = name.strip_prefix("rearFrame.") {
        frame(&outputs.rear_frame, quantity)
    } else if let Some((leg, quantity)) = indexed("leg[") {
        outputs.legs.get(leg).and_then(|leg| match quantity {
            "liftCylinder.length" => Some(leg.lift_length),
            "dropCylinder.length" => Some(leg.drop_length),
            "liftCylinder.force" => Some(leg.lift_force),
            "dropCylinder.force" => Some(leg.drop_force),
            "liftCylinder.lengthRate" => Some(leg.lift_rate),
            "dropCylinder.lengthRate" => Some(leg.drop_rate),
            _ => None,
        })
    } else if let Some((wheel, quantity)) = indexed("wheel[") {
        match (outputs.wheels.get(wheel), quantity) {
            (Some(_), "holdingTorque") => match holding.and_then(|h| h.get(wheel)) {
                Some(torque) => Some(*torque),
                None => return DualOutput::Constant,
            },
            (Some(wheel), "normalForce") => Some(wheel.normal_force),
            (Some(wheel), "angularVelocity") => Some(wheel.angular_velocity),
            (Some(wheel), "groundHeight") => Some(wheel.ground_height),
            _ => None,
        }
    } else if name.starts_with("comfort.") {
        return DualOutput::Constant;
    } else if let Some(sample) = name.strip_prefix("scanner.") {
        scanned_height(chassis, outputs, scanner, sample)
    } else {
        let axis = |vector: &nalgebra::Vector3<D>, name: &str, prefix: &str| {
            let index = AXES
                .iter()
                .position(|a| name.strip_prefix(prefix) == Some(*a))?;
            vector.get(index).copied()
        };
        match name {
            "joint.yaw" => Some(outputs.joint_yaw),
            "joint.pitch" => Some(outputs.joint_pitch),
            "joint.roll" => Some(outputs.joint_roll),
            "speed" => Some(outputs.speed),
            "distance" => Some(outputs.distance),
            "legs.scheduleTime" => Some(outputs.schedule_time),
            "stability.lateralLoadTransfer" => Some(outputs.lateral_load_transfer),
            _ => axis(&outputs.crane_mount_position, name, "crane.mount.position.")
                .or_else(|| axis(&outputs.crane_mount_velocity, name, "crane.mount.velocity.")),
        }
    };
    value.map_or(
        DualOutput::NotProvided("not a continuous output of the chassis"),
        DualOutput::Value,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmi2::instance::fresh_model;
    use crate::fmi2::{Access, Diagnostics, FmuModel, Severity};
    use modeldescription::{Causality, ScalarType};

    type M = ForestryChassis;

    struct Quiet;
    impl Diagnostics for Quiet {
        fn report(&mut self, _severity: Severity, _message: &str) {}
    }

    /// Every Real output's dual value is the output itself (up to rounding), or it is one the
    /// table answers with an exact 0 or refuses: the name table above agrees with the variable
    /// table. Torque drive and external legs, so that every block of outputs moves.
    #[test]
    fn dual_outputs_are_the_outputs() {
        let mut model: M = fresh_model();
        model.parameters.drive = crate::model::tyre::Drive::Torque;
        model.parameters.leg_mode = crate::model::chassis::LegMode::External;
        model.inputs.crane_force = nalgebra::Vector3::new(300.0, -100.0, -2000.0);
        assert_eq!(model.initialize(&mut Quiet), Ok(()));
        let mut x = [0.0; ODE_STATES];
        model.continuous_states(&mut x);
        // Off the equilibrium: moving, pitching, the legs extending.
        for (index, delta) in [(2, 0.002), (7, 0.01), (10, 0.05), (12, 0.3), (17, -0.01)] {
            x[index] += delta;
        }
        model.set_continuous_states(&x);
        model.inputs.cylinder_velocities[1].drop = 0.02;
        model.update_outputs();
        let (Some(chassis), Some(state)) = (&model.chassis, &model.state) else {
            panic!("not initialized");
        };
        let configuration = model.seeded_configuration(&Seed::default(), state.configuration.time);
        let inputs = seeded_inputs(&model.inputs, &Seed::default());
        let outputs = chassis
            .dual_outputs(&configuration, &inputs)
            .unwrap_or_else(|e| panic!("{e}"));
        let (mut values, mut constants, mut refused) = (0, 0, 0);
        for variable in M::variables().iter() {
            if variable.decl.causality != Causality::Output
                || !matches!(variable.decl.ty, ScalarType::Real(_))
            {
                continue;
            }
            let Access::Real(get, _) = &variable.access else {
                continue;
            };
            let name = variable.decl.name.as_str();
            match dual_output(chassis, &model.scanner, &outputs, None, name) {
                DualOutput::Value(dual) => {
                    let value = get(&model);
                    assert!(
                        (dual.re - value).abs() <= 1e-9 * value.abs().max(1.0),
                        "{name}: {} vs {value}",
                        dual.re
                    );
                    values += 1;
                }
                DualOutput::Constant => constants += 1,
                DualOutput::NotProvided(reason) => {
                    println!("{name}: {reason}");
                    refused += 1;
                }
            }
        }
        assert_eq!((values, constants, refused), (103, 16, 0));
    }
}
