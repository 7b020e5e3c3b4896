//! Force-driven legs (`legs.mode` = force, issue 14): each wheel-leg is the 2-DOF dynamic leg of
//! MODEL.md §4.4 inside the vehicle, its coordinates (θ1, φ) generalized coordinates of the
//! chassis beside the floating base and the joint angles.
//!
//! Bodies: per leg the rotary structure BDE (revolute about D) and the leg with its wheel
//! (revolute about C), both children of the rear frame, their axes the rear frame's lateral axis
//! n = to_frame(X̂) × to_frame(Ŷ). The cylinders are force elements between the bodies (lift
//! O–E: rear frame – rotary structure; drop B–A: rotary structure – leg), so they enter only
//! the leg coordinates' equations, as (∂L/∂q)ᵀ·F (§4.4; their lengths do not depend on the
//! rear frame's motion). The tyre force of a leg's wheel acts on the leg body.
//!
//! Equations: the tree's Newton–Euler equations with the leg bodies eliminated exactly by the
//! articulated-body step of Featherstone (2008, §7.2) for a single-DOF child: with s_b the
//! joint's spatial axis (rear coordinates about J, constant: the pivot and the axis are fixed in
//! the rear frame), I_b the body's spatial inertia, h_b = I_b·s_b, d_b = s_bᵀ·h_b (its inertia
//! about the pivot, J_D or J_C), p_b the body's net wrench at zero accelerations (external minus
//! the velocity-product terms, with the bias acceleration c_b = (v_R ×ₘ s_b)·q̇_b) and
//! u_b = s_bᵀ·p_b + (∂L/∂q)ᵀ·F:
//!
//! ```text
//! (M_vehicle + Σ_b (I_b − h_b·h_bᵀ/d_b) on the base block)·ν̇ = Q_vehicle + Σ_b (p_b − h_b·u_b/d_b)
//! q̈_b = (u_b − h_bᵀ·a_R)/d_b
//! ```
//!
//! the same solution as the full (8 + 8)-dimensional M·[ν̇; q̈] = Q with the leg bodies' inertia
//! and the base–leg coupling h_b in M (checked against it in the tests). The leg bodies are
//! planar: their rotational inertia about the centre of mass is (d_b − m_b·R_b²) about n only
//! (MODEL.md §4.4 gives nothing else), their mass counts fully in every direction.
//!
//! The rear frame's parameters (`rearFrame.*`) describe it with the legs at the neutral pose
//! (MODEL.md A20, as every other mode lumps them); in force mode the leg bodies at their neutral
//! pose are taken out of it, so that the vehicle's total mass, centre of mass and inertia at the
//! neutral pose are those of the other modes.
//!
//! The dynamics and the holding forces are generic over the scalar (`f64` for the simulation,
//! `Dual64` for fmi2GetDirectionalDerivative, docs/chassis-model.md "Partial derivatives"): the
//! leg bodies' moving centres are `body.rs`, the linear solves, where the two scalars differ,
//! `solve.rs`; with `f64` every operation is the one the `f64`-only code did (trace hash
//! `force_mode_output_trace_hash`).

mod body;
mod solve;

use nalgebra::{Complex, Matrix2, Matrix3, Vector2, Vector3};

pub(crate) use self::solve::ForceLegScalar;
use super::dynamics::Velocities;
use super::legs::LegMotion;
use super::model::{Chassis, LegMount, LEG_COUNT};
use super::parameters::{ChassisParameters, CylinderStops, ParameterError};
use super::state::{Configuration, Cylinders, LegCoordinates};
use crate::model::leg::{LegGeometry, LegInertia, LegPose, LengthMap};
use crate::model::scalar::{constant, Real};
use crate::model::spatial::{constant3, Force, Motion, RigidBodyInertia};
use body::LegBodyInertia;

/// One leg body's spatial inertia and joint axis, rear-frame coordinates about J.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LegBody<T: Real = f64> {
    pub inertia: LegBodyInertia<T>,
    /// s_b: unit rotation about the pivot (angular n, linear p × n at J).
    pub axis: Motion<T>,
}

/// What the dynamics found for one force-driven leg at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LegDynamics<T: Real = f64> {
    /// ∂L/∂q (rows L1, L2; columns θ1, φ; m/rad).
    pub length_jacobian: Matrix2<T>,
    /// The end stops' forces on the cylinders (lift, drop; N, push > 0).
    pub stop_forces: Vector2<T>,
    /// The generalized forces on (θ1, φ) other than the applied cylinder forces: gravity, the
    /// tyre, the velocity terms and the end stops (N·m).
    pub passive_forces: Vector2<T>,
    /// (θ̈1, φ̈) (rad/s²).
    pub accelerations: Vector2<T>,
}

impl<T: Real> Default for LegDynamics<T> {
    fn default() -> Self {
        let zero = Vector2::from_element(T::zero());
        Self {
            length_jacobian: Matrix2::from_element(T::zero()),
            stop_forces: zero,
            passive_forces: zero,
            accelerations: zero,
        }
    }
}

fn scaled<T: Real>(motion: &Motion<T>, factor: T) -> Motion<T> {
    Motion::new(motion.angular * factor, motion.linear * factor)
}

