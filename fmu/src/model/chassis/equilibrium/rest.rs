//! The start on rough ground or a measured grid where Newton finds no steady creep (issue 13):
//! the pose at rest, found by minimizing the potential energy, then moving at the drive speed.
//!
//! Why not the creep: on ground whose wheels stand on different local slopes the creep residual
//! is only piecewise smooth. A tyre lifting or touching changes its Jacobian, and with a rigid
//! rear frame on four wheels (a wobbly table) the root often lies on such a kink. There the
//! full-residual Newton steps were no descent direction at all (class D seed 0: the residual
//! grew along the step from 10⁻⁴ of it on, the pose stalled at 1.7 kN·m), so no halving helped.
//! The pose at rest has a merit function the creep lacks: with every velocity zero the tyres
//! carry only their springs along the surface normals, whose forces are the gradient of the
//! potential energy (gravity, the tyre springs ½·k·δ², the joint stops and the crane force).
//! That energy is continuously differentiable across touch-down and lift-off, and a damped
//! (Levenberg–Marquardt) Newton step that lowers it always exists away from a minimum.

use nalgebra::{SMatrix, SVector, Vector3};

use super::pose_scalar::PoseScalar;
use super::{
    supported_stably, Balance, CreepUnknowns, Start, Unknowns, CREEP_TRUST_ANGLE, MAX_ITERATIONS,
};
use super::{MAX_HEIGHT_STEP, TOLERANCE};
use crate::model::chassis::dynamics::Evaluation;
use crate::model::chassis::model::{Chassis, WHEEL_COUNT};
use crate::model::chassis::state::{ChassisInputs, ChassisState};
use crate::model::chassis::ChassisError;
use crate::model::scalar::Spatial;

/// Attempts of the Levenberg–Marquardt damping per iteration (the damping grows ×10 each).
const DAMPING_ATTEMPTS: usize = 16;

/// One resting pose's balance.
struct Rest {
    /// The generalized forces conjugate to the pose unknowns (z_J, rear roll, rear pitch, joint
    /// pitch, joint roll): −∂E/∂q.
    residual: Unknowns,
    /// The potential energy E (J): the merit function.
    energy: f64,
    /// The net horizontal force the tyres' tangential forces would have to carry (world, N).
    horizontal: nalgebra::Vector2<f64>,
    normal_forces: [f64; WHEEL_COUNT],
}

/// −∂E/∂q: the generalized forces conjugate to the pose unknowns (z_J, rear roll, rear pitch,
/// joint pitch, joint roll) of the rear frame's wrench `balance` at rear pitch `pitch`.
fn rest_residual<T: Spatial>(balance: &Balance<T>, pitch: T) -> SVector<T, 5> {
    // R = Ry(pitch)·Rx(roll): a change of roll turns the vehicle about Ry(pitch)·x, a change of
    // pitch about the world y, so those are the moments' conjugate components.
    let roll_axis = Vector3::new(pitch.cos(), T::zero(), -pitch.sin());
    SVector::<T, 5>::new(
        balance.force.z,
        balance.moment.dot(&roll_axis),
        balance.moment.y,
        balance.pitch_torque,
        balance.roll_torque,
    )
}

impl Chassis {
    /// The rest pose's residual (`Rest::residual`) in the scalar `T`: F(x, u) of the pose at
    /// rest, at the inputs at rest (no drive speed).
    pub(super) fn rest_residual_of<T: PoseScalar>(
        &self,
        inputs: &ChassisInputs<T>,
        unknowns: &SVector<T, 5>,
    ) -> Result<SVector<T, 5>, ChassisError> {
        let resting = ChassisInputs {
            drive_speed: T::zero(),
            ..*inputs
        };
        let configuration = self.pose_configuration(&resting, unknowns);
        let balance = self.balance(&configuration, &resting)?;
        let [_, _, pitch, _, _]: [T; 5] = (*unknowns).into();
        Ok(rest_residual(&balance, pitch))
    }

