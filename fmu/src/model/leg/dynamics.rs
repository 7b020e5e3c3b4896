//! 2-DOF Euler–Lagrange dynamics of the wheel-leg (MODEL.md §4.4), SI units.
//!
//! Generalised coordinates q = (θ1, φ): the rotary structure about D and the leg about C. With
//! both cylinders as force elements they are independent and the mass matrix is constant,
//! M = diag(J_D, J_C):
//!
//! ```text
//! M·q̈ = Q_g(q) + Q_w(q, f) + (∂L/∂q)ᵀ·F              (F = cylinder forces, push > 0)
//! Q_g = (m_r·g·∂G_r/∂θ1, m_l·g·∂G_l/∂φ)               (gravity g: a vector in the leg frame)
//! Q_w = (0, L_CF·(−sin φ, cos φ)·f)                   (ground force f on the wheel at F)
//! ```
//!
//! The cylinder lengths are explicit functions of q: L1 = |E(θ1)|, L2 = |A(φ) − B(θ1)|. So
//! L̇ = (∂L/∂q)·q̇ and L̈ = (∂L/∂q)·q̈ + κ, κ_i = q̇ᵀ·(∂²L_i/∂q²)·q̇, with the Hessians in
//! closed form ([`LengthMap`]): the second-order terms are exact, not finite differences.
//! In cylinder-length coordinates the same equations read
//!
//! ```text
//! M_L·L̈ = F + b,   M_L = (∂L/∂q)⁻ᵀ·M·(∂L/∂q)⁻¹,   b = (∂L/∂q)⁻ᵀ·(Q_g + Q_w + M·(∂L/∂q)⁻¹·κ)
//! ```
//!
//! which is what velocity mode (inverse dynamics) and force mode (forward dynamics, stroke stops
//! as constraints on one length) both need.

use nalgebra::{Matrix2, Vector2};
use serde::{Deserialize, Serialize};

use super::geometry::{unit, LegGeometry};
use super::kinematics::{LegPoints, LegPose};
use crate::model::scalar::{constant_vector, Real};

/// Inertial data of the moving bodies (MODEL.md §4.4, assumption A3), SI.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LegInertia {
    /// m_l: leg with wheel, hub and motor (kg).
    pub leg_mass: f64,
    /// R_l: distance of the leg's centre of mass from C, on the line C→F (m).
    pub leg_cg_from_c: f64,
    /// J_C: moment of inertia of leg + wheel about C (kg·m²).
    pub leg_inertia_about_c: f64,
    /// m_r: rotary structure BDE (kg).
    pub rotary_mass: f64,
    /// Distance of the rotary structure's centre of mass from D, on the line D→E (m).
    pub rotary_cg_from_d: f64,
    /// J_D: moment of inertia of the rotary structure about D (kg·m²).
    pub rotary_inertia_about_d: f64,
}

impl Default for LegInertia {
    /// MODEL.md A3.
    fn default() -> Self {
        Self {
            leg_mass: 45.0,
            leg_cg_from_c: 0.583,
            leg_inertia_about_c: 18.2,
            rotary_mass: 5.0,
            rotary_cg_from_d: 0.08,
            rotary_inertia_about_d: 0.05,
        }
    }
}

impl LegInertia {
    /// No mass and no inertia: the quasi-static leg of MODEL.md §4.4 "static cylinder forces".
    pub const MASSLESS: Self = Self {
        leg_mass: 0.0,
        leg_cg_from_c: 0.0,
        leg_inertia_about_c: 0.0,
        rotary_mass: 0.0,
        rotary_cg_from_d: 0.0,
        rotary_inertia_about_d: 0.0,
    };