fn force_vector<T: Real>(force: &Force<T>) -> nalgebra::Vector6<T> {
    nalgebra::Vector6::new(
        force.moment.x,
        force.moment.y,
        force.moment.z,
        force.force.x,
        force.force.y,
        force.force.z,
    )
}

/// The force of one end stop on a cylinder at `length`, `rate` (zero inside the stroke; the
/// smooth spring-damper law on either side of the stroke end, differentiated as it is).
pub(crate) fn end_stop_force<T: Real>(
    stops: &CylinderStops,
    stroke: &crate::model::leg::Stroke,
    length: T,
    rate: T,
) -> T {
    let beyond = if length > stroke.max {
        length - stroke.max
    } else if length < stroke.min {
        length - stroke.min
    } else {
        return T::zero();
    };
    beyond * -stops.stiffness - rate * stops.damping
}

/// How far (m) a force-driven cylinder must run past a stroke end before its stop counts as
/// engaged for the notices (10 N on the default 10⁷ N/m stop): the default neutral L1 is the
/// lift stroke's end, where a held cylinder sits within rounding of the stop and would
/// otherwise announce an engagement at every other sub-step.
pub(crate) const ENGAGED_OVERTRAVEL: f64 = 1e-6;

/// Whether a cylinder at `length` is on its end stop (beyond `ENGAGED_OVERTRAVEL`).
fn engaged(stroke: &crate::model::leg::Stroke, length: f64) -> bool {
    length > stroke.max + ENGAGED_OVERTRAVEL || length < stroke.min - ENGAGED_OVERTRAVEL
}

/// Spring energy (J) and damper dissipation (W) of one end stop.
pub(crate) fn end_stop_energy_and_dissipation(
    stops: &CylinderStops,
    stroke: &crate::model::leg::Stroke,
    length: f64,
    rate: f64,
) -> (f64, f64) {
    let beyond = if length > stroke.max {
        length - stroke.max
    } else if length < stroke.min {
        length - stroke.min
    } else {
        return (0.0, 0.0);
    };
    (
        0.5 * stops.stiffness * beyond * beyond,
        stops.damping * rate * rate,
    )
}

/// The two bodies of the leg on `mount` at `pose` (rotary structure, leg): spatial inertias in
/// rear-frame coordinates about J and joint axes. Generic over the scalar: the centres of mass
/// follow the pose; the axes, the masses and the inertias about the centres are constants.
pub(crate) fn leg_bodies<T: Real>(
    geometry: &LegGeometry,
    inertia: &LegInertia,
    mount: &LegMount,
    pose: &LegPose<T>,
) -> [LegBody<T>; 2] {
    let axis = mount
        .to_frame_vector(&Vector2::x())
        .cross(&mount.to_frame_vector(&Vector2::y()));
    let planar = axis * axis.transpose();
    let d = geometry.point_d();
    let c = geometry.point_c();
    let (d_t, c_t) = (
        crate::model::scalar::constant_vector::<T>(d),
        crate::model::scalar::constant_vector::<T>(c),
    );
    let rotary_centre =
        d_t + (pose.e - d_t) * constant::<T>(inertia.rotary_cg_from_d / geometry.rotary_arm_de);
    let leg_centre = c_t + pose.along_leg * constant::<T>(inertia.leg_cg_from_c);
    let body = |mass: f64, pivot_inertia: f64, arm: f64, centre, pivot| {
        let pivot = mount.to_frame(&pivot);
        LegBody {
            inertia: LegBodyInertia {
                mass,
                com: mount.to_frame(&centre),
                inertia_at_com: planar * (pivot_inertia - mass * arm * arm).max(0.0),
            },
            axis: Motion::new(constant3(&axis), constant3(&pivot.cross(&axis))),
        }
    };
    [
        body(
            inertia.rotary_mass,
            inertia.rotary_inertia_about_d,
            inertia.rotary_cg_from_d,
            rotary_centre,
            d,
        ),
        body(
            inertia.leg_mass,
            inertia.leg_inertia_about_c,
            inertia.leg_cg_from_c,
            leg_centre,
            c,
        ),
    ]
}

/// `whole` with the bodies `parts` taken out (mass, centre of mass and inertia about J are
/// additive); `None` when what is left is not a body (mass or rotational inertia about its
/// centre not positive).
fn without(whole: &RigidBodyInertia, parts: &[RigidBodyInertia]) -> Option<RigidBodyInertia> {
    let about_joint = |body: &RigidBodyInertia| {
        let c = body.com;
        body.inertia_at_com
            + (Matrix3::from_diagonal_element(c.norm_squared()) - c * c.transpose()) * body.mass
    };
    let mut mass = whole.mass;
    let mut first_moment = whole.com * whole.mass;
    let mut rotational = about_joint(whole);
    for part in parts {
        mass -= part.mass;
        first_moment -= part.com * part.mass;
        rotational -= about_joint(part);
    }
    if mass.is_nan() || mass <= 0.0 {
        return None;
    }
    let com = first_moment / mass;
    let at_com = rotational
        - (Matrix3::from_diagonal_element(com.norm_squared()) - com * com.transpose()) * mass;
    at_com.cholesky()?;
    Some(RigidBodyInertia {
        mass,
        com,
        inertia_at_com: at_com,
    })
}

