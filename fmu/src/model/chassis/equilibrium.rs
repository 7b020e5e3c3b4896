//! Initialization: the design pose with the front axle at x = 0, settled into static equilibrium
//! on the terrain by Newton's method on z_J and the rear frame's roll and pitch and the joint's
//! pitch and roll (x, y and heading kept), then moving forward at the drive speed.

use nalgebra::{SMatrix, SVector, Vector3};

use super::dynamics::{ChassisScalar, Evaluation};
use super::model::{Chassis, LEG_COUNT};
use super::state::{ChassisInputs, ChassisState, Configuration, Cylinders, LegCoordinates};
use super::ChassisError;
use crate::model::scalar::Real;
use pose_scalar::PoseScalar;

mod pose_scalar;
mod rest;
mod tangent;

type Unknowns = SVector<f64, 5>;

const MAX_ITERATIONS: usize = 100;
/// Convergence: residual forces below this (N, N·m).
const TOLERANCE: f64 = 1e-8;
/// The largest change of z_J in one Newton step (m); 50 of them reach 1 m below the first guess.
/// The default vehicle settles in 5 steps, the shortest neutral cylinders of the strokes in ≈ 10.
const MAX_HEIGHT_STEP: f64 = 0.02;

/// Which start [`Chassis::start`] took (docs/chassis-model.md, "Initial state on sloped
/// ground").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Start {
    /// Static equilibrium, or on sloped ground the steady creep: balanced at t0.
    Balanced,
    /// Rough ground or a grid on a nearly level plane without a steady creep: the flat-ground
    /// Newton's pose on that ground, settling in the first tenths of a second.
    LevelGroundPose,
    /// The pose at rest (the potential energy's minimum), from which Newton found the steady
    /// creep: balanced at t0, but found by the fallback.
    RestPoseThenCreep,
    /// The pose at rest moving at the drive speed, without a creep balance: the vehicle
    /// settles from it in the first tenths of a second.
    RestPose,
}

impl Start {
    /// What a log should say about this start, if anything (a start by design: information,
    /// not a warning).
    pub fn notice(self) -> Option<&'static str> {
        match self {
            Start::Balanced => None,
            Start::LevelGroundPose => Some(
                "start: no steady creep found on this ground; the vehicle starts from the \
                 flat-ground equilibrium's pose laid on it and settles in the first tenths of a \
                 second (docs/chassis-model.md, \"Initial state on sloped ground\")",
            ),
            Start::RestPoseThenCreep => Some(
                "start: the steady creep was found from the pose at rest (the potential \
                 energy's minimum on this ground), as the direct Newton found none \
                 (docs/chassis-model.md, \"Initial state on sloped ground\")",
            ),
            Start::RestPose => Some(
                "start: no steady creep found on this ground; the vehicle starts from its pose \
                 at rest (the potential energy's minimum) moving at the drive speed and settles \
                 in the first tenths of a second (docs/chassis-model.md, \"Initial state on \
                 sloped ground\")",
            ),
        }
    }
}

/// The net generalized force of an equilibrium candidate: force and moment about J in world
/// axes, and the two passive joint torques (N, N·m).
struct Balance<T: Real = f64> {
    force: Vector3<T>,
    moment: Vector3<T>,
    pitch_torque: T,
    roll_torque: T,
}

impl<T: ChassisScalar> Balance<T> {
    /// The rear frame's wrench about J in world axes and the joint torques of an evaluation.
    fn of(evaluation: &Evaluation<T>) -> Self {
        let q = &evaluation.generalized_forces;
        let rotation = &evaluation.frames.rear_rotation;
        let [_, _, _, _, _, _, pitch_torque, roll_torque]: [T; 8] = (*q).into();
        Self {
            force: rotation * q.fixed_rows::<3>(3),
            moment: rotation * q.fixed_rows::<3>(0),
            pitch_torque,
            roll_torque,
        }
    }
}