    /// Every value finite and ≥ 0, and each inertia at least m·R² (parallel-axis theorem). The
    /// error names the field.
    pub fn validate(&self) -> Result<(), String> {
        let values = [
            ("leg_mass", self.leg_mass),
            ("leg_cg_from_c", self.leg_cg_from_c),
            ("leg_inertia_about_c", self.leg_inertia_about_c),
            ("rotary_mass", self.rotary_mass),
            ("rotary_cg_from_d", self.rotary_cg_from_d),
            ("rotary_inertia_about_d", self.rotary_inertia_about_d),
        ];
        for (name, value) in values {
            if !(value.is_finite() && value >= 0.0) {
                return Err(format!("{name} = {value} must be finite and non-negative"));
            }
        }
        let leg_point_mass = self.leg_mass * self.leg_cg_from_c * self.leg_cg_from_c;
        if self.leg_inertia_about_c < leg_point_mass * (1.0 - 1e-12) {
            return Err(format!(
                "leg_inertia_about_c = {} kg·m² must be at least leg_mass·leg_cg_from_c² = {leg_point_mass} kg·m²",
                self.leg_inertia_about_c
            ));
        }
        let rotary_point_mass = self.rotary_mass * self.rotary_cg_from_d * self.rotary_cg_from_d;
        if self.rotary_inertia_about_d < rotary_point_mass * (1.0 - 1e-12) {
            return Err(format!(
                "rotary_inertia_about_d = {} kg·m² must be at least rotary_mass·rotary_cg_from_d² = {rotary_point_mass} kg·m²",
                self.rotary_inertia_about_d
            ));
        }
        Ok(())
    }

    /// Whether forward dynamics is defined (both inertias > 0, so M is invertible).
    pub fn has_inertia(&self) -> bool {
        self.leg_inertia_about_c > 0.0 && self.rotary_inertia_about_d > 0.0
    }

    /// M = diag(J_D, J_C).
    pub fn mass_matrix(&self) -> Matrix2<f64> {
        Matrix2::new(
            self.rotary_inertia_about_d,
            0.0,
            0.0,
            self.leg_inertia_about_c,
        )
    }
}

/// The cylinder lengths as functions of q = (θ1, φ), with first and second derivatives.
///
/// Everything from here to [`LengthSpaceDynamics::respond`] is generic over the scalar (`f64`,
/// or a dual number for exact partial derivatives, [`crate::model::scalar`]); with `f64` every
/// operation is that of the plain `f64` code (a constant moved to the right of a commutative
/// operation is the same IEEE operation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LengthMap<T: Real = f64> {
    /// ∂L/∂q = [[dL1/dθ1, 0], [∂L2/∂θ1, ∂L2/∂φ]] (m/rad), lower triangular.
    pub jacobian: Matrix2<T>,
    /// d²L1/dθ1² (m/rad²).
    pub lift_hessian: T,
    /// ∂²L2/∂q² (m/rad²), symmetric.
    pub drop_hessian: Matrix2<T>,
}

impl<T: Real> LengthMap<T> {
    /// At `pose`, with `lengths` = (L1, L2) of that pose.
    pub fn new(geometry: &LegGeometry, pose: &LegPose<T>, lengths: Vector2<T>) -> Self {
        Self::at_points(geometry, &pose.points(), lengths)
    }