/// The rear frame without the four leg bodies at the neutral pose (module docs); in the other
/// leg modes the rear frame itself.
pub(crate) fn rear_body(
    parameters: &ChassisParameters,
    rear: &RigidBodyInertia,
    mounts: &[LegMount; LEG_COUNT],
    neutral: &LegPose,
) -> Result<RigidBodyInertia, ParameterError> {
    if parameters.leg_mode != super::parameters::LegMode::Force {
        return Ok(*rear);
    }
    let parts: Vec<RigidBodyInertia> = mounts
        .iter()
        .flat_map(|mount| {
            leg_bodies(
                &parameters.leg_geometry,
                &parameters.leg_inertia,
                mount,
                neutral,
            )
            .map(|body| body.inertia.rigid())
        })
        .collect();
    without(rear, &parts).ok_or(ParameterError {
        name: "rearFrame.mass",
        value: parameters.rear_frame.mass,
        range: "more than the four legs' moving masses, with a positive definite inertia once \
                they are taken out (legs.mode = 5 (force): rearFrame.* include the legs at the \
                neutral pose)",
    })
}

/// The RK4 stability factor R(z) = 1 + z + z²/2 + z³/6 + z⁴/24 (Hairer & Wanner II, §IV.2): a
/// linear mode ẏ = λ·y integrated in fixed steps h decays only where |R(h·λ)| ≤ 1.
fn rk4_amplification(z: Complex<f64>) -> f64 {
    (Complex::new(1.0, 0.0) + z * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z / 24.0)))).norm()
}

/// The fastest eigenvalues of the force-driven leg on its end stops at `pose` (both cylinders
/// engaged, the worst case: one stop alone meets a heavier effective mass): for the leg's
/// inverse mass in cylinder-length coordinates M_L⁻¹ = (∂L/∂q)·diag(J_D, J_C)⁻¹·(∂L/∂q)ᵀ with
/// the largest eigenvalue μ (1/μ the light mode's mass, ≈ 1.4 kg by default), the roots of
/// s² + c·μ·s + k·μ = 0.
pub(crate) fn end_stop_eigenvalues(
    geometry: &LegGeometry,
    inertia: &LegInertia,
    stops: &CylinderStops,
    pose: &LegPose,
    lengths: Vector2<f64>,
) -> [Complex<f64>; 2] {
    let map = LengthMap::new(geometry, pose, lengths);
    let inverse_mass = Matrix2::new(
        1.0 / inertia.rotary_inertia_about_d,
        0.0,
        0.0,
        1.0 / inertia.leg_inertia_about_c,
    );
    let inverse_length_mass = map.jacobian * inverse_mass * map.jacobian.transpose();
    // Symmetric 2×2: the largest eigenvalue in closed form.
    let (a, b, d) = (
        inverse_length_mass.m11,
        inverse_length_mass.m12,
        inverse_length_mass.m22,
    );
    let mu = 0.5 * (a + d) + (0.25 * (a - d) * (a - d) + b * b).sqrt();
    let half_damping = 0.5 * stops.damping * mu;
    let discriminant = Complex::new(half_damping * half_damping - stops.stiffness * mu, 0.0).sqrt();
    [
        Complex::new(-half_damping, 0.0) + discriminant,
        Complex::new(-half_damping, 0.0) - discriminant,
    ]
}

/// `solver.mode` = fixed step with `legs.mode` = force: the fixed RK4 sub-steps (at most
/// `solver.maxStep` long) must keep the end stops' light mode stable at the neutral pose and at
/// the four stroke-end corners (where the stops act), or the
/// first stop contact (the default neutral L1 is the lift stroke's end) grows without bound
/// within a fraction of a second (measured: a frame flips after 23 ms at 7.5 ms with slack
/// cylinders, a wheel sinks after 0.15 s held by the holding forces). Refused at
/// initialization, naming `solver.maxStep`, instead of integrating garbage; the variable-step
/// mode's error control shortens its sub-steps on the stops by itself.
pub(crate) fn check_fixed_step_stops(
    parameters: &ChassisParameters,
    neutral: &LegPose,
) -> Result<(), ParameterError> {
    if parameters.leg_mode != super::parameters::LegMode::Force
        || parameters.solver_mode != super::parameters::SolverMode::FixedStep
    {
        return Ok(());
    }
    let geometry = &parameters.leg_geometry;
    let (lift, drop) = (geometry.lift_stroke, geometry.drop_stroke);
    // The stops engage at the stroke ends, where the light mode's mass differs from the
    // neutral pose's (lighter when folded: a step stable at the neutral pose rang on the stops).
    let corners = [
        (
            parameters.neutral_lift_length,
            parameters.neutral_drop_length,
        ),
        (lift.min, drop.min),
        (lift.min, drop.max),
        (lift.max, drop.min),
        (lift.max, drop.max),
    ];
    let h = parameters.max_step;
    let stable = corners.iter().all(|&(lift_length, drop_length)| {
        let pose = if (lift_length, drop_length)
            == (
                parameters.neutral_lift_length,
                parameters.neutral_drop_length,
            ) {
            *neutral
        } else {
            geometry.pose(lift_length, drop_length)
        };
        end_stop_eigenvalues(
            geometry,
            &parameters.leg_inertia,
            &parameters.cylinder_stops,
            &pose,
            Vector2::new(lift_length, drop_length),
        )
        .iter()
        // A stroke corner the geometry cannot assemble (non-finite) is never reached: the
        // stops engage before it, and the neutral pose is always checked.
        .all(|lambda| {
            let z = lambda * h;
            !(z.re.is_finite() && z.im.is_finite()) || rk4_amplification(z) <= 1.0
        })
    });
    if stable {
        return Ok(());
    }
    Err(ParameterError {
        name: "solver.maxStep",
        value: h,
        range: "short enough for the end stops in solver.mode = 1 (fixedStep) with legs.mode = 5 \
                (force): |R(h*lambda)| <= 1 for the classical RK4 on the stops' light leg mode \
                (at most 0.38 ms with the default legs.endStop.*; docs/chassis-model.md, \
                \"Fixed-step mode\")",
    })
}

