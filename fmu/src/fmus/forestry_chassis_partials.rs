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

use super::ForestryChassis;
use crate::fmi2::ode::OdeModel;
use crate::fmi2::partials::{Seed, Unknown};
use crate::fmi2::ModelError;
use crate::model::chassis::{ChassisInputs, Configuration, Cylinders, ODE_STATES};
use crate::model::scalar::{seeded, Dual64};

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
        let time = state.configuration.time;
        let configuration = self.seeded_configuration(seed, time);
        let inputs = seeded_inputs(&self.inputs, seed);
        let wants_derivatives = unknowns.iter().any(|u| matches!(u, Unknown::Derivative(_)));
        let derivatives = if wants_derivatives {
            let derivatives = chassis.ode_directional_derivative(&configuration, &inputs);
            Some(derivatives.map_err(|error| ModelError::Discard(error.to_string()))?)
        } else {
            None
        };
        for (slot, unknown) in out.iter_mut().zip(unknowns) {
            let value = match unknown {
                Unknown::Derivative(index) => derivatives.and_then(|d| d.get(*index).copied()),
                Unknown::Output(_) => None,
            };
            let Some(value) = value else {
                return Err(ModelError::Invalid(format!(
                    "no partial derivatives of {unknown:?} in this model"
                )));
            };
            *slot = value.eps;
        }
        Ok(())
    }
}
