//! One luffing wheel-leg (MODEL.md §1–4) in SI units: geometry, coupled kinematics, Jacobians,
//! inverse kinematics, 2-DOF dynamics, and the force-driven time integration with stroke stops.
//!
//! Lengths in m, angles in rad, forces in N, all in the leg frame (origin O, +X along O→D, +Y
//! along O→C, physically down). MODEL.md quotes mm; convert at the boundary.

mod angle_response;
pub mod dynamics;
pub mod force_driven;
pub mod geometry;
pub mod inverse;
pub mod jacobian;
pub mod kinematics;
pub mod precomputed;

#[cfg(test)]
mod oracle_tests;

pub use dynamics::{
    angle_accelerations, cylinder_forces, kinetic_energy, potential_energy, CylinderDrive,
    CylinderResponse, LegInertia, LengthMap, LengthSpaceDynamics,
};
pub use force_driven::{
    advance_force_driven, advance_force_driven_with, force_driven_derivative, settle_on_stops,
    stop_pushes, stop_response, ForceStep, LegLoads, LegMotion, Stops, StrokeEnd,
};
pub use geometry::{LegGeometry, Stroke};
pub use jacobian::LegJacobian;
pub use kinematics::{LegPoints, LegPose};
pub use precomputed::LegKinematics;