impl Chassis {
    /// The legs' coordinates at the neutral cylinder lengths, at rest.
    pub(crate) fn neutral_leg_coordinates(&self) -> [LegCoordinates; LEG_COUNT] {
        [LegCoordinates {
            theta1: self.neutral_pose.theta1,
            phi: self.neutral_pose.phi,
            theta1_rate: 0.0,
            phi_rate: 0.0,
        }; LEG_COUNT]
    }

    /// The force-driven legs' poses and cylinder lengths from their coordinates, and which
    /// cylinders are on an end stop (`pushing_stop`, for the notices; the rates follow in
    /// [`Chassis::force_leg_dynamics`]; the Jacobian of the length-driven modes is not used in
    /// this mode and keeps its neutral value).
    pub(crate) fn force_leg_motions<T: ForceLegScalar>(
        &self,
        state: &Configuration<T>,
        legs: &mut [LegMotion<T>; LEG_COUNT],
    ) {
        for (motion, coordinates) in legs.iter_mut().zip(&state.leg_coordinates) {
            let (pose, lift, drop) = self
                .leg_kinematics
                .pose_at_angles(coordinates.theta1, coordinates.phi);
            motion.pose = pose;
            motion.lengths = Cylinders { lift, drop };
            let geometry = &self.parameters.leg_geometry;
            motion.pushing_stop = (
                engaged(&geometry.lift_stroke, lift.value()),
                engaged(&geometry.drop_stroke, drop.value()),
            );
        }
    }