    /// At the pose with the points `pose`, with `lengths` = (L1, L2) of that pose.
    pub fn at_points(geometry: &LegGeometry, pose: &LegPoints<T>, lengths: Vector2<T>) -> Self {
        // The directions come from the pose's points, not from its angles (no trigonometry).
        // L1 = |E|, E = D − L_DE·(cos θ1, sin θ1): E′ = L_DE·(sin θ1, −cos θ1), E″ = D − E.
        let point_d = constant_vector::<T>(geometry.point_d());
        let d_minus_e = point_d - pose.e;
        let e1 = turned_clockwise(&d_minus_e);
        let e2 = d_minus_e;
        let lift = lengths.x;
        let dlift = pose.e.dot(&e1) / lift;
        let lift_hessian = (e1.dot(&e1) + pose.e.dot(&e2) - dlift * dlift) / lift;
        // L2 = |d|, d = A(φ) − B(θ1), B = D − L_DB·(cos ψ, sin ψ), ψ = θ1 + ∠BDE:
        // ∂d/∂θ1 = −B′, ∂d/∂φ = A′, ∂²d/∂θ1² = −B″ = B − D, ∂²d/∂φ² = −(A − C).
        let d_minus_b = point_d - pose.b;
        let d_theta = -turned_clockwise(&d_minus_b);
        let d_theta_theta = -d_minus_b;
        let d_phi = pose.leg_normal() * T::from(geometry.leg_ca);
        let d_phi_phi = pose.along_leg * T::from(-geometry.leg_ca);
        let drop = lengths.y;
        let d = pose.a - pose.b;
        let g_theta = d.dot(&d_theta) / drop;
        let g_phi = d.dot(&d_phi) / drop;
        let h_tt = (d_theta.dot(&d_theta) + d.dot(&d_theta_theta) - g_theta * g_theta) / drop;
        let h_tp = (d_theta.dot(&d_phi) - g_theta * g_phi) / drop;
        let h_pp = (d_phi.dot(&d_phi) + d.dot(&d_phi_phi) - g_phi * g_phi) / drop;
        Self {
            jacobian: Matrix2::new(dlift, T::from(0.0), g_theta, g_phi),
            lift_hessian,
            drop_hessian: Matrix2::new(h_tt, h_tp, h_tp, h_pp),
        }
    }

    /// (∂L/∂q)⁻¹, by the triangular structure.
    pub fn inverse_jacobian(&self) -> Matrix2<T> {
        let a = self.jacobian.m11;
        let c = self.jacobian.m21;
        let d = self.jacobian.m22;
        let one = T::from(1.0);
        Matrix2::new(one / a, T::from(0.0), -c / (a * d), one / d)
    }

    /// q̇ = (∂L/∂q)⁻¹·L̇ = (θ̇1, φ̇).
    pub fn angle_rates(&self, length_rates: Vector2<T>) -> Vector2<T> {
        self.inverse_jacobian() * length_rates
    }

    /// κ = (q̇ᵀ·∂²L1/∂q²·q̇, q̇ᵀ·∂²L2/∂q²·q̇): L̈ = (∂L/∂q)·q̈ + κ.
    pub fn second_order_terms(&self, angle_rates: Vector2<T>) -> Vector2<T> {
        let theta_rate = angle_rates.x;
        Vector2::new(
            self.lift_hessian * theta_rate * theta_rate,
            angle_rates.dot(&(self.drop_hessian * angle_rates)),
        )
    }

    /// q̈ for length accelerations L̈ at angle rates q̇: (∂L/∂q)⁻¹·(L̈ − κ).
    pub fn angle_accelerations(
        &self,
        angle_rates: Vector2<T>,
        length_accelerations: Vector2<T>,
    ) -> Vector2<T> {
        self.inverse_jacobian() * (length_accelerations - self.second_order_terms(angle_rates))
    }
}

/// (v.y, −v.x): `v` turned clockwise by 90°. For a point D − L·(cos t, sin t) on a circle about
/// D, d/dt = L·(sin t, −cos t) = `turned_clockwise`(L·(cos t, sin t)).
fn turned_clockwise<T: Real>(v: &Vector2<T>) -> Vector2<T> {
    Vector2::new(v.y, -v.x)
}

/// Generalised gravity and wheel forces Q_g + Q_w on q = (θ1, φ) (N·m).
pub fn generalized_forces(
    geometry: &LegGeometry,
    inertia: &LegInertia,
    pose: &LegPose,
    wheel_force: Vector2<f64>,
    gravity: Vector2<f64>,
) -> Vector2<f64> {
    generalized_forces_at(geometry, inertia, &pose.points(), wheel_force, gravity)
}

