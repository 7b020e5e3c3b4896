//! The start's derivative in the inputs: fmi2GetDirectionalDerivative in Initialization Mode
//! (FMI 2.0.4 sections 2.1.9 and 2.2.8: the initial unknowns with respect to the inputs), for
//! every [`Start`] (docs/chassis-model.md, "Partial derivatives").
//!
//! Each start is the root x of residual equations F(x, u) = 0 that one of the Newton solves of
//! this module found at the inputs u: the flat-ground balance (`Chassis::residual`, five pose
//! unknowns; also the level-ground pose), the steady creep (`Chassis::creep_residual`, the pose
//! and two creep velocities) or the pose at rest (`Chassis::rest_residual_of`, −∂E/∂q at no
//! drive speed). By the implicit function theorem its derivative along the inputs' direction du
//! is dx = −F_x⁻¹·F_u·du. F_x is taken exactly, a column per unknown by one dual evaluation of
//! the same residual the Newton solves (the Newton's own Jacobian is a finite difference), and
//! F_u·du by one more with the inputs seeded. The start's configuration is then built in dual
//! numbers from (x + ε·dx, u + ε·du) by the same function the Newton's state comes from, so that
//! the derivative parts of everything evaluated at it (outputs, state derivatives, the states
//! themselves) are the total derivatives d/du = ∂/∂x·dx/du + ∂/∂u, the explicit dependencies
//! included (the joint's yaw is the steering angle, the velocity follows the drive speed, the
//! torque drive's wheel spins too).
//!
//! The derivative is that of the root Newton converged to (residual below 10⁻⁸ N): its error
//! from the exact root's derivative is of the order of that residual times F's curvature, far
//! below the directional derivatives' test bound.

use nalgebra::{DMatrix, DVector, SMatrix, SVector, Vector3};

use super::{Start, Unknowns};
use crate::model::chassis::dynamics::Evaluation;
use crate::model::chassis::model::Chassis;
use crate::model::chassis::model::WHEEL_COUNT;
use crate::model::chassis::state::{ChassisInputs, ChassisState, Configuration, Cylinders, PACKED};
use crate::model::chassis::ChassisError;
use crate::model::chassis::ODE_STATES;
use crate::model::scalar::{seeded, Dual64};
use crate::model::tyre::Drive;

type D = Dual64;

/// The inputs' values with no derivative parts: the knowns held while F_x is taken.
fn values_of(inputs: &ChassisInputs<D>) -> ChassisInputs<D> {
    let value = |d: D| D::from(d.re);
    let cylinders = |c: &Cylinders<D>| Cylinders {
        lift: value(c.lift),
        drop: value(c.drop),
    };
    ChassisInputs {
        drive_speed: value(inputs.drive_speed),
        steering_angle: value(inputs.steering_angle),
        cylinder_velocities: inputs.cylinder_velocities.map(|c| cylinders(&c)),
        crane_force: inputs.crane_force.map(value),
        crane_torque: inputs.crane_torque.map(value),
        drive_torques: inputs.drive_torques.map(value),
        cylinder_forces: inputs.cylinder_forces.map(|c| cylinders(&c)),
    }
}

/// The pose unknowns (z_J, rear roll, rear pitch, joint pitch, joint roll) of a start's
/// configuration (`Chassis::pose_state` read back).
fn pose_unknowns(configuration: &Configuration) -> Unknowns {
    let (roll, pitch, _) = configuration.rear_orientation.euler_angles();
    Unknowns::new(
        configuration.joint_position.z,
        roll,
        pitch,
        configuration.joint_pitch,
        configuration.joint_roll,
    )
}

/// The creep unknowns of a start's configuration (`Chassis::creep_state` read back): the pose
/// and the creep velocity along x and y relative to the drive speed.
fn creep_unknowns(configuration: &Configuration, drive_speed: f64) -> SVector<f64, 7> {
    let world: Vector3<f64> = configuration.rear_orientation * configuration.joint_velocity;
    let pose = pose_unknowns(configuration);
    SVector::<f64, 7>::from_iterator(pose.iter().copied().chain([world.x - drive_speed, world.y]))
}