    /// The accelerations of the vehicle and of the force-driven legs (module docs).
    ///
    /// `vehicle` holds the generalized forces of the vehicle's own bodies (rear frame without
    /// the legs, front frame); on return it holds them with the leg bodies' wrenches added to
    /// the base rows (the force the whole vehicle receives: what the equilibrium balances).
    /// `leg_wrenches` are the tyre (and drive) wrenches on each leg's wheel, rear-frame
    /// coordinates about J. Returns ν̇, or `None` when the mass matrix is not positive definite.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn force_leg_dynamics<T: ForceLegScalar>(
        &self,
        state: &Configuration<T>,
        frames: &super::kinematics::Frames<T>,
        gravity_rear: &Vector3<T>,
        applied: &[Cylinders<T>; LEG_COUNT],
        leg_wrenches: &[Force<T>; LEG_COUNT],
        legs: &mut [LegMotion<T>; LEG_COUNT],
        dynamics: &mut [LegDynamics<T>; LEG_COUNT],
        vehicle: &mut Velocities<T>,
    ) -> Option<Velocities<T>> {
        let p = &self.parameters;
        let geometry = &p.leg_geometry;
        let mut mass = self.mass_matrix_with(&self.rear_body_inertia, frames);
        let mut right = *vehicle;
        let rear_velocity = &frames.rear_velocity;
        let zero = T::zero();
        let no_cylinder_force = Cylinders {
            lift: zero,
            drop: zero,
        };
        // Per body: (h_b, d_b, u_b) for the back-substitution.
        let mut eliminated = [[(Force::zero(), zero, zero); 2]; LEG_COUNT];
        for (leg, (((mount, motion), coordinates), (dynamic, slot))) in self
            .legs
            .iter()
            .zip(legs.iter_mut())
            .zip(&state.leg_coordinates)
            .zip(dynamics.iter_mut().zip(eliminated.iter_mut()))
            .enumerate()
        {
            let lengths = Vector2::new(motion.lengths.lift, motion.lengths.drop);
            let map = LengthMap::at_points(geometry, &motion.pose.points(), lengths);
            let angle_rates = Vector2::new(coordinates.theta1_rate, coordinates.phi_rate);
            let rates = map.jacobian * angle_rates;
            motion.rates = Cylinders {
                lift: rates.x,
                drop: rates.y,
            };
            let stop_forces = Vector2::new(
                end_stop_force(&p.cylinder_stops, &geometry.lift_stroke, lengths.x, rates.x),
                end_stop_force(&p.cylinder_stops, &geometry.drop_stroke, lengths.y, rates.y),
            );
            let applied = applied.get(leg).copied().unwrap_or(no_cylinder_force);
            let applied = Vector2::new(applied.lift, applied.drop);
            let cylinder_stops = map.jacobian.transpose() * stop_forces;
            let cylinder_applied = map.jacobian.transpose() * applied;
            let bodies = leg_bodies(geometry, &p.leg_inertia, mount, &motion.pose);
            let wheel_wrench = leg_wrenches.get(leg).copied().unwrap_or(Force::zero());
            let mut passive = Vector2::from_element(zero);
            for (index, (body, eliminated)) in bodies.iter().zip(slot.iter_mut()).enumerate() {
                let rate = if index == 0 {
                    angle_rates.x
                } else {
                    angle_rates.y
                };
                let velocity = *rear_velocity + scaled(&body.axis, rate);
                let bias = scaled(&rear_velocity.cross_motion(&body.axis), rate);
                let mut external = Force::at_point(
                    &body.inertia.com,
                    &(gravity_rear * constant::<T>(body.inertia.mass)),
                );
                if index == 1 {
                    external += wheel_wrench;
                }
                let net = external
                    - body.inertia.momentum(&bias)
                    - velocity.cross_force(&body.inertia.momentum(&velocity));
                let h = body.inertia.momentum(&body.axis);
                let d = body.axis.dot(&h);
                let own = body.axis.dot(&net)
                    + if index == 0 {
                        cylinder_stops.x
                    } else {
                        cylinder_stops.y
                    };
                let u = own
                    + if index == 0 {
                        cylinder_applied.x
                    } else {
                        cylinder_applied.y
                    };
                if index == 0 {
                    passive.x = own;
                } else {
                    passive.y = own;
                }
                if d.value().is_nan() || d <= 0.0 {
                    return None;
                }
                // The whole vehicle's base rows: the leg body's wrench.
                let net_vector = force_vector(&net);
                let h_vector = force_vector(&h);
                for row in 0..6 {
                    if let Some(v) = vehicle.get_mut(row) {
                        *v += net_vector.get(row).copied().unwrap_or(zero);
                    }
                }
                // The articulated-body step: its inertia less what its own joint takes.
                let articulated =
                    body.inertia.matrix() - h_vector * h_vector.transpose() * (T::one() / d);
                let mut block = mass.fixed_view_mut::<6, 6>(0, 0);
                block += articulated;
                let mut base_rows = right.fixed_rows_mut::<6>(0);
                base_rows += net_vector - h_vector * (u / d);
                *eliminated = (h, d, u);
            }
            dynamic.length_jacobian = map.jacobian;
            dynamic.stop_forces = stop_forces;
            dynamic.passive_forces = passive;
        }
        let accelerations = T::solve_positive_definite(mass, &right)?;
        let base = Motion::new(
            accelerations.fixed_rows::<3>(0).into_owned(),
            accelerations.fixed_rows::<3>(3).into_owned(),
        );
        for (dynamic, slot) in dynamics.iter_mut().zip(&eliminated) {
            let [(h_r, d_r, u_r), (h_l, d_l, u_l)] = *slot;
            dynamic.accelerations =
                Vector2::new((u_r - base.dot(&h_r)) / d_r, (u_l - base.dot(&h_l)) / d_l);
        }
        Some(accelerations)
    }

    /// The holding forces at `evaluation` with force-driven legs (`leg[i].*Cylinder.force`, in
    /// both scalars' outputs); `None` in the other modes, or where
    /// [`Chassis::holding_forces`] finds no solution.
    pub(crate) fn evaluated_holding_forces<T: ForceLegScalar>(
        &self,
        evaluation: &super::dynamics::Evaluation<T>,
    ) -> Option<[Vector2<T>; LEG_COUNT]> {
        if self.parameters.leg_mode != super::parameters::LegMode::Force {
            return None;
        }
        self.holding_forces(
            &evaluation.frames,
            &evaluation.legs,
            &evaluation.leg_dynamics,
            &evaluation.generalized_forces,
        )
    }

    /// The cylinder forces that hold each force-driven leg still relative to the rear frame at
    /// this instant (N, push > 0): the legs-locked motion of the vehicle (the base block of M
    /// with the leg bodies rigid, solved for the whole vehicle's generalized forces), then the
    /// forces that give q̈ = 0 in each leg's two equations. At a static start these are the
    /// static holding forces (`leg[i].*Cylinder.force` in force mode).
    pub(crate) fn holding_forces<T: ForceLegScalar>(
        &self,
        frames: &super::kinematics::Frames<T>,
        legs: &[LegMotion<T>; LEG_COUNT],
        dynamics: &[LegDynamics<T>; LEG_COUNT],
        vehicle: &Velocities<T>,
    ) -> Option<[Vector2<T>; LEG_COUNT]> {
        let p = &self.parameters;
        let mut mass = self.mass_matrix_with(&self.rear_body_inertia, frames);
        // Fixed-size (no allocation on the output path).
        let all_bodies: [Option<[LegBody<T>; 2]>; LEG_COUNT] = std::array::from_fn(|leg| {
            let (mount, motion) = (self.legs.get(leg)?, legs.get(leg)?);
            Some(leg_bodies(
                &p.leg_geometry,
                &p.leg_inertia,
                mount,
                &motion.pose,
            ))
        });
        for body in all_bodies.iter().flatten().flatten() {
            let mut block = mass.fixed_view_mut::<6, 6>(0, 0);
            block += body.inertia.matrix();
        }
        let locked = T::solve_positive_definite(mass, vehicle)?;
        let base = Motion::new(
            locked.fixed_rows::<3>(0).into_owned(),
            locked.fixed_rows::<3>(3).into_owned(),
        );
        let mut forces = [Vector2::from_element(T::zero()); LEG_COUNT];
        for ((force, bodies), dynamic) in forces.iter_mut().zip(&all_bodies).zip(dynamics) {
            let [rotary, leg] = bodies.as_ref()?;
            // d_b·q̈_b = u_b − h_bᵀ·a_R = 0 with u_b = passive_b + ((∂L/∂q)ᵀ·F)_b.
            let needed = Vector2::new(
                base.dot(&rotary.inertia.momentum(&rotary.axis)),
                base.dot(&leg.inertia.momentum(&leg.axis)),
            ) - dynamic.passive_forces;
            *force = T::solve_transposed(&dynamic.length_jacobian, &needed)?;
        }
        Some(forces)
    }

    /// Kinetic and potential energy of the leg bodies and the end stops' spring energy (J).
    pub(crate) fn force_leg_energy(
        &self,
        state: &Configuration,
        frames: &super::kinematics::Frames,
        legs: &[LegMotion; LEG_COUNT],
    ) -> f64 {
        let p = &self.parameters;
        let geometry = &p.leg_geometry;
        let mut energy = 0.0;
        for ((mount, motion), coordinates) in self.legs.iter().zip(legs).zip(&state.leg_coordinates)
        {
            let bodies = leg_bodies(geometry, &p.leg_inertia, mount, &motion.pose);
            for (index, body) in bodies.iter().enumerate() {
                let rate = if index == 0 {
                    coordinates.theta1_rate
                } else {
                    coordinates.phi_rate
                };
                let velocity = frames.rear_velocity + scaled(&body.axis, rate);
                let height = (state.joint_position + frames.rear_rotation * body.inertia.com).z;
                energy += body.inertia.rigid().kinetic_energy(&velocity)
                    + p.gravity * body.inertia.mass * height;
            }
            let (lift, _) = end_stop_energy_and_dissipation(
                &p.cylinder_stops,
                &geometry.lift_stroke,
                motion.lengths.lift,
                motion.rates.lift,
            );
            let (drop, _) = end_stop_energy_and_dissipation(
                &p.cylinder_stops,
                &geometry.drop_stroke,
                motion.lengths.drop,
                motion.rates.drop,
            );
            energy += lift + drop;
        }
        energy
    }
}