impl Chassis {
    /// The state at rest on the terrain for unknowns (z_J, rear roll, rear pitch, joint pitch,
    /// joint roll), moving forward horizontally at the drive speed.
    fn pose_state(&self, inputs: &ChassisInputs, unknowns: &Unknowns) -> ChassisState {
        ChassisState::at(self.pose_configuration(inputs, unknowns))
    }

    /// [`Chassis::pose_state`]'s configuration in the scalar `T` (for `Dual64`: with the
    /// derivative parts of the unknowns and the inputs, that of the pose, `tangent.rs`).
    fn pose_configuration<T: PoseScalar>(
        &self,
        inputs: &ChassisInputs<T>,
        unknowns: &SVector<T, 5>,
    ) -> Configuration<T> {
        let p = &self.parameters;
        let [z, roll, pitch, joint_pitch, joint_roll]: [T; 5] = (*unknowns).into();
        let zero = T::zero();
        let orientation = T::level_orientation(roll, pitch);
        let world_velocity = Vector3::new(inputs.drive_speed, zero, zero);
        Configuration {
            time: 0.0,
            joint_position: Vector3::new(T::from(self.initial_joint_x), zero, z),
            rear_orientation: orientation,
            joint_yaw: inputs.steering_angle,
            joint_pitch,
            joint_roll,
            rear_angular_velocity: Vector3::from_element(zero),
            joint_velocity: T::to_body(&orientation, &world_velocity),
            joint_pitch_rate: zero,
            joint_roll_rate: zero,
            cylinders: [Cylinders {
                lift: T::from(p.neutral_lift_length),
                drop: T::from(p.neutral_drop_length),
            }; LEG_COUNT],
            distance: zero,
            wheel_spins: self.initial_wheel_spins(inputs),
            leg_coordinates: self.neutral_leg_coordinates().map(|leg| LegCoordinates {
                theta1: T::from(leg.theta1),
                phi: T::from(leg.phi),
                theta1_rate: T::from(leg.theta1_rate),
                phi_rate: T::from(leg.phi_rate),
            }),
        }
    }

    /// The net generalized force at `configuration` at rest (velocities as the configuration
    /// has them), the rear frame's wrench about J in world axes: what both equilibrium
    /// residuals balance.
    fn balance<T: ChassisScalar>(
        &self,
        configuration: &Configuration<T>,
        inputs: &ChassisInputs<T>,
    ) -> Result<Balance<T>, ChassisError> {
        let mut evaluation = Evaluation::blank(self);
        self.evaluate(configuration, T::zero(), inputs, &mut evaluation)?;
        Ok(Balance::of(&evaluation))
    }

    /// Vertical force, roll and pitch moments about J (world axes) and the joint torques.
    fn residual(
        &self,
        inputs: &ChassisInputs,
        unknowns: &Unknowns,
    ) -> Result<Unknowns, ChassisError> {
        self.residual_of(inputs, unknowns)
    }

    /// [`Chassis::residual`] in the scalar `T`: F(x, u) of the flat-ground Newton.
    fn residual_of<T: PoseScalar>(
        &self,
        inputs: &ChassisInputs<T>,
        unknowns: &SVector<T, 5>,
    ) -> Result<SVector<T, 5>, ChassisError> {
        let configuration = self.pose_configuration(inputs, unknowns);
        let Balance {
            force,
            moment,
            pitch_torque,
            roll_torque,
        } = self.balance(&configuration, inputs)?;
        Ok(SVector::<T, 5>::new(
            force.z,
            moment.x,
            moment.y,
            pitch_torque,
            roll_torque,
        ))
    }

    /// The initial state: static equilibrium of the design pose (MODEL.md §0, §10.6); on ground
    /// other than the flat z = 0, the steady creep on the local slope ([`Chassis::creep_equilibrium`]).
    /// Where no creep is found on a base plane within 1° of level (rough ground, a grid:
    /// the wheels on different local slopes, where the residual's contact search is not smooth
    /// enough for Newton), the vehicle starts from the pose of the flat-ground Newton on that
    /// ground (vertical force and moments balanced at the drive speed) and settles from there in
    /// the first tenths of a second (docs/chassis-model.md, "Initial state on sloped ground").
    /// Where neither is found on ground with a rough or grid layer, the start comes from the pose
    /// at rest (`Chassis::rest_start`).
    pub fn equilibrium(&self, inputs: &ChassisInputs) -> Result<ChassisState, ChassisError> {
        self.start(inputs).map(|(state, _)| state)
    }