/// F_x at a root of F(·, u) = 0 and F_u·du.
type ImplicitSystem<const N: usize> = (SMatrix<f64, N, N>, SVector<f64, N>);

/// F_x at the root `root` and F_u·du, exactly (`residual` is F in dual numbers; `inputs` carry
/// du, `values` none): N + 1 dual evaluations.
fn implicit_system<const N: usize>(
    root: &SVector<f64, N>,
    values: &ChassisInputs<D>,
    inputs: &ChassisInputs<D>,
    residual: impl Fn(&ChassisInputs<D>, &SVector<D, N>) -> Result<SVector<D, N>, ChassisError>,
) -> Result<ImplicitSystem<N>, ChassisError> {
    let along = |column: Option<usize>| {
        root.map_with_location(|row, _, value| {
            seeded(value, if Some(row) == column { 1.0 } else { 0.0 })
        })
    };
    let mut jacobian = SMatrix::<f64, N, N>::zeros();
    for column in 0..N {
        let derivative = residual(values, &along(Some(column)))?.map(|d| d.eps);
        jacobian.set_column(column, &derivative);
    }
    let forcing = residual(inputs, &along(None))?.map(|d| d.eps);
    Ok((jacobian, forcing))
}

/// The largest condition number of F_x (its rows and then its columns scaled to a largest
/// entry of 1, so that the residuals' and the unknowns' units do not count) at which dx is
/// taken: the solve's relative error is about that times 2⁻⁵², here 10⁻⁶, the directional
/// derivatives' test bound. Beyond it the start is (numerically) not fixed by the equations.
const MAX_CONDITION: f64 = 1e10;

/// The condition number of `jacobian` scaled as [`MAX_CONDITION`] says (infinite where a row
/// or a column is 0).
fn scaled_condition(jacobian: &DMatrix<f64>) -> f64 {
    let mut scaled = jacobian.clone();
    for mut row in scaled.row_iter_mut() {
        let largest = row.amax();
        if largest > 0.0 {
            row /= largest;
        }
    }
    for mut column in scaled.column_iter_mut() {
        let largest = column.amax();
        if largest > 0.0 {
            column /= largest;
        }
    }
    let singular = scaled.singular_values();
    singular.max() / singular.min()
}

/// The root moved along the inputs' direction: x + ε·dx with dx = −F_x⁻¹·F_u·du, or an error
/// naming why there is none (F_x not finite, singular or too ill-conditioned for dx to hold
/// the digits the derivative is asked for).
fn moved_root<const N: usize>(
    root: &SVector<f64, N>,
    system: ImplicitSystem<N>,
) -> Result<SVector<D, N>, ChassisError> {
    let (jacobian, forcing) = system;
    let refusal = |why: String| {
        ChassisError::Equilibrium(format!(
            "the start's derivative in the inputs is not defined there: {why} (the implicit \
             function theorem's dx = -F_x^-1 F_u du, docs/chassis-model.md, \"Partial \
             derivatives\")"
        ))
    };
    // Checked before the singular values: nalgebra's SVD need not end on a NaN.
    if !(jacobian.iter().chain(forcing.iter()).all(|v| v.is_finite())) {
        return Err(refusal(
            "the start's residual or its Jacobian F_x is not finite".to_owned(),
        ));
    }
    let jacobian = DMatrix::from_column_slice(N, N, jacobian.as_slice());
    let condition = scaled_condition(&jacobian);
    // NaN: F_x is 0.
    if condition.is_nan() || condition > MAX_CONDITION {
        return Err(refusal(format!(
            "the residual Jacobian F_x is singular or nearly so (scaled condition number \
             {condition:.1e}, above {MAX_CONDITION:.0e}: a pose that no load fixes)"
        )));
    }
    let change = jacobian
        .lu()
        .solve(&DVector::from_iterator(N, forcing.iter().map(|f| -f)))
        .filter(|change| change.iter().all(|c| c.is_finite()))
        .ok_or_else(|| refusal("the residual Jacobian F_x is singular".to_owned()))?;
    Ok(SVector::<D, N>::from_iterator(
        root.iter()
            .zip(change.iter())
            .map(|(x, dx)| seeded(*x, *dx)),
    ))
}