/// [`generalized_forces`] at the pose with the points `pose`.
pub fn generalized_forces_at<T: Real>(
    geometry: &LegGeometry,
    inertia: &LegInertia,
    pose: &LegPoints<T>,
    wheel_force: Vector2<T>,
    gravity: Vector2<T>,
) -> Vector2<T> {
    // G_r = D − R_r·(cos θ1, sin θ1), G_l = C + R_l·(cos φ, sin φ); the directions from the
    // pose's points: (cos θ1, sin θ1) = (D − E)/L_DE.
    let from_e_toward_d =
        (constant_vector::<T>(geometry.point_d()) - pose.e) / T::from(geometry.rotary_arm_de);
    let rotary_cg_rate = turned_clockwise(&from_e_toward_d) * T::from(inertia.rotary_cg_from_d);
    let normal = pose.leg_normal();
    Vector2::new(
        gravity.dot(&rotary_cg_rate) * inertia.rotary_mass,
        gravity.dot(&normal) * (inertia.leg_mass * inertia.leg_cg_from_c)
            + wheel_force.dot(&normal) * geometry.leg_cf,
    )
}

/// The dynamics in cylinder-length coordinates at one state: M_L·L̈ = F + b.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LengthSpaceDynamics<T: Real = f64> {
    /// M_L (kg), symmetric, positive semi-definite.
    pub mass_matrix: Matrix2<T>,
    /// b (N): gravity, wheel force and velocity terms mapped onto the cylinders.
    pub bias: Vector2<T>,
}

/// What drives one cylinder in [`LengthSpaceDynamics::respond`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CylinderDrive<T: Real = f64> {
    /// The cylinder applies this force (N, push > 0); its acceleration follows.
    Force(T),
    /// The cylinder's length has this acceleration (m/s²; 0 for a blocked cylinder); its force follows.
    Acceleration(T),
}

/// Accelerations and forces of both cylinders that satisfy the dynamics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CylinderResponse<T: Real = f64> {
    /// L̈ (m/s²).
    pub accelerations: Vector2<T>,
    /// Total force each cylinder exerts (N, push > 0).
    pub forces: Vector2<T>,
}

/// The inverse of a 2×2 matrix, `None` when its determinant is 0: nalgebra's `try_inverse`
/// for 2×2 (the same operations in the same order, so the same `f64` results), for any scalar.
fn inverse_2x2<T: Real>(m: &Matrix2<T>) -> Option<Matrix2<T>> {
    let determinant = m.m11 * m.m22 - m.m21 * m.m12;
    if determinant == 0.0 {
        return None;
    }
    Some(Matrix2::new(
        m.m22 / determinant,
        -m.m12 / determinant,
        -m.m21 / determinant,
        m.m11 / determinant,
    ))
}

impl<T: Real> LengthSpaceDynamics<T> {
    /// At `pose` (= pose(lengths)) with cylinder rates `rates`.
    pub fn new(
        geometry: &LegGeometry,
        inertia: &LegInertia,
        pose: &LegPose<T>,
        lengths: Vector2<T>,
        rates: Vector2<T>,
        wheel_force: Vector2<T>,
        gravity: Vector2<T>,
    ) -> Self {
        Self::at_points(
            geometry,
            inertia,
            &pose.points(),
            lengths,
            rates,
            wheel_force,
            gravity,
        )
    }

    /// As [`new`](Self::new), at the pose with the points `pose`.
    pub fn at_points(
        geometry: &LegGeometry,
        inertia: &LegInertia,
        pose: &LegPoints<T>,
        lengths: Vector2<T>,
        rates: Vector2<T>,
        wheel_force: Vector2<T>,
        gravity: Vector2<T>,
    ) -> Self {
        let map = LengthMap::at_points(geometry, pose, lengths);
        let inverse = map.inverse_jacobian();
        let mass = inertia.mass_matrix().map(T::from);
        let angle_rates = inverse * rates;
        let kappa = map.second_order_terms(angle_rates);
        let q_forces = generalized_forces_at(geometry, inertia, pose, wheel_force, gravity);
        Self {
            mass_matrix: inverse.transpose() * mass * inverse,
            bias: inverse.transpose() * (q_forces + mass * (inverse * kappa)),
        }
    }