    /// [`Chassis::equilibrium`], and which of its starts it took (for the shell's log).
    pub fn start(&self, inputs: &ChassisInputs) -> Result<(ChassisState, Start), ChassisError> {
        if self.ground.is_flat() {
            return Ok((self.vertical_equilibrium(inputs)?, Start::Balanced));
        }
        let creep = match self.creep_equilibrium(inputs) {
            Ok(state) => return Ok((state, Start::Balanced)),
            Err(creep) => creep,
        };
        if self.ground.plane().is_nearly_level() {
            if let Some(state) = self
                .vertical_equilibrium(inputs)
                .ok()
                .filter(|state| self.starts_stably(state, inputs))
            {
                return Ok((state, Start::LevelGroundPose));
            }
        }
        if self.ground.layer_specs().next().is_none() {
            return Err(creep);
        }
        self.rest_start(inputs).map_err(|rest| {
            let explain = |error: ChassisError| match error {
                ChassisError::Equilibrium(message) => message,
                other => other.to_string(),
            };
            ChassisError::Equilibrium(format!(
                "no start on this ground: {}; and from the pose at rest: {} (the layers: \
                 terrain.roughness.class and .seed, terrain.file; the tyre: tyre.friction; see \
                 docs/chassis-model.md, \"Initial state on sloped ground\")",
                explain(creep),
                explain(rest)
            ))
        })
    }

    /// Newton on (z_J, rear roll, rear pitch, joint pitch, joint roll) for the vertical force,
    /// the roll and pitch moments and the joint torques, moving at the drive speed.
    pub(crate) fn vertical_equilibrium(
        &self,
        inputs: &ChassisInputs,
    ) -> Result<ChassisState, ChassisError> {
        let p = &self.parameters;
        // Start a little below the design height so that every tyre carries load.
        let mut unknowns = Unknowns::new(p.joint_design_height - 0.005, 0.0, 0.0, 0.0, 0.0);
        // Where the legs reach lower than the design's (a longer dropping cylinder, a lower
        // design height), that can sink a wheel centre below the ground, where no tyre force is
        // defined: raise the first guess until every wheel centre is above the ground.
        let mut first = self.residual(inputs, &unknowns);
        for _ in 0..MAX_ITERATIONS {
            if first.is_ok() {
                break;
            }
            unknowns.x += MAX_HEIGHT_STEP;
            first = self.residual(inputs, &unknowns);
        }
        let mut residual = first?;
        for _ in 0..MAX_ITERATIONS {
            if residual.amax() < TOLERANCE {
                return Ok(self.pose_state(inputs, &unknowns));
            }
            let mut jacobian = SMatrix::<f64, 5, 5>::zeros();
            for column in 0..5 {
                let step = 1e-7;
                let mut plus = unknowns;
                let mut minus = unknowns;
                if let (Some(up), Some(down)) = (plus.get_mut(column), minus.get_mut(column)) {
                    *up += step;
                    *down -= step;
                }
                let derivative =
                    (self.residual(inputs, &plus)? - self.residual(inputs, &minus)?) / (2.0 * step);
                jacobian.set_column(column, &derivative);
            }
            match jacobian.lu().solve(&residual) {
                Some(correction) if correction.iter().all(|c| c.is_finite()) => {
                    // Damped update: never move z by more than 2 cm or an angle by more than
                    // 0.05 rad.
                    let largest = (correction.x.abs() / MAX_HEIGHT_STEP)
                        .max(correction.fixed_rows::<4>(1).amax() / 0.05)
                        .max(1.0);
                    unknowns -= correction / largest;
                }
                // Singular: some wheels carry nothing, so the moments do not change with the
                // angles they would set (a lifting cylinder shorter than the design's raises its
                // wheel clear of the ground at the first guess; with no tyre touching, nothing
                // changes at all). Lower the vehicle by the largest step until they touch.
                _ => unknowns.x -= MAX_HEIGHT_STEP,
            }
            residual = self.residual(inputs, &unknowns)?;
        }
        if residual.amax() < TOLERANCE {
            return Ok(self.pose_state(inputs, &unknowns));
        }
        Err(ChassisError::Equilibrium(format!(
            "Newton did not converge: residual {:.3e} N (or N·m)",
            residual.amax()
        )))
    }
}

