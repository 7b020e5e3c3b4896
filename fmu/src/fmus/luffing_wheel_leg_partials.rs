//! The leg's exact partial derivatives (fmi2GetDirectionalDerivative, both interfaces): one
//! evaluation of the same generic physics the simulation runs in `f64`, in forward-mode dual
//! numbers whose derivative parts are the seed (`crate::model::scalar`).
//!
//! The knowns are the states L1, L2, L̇1, L̇2 and the six inputs; each becomes a dual number
//! with its seed as derivative, parameters stay constants. The state derivatives are
//! `force_driven_derivative` (force mode, the blocked set of the last event held) or the
//! commanded rates (velocity mode, 0 while a stop holds the cylinder); the outputs are the pose
//! and Jacobian of `LegKinematics::pose_and_jacobian` (equal to the `f64` outputs' `pose` and
//! `jacobian` up to rounding), the wheel velocity, and the cylinder forces (force mode: the stop
//! response; velocity mode: the inverse dynamics). At a state on a switching surface (a stop
//! engaging or releasing, a velocity command of exactly 0 at a stop) the derivative is that of
//! the branch the value takes, as everywhere in the model.

use nalgebra::Vector2;

use super::ode::not_finite;
use super::{effective_rate, LuffingWheelLeg, FORCE};
use crate::fmi2::partials::{Seed, Unknown};
use crate::fmi2::ModelError;
use crate::model::leg::{
    stop_response, LegJacobian, LegKinematics, LegLoads, LegMotion, LegPose, LengthSpaceDynamics,
};
use crate::model::scalar::{constant_vector, seeded, Dual64};

type D = Dual64;

/// The leg's outputs other than the lengths, in dual numbers.
struct DualOutputs {
    pose: LegPose<D>,
    jacobian: LegJacobian<D>,
    wheel_velocity: Vector2<D>,
    forces: Vector2<D>,
}

impl LuffingWheelLeg {
    /// The states and loads as dual numbers seeded with `seed`.
    fn seeded_state(&self, seed: &Seed) -> (LegMotion<D>, LegLoads<D>, Vector2<D>) {
        let dual = |value: f64, name: &str| seeded(value, seed.of(name));
        let pair = |values: Vector2<f64>, names: [&str; 2]| {
            Vector2::new(dual(values.x, names[0]), dual(values.y, names[1]))
        };
        let motion = LegMotion {
            lengths: pair(
                self.motion.lengths,
                ["liftCylinder.length", "dropCylinder.length"],
            ),
            rates: pair(
                self.motion.rates,
                ["liftCylinder.rate", "dropCylinder.rate"],
            ),
        };
        let loads = LegLoads {
            cylinder_forces: pair(
                self.applied_forces,
                ["liftCylinder.appliedForce", "dropCylinder.appliedForce"],
            ),
            wheel_force: pair(self.wheel_force, ["wheel.force.x", "wheel.force.y"]),
            gravity: constant_vector(self.gravity_vector()),
        };
        let velocities = Vector2::new(
            dual(self.lift_velocity, "liftCylinder.velocity"),
            dual(self.drop_velocity, "dropCylinder.velocity"),
        );
        (motion, loads, velocities)
    }

    /// The outputs of `compute_outputs` in dual numbers.
    fn dual_outputs(
        &self,
        motion: &LegMotion<D>,
        loads: &LegLoads<D>,
        velocities: &Vector2<D>,
    ) -> Result<DualOutputs, ModelError> {
        let kinematics = LegKinematics::new(&self.geometry);
        let lengths = motion.lengths;
        let (pose, jacobian) = kinematics.pose_and_jacobian(lengths.x, lengths.y);
        let (rates, forces) = if self.actuation == FORCE {
            let (response, _) = stop_response(&self.geometry, &self.inertia, motion, loads)
                .ok_or_else(|| not_finite(&self.motion))?;
            (motion.rates, response.forces)
        } else {
            let rates = Vector2::new(
                effective_rate(&self.geometry.lift_stroke, lengths.x, velocities.x),
                effective_rate(&self.geometry.drop_stroke, lengths.y, velocities.y),
            );
            let dynamics = LengthSpaceDynamics::at_points(
                &self.geometry,
                &self.inertia,
                &pose.points(),
                lengths,
                rates,
                loads.wheel_force,
                loads.gravity,
            );
            let at_rest = Vector2::new(D::from(0.0), D::from(0.0));
            (rates, dynamics.forces_for(at_rest))
        };
        Ok(DualOutputs {
            wheel_velocity: jacobian.wheel_velocity(rates),
            pose,
            jacobian,
            forces,
        })
    }