#[cfg(test)]
mod tests {
    use super::super::kinematics::frames;
    use super::super::parameters::{ChassisParameters, LegMode};
    use super::*;
    use nalgebra::{SMatrix, UnitQuaternion};

    /// A measurement, not a check: the output trace hash (every output's shortest round-trip
    /// digits at every 7.5 ms point) of 6 s of force-driven legs at 0.42 m/s onto the paper's
    /// obstacle, the cylinders driven by the holding-force outputs plus a weak position loop
    /// (5000 N/m, 150 N·s/m about the start's lengths, as the `force_legs` bench's master), to
    /// compare a build before and after a refactor that must keep the results bit-identical.
    /// Run: `cargo test --release -p fmu --lib force_mode_output_trace_hash -- --ignored
    /// --nocapture`.
    #[test]
    #[ignore = "a measurement: prints a force-mode output trace hash"]
    fn force_mode_output_trace_hash() {
        use std::hash::{DefaultHasher, Hash, Hasher};
        let speed = 0.42;
        let parameters = ChassisParameters {
            leg_mode: LegMode::Force,
            obstacle: crate::model::terrain::Obstacle {
                height: 0.1,
                start_x: speed * 3.8 + 0.0478,
                ..crate::model::terrain::Obstacle::default()
            },
            ..ChassisParameters::default()
        };
        let chassis = Chassis::new(&parameters).unwrap_or_else(|e| panic!("{e}"));
        let mut inputs = super::super::state::ChassisInputs::driving(speed);
        let mut state = chassis
            .equilibrium(&inputs)
            .unwrap_or_else(|e| panic!("{e}"));
        let first = chassis
            .outputs(&state, &inputs)
            .unwrap_or_else(|e| panic!("{e}"));
        let mut out = first;
        let mut hasher = DefaultHasher::new();
        let mut peak: f64 = 0.0;
        for _ in 0..800 {
            for ((applied, now), start) in inputs
                .cylinder_forces
                .iter_mut()
                .zip(&out.legs)
                .zip(&first.legs)
            {
                applied.lift = now.lift_force + 5000.0 * (start.lift_length - now.lift_length)
                    - 150.0 * now.lift_rate;
                applied.drop = now.drop_force + 5000.0 * (start.drop_length - now.drop_length)
                    - 150.0 * now.drop_rate;
            }
            chassis
                .advance(&mut state, &inputs, 0.0075)
                .unwrap_or_else(|e| panic!("{e}"));
            out = chassis
                .outputs(&state, &inputs)
                .unwrap_or_else(|e| panic!("{e}"));
            format!("{out:?}").hash(&mut hasher);
            peak = peak.max((out.joint_pitch - first.joint_pitch).abs());
        }
        println!(
            "force-mode trace hash {:016x}, peak pitch {:.6} deg",
            hasher.finish(),
            peak.to_degrees()
        );
    }