/// Unknowns on sloped ground: z_J, rear roll, rear pitch, joint pitch, joint roll, and the
/// creep velocity (along the ground's x and y tangents at J, relative to the drive speed).
type CreepUnknowns = SVector<f64, 7>;

/// Halvings of a creep Newton step before it is taken anyway.
const BACKTRACKS: usize = 12;

/// How far (rad) the creep Newton may turn the rear frame's roll and pitch and the joint's pitch
/// and roll from the start laid on the ground at J. The stable creep on the slopes accepted
/// (≤ 45°) and on ISO 8608 ground lies within a few degrees of it; the other root of the same
/// equations, the vehicle balanced on one side's (or one axle's) wheels at its tip-over angle
/// (≈ 50° of roll for the default vehicle), lies far beyond. Rough ground makes contacts appear
/// and vanish with the pose, so without this bound Newton can wander there (issue 13: class D
/// seed 2 started balanced on its left wheels, rolled 50°, and fell over at 0.89 s).
const CREEP_TRUST_ANGLE: f64 = 0.35;

/// Whether the loaded tyres can hold the vehicle statically stable: tyres carry load on both
/// sides (left wheels 1, 3, 5 at even indices) and on at least two axles (wheel pairs). Loaded
/// tyres all on one side, or all on one axle, lie on one line: an equilibrium balanced on that
/// line is the unstable tip-over point, not a start.
fn supported_stably(normal_forces: &[f64]) -> bool {
    let loaded = |index: &usize| normal_forces.get(*index).is_some_and(|&force| force > 0.0);
    let left = (0..normal_forces.len()).step_by(2).any(|i| loaded(&i));
    let right = (1..normal_forces.len()).step_by(2).any(|i| loaded(&i));
    let axles = (0..normal_forces.len())
        .step_by(2)
        .filter(|&i| loaded(&i) || loaded(&(i + 1)))
        .count();
    left && right && axles >= 2
}

/// Moves z_J (the first unknown) by `step`.
fn raise(unknowns: &mut CreepUnknowns, step: f64) {
    if let Some(z) = unknowns.get_mut(0) {
        *z += step;
    }
}

impl Chassis {
    /// The state for creep unknowns: the pose as [`Chassis::pose_state`], moving at
    /// (v + c_x)·(1, 0, ∂z/∂x) + c_y·(0, 1, ∂z/∂y), along the ground at J.
    fn creep_state(&self, inputs: &ChassisInputs, unknowns: &CreepUnknowns) -> ChassisState {
        ChassisState::at(self.creep_configuration(inputs, unknowns))
    }

    /// [`Chassis::creep_state`]'s configuration in the scalar `T`.
    fn creep_configuration<T: PoseScalar>(
        &self,
        inputs: &ChassisInputs<T>,
        unknowns: &SVector<T, 7>,
    ) -> Configuration<T> {
        let pose = SVector::<T, 5>::from_iterator(unknowns.iter().take(5).copied());
        let mut configuration = self.pose_configuration(inputs, &pose);
        let [_, _, _, _, _, forward, sideways]: [T; 7] = (*unknowns).into();
        // J's x and y are no unknowns: the ground's slopes there are constants.
        let at_joint = self.ground.sample(
            configuration.joint_position.x.value(),
            configuration.joint_position.y.value(),
        );
        let along = inputs.drive_speed + forward;
        let world_velocity = Vector3::new(
            along,
            sideways,
            along * at_joint.slope_x + sideways * at_joint.slope_y,
        );
        configuration.joint_velocity = T::to_body(&configuration.rear_orientation, &world_velocity);
        configuration
    }