    /// Inverse dynamics: F = M_L·L̈ − b.
    pub fn forces_for(&self, accelerations: Vector2<T>) -> Vector2<T> {
        self.mass_matrix * accelerations - self.bias
    }

    /// Forward dynamics with both cylinders as force elements: L̈ = M_L⁻¹·(F + b).
    /// `None` when M_L is singular (a massless leg).
    pub fn accelerations_for(&self, forces: Vector2<T>) -> Option<Vector2<T>> {
        self.respond([
            CylinderDrive::Force(forces.x),
            CylinderDrive::Force(forces.y),
        ])
        .map(|response| response.accelerations)
    }

    /// Mixed problem: for each cylinder either its force or its acceleration is given.
    /// `None` when the system for the unknown accelerations is singular.
    pub fn respond(&self, drives: [CylinderDrive<T>; 2]) -> Option<CylinderResponse<T>> {
        let m = &self.mass_matrix;
        let b = &self.bias;
        let accelerations = match drives {
            [CylinderDrive::Acceleration(a1), CylinderDrive::Acceleration(a2)] => {
                Vector2::new(a1, a2)
            }
            [CylinderDrive::Force(f1), CylinderDrive::Force(f2)] => {
                let inverse = inverse_2x2(m)?;
                inverse * (Vector2::new(f1, f2) + b)
            }
            [CylinderDrive::Acceleration(a1), CylinderDrive::Force(f2)] => {
                // Row 2: m21·a1 + m22·a2 = f2 + b2.
                Vector2::new(a1, solve_scalar(m.m22, f2 + b.y - m.m21 * a1)?)
            }
            [CylinderDrive::Force(f1), CylinderDrive::Acceleration(a2)] => {
                Vector2::new(solve_scalar(m.m11, f1 + b.x - m.m12 * a2)?, a2)
            }
        };
        let mut forces = self.forces_for(accelerations);
        // Where the force was given, report it exactly (not its round-off reconstruction).
        if let CylinderDrive::Force(f1) = drives[0] {
            forces.x = f1;
        }
        if let CylinderDrive::Force(f2) = drives[1] {
            forces.y = f2;
        }
        Some(CylinderResponse {
            accelerations,
            forces,
        })
    }
}

fn solve_scalar<T: Real>(coefficient: T, right: T) -> Option<T> {
    if coefficient > 0.0 {
        Some(right / coefficient)
    } else {
        None
    }
}

/// Inverse dynamics (MODEL.md §4.4): the cylinder forces (N, push > 0) that give the cylinders
/// the accelerations `accelerations` at `rates`, under the ground force `wheel_force` on the
/// wheel and `gravity` (m/s², a vector in the leg frame; (0, +g) for an upright leg, +Y down).
/// `lengths`, `rates`, `accelerations` are (lift, drop). With [`LegInertia::MASSLESS`] this is
/// the static F1 = N·∂y/∂L1, F2 = N·∂y/∂L2 of §4.4 for f = (0, −N).
#[allow(clippy::too_many_arguments)]
pub fn cylinder_forces(
    geometry: &LegGeometry,
    inertia: &LegInertia,
    pose: &LegPose,
    lengths: Vector2<f64>,
    rates: Vector2<f64>,
    accelerations: Vector2<f64>,
    wheel_force: Vector2<f64>,
    gravity: Vector2<f64>,
) -> (f64, f64) {
    let dynamics = LengthSpaceDynamics::new(
        geometry,
        inertia,
        pose,
        lengths,
        rates,
        wheel_force,
        gravity,
    );
    let forces = dynamics.forces_for(accelerations);
    (forces.x, forces.y)
}