impl Chassis {
    /// The start `state` (which `start` took, [`Chassis::start`] at the values of `inputs`) in
    /// dual numbers whose derivative parts are its derivative along the inputs' seed (the
    /// derivative parts of `inputs`): module documentation.
    pub(crate) fn start_tangent(
        &self,
        state: &ChassisState,
        start: Start,
        inputs: &ChassisInputs<D>,
    ) -> Result<Configuration<D>, ChassisError> {
        let values = values_of(inputs);
        let configuration = &state.configuration;
        let flat_balance = |root: &Unknowns| {
            let system = implicit_system(root, &values, inputs, |u, x| self.residual_of(u, x))?;
            Ok(self.pose_configuration(inputs, &moved_root(root, system)?))
        };
        match start {
            Start::Balanced if self.ground.is_flat() => flat_balance(&pose_unknowns(configuration)),
            Start::LevelGroundPose => flat_balance(&pose_unknowns(configuration)),
            Start::Balanced | Start::RestPoseThenCreep => {
                let root = creep_unknowns(configuration, inputs.drive_speed.re);
                let system =
                    implicit_system(&root, &values, inputs, |u, x| self.creep_residual_of(u, x))?;
                let creep = moved_root(&root, system)?;
                Ok(self.creep_configuration(inputs, &creep))
            }
            Start::RestPose => {
                let root = pose_unknowns(configuration);
                let system =
                    implicit_system(&root, &values, inputs, |u, x| self.rest_residual_of(u, x))?;
                let pose = moved_root(&root, system)?;
                // Moving at the drive speed along the ground at J, no creep velocity
                // (`Chassis::rest_start`).
                let creep = SVector::<D, 7>::from_iterator(
                    pose.iter().copied().chain([D::from(0.0), D::from(0.0)]),
                );
                Ok(self.creep_configuration(inputs, &creep))
            }
        }
    }
}

impl Chassis {
    /// With the torque drive, the drive torques that hold the start `configuration` (the
    /// speed-controlled drive's, evaluated as the outputs are, with the steering joint at rest:
    /// `wheel[i].holdingTorque`, fixed by `initialize`) in dual numbers; 0 in the other drive
    /// modes.
    pub(crate) fn dual_holding_torques(
        &self,
        configuration: &Configuration<D>,
        inputs: &ChassisInputs<D>,
    ) -> Result<[D; WHEEL_COUNT], ChassisError> {
        if self.parameters.drive != Drive::Torque {
            return Ok([D::from(0.0); WHEEL_COUNT]);
        }
        let mut ideal = self.clone();
        ideal.parameters.drive = Drive::SpeedControlled;
        let mut evaluation = Evaluation::blank(&ideal);
        ideal.evaluate(configuration, D::from(0.0), inputs, &mut evaluation)?;
        Ok(evaluation.drive_torques)
    }
}