    /// The inputs at rest: no drive speed (so no tangential tyre force at zero velocity), the
    /// rest as given.
    fn resting(inputs: &ChassisInputs) -> ChassisInputs {
        ChassisInputs {
            drive_speed: 0.0,
            ..*inputs
        }
    }

    /// The balance of the pose `unknowns` at rest.
    fn rest_balance(
        &self,
        inputs: &ChassisInputs,
        unknowns: &Unknowns,
    ) -> Result<Rest, ChassisError> {
        let resting = Self::resting(inputs);
        let state = self.pose_state(&resting, unknowns);
        let configuration = &state.configuration;
        let mut evaluation = Evaluation::blank(self);
        self.evaluate(configuration, 0.0, &resting, &mut evaluation)?;
        let frames = &evaluation.frames;
        let rotation = &frames.rear_rotation;
        let balance = Balance::of(&evaluation);
        let force = balance.force;
        let [_, _, pitch, _, _]: [f64; 5] = (*unknowns).into();
        let residual = rest_residual(&balance, pitch);
        let p = &self.parameters;
        let joint = &configuration.joint_position;
        let height =
            |rotation: &nalgebra::Matrix3<f64>, com: &Vector3<f64>| (joint + rotation * com).z;
        let gravity = p.gravity
            * (self.rear_inertia.mass * height(rotation, &self.rear_inertia.com)
                + self.front_inertia.mass
                    * height(&frames.front_rotation, &self.front_inertia.com));
        let (crane_mount, _) = self.crane_mount_motion(configuration, frames);
        // The crane torque input has no potential in these unknowns and is left out: with one,
        // E is not exact and a step is accepted by the residual's norm as well.
        let energy = gravity + evaluation.spring_energy + self.port_and_stop_energy(configuration)
            - inputs.crane_force.dot(&crane_mount);
        Ok(Rest {
            residual,
            energy,
            horizontal: nalgebra::Vector2::new(force.x, force.y),
            normal_forces: evaluation.normal_forces,
        })
    }

    /// The pose at rest nearest `start` (z_J, rear roll, rear pitch, joint pitch, joint roll):
    /// Newton on −∂E/∂q = 0 with its Hessian damped (Levenberg–Marquardt) until the step lowers
    /// the energy E or the residual's norm (near the root E's changes drown in rounding), steps
    /// limited as the creep Newton's, bounded to [`CREEP_TRUST_ANGLE`] of the start.
    fn rest_pose(
        &self,
        inputs: &ChassisInputs,
        start: &Unknowns,
    ) -> Result<(Unknowns, Rest), ChassisError> {
        let mut pose = *start;
        let mut current = self.rest_balance(inputs, &pose)?;
        for _ in 0..MAX_ITERATIONS {
            if current.residual.amax() < TOLERANCE {
                return Ok((pose, current));
            }
            let mut jacobian = SMatrix::<f64, 5, 5>::zeros();
            for column in 0..5 {
                let step = 1e-7;
                let mut plus = pose;
                let mut minus = pose;
                if let (Some(up), Some(down)) = (plus.get_mut(column), minus.get_mut(column)) {
                    *up += step;
                    *down -= step;
                }
                let derivative = (self.rest_balance(inputs, &plus)?.residual
                    - self.rest_balance(inputs, &minus)?.residual)
                    / (2.0 * step);
                jacobian.set_column(column, &derivative);
            }
            // The energy's Hessian is −∂residual/∂q (symmetric up to the finite differences).
            let hessian = -(jacobian + jacobian.transpose()) * 0.5;
            let scale = hessian.diagonal().amax().max(1.0);
            let mut damping = 0.0;
            let mut accepted = None;
            for _ in 0..DAMPING_ATTEMPTS {
                let damped = hessian + SMatrix::<f64, 5, 5>::identity() * (damping * scale);
                if let Some(factor) = damped.cholesky() {
                    let step = factor.solve(&current.residual);
                    let largest = (step.x.abs() / MAX_HEIGHT_STEP)
                        .max(step.fixed_rows::<4>(1).amax() / 0.05)
                        .max(1.0);
                    let candidate = pose + step / largest;
                    if let Ok(next) = self.rest_balance(inputs, &candidate) {
                        if next.energy < current.energy
                            || next.residual.norm() < current.residual.norm()
                        {
                            accepted = Some((candidate, next));
                            break;
                        }
                    }
                }
                damping = if damping == 0.0 { 1e-6 } else { damping * 10.0 };
            }
            let Some((candidate, next)) = accepted else {
                break;
            };
            pose = candidate;
            current = next;
            let turned = (pose - start).fixed_rows::<4>(1).amax();
            if turned > CREEP_TRUST_ANGLE {
                return Err(ChassisError::Equilibrium(format!(
                    "no pose at rest near the ground's: the frames turned by {:.1}° from it (more \
                     than {:.0}°)",
                    turned.to_degrees(),
                    CREEP_TRUST_ANGLE.to_degrees()
                )));
            }
        }
        if current.residual.amax() < TOLERANCE {
            return Ok((pose, current));
        }
        Err(ChassisError::Equilibrium(format!(
            "no pose at rest found (residual {:.3e} N or N·m)",
            current.residual.amax()
        )))
    }