    /// The force (world), the roll and pitch moments about J (world axes) and the joint torques.
    fn creep_residual(
        &self,
        inputs: &ChassisInputs,
        unknowns: &CreepUnknowns,
    ) -> Result<CreepUnknowns, ChassisError> {
        self.creep_residual_of(inputs, unknowns)
    }

    /// [`Chassis::creep_residual`] in the scalar `T`: F(x, u) of the creep Newton.
    fn creep_residual_of<T: PoseScalar>(
        &self,
        inputs: &ChassisInputs<T>,
        unknowns: &SVector<T, 7>,
    ) -> Result<SVector<T, 7>, ChassisError> {
        let configuration = self.creep_configuration(inputs, unknowns);
        let Balance {
            force,
            moment,
            pitch_torque,
            roll_torque,
        } = self.balance(&configuration, inputs)?;
        Ok(SVector::<T, 7>::from([
            force.x,
            force.y,
            force.z,
            moment.x,
            moment.y,
            pitch_torque,
            roll_torque,
        ]))
    }

    /// The initial state on sloped or rough ground: the steady creep. The paper's tyre has no
    /// static friction (its slip forces vanish at zero slip velocity), so a vehicle held on a
    /// slope creeps: the state is the pose and the constant velocity along the ground at which
    /// every force and every moment but the yaw moment balance (tyre slip carries the downhill
    /// weight), found by Newton's method from the design pose laid on the base plane at J.
    /// docs/chassis-model.md, "Tyres on slopes".
    pub fn creep_equilibrium(&self, inputs: &ChassisInputs) -> Result<ChassisState, ChassisError> {
        // Newton leaving the model's validity (a wheel sunk, a flipped frame) means there is no
        // creep near the start: the vehicle slides.
        // Two starts: laid on the wheels' footprint, then (where Newton finds no stable creep
        // from there) laid on the ground's tangent plane at J.
        self.solve_creep(inputs, true)
            .or_else(|_| self.solve_creep(inputs, false))
            .map_err(|error| match error {
                ChassisError::Invalid { message, .. } => ChassisError::Equilibrium(format!(
                    "no steady creep on this ground: Newton left the model ({message}); the tyres \
                 cannot hold the vehicle on the slope (see docs/chassis-model.md, \"Tyres on \
                 slopes\")"
                )),
                other => other,
            })
    }

    fn solve_creep(
        &self,
        inputs: &ChassisInputs,
        on_footprint: bool,
    ) -> Result<ChassisState, ChassisError> {
        let mut unknowns = self.laid_start(inputs)?;
        if on_footprint {
            self.lay_on_footprint(inputs, &mut unknowns)?;
        }
        self.creep_newton(inputs, unknowns)
    }

    /// The design pose laid on the ground's tangent plane at J (body z along its normal), raised
    /// until every wheel centre is above the ground; no creep velocity.
    fn laid_start(&self, inputs: &ChassisInputs) -> Result<CreepUnknowns, ChassisError> {
        let p = &self.parameters;
        let at_joint = self.ground.sample(self.initial_joint_x, 0.0);
        let normal = crate::model::terrain::surface_normal(at_joint.slope_x, at_joint.slope_y);
        // Body z along the ground normal: R = Ry(pitch)·Rx(roll) maps z to
        // (cos r sin p, −sin r, cos r cos p).
        let roll = (-normal.y).asin();
        let pitch = normal.x.atan2(normal.z);
        let mut unknowns = CreepUnknowns::from([
            at_joint.height + (p.joint_design_height - 0.005) / normal.z,
            roll,
            pitch,
            0.0,
            0.0,
            0.0,
            0.0,
        ]);
        let mut first = self.creep_residual(inputs, &unknowns);
        for _ in 0..MAX_ITERATIONS {
            if first.is_ok() {
                break;
            }
            raise(&mut unknowns, MAX_HEIGHT_STEP);
            first = self.creep_residual(inputs, &unknowns);
        }
        first?;
        Ok(unknowns)
    }