/// Forward dynamics in q (MODEL.md §4.4): (θ̈1, φ̈) from the applied cylinder forces (N, push > 0),
/// the wheel force and gravity. The mass matrix is constant, so velocities do not enter.
/// `None` for a leg without inertia.
pub fn angle_accelerations(
    geometry: &LegGeometry,
    inertia: &LegInertia,
    pose: &LegPose,
    lengths: Vector2<f64>,
    cylinder_forces: Vector2<f64>,
    wheel_force: Vector2<f64>,
    gravity: Vector2<f64>,
) -> Option<Vector2<f64>> {
    if !inertia.has_inertia() {
        return None;
    }
    let map = LengthMap::new(geometry, pose, lengths);
    let q_forces = generalized_forces(geometry, inertia, pose, wheel_force, gravity)
        + map.jacobian.transpose() * cylinder_forces;
    Some(Vector2::new(
        q_forces.x / inertia.rotary_inertia_about_d,
        q_forces.y / inertia.leg_inertia_about_c,
    ))
}

/// Potential energy of gravity (J), U = −g·(m_r·G_r + m_l·G_l), zero at D and C.
pub fn potential_energy(inertia: &LegInertia, pose: &LegPose, gravity: Vector2<f64>) -> f64 {
    let rotary_offset = -inertia.rotary_cg_from_d * unit(pose.theta1);
    let leg_offset = inertia.leg_cg_from_c * unit(pose.phi);
    -gravity.dot(&(inertia.rotary_mass * rotary_offset + inertia.leg_mass * leg_offset))
}

/// Kinetic energy (J), T = ½·J_D·θ̇1² + ½·J_C·φ̇².
pub fn kinetic_energy(
    geometry: &LegGeometry,
    inertia: &LegInertia,
    pose: &LegPose,
    lengths: Vector2<f64>,
    rates: Vector2<f64>,
) -> f64 {
    let q_rates = LengthMap::new(geometry, pose, lengths).angle_rates(rates);
    0.5 * q_rates.dot(&(inertia.mass_matrix() * q_rates))
}

#[cfg(test)]
mod tests {
    use super::*;

    const STATES: [(f64, f64, f64, f64, f64, f64); 5] = [
        // L1, L2, L̇1, L̇2, L̈1, L̈2
        (0.2, 0.4, 0.0, 0.0, 0.0, 0.0),
        (0.25, 0.38, 0.1, -0.2, 0.0, 0.0),
        (0.15, 0.48, -0.15, 0.2, 1.5, -2.0),
        (0.175, 0.35, 0.3, 0.3, -0.7, 0.4),
        (0.249, 0.33, 0.05, -0.1, 3.0, 2.0),
    ];

    fn upright() -> Vector2<f64> {
        Vector2::new(0.0, 9.81)
    }

    #[test]
    fn inertia_defaults_are_valid_and_checked() {
        assert_eq!(LegInertia::default().validate(), Ok(()));
        assert_eq!(LegInertia::MASSLESS.validate(), Ok(()));
        let thin = LegInertia {
            leg_inertia_about_c: 10.0,
            ..LegInertia::default()
        };
        assert!(thin
            .validate()
            .err()
            .unwrap_or_default()
            .contains("leg_inertia_about_c"));
        let negative = LegInertia {
            rotary_mass: -1.0,
            ..LegInertia::default()
        };
        assert!(negative
            .validate()
            .err()
            .unwrap_or_default()
            .contains("rotary_mass"));
        let thin_rotary = LegInertia {
            rotary_inertia_about_d: 0.01,
            ..LegInertia::default()
        };
        assert!(thin_rotary
            .validate()
            .err()
            .unwrap_or_default()
            .contains("rotary_inertia_about_d"));
    }