    /// The dual outputs of force-driven legs (lengths, rates, holding forces) carry the
    /// simulation's values: the dual evaluation runs the same code.
    #[test]
    fn the_dual_leg_outputs_are_the_outputs() {
        use super::super::state::ChassisInputs;
        use crate::model::scalar::Dual64;
        let chassis = Chassis::new(&ChassisParameters {
            leg_mode: LegMode::Force,
            ..ChassisParameters::default()
        })
        .unwrap_or_else(|e| panic!("{e}"));
        let mut inputs = ChassisInputs {
            crane_force: Vector3::new(300.0, -100.0, -2000.0),
            ..ChassisInputs::driving(0.3)
        };
        for (leg, applied) in inputs.cylinder_forces.iter_mut().enumerate() {
            applied.lift = 4000.0 + 100.0 * leg as f64;
            applied.drop = 2000.0;
        }
        let mut state = chassis
            .equilibrium(&inputs)
            .unwrap_or_else(|e| panic!("{e}"));
        // Off the start: the legs moving and a little into their strokes.
        for (leg, coordinates) in state.configuration.leg_coordinates.iter_mut().enumerate() {
            coordinates.theta1 += 0.01;
            coordinates.phi -= 0.005 * leg as f64;
            coordinates.theta1_rate = 0.05;
            coordinates.phi_rate = -0.02 * leg as f64;
        }
        state.cache = None;
        let outputs = chassis
            .outputs(&state, &inputs)
            .unwrap_or_else(|e| panic!("{e}"));
        let x = state.configuration.ode_states();
        let dual_x = x.map(Dual64::from);
        let configuration = Configuration::from_ode_states_of(&dual_x, state.configuration.time);
        let constant_pair = |c: &Cylinders| Cylinders {
            lift: Dual64::from(c.lift),
            drop: Dual64::from(c.drop),
        };
        let dual_inputs = ChassisInputs {
            drive_speed: Dual64::from(inputs.drive_speed),
            steering_angle: Dual64::from(inputs.steering_angle),
            cylinder_velocities: inputs.cylinder_velocities.map(|c| constant_pair(&c)),
            crane_force: inputs.crane_force.map(Dual64::from),
            crane_torque: inputs.crane_torque.map(Dual64::from),
            drive_torques: inputs.drive_torques.map(Dual64::from),
            cylinder_forces: inputs.cylinder_forces.map(|c| constant_pair(&c)),
        };
        let dual = chassis
            .dual_outputs(&configuration, &dual_inputs)
            .unwrap_or_else(|e| panic!("{e}"));
        for (leg, (value, dual)) in outputs.legs.iter().zip(&dual.legs).enumerate() {
            for (name, value, dual) in [
                ("lift length", value.lift_length, dual.lift_length),
                ("drop length", value.drop_length, dual.drop_length),
                ("lift rate", value.lift_rate, dual.lift_rate),
                ("drop rate", value.drop_rate, dual.drop_rate),
                ("lift force", value.lift_force, dual.lift_force),
                ("drop force", value.drop_force, dual.drop_force),
            ] {
                assert!(
                    (dual.re - value).abs() <= 1e-9 * value.abs().max(1.0),
                    "leg {leg} {name}: {} vs {value}",
                    dual.re
                );
            }
        }
    }

    #[test]
    fn the_legs_taken_out_leave_the_vehicle_as_the_other_modes_have_it() {
        let parameters = ChassisParameters {
            leg_mode: LegMode::Force,
            ..ChassisParameters::default()
        };
        let chassis = Chassis::new(&parameters).unwrap_or_else(|e| panic!("{e}"));
        let neutral = chassis.neutral_pose;
        let mut parts: Vec<RigidBodyInertia> = chassis
            .legs
            .iter()
            .flat_map(|mount| {
                leg_bodies(
                    &parameters.leg_geometry,
                    &parameters.leg_inertia,
                    mount,
                    &neutral,
                )
                .map(|b| b.inertia.rigid())
            })
            .collect();
        parts.push(chassis.rear_body_inertia);
        let whole = chassis.rear_inertia.matrix();
        let sum = parts
            .iter()
            .fold(nalgebra::Matrix6::zeros(), |acc, b| acc + b.matrix());
        assert!((whole - sum).amax() < 1e-9, "{whole} vs {sum}");
        assert!((chassis.rear_body_inertia.mass - 460.0).abs() < 1e-9);
    }

