//! The variables of the chassis' physical ports (issue 14, docs/chassis-model.md "Ports"): the
//! crane mount and the wheel-torque drive. Declared after the variables of main before issues
//! 13 and 14 (the terrain and comfort ones are declared beside them, also at the end), so that
//! the value references of the earlier ones keep their numbers.

use modeldescription::Variability;

use super::{metres, ChassisDependencies, ForestryChassis, WHEEL_NAMES};
use crate::fmi2::variables::{real, real_unset, RealAttributesExt};
use crate::fmi2::VariableTable;
use crate::model::chassis::{ChassisParameters, WHEEL_COUNT};

const AXES: [&str; 3] = ["x", "y", "z"];
/// Largest |crane.force.*| (N) and |crane.torque.*| (N·m) accepted (see `declare_ports`).
const CRANE_FORCE_RANGE: f64 = 1.0e4;
const CRANE_TORQUE_RANGE: f64 = 1.0e4;

/// The port inputs, by name: they reach the accelerations (hence `*.az`) within a
/// communication point and the equilibrium at initialization.
pub(super) fn port_inputs() -> Vec<String> {
    let crane = ["force", "torque"]
        .into_iter()
        .flat_map(|kind| AXES.map(|axis| format!("crane.{kind}.{axis}")));
    let drives = (1..=WHEEL_COUNT).map(|index| format!("wheel[{index}].driveTorque"));
    crane.chain(drives).collect()
}

/// Parameters the time step alone reads (the spin inertia does not enter the equilibrium).
pub(super) const STEP_ONLY_PORT_PARAMETERS: [&str; 1] = ["wheel.spinInertia"];

pub(super) fn declare_ports(
    table: &mut VariableTable<ForestryChassis>,
    depends: &ChassisDependencies,
) {
    let d = ChassisParameters::default();
    for (index, axis) in AXES.into_iter().enumerate() {
        table.real_parameter(
            &format!("crane.mount.{axis}"),
            &format!("Crane mount point relative to J, {axis} in rear-frame axes: where the crane.force/torque inputs and crane.payload.mass act"),
            Variability::Fixed,
            metres(d.crane.position.get(index).copied().unwrap_or(0.0)),
            move |m| m.parameters.crane.position.get(index).copied().unwrap_or(0.0),
            move |m, v| {
                if let Some(slot) = m.parameters.crane.position.get_mut(index) {
                    *slot = v;
                }
            },
        );
    }
    table.real_parameter(
        "crane.payload.mass",
        "Point mass at the crane mount, part of the rear frame's mass properties (weight and inertia); 0 = none",
        Variability::Fixed,
        real(d.crane.payload_mass).unit_only("kg").min(0.0),
        |m| m.parameters.crane.payload_mass,
        |m, v| m.parameters.crane.payload_mass = v,
    );
    table.real_parameter(
        "wheel.spinInertia",
        "Spin inertia of each wheel about its axle (drive.mode = torque only)",
        Variability::Fixed,
        real(d.wheel_spin_inertia).unit_only("kg.m2").min(0.0),
        |m| m.parameters.wheel_spin_inertia,
        |m, v| m.parameters.wheel_spin_inertia = v,
    );
    // The crane ports' declared range: about the vehicle's weight (≈ 1.2 t, 1.2·10⁴ N), as
    // force and as moment about the mount: a 1 t payload hung from the mount, or the base wrench
    // of a crane of this small prototype's size. Beyond it the wheels lift or sink (the model's
    // validity), and a declared range must say what the model handles. A horizontal force
    // beyond the tyres' grip (μ·m·g ≈ 3.6·10³ N with the paper's μ = 0.3) has no static start:
    // fmi2ExitInitializationMode then fails with the equilibrium's message.
    for (index, axis) in AXES.into_iter().enumerate() {
        table.real_input(
            &format!("crane.force.{axis}"),
            &format!("Force on the rear frame at the crane mount, world {axis} axis"),
            real(0.0)
                .unit("N", "kN")
                .range(-CRANE_FORCE_RANGE, CRANE_FORCE_RANGE),
            move |m| m.inputs.crane_force.get(index).copied().unwrap_or(0.0),
            move |m, v| {
                if let Some(slot) = m.inputs.crane_force.get_mut(index) {
                    *slot = v;
                }
            },
        );
    }
    for (index, axis) in AXES.into_iter().enumerate() {
        table.real_input(
            &format!("crane.torque.{axis}"),
            &format!("Torque on the rear frame from the crane, world {axis} axis"),
            real(0.0)
                .unit("N.m", "kN.m")
                .range(-CRANE_TORQUE_RANGE, CRANE_TORQUE_RANGE),
            move |m| m.inputs.crane_torque.get(index).copied().unwrap_or(0.0),
            move |m, v| {
                if let Some(slot) = m.inputs.crane_torque.get_mut(index) {
                    *slot = v;
                }
            },
        );
    }
    for (wheel, name) in WHEEL_NAMES.iter().enumerate() {
        let index = wheel + 1;
        table.real_input(
            &format!("wheel[{index}].driveTorque"),
            &format!("Drive torque on wheel {index} ({name}) about its axle, positive forward, reacting on its carrier frame; used when drive.mode = torque"),
            real(0.0).unit_only("N.m").range(-1e5, 1e5),
            move |m| m.inputs.drive_torques.get(wheel).copied().unwrap_or(0.0),
            move |m, v| {
                if let Some(slot) = m.inputs.drive_torques.get_mut(wheel) {
                    *slot = v;
                }
            },
        );
    }
    for (index, axis) in AXES.into_iter().enumerate() {
        table.real_output(
            &format!("crane.mount.position.{axis}"),
            &format!("World {axis} of the crane mount"),
            real_unset().unit("m", "mm"),
            depends.pose(),
            move |m| {
                m.outputs
                    .crane_mount_position
                    .get(index)
                    .copied()
                    .unwrap_or(0.0)
            },
        );
    }
    for (index, axis) in AXES.into_iter().enumerate() {
        table.real_output(
            &format!("crane.mount.velocity.{axis}"),
            &format!("World {axis} velocity of the crane mount"),
            real_unset().unit("m/s", "mm/s"),
            depends.pose(),
            move |m| {
                m.outputs
                    .crane_mount_velocity
                    .get(index)
                    .copied()
                    .unwrap_or(0.0)
            },
        );
    }
    for (wheel, name) in WHEEL_NAMES.iter().enumerate() {
        let index = wheel + 1;
        table.real_output(
            &format!("wheel[{index}].angularVelocity"),
            &format!("Spin of wheel {index} ({name}) relative to its carrier frame, positive rolling forward (drive.mode = torque; 0 otherwise)"),
            real_unset().unit("rad/s", "deg/s"),
            depends.pose(),
            move |m| m.outputs.wheels.get(wheel).map_or(0.0, |w| w.angular_velocity),
        );
    }
}