    #[test]
    fn length_map_matches_central_differences() {
        let geometry = LegGeometry::default();
        let h = 1e-6;
        for (lift, drop, ..) in STATES {
            let pose = geometry.pose(lift, drop);
            let map = LengthMap::new(&geometry, &pose, Vector2::new(lift, drop));
            let lengths = |theta1: f64, phi: f64| {
                Vector2::new(
                    geometry.lift_length_for_theta1(theta1),
                    geometry.drop_length_for_angles(theta1, phi),
                )
            };
            let (t, p) = (pose.theta1, pose.phi);
            let d_theta = (lengths(t + h, p) - lengths(t - h, p)) / (2.0 * h);
            let d_phi = (lengths(t, p + h) - lengths(t, p - h)) / (2.0 * h);
            assert!((map.jacobian.column(0) - d_theta).norm() < 1e-9);
            assert!((map.jacobian.column(1) - d_phi).norm() < 1e-9);
            let k = 1e-4;
            let second = |dt: f64, dp: f64| {
                (lengths(t + dt, p + dp) - 2.0 * lengths(t, p) + lengths(t - dt, p - dp)) / (k * k)
            };
            let tt = second(k, 0.0);
            let pp = second(0.0, k);
            let diag = second(k, k); // = H_tt + 2·H_tp + H_pp
            assert!((map.lift_hessian - tt.x).abs() < 1e-6);
            assert!((map.drop_hessian.m11 - tt.y).abs() < 1e-6);
            assert!((map.drop_hessian.m22 - pp.y).abs() < 1e-6);
            let h_tp = 0.5 * (diag.y - tt.y - pp.y);
            assert!((map.drop_hessian.m12 - h_tp).abs() < 1e-6);
            assert!(pp.x.abs() < 1e-6);
        }
    }

    #[test]
    fn second_order_terms_match_a_time_finite_difference() {
        // Drive L(t) = L0 + L̇·t + ½·L̈·t² and differentiate φ(t), θ1(t) numerically twice.
        let geometry = LegGeometry::default();
        let step = 1e-4;
        for (lift, drop, lift_rate, drop_rate, lift_acc, drop_acc) in STATES {
            let rates = Vector2::new(lift_rate, drop_rate);
            let accelerations = Vector2::new(lift_acc, drop_acc);
            let angles_at = |t: f64| {
                let lengths = Vector2::new(lift, drop) + rates * t + 0.5 * accelerations * t * t;
                let pose = geometry.pose(lengths.x, lengths.y);
                Vector2::new(pose.theta1, pose.phi)
            };
            let expected =
                (angles_at(step) - 2.0 * angles_at(0.0) + angles_at(-step)) / (step * step);
            let pose = geometry.pose(lift, drop);
            let map = LengthMap::new(&geometry, &pose, Vector2::new(lift, drop));
            let angle_rates = map.angle_rates(rates);
            let exact = map.angle_accelerations(angle_rates, accelerations);
            assert!(
                (exact - expected).norm() < 1e-5 * (1.0 + expected.norm()),
                "{exact} {expected}"
            );
            let velocity = (angles_at(step) - angles_at(-step)) / (2.0 * step);
            assert!((angle_rates - velocity).norm() < 1e-6 * (1.0 + velocity.norm()));
        }
    }

    #[test]
    fn massless_static_forces_are_load_times_jacobian() {
        let geometry = LegGeometry::default();
        let load = 1815.0;
        for (lift, drop, ..) in STATES {
            let pose = geometry.pose(lift, drop);
            let jac = geometry.jacobian(&pose, lift, drop);
            let (f1, f2) = cylinder_forces(
                &geometry,
                &LegInertia::MASSLESS,
                &pose,
                Vector2::new(lift, drop),
                Vector2::zeros(),
                Vector2::zeros(),
                Vector2::new(0.0, -load),
                upright(),
            );
            assert!((f1 - load * jac.wheel_per_lift.y).abs() < 1e-9 * load);
            assert!((f2 - load * jac.wheel_per_drop.y).abs() < 1e-9 * load);
        }
    }