impl Configuration<D> {
    /// The ODE form's state vector (`Configuration::ode_states`) in dual numbers: for the start
    /// of [`Chassis::start_tangent`], the states' derivatives in the inputs (the states are
    /// initial unknowns, FMI 2.0.4 section 2.2.8).
    pub(crate) fn dual_ode_states(&self) -> [D; ODE_STATES] {
        let packed = self.pack();
        std::array::from_fn(|index| match packed.get(index) {
            Some(value) => *value,
            None if index == PACKED => self.joint_yaw,
            None => D::from(0.0),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::chassis::tests::rough::{rough_chassis, STALLED_STARTS};
    use crate::model::chassis::ChassisParameters;

    /// The inputs moved: the drive speed (0), the crane's vertical force (1), the steering
    /// angle (2), by `delta`.
    fn moved(inputs: &ChassisInputs, input: usize, delta: f64) -> ChassisInputs {
        let mut moved = *inputs;
        match input {
            0 => moved.drive_speed += delta,
            1 => moved.crane_force.z += delta,
            _ => moved.steering_angle += delta,
        }
        moved
    }

    /// The inputs in dual numbers, seeded by `unit` along input `input` (as [`moved`] numbers
    /// them).
    fn seeded_along(inputs: &ChassisInputs, input: usize, unit: f64) -> ChassisInputs<D> {
        let seed = |on: bool, value: f64| seeded(value, if on { unit } else { 0.0 });
        let constant = |value: f64| D::from(value);
        let cylinders = |c: &Cylinders| Cylinders {
            lift: constant(c.lift),
            drop: constant(c.drop),
        };
        ChassisInputs {
            drive_speed: seed(input == 0, inputs.drive_speed),
            steering_angle: seed(input == 2, inputs.steering_angle),
            cylinder_velocities: inputs.cylinder_velocities.map(|c| cylinders(&c)),
            crane_force: Vector3::new(
                constant(inputs.crane_force.x),
                constant(inputs.crane_force.y),
                seed(input == 1, inputs.crane_force.z),
            ),
            crane_torque: inputs.crane_torque.map(constant),
            drive_torques: inputs.drive_torques.map(constant),
            cylinder_forces: inputs.cylinder_forces.map(|c| cylinders(&c)),
        }
    }

    /// A singular, an ill-conditioned (a pose unknown no equation fixes, up to rounding) and a
    /// not finite F_x are refused with the reason, never answered; a well-conditioned one of
    /// badly mixed units (N/m against N·m/rad) is solved.
    #[test]
    fn the_root_moves_only_where_the_jacobian_fixes_it() {
        let root = SVector::<f64, 2>::new(0.5, -0.1);
        let forcing = SVector::<f64, 2>::new(3.0, -2.0);
        let refused =
            |jacobian: SMatrix<f64, 2, 2>, forcing: SVector<f64, 2>, why: &str| match moved_root(
                &root,
                (jacobian, forcing),
            ) {
                Err(ChassisError::Equilibrium(message)) => {
                    assert!(message.contains(why), "{message}")
                }
                other => panic!("{jacobian}: {other:?}"),
            };
        refused(
            SMatrix::<f64, 2, 2>::new(1.0, 2.0, 2.0, 4.0),
            forcing,
            "singular",
        );
        refused(
            SMatrix::<f64, 2, 2>::new(1.0, 1.0, 1.0, 1.0 + 1e-13),
            forcing,
            "condition number",
        );
        refused(SMatrix::<f64, 2, 2>::zeros(), forcing, "singular");
        refused(
            SMatrix::<f64, 2, 2>::new(f64::NAN, 0.0, 0.0, 1.0),
            forcing,
            "not finite",
        );
        refused(
            SMatrix::<f64, 2, 2>::identity(),
            SVector::<f64, 2>::new(f64::INFINITY, 0.0),
            "not finite",
        );
        let jacobian = SMatrix::<f64, 2, 2>::new(2e6, 1e3, 5e2, 3e4);
        let moved = moved_root(&root, (jacobian, forcing)).unwrap_or_else(|e| panic!("{e}"));
        let change = moved.map(|d| d.eps);
        assert!((jacobian * change + forcing).amax() < 1e-12);
        assert_eq!(moved.map(|d| d.re), root);
    }

    /// The start's ODE states at `inputs`, and which start it took.
    fn start_states(chassis: &Chassis, inputs: &ChassisInputs) -> (Vec<f64>, Start) {
        let (state, start) = chassis
            .start(inputs)
            .unwrap_or_else(|e| panic!("{inputs:?}: {e}"));
        (state.configuration.ode_states().to_vec(), start)
    }

    /// The start's derivative (its ODE states') along the drive speed, the crane's vertical
    /// force and the steering angle against fourth-order central differences of the whole start
    /// (`Chassis::start` at u ± h, ± 2h), for every kind of start: the flat ground's balance,
    /// the steady creep on a slope, and the starts from the pose at rest on rough ground where
    /// no creep is found directly (issue 13's stalled starts: the pose at rest, or the creep
    /// Newton from it). An entry whose differences with h and h/2 disagree (a tyre touching or
    /// lifting within the stencil: the rest pose of a rigid frame on four wheels can lie on
    /// such a kink) is not compared; at most one in ten.
    #[test]
    #[cfg_attr(debug_assertions, ignore = "slow in debug builds; run with --release")]
    fn the_start_tangent_is_the_derivative_of_the_start() {
        let friction = ChassisParameters::default().tyre.friction;
        let mut graded = ChassisParameters::default();
        graded.terrain_plane.grade = 0.1;
        graded.terrain_plane.cross_slope = 0.05;
        let mut cases = vec![
            (
                "flat".to_owned(),
                Chassis::new(&ChassisParameters::default()).unwrap_or_else(|e| panic!("{e}")),
            ),
            (
                "graded".to_owned(),
                Chassis::new(&graded).unwrap_or_else(|e| panic!("{e}")),
            ),
        ];
        for (class, seed) in &STALLED_STARTS {
            cases.push((
                format!("rough {class:?} {seed}"),
                rough_chassis(*class, *seed, friction),
            ));
        }
        let mut inputs = ChassisInputs::driving(1.0);
        inputs.crane_force = Vector3::new(0.0, 0.0, -2000.0);
        inputs.steering_angle = 0.02;
        // The inputs' directions in units of their working size (m/s, kN, rad), so that the
        // crane force's column (about 10⁻⁷ m/N) is not below the bound's floor (a sign error in
        // dx there would stay within 10⁻⁶); the difference step is 10⁻³ of that unit.
        let units = [1.0, 1000.0, 1.0];
        let step = 1e-3;
        let (mut compared, mut straddling, mut worst) = (0, 0, 0.0f64);
        for (name, chassis) in &cases {
            let (state, start) = chassis
                .start(&inputs)
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            for (input, unit) in units.into_iter().enumerate() {
                let tangent = chassis
                    .start_tangent(&state, start, &seeded_along(&inputs, input, unit))
                    .unwrap_or_else(|e| panic!("{name}: {e}"))
                    .dual_ode_states();
                let difference = |h: f64| -> Vec<f64> {
                    let [a, b, c, d] = [2.0, 1.0, -1.0, -2.0].map(|k| {
                        let (states, moved_start) =
                            start_states(chassis, &moved(&inputs, input, k * h * unit));
                        assert_eq!(moved_start, start, "{name}: input {input} ± {h}");
                        states
                    });
                    (0..a.len())
                        .map(|i| (-a[i] + 8.0 * b[i] - 8.0 * c[i] + d[i]) / (12.0 * h))
                        .collect()
                };
                let (coarse, fine) = (difference(step), difference(step / 2.0));
                let norm = coarse.iter().map(|d| d.abs()).fold(0.0, f64::max);
                let bound = 1e-6 * norm.max(1.0);
                for (index, ((exact, d), finer)) in
                    tangent.iter().zip(&coarse).zip(&fine).enumerate()
                {
                    if (d - finer).abs() > 0.25 * bound {
                        straddling += 1;
                        continue;
                    }
                    assert!(
                        (exact.eps - d).abs() <= bound,
                        "{name} ({start:?}), input {input}, state {index}: exact {:e}, central \
                         difference {d:e} (bound {bound:e})",
                        exact.eps
                    );
                    worst = worst.max((exact.eps - d).abs() / bound);
                    compared += 1;
                }
            }
            println!("{name}: {start:?}");
        }
        println!(
            "{compared} entries compared (worst {worst:.3} of the bound), {straddling} straddling"
        );
        assert!(
            straddling * 10 <= compared,
            "{straddling} of {compared} straddle"
        );
    }
}