    /// Newton's method for the steady creep from `start`, bounded to [`CREEP_TRUST_ANGLE`] of
    /// it, with backtracking.
    fn creep_newton(
        &self,
        inputs: &ChassisInputs,
        start: CreepUnknowns,
    ) -> Result<ChassisState, ChassisError> {
        let mut unknowns = start;
        let mut residual = self.creep_residual(inputs, &unknowns)?;
        for _ in 0..MAX_ITERATIONS {
            let turned = (unknowns - start).fixed_rows::<4>(1).amax();
            if turned > CREEP_TRUST_ANGLE {
                return Err(ChassisError::Equilibrium(format!(
                    "no steady creep near the ground's pose: Newton turned the frames by \
                     {:.1}° from it (more than {:.0}°)",
                    turned.to_degrees(),
                    CREEP_TRUST_ANGLE.to_degrees()
                )));
            }
            if residual.amax() < TOLERANCE {
                return self.stable_creep_state(inputs, &unknowns);
            }
            let mut jacobian = SMatrix::<f64, 7, 7>::zeros();
            for column in 0..7 {
                let step = 1e-7;
                let mut plus = unknowns;
                let mut minus = unknowns;
                if let (Some(up), Some(down)) = (plus.get_mut(column), minus.get_mut(column)) {
                    *up += step;
                    *down -= step;
                }
                let derivative = (self.creep_residual(inputs, &plus)?
                    - self.creep_residual(inputs, &minus)?)
                    / (2.0 * step);
                jacobian.set_column(column, &derivative);
            }
            match jacobian.lu().solve(&residual) {
                Some(correction) if correction.iter().all(|c| c.is_finite()) => {
                    // Damped as on flat ground; a creep speed changes by at most 0.1 m/s.
                    let largest = (correction.fixed_rows::<1>(0).amax() / MAX_HEIGHT_STEP)
                        .max(correction.fixed_rows::<4>(1).amax() / 0.05)
                        .max(correction.fixed_rows::<2>(5).amax() / 0.1)
                        .max(1.0);
                    // Backtracking (halving the step until the largest residual falls): on
                    // rough ground a wheel's contacts appear and vanish with the pose, and the
                    // full Newton step can overshoot into a worse pose.
                    let mut step = correction / largest;
                    let mut accepted = None;
                    for _ in 0..BACKTRACKS {
                        let candidate = unknowns - step;
                        if let Ok(next) = self.creep_residual(inputs, &candidate) {
                            if next.amax() < residual.amax() {
                                accepted = Some((candidate, next));
                                break;
                            }
                        }
                        step /= 2.0;
                    }
                    match accepted {
                        Some((candidate, next)) => {
                            unknowns = candidate;
                            residual = next;
                            continue;
                        }
                        None => unknowns -= step,
                    }
                }
                _ => raise(&mut unknowns, -MAX_HEIGHT_STEP),
            }
            residual = self.creep_residual(inputs, &unknowns)?;
        }
        if residual.amax() < TOLERANCE
            && (unknowns - start).fixed_rows::<4>(1).amax() <= CREEP_TRUST_ANGLE
        {
            return self.stable_creep_state(inputs, &unknowns);
        }
        Err(ChassisError::Equilibrium(format!(
            "no steady creep on this ground (residual {:.3e} N or N·m): the tyres cannot hold \
             the vehicle on the slope (see docs/chassis-model.md, \"Tyres on slopes\")",
            residual.amax()
        )))
    }