    #[test]
    fn forward_of_inverse_is_identity() {
        let geometry = LegGeometry::default();
        let inertia = LegInertia::default();
        let wheel_force = Vector2::new(120.0, -1815.0);
        let gravity = Vector2::new(1.2, 9.7);
        for (lift, drop, lift_rate, drop_rate, lift_acc, drop_acc) in STATES {
            let lengths = Vector2::new(lift, drop);
            let rates = Vector2::new(lift_rate, drop_rate);
            let accelerations = Vector2::new(lift_acc, drop_acc);
            let pose = geometry.pose(lift, drop);
            let (f1, f2) = cylinder_forces(
                &geometry,
                &inertia,
                &pose,
                lengths,
                rates,
                accelerations,
                wheel_force,
                gravity,
            );
            let forces = Vector2::new(f1, f2);
            let dynamics = LengthSpaceDynamics::new(
                &geometry,
                &inertia,
                &pose,
                lengths,
                rates,
                wheel_force,
                gravity,
            );
            let back = dynamics
                .accelerations_for(forces)
                .unwrap_or_else(|| panic!("singular at {lengths}"));
            assert!((back - accelerations).norm() < 1e-9 * (1.0 + accelerations.norm()));
            // The same in q: forward dynamics in (θ1, φ) against q̈ of the prescribed motion.
            let map = LengthMap::new(&geometry, &pose, lengths);
            let expected = map.angle_accelerations(map.angle_rates(rates), accelerations);
            let q_acc = angle_accelerations(
                &geometry,
                &inertia,
                &pose,
                lengths,
                forces,
                wheel_force,
                gravity,
            )
            .unwrap_or_else(|| panic!("singular leg"));
            assert!((q_acc - expected).norm() < 1e-9 * (1.0 + expected.norm()));
            // Mixed problems: block one cylinder at the prescribed acceleration, drive the other.
            for blocked in 0..2 {
                let drives = if blocked == 0 {
                    [
                        CylinderDrive::Acceleration(lift_acc),
                        CylinderDrive::Force(f2),
                    ]
                } else {
                    [
                        CylinderDrive::Force(f1),
                        CylinderDrive::Acceleration(drop_acc),
                    ]
                };
                let response = dynamics.respond(drives);
                let response = response.map(|r| (r.accelerations, r.forces));
                let (acc, frc) = response.unwrap_or_else(|| panic!("no response for {drives:?}"));
                assert!((acc - accelerations).norm() < 1e-9 * (1.0 + accelerations.norm()));
                assert!((frc - forces).norm() < 1e-9 * forces.norm());
            }
        }
    }

    #[test]
    fn massless_forward_dynamics_is_refused() {
        let geometry = LegGeometry::default();
        let pose = geometry.pose(0.2, 0.4);
        let lengths = Vector2::new(0.2, 0.4);
        let dynamics = LengthSpaceDynamics::new(
            &geometry,
            &LegInertia::MASSLESS,
            &pose,
            lengths,
            Vector2::zeros(),
            Vector2::zeros(),
            upright(),
        );
        assert!(dynamics.accelerations_for(Vector2::new(1.0, 1.0)).is_none());
        let q = angle_accelerations(
            &geometry,
            &LegInertia::MASSLESS,
            &pose,
            lengths,
            Vector2::zeros(),
            Vector2::zeros(),
            upright(),
        );
        assert!(q.is_none());
    }

    #[test]
    fn gravity_pulls_the_leg_down() {
        // +Y is down: with no cylinder force the leg angle φ accelerates positive (falls), and the
        // drop cylinder must push to hold the leg's weight.
        let geometry = LegGeometry::default();
        let inertia = LegInertia::default();
        let lengths = Vector2::new(0.25, 0.38);
        let pose = geometry.pose(lengths.x, lengths.y);
        let q = angle_accelerations(
            &geometry,
            &inertia,
            &pose,
            lengths,
            Vector2::zeros(),
            Vector2::zeros(),
            upright(),
        )
        .unwrap_or_else(|| panic!("singular leg"));
        let expected = 45.0 * 9.81 * 0.583 * pose.phi.cos() / 18.2;
        assert!((q.y - expected).abs() < 1e-12);
        let (_, f2) = cylinder_forces(
            &geometry,
            &inertia,
            &pose,
            lengths,
            Vector2::zeros(),
            Vector2::zeros(),
            Vector2::zeros(),
            upright(),
        );
        assert!(
            f2 < 0.0,
            "the leg's weight pulls the drop cylinder out: it must pull back, {f2}"
        );
    }
}