    /// The start where no steady creep is found on a curved layer: the pose at rest
    /// ([`Chassis::rest_pose`]) from the design pose laid on the wheels' footprint, refused when
    /// its loaded tyres lie on one line ([`supported_stably`]) or when the horizontal force of
    /// its normal forces exceeds what the tyres' friction could carry (μ·ΣN: no static start
    /// exists, the vehicle would slide). From that pose Newton looks for the steady creep once
    /// more; where it finds none, the vehicle starts from the pose at rest moving at the drive
    /// speed along the ground at J and settles in the first tenths of a second
    /// (docs/chassis-model.md, "Initial state on sloped ground").
    pub(super) fn rest_start(
        &self,
        inputs: &ChassisInputs,
    ) -> Result<(ChassisState, Start), ChassisError> {
        let mut unknowns = self.laid_start(inputs)?;
        self.lay_on_footprint(inputs, &mut unknowns)?;
        let start = Unknowns::from_iterator(unknowns.iter().take(5).copied());
        let (pose, rest) = self.rest_pose(inputs, &start)?;
        if !supported_stably(&rest.normal_forces) {
            return Err(ChassisError::Equilibrium(format!(
                "the pose at rest balances the vehicle on one side's or one axle's wheels (tyre \
                 loads {:?} N), its unstable tip-over point",
                rest.normal_forces.map(|force| force.round())
            )));
        }
        let total: f64 = rest.normal_forces.iter().sum();
        let grip = self.parameters.tyre.friction * total;
        if rest.horizontal.norm() > grip {
            return Err(ChassisError::Equilibrium(format!(
                "no static start: at rest the ground's slopes under the wheels push the vehicle \
                 with {:.0} N, more than the tyres' friction can hold (tyre.friction · ΣN = {:.0} \
                 N)",
                rest.horizontal.norm(),
                grip
            )));
        }
        let mut creep = CreepUnknowns::zeros();
        creep.fixed_rows_mut::<5>(0).copy_from(&pose);
        Ok(match self.creep_newton(inputs, creep) {
            Ok(state) => (state, Start::RestPoseThenCreep),
            Err(_) => (self.creep_state(inputs, &creep), Start::RestPose),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::chassis::tests::rough::{rough_chassis, STALLED_STARTS};
    use crate::model::chassis::ChassisParameters;

    /// A start from the pose at rest says so (the shell logs it as a notice, fmi2OK); the
    /// flat ground's start says nothing.
    #[test]
    #[cfg_attr(debug_assertions, ignore = "slow in debug builds; run with --release")]
    fn a_start_from_the_pose_at_rest_has_a_notice() {
        let friction = ChassisParameters::default().tyre.friction;
        let inputs = ChassisInputs::driving(1.0);
        let (class, seed) = STALLED_STARTS[0];
        let chassis = rough_chassis(class, seed, friction);
        let (_, start) = chassis
            .start(&inputs)
            .unwrap_or_else(|e| panic!("{class:?} {seed}: {e}"));
        assert!(
            matches!(start, Start::RestPose | Start::RestPoseThenCreep),
            "{class:?} {seed}: {start:?}"
        );
        let notice = start.notice().unwrap_or_default();
        println!("{class:?} {seed}: {start:?}: {notice}");
        assert!(notice.contains("pose at rest"), "{notice}");
        assert_eq!(Start::Balanced.notice(), None);
    }

    /// The residual is the energy's negative gradient (what makes the energy a merit function),
    /// and the pose at rest found is a minimum of it, balanced, on tyres both sides and on two
    /// axles, with less horizontal force than the tyres' friction holds.
    #[test]
    #[cfg_attr(debug_assertions, ignore = "slow in debug builds; run with --release")]
    fn the_pose_at_rest_is_a_balanced_energy_minimum() {
        let friction = ChassisParameters::default().tyre.friction;
        let inputs = ChassisInputs::driving(1.0);
        for (class, seed) in STALLED_STARTS {
            let chassis = rough_chassis(class, seed, friction);
            let mut laid = chassis
                .laid_start(&inputs)
                .unwrap_or_else(|e| panic!("{e}"));
            chassis
                .lay_on_footprint(&inputs, &mut laid)
                .unwrap_or_else(|e| panic!("{e}"));
            let start = Unknowns::from_iterator(laid.iter().take(5).copied());
            let energy = |pose: &Unknowns| {
                chassis
                    .rest_balance(&inputs, pose)
                    .unwrap_or_else(|e| panic!("{e}"))
                    .energy
            };
            // At the start (tyres loaded unevenly), −∂E/∂q by central differences. They agree
            // to 0.1 % of the largest component on class D and E ground and 1.4 % on class F,
            // not to rounding: the contact's depth is the tilted disk's against the tangent
            // plane at the section's closest point, not exactly the distance whose gradient the
            // normal force would be. Descent on E needs the sign, not the digits.
            let at_start = chassis
                .rest_balance(&inputs, &start)
                .unwrap_or_else(|e| panic!("{e}"));
            let scale = at_start.residual.amax();
            for unknown in 0..5 {
                let h = 1e-6;
                let mut plus = start;
                let mut minus = start;
                plus[unknown] += h;
                minus[unknown] -= h;
                let gradient = -(energy(&plus) - energy(&minus)) / (2.0 * h);
                let residual = at_start.residual[unknown];
                println!(
                    "{class:?} {seed} q{unknown}: residual {residual:.3} −∂E/∂q {gradient:.3}"
                );
                assert!(
                    (gradient - residual).abs() < 0.03 * scale,
                    "{class:?} {seed} q{unknown}: residual {residual} against −∂E/∂q {gradient}"
                );
            }
            let (pose, rest) = chassis
                .rest_pose(&inputs, &start)
                .unwrap_or_else(|e| panic!("{class:?} {seed}: {e}"));
            assert!(
                rest.residual.amax() < TOLERANCE,
                "{class:?} {seed}: {rest:?}",
                rest = rest.residual
            );
            // A minimum: 1 mm or 1 mrad either way raises the energy (the curvature term,
            // ≈ ½·10⁶·10⁻⁶ J, dominates the residual's 1 % departure from −∂E/∂q).
            for unknown in 0..5 {
                for offset in [-1e-3, 1e-3] {
                    let mut moved = pose;
                    moved[unknown] += offset;
                    assert!(
                        energy(&moved) > rest.energy,
                        "{class:?} {seed}: q{unknown} {offset:+e} lowers the energy"
                    );
                }
            }
            assert!(supported_stably(&rest.normal_forces), "{class:?} {seed}");
            let total: f64 = rest.normal_forces.iter().sum();
            println!(
                "{class:?} {seed}: pose at rest {:?}, tyre loads {:?} N, horizontal force {:.0} N \
                 against μ·ΣN = {:.0} N",
                pose.as_slice(),
                rest.normal_forces.map(|force| force.round()),
                rest.horizontal.norm(),
                friction * total
            );
            assert!(
                rest.horizontal.norm() < friction * total,
                "{class:?} {seed}"
            );
        }
    }
}