    /// The converged creep's state, refused when its tyres cannot hold it stably
    /// ([`supported_stably`]).
    fn stable_creep_state(
        &self,
        inputs: &ChassisInputs,
        unknowns: &CreepUnknowns,
    ) -> Result<ChassisState, ChassisError> {
        let state = self.creep_state(inputs, unknowns);
        let mut evaluation = Evaluation::blank(self);
        self.evaluate(&state.configuration, 0.0, inputs, &mut evaluation)?;
        if supported_stably(&evaluation.normal_forces) {
            Ok(state)
        } else {
            Err(ChassisError::Equilibrium(format!(
                "the only creep found balances the vehicle on one side's or one axle's wheels \
                 (tyre loads {:?} N), its unstable tip-over point",
                evaluation.normal_forces.map(|force| force.round())
            )))
        }
    }

    /// Lays the start on the ground under the wheels rather than at J alone: the rear frame's
    /// roll and pitch from the least-squares plane through the ground heights below the six
    /// wheel centres, then z_J by a damped secant on the vertical force alone. On rough ground
    /// the tangent plane at J can tilt several degrees from the plane the wheels stand on, and
    /// the full Newton from there (some tyres deep, others hanging) can run to the tip-over root
    /// (issue 13, class D seed 2).
    fn lay_on_footprint(
        &self,
        inputs: &ChassisInputs,
        unknowns: &mut CreepUnknowns,
    ) -> Result<(), ChassisError> {
        let state = self.creep_state(inputs, unknowns);
        let mut evaluation = Evaluation::blank(self);
        self.evaluate(&state.configuration, 0.0, inputs, &mut evaluation)?;
        // Normal equations of z = a + b·x + c·y over the wheel centres' ground points.
        let mut normal_matrix = nalgebra::Matrix3::<f64>::zeros();
        let mut right_side = Vector3::<f64>::zeros();
        for wheel in &evaluation.wheels {
            let (x, y) = (wheel.centre.x, wheel.centre.y);
            let row = Vector3::new(1.0, x, y);
            normal_matrix += row * row.transpose();
            right_side += row * self.terrain.height_on(&self.ground, x, y);
        }
        let Some(plane) = normal_matrix.lu().solve(&right_side) else {
            return Ok(());
        };
        let normal = crate::model::terrain::surface_normal(plane.y, plane.z);
        if let Some(roll) = unknowns.get_mut(1) {
            *roll = (-normal.y).asin();
        }
        if let Some(pitch) = unknowns.get_mut(2) {
            *pitch = normal.x.atan2(normal.z);
        }
        // Keep J at the same height above the fitted plane as above the tangent plane at J.
        let joint = state.configuration.joint_position;
        raise(
            unknowns,
            plane.x + plane.y * joint.x + plane.z * joint.y - self.ground.height(joint.x, joint.y),
        );
        let vertical_force = |unknowns: &CreepUnknowns| {
            self.creep_residual(inputs, unknowns)
                .map(|residual| residual.get(2).copied().unwrap_or(0.0))
        };
        for _ in 0..MAX_ITERATIONS {
            let force = match vertical_force(unknowns) {
                Ok(force) => force,
                Err(_) => {
                    raise(unknowns, MAX_HEIGHT_STEP);
                    continue;
                }
            };
            if force.abs() < 1e-3 {
                break;
            }
            let step = 1e-7;
            let mut plus = *unknowns;
            raise(&mut plus, step);
            let slope = (vertical_force(&plus)? - force) / step;
            // Raising the vehicle unloads the tyres (slope < 0); with no tyre touching the force
            // is the weight alone (slope 0) and the vehicle is lowered.
            let change = if slope < 0.0 {
                (-force / slope).clamp(-MAX_HEIGHT_STEP, MAX_HEIGHT_STEP)
            } else {
                -MAX_HEIGHT_STEP
            };
            raise(unknowns, change);
        }
        Ok(())
    }

    /// Whether the loaded tyres at `state` hold it stably ([`supported_stably`]); the fallback
    /// start on nearly level rough ground is refused as well when it balances on a line.
    fn starts_stably(&self, state: &ChassisState, inputs: &ChassisInputs) -> bool {
        let mut evaluation = Evaluation::blank(self);
        self.evaluate(&state.configuration, 0.0, inputs, &mut evaluation)
            .is_ok()
            && supported_stably(&evaluation.normal_forces)
    }
}