    /// `OdeModel::directional_derivative`: one dual evaluation for the seed's direction.
    pub(super) fn exact_directional_derivative(
        &self,
        seed: &Seed,
        unknowns: &[Unknown],
        out: &mut [f64],
    ) -> Result<(), ModelError> {
        let (motion, loads, velocities) = self.seeded_state(seed);
        let wants_derivatives = unknowns.iter().any(|u| matches!(u, Unknown::Derivative(_)));
        let wants_outputs = unknowns.iter().any(|u| matches!(u, Unknown::Output(_)));
        let derivatives = if wants_derivatives {
            let derivatives = self.state_derivatives(&motion, &loads, velocities);
            Some(derivatives.ok_or_else(|| not_finite(&self.motion))?)
        } else {
            None
        };
        let outputs = if wants_outputs {
            Some(self.dual_outputs(&motion, &loads, &velocities)?)
        } else {
            None
        };
        for (slot, unknown) in out.iter_mut().zip(unknowns) {
            let value = match unknown {
                // The states in `OdeModel::STATES`' order (L1, L2, L̇1, L̇2); in Initialization
                // Mode, where they are unknowns, they start from parameters (the start lengths,
                // at rest), so their derivative parts are 0 there.
                Unknown::State(index) => [
                    motion.lengths.x,
                    motion.lengths.y,
                    motion.rates.x,
                    motion.rates.y,
                ]
                .get(*index)
                .copied(),
                Unknown::Derivative(index) => derivatives.and_then(|d| d.get(*index).copied()),
                Unknown::Output(name) => outputs
                    .as_ref()
                    .and_then(|outputs| dual_output(outputs, &motion, name)),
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

/// The output `name` in dual numbers: the same field as its getter in the variable table (the
/// unit test `dual_outputs_are_the_outputs` holds the two together).
fn dual_output(outputs: &DualOutputs, motion: &LegMotion<D>, name: &str) -> Option<D> {
    let DualOutputs {
        pose,
        jacobian,
        wheel_velocity,
        forces,
    } = outputs;
    Some(match name {
        "liftCylinder.length" => motion.lengths.x,
        "dropCylinder.length" => motion.lengths.y,
        "theta1" => pose.theta1,
        "theta2" => pose.beta,
        "gamma" => pose.gamma,
        "phi" => pose.phi,
        "wheel.x" => pose.wheel.x,
        "wheel.y" => pose.wheel.y,
        "wheel.vx" => wheel_velocity.x,
        "wheel.vy" => wheel_velocity.y,
        "jacobian.x_lift" => jacobian.wheel_per_lift.x,
        "jacobian.y_lift" => jacobian.wheel_per_lift.y,
        "jacobian.x_drop" => jacobian.wheel_per_drop.x,
        "jacobian.y_drop" => jacobian.wheel_per_drop.y,
        "liftCylinder.force" => forces.x,
        "dropCylinder.force" => forces.y,
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmi2::ode::OdeModel;
    use crate::fmi2::{Access, FmuModel};
    use modeldescription::Causality;

    type M = LuffingWheelLeg;

    /// Every output's dual value is the output itself (up to the rounding of the two pose
    /// constructions): the name table above agrees with the variable table.
    #[test]
    fn dual_outputs_are_the_outputs() {
        for actuation in [0, FORCE] {
            let mut model: M = crate::fmi2::instance::fresh_model();
            model.actuation = actuation;
            model.motion.lengths = Vector2::new(0.2, 0.41);
            model.motion.rates = Vector2::new(0.03, -0.02);
            model.lift_velocity = 0.05;
            model.drop_velocity = -0.04;
            model.wheel_force = Vector2::new(120.0, -1800.0);
            model.applied_forces = Vector2::new(900.0, 2500.0);
            let (motion, loads, velocities) = model.seeded_state(&Seed::default());
            let outputs = model.dual_outputs(&motion, &loads, &velocities);
            let outputs = outputs.unwrap_or_else(|e| panic!("{e:?}"));
            let mut count = 0;
            for variable in M::variables().iter() {
                if variable.decl.causality != Causality::Output {
                    continue;
                }
                let Access::Real(get, _) = &variable.access else {
                    continue;
                };
                let name = variable.decl.name.as_str();
                let dual = dual_output(&outputs, &motion, name);
                let dual = dual.unwrap_or_else(|| panic!("{name} has no dual form"));
                let value = get(&model);
                assert!(
                    (dual.re - value).abs() <= 1e-9 * value.abs().max(1.0),
                    "{name}: {} vs {value} (actuation {actuation})",
                    dual.re
                );
                count += 1;
            }
            assert_eq!(count, 16);
            let derivatives = model.state_derivatives(&motion, &loads, velocities);
            let derivatives = derivatives.unwrap_or_else(|| panic!("not finite"));
            let mut dx = [f64::NAN; 4];
            assert_eq!(model.derivatives(&mut dx), Ok(()));
            // num-dual divides by multiplying with the reciprocal: equal up to rounding.
            for (dual, value) in derivatives.iter().zip(dx) {
                assert!((dual.re - value).abs() <= 1e-12 * value.abs().max(1.0));
            }
        }
    }
}