    #[test]
    fn the_articulated_solution_is_the_full_mass_matrix_solution() {
        // The 16-dimensional M·[ν̇; q̈] = Q assembled from its definition (the vehicle's M, the
        // leg bodies' inertias on the base block, the couplings h_b, d_b on the diagonal)
        // against the articulated-body elimination.
        let parameters = ChassisParameters {
            leg_mode: LegMode::Force,
            ..ChassisParameters::default()
        };
        let chassis = Chassis::new(&parameters).unwrap_or_else(|e| panic!("{e}"));
        let mut configuration = Configuration {
            time: 0.0,
            joint_position: Vector3::new(0.1, 0.2, 0.5),
            rear_orientation: UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3),
            joint_yaw: 0.4,
            joint_pitch: -0.3,
            joint_roll: 0.2,
            rear_angular_velocity: Vector3::new(0.3, -0.5, 0.7),
            joint_velocity: Vector3::new(1.0, 0.2, -0.3),
            joint_pitch_rate: 0.8,
            joint_roll_rate: -0.6,
            cylinders: Default::default(),
            distance: 0.0,
            wheel_spins: Default::default(),
            leg_coordinates: chassis.neutral_leg_coordinates(),
        };
        for (leg, coordinates) in configuration.leg_coordinates.iter_mut().enumerate() {
            coordinates.theta1 += 0.05 * leg as f64;
            coordinates.phi -= 0.03 * leg as f64;
            coordinates.theta1_rate = 0.7 - 0.2 * leg as f64;
            coordinates.phi_rate = -0.4 + 0.3 * leg as f64;
        }
        let frames = frames(&configuration, 0.2);
        let mut legs = [chassis.neutral_leg_motion(); LEG_COUNT];
        chassis.force_leg_motions(&configuration, &mut legs);
        let applied = std::array::from_fn(|leg| Cylinders {
            lift: 3000.0 + 100.0 * leg as f64,
            drop: 2500.0 - 70.0 * leg as f64,
        });
        let wrenches = std::array::from_fn(|leg| {
            Force::new(
                Vector3::new(10.0, -40.0 * leg as f64, 5.0),
                Vector3::new(50.0, 20.0, 1800.0 + leg as f64),
            )
        });
        let vehicle_forces =
            Velocities::from([120.0, -340.0, 55.0, 900.0, -2100.0, 10900.0, 75.0, -30.0]);
        let mut vehicle = vehicle_forces;
        let mut dynamics = [LegDynamics::default(); LEG_COUNT];
        let gravity = Vector3::new(0.3, -0.2, -9.8);
        let accelerations = chassis
            .force_leg_dynamics(
                &configuration,
                &frames,
                &gravity,
                &applied,
                &wrenches,
                &mut legs,
                &mut dynamics,
                &mut vehicle,
            )
            .unwrap_or_else(|| panic!("not positive definite"));
        // The full system.
        let mut mass = SMatrix::<f64, 16, 16>::zeros();
        mass.fixed_view_mut::<8, 8>(0, 0)
            .copy_from(&chassis.mass_matrix_with(&chassis.rear_body_inertia, &frames));
        let mut right = nalgebra::SVector::<f64, 16>::zeros();
        right.fixed_rows_mut::<8>(0).copy_from(&vehicle);
        for (leg, (mount, motion)) in chassis.legs.iter().zip(&legs).enumerate() {
            let bodies = leg_bodies(
                &parameters.leg_geometry,
                &parameters.leg_inertia,
                mount,
                &motion.pose,
            );
            for (index, body) in bodies.iter().enumerate() {
                let k = 8 + 2 * leg + index;
                let mut block = mass.fixed_view_mut::<6, 6>(0, 0);
                block += body.inertia.matrix();
                let h = force_vector(&body.inertia.momentum(&body.axis));
                for row in 0..6 {
                    mass[(row, k)] = h[row];
                    mass[(k, row)] = h[row];
                }
                mass[(k, k)] = body.axis.dot(&body.inertia.momentum(&body.axis));
                let passive = dynamics[leg].passive_forces;
                let cylinder = dynamics[leg].length_jacobian.transpose()
                    * Vector2::new(applied[leg].lift, applied[leg].drop);
                right[k] = if index == 0 {
                    passive.x + cylinder.x
                } else {
                    passive.y + cylinder.y
                };
            }
        }
        let full = mass
            .cholesky()
            .unwrap_or_else(|| panic!("not positive definite"))
            .solve(&right);
        for row in 0..8 {
            assert!(
                (full[row] - accelerations[row]).abs() < 1e-9 * full.amax(),
                "row {row}: {} vs {}",
                full[row],
                accelerations[row]
            );
        }
        for (leg, dynamic) in dynamics.iter().enumerate() {
            for (index, value) in [dynamic.accelerations.x, dynamic.accelerations.y]
                .iter()
                .enumerate()
            {
                let reference = full[8 + 2 * leg + index];
                assert!(
                    (reference - value).abs() < 1e-9 * full.amax(),
                    "leg {leg} coordinate {index}: {reference} vs {value}"
                );
            }
        }
    }
}
