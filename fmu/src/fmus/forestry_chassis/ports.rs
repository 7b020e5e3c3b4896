//! The variables of the chassis' physical ports (issue 14, docs/chassis-model.md "Ports"): the
//! crane mount and the wheel-torque drive. Declared after the variables of main before issues
//! 13 and 14 (the terrain and comfort ones are declared beside them, also at the end), so that
//! the value references of the earlier ones keep their numbers.

use modeldescription::Variability;

use super::{metres, ChassisDependencies, ForestryChassis, LEG_NAMES, WHEEL_NAMES};
use crate::field_path;
use crate::fmi2::variables::{real, real_unset, RealAttributesExt};
use crate::fmi2::VariableTable;
use crate::model::chassis::{
    Chassis, ChassisInputs, ChassisParameters, ChassisState, LegOutputs, WheelOutputs, LEG_COUNT,
    MAX_CRANE_MOUNT_REACH, WHEEL_COUNT,
};
use crate::model::tyre::Drive;

const AXES: [&str; 3] = ["x", "y", "z"];
/// Largest |crane.force.*| (N) and |crane.torque.*| (N·m) accepted (see `declare_ports`).
const CRANE_FORCE_RANGE: f64 = 1.0e4;
const CRANE_TORQUE_RANGE: f64 = 1.0e4;

/// The port inputs, by name: they reach the accelerations (hence `*.az`) within a
/// communication point and the equilibrium at initialization.
pub(super) fn port_inputs() -> Vec<String> {
    let mut inputs = wrench_inputs();
    inputs.extend(cylinder_force_inputs());
    inputs
}

/// The crane wrench and the drive torques, by name: with force-driven legs they also reach the
/// cylinders' holding forces (through the vehicle's legs-locked acceleration), the applied
/// cylinder forces do not.
pub(super) fn wrench_inputs() -> Vec<String> {
    let crane = ["force", "torque"]
        .into_iter()
        .flat_map(|kind| AXES.map(|axis| format!("crane.{kind}.{axis}")));
    let drives = (1..=WHEEL_COUNT).map(|index| format!("wheel[{index}].driveTorque"));
    crane.chain(drives).collect()
}

/// The applied cylinder forces of `legs.mode` = force, by name.
fn cylinder_force_inputs() -> impl Iterator<Item = String> {
    (1..=LEG_COUNT).flat_map(|index| {
        ["liftCylinder", "dropCylinder"]
            .map(|cylinder| format!("leg[{index}].{cylinder}.appliedForce"))
    })
}

/// The force-driven legs' variables (docs/chassis-model.md, "Force-driven legs"): the leg
/// bodies' inertial data (the LuffingWheelLeg FMU's force-mode parameters and defaults), the
/// end stops, the applied cylinder forces and the cylinders' rates.
fn declare_force_legs(table: &mut VariableTable<ForestryChassis>, depends: &ChassisDependencies) {
    let d = ChassisParameters::default();
    let i = d.leg_inertia;
    type Row = (
        &'static str,
        &'static str,
        f64,
        &'static str,
        fn(&ForestryChassis) -> f64,
        fn(&mut ForestryChassis, f64),
    );
    let rows: [Row; 8] = [
        ("legs.leg.mass", "Mass of each leg with its wheel, hub and motor (MODEL.md §4.4, A3; LuffingWheelLeg leg.mass): a body of its own in legs.mode = 5, else lumped in rearFrame.mass", i.leg_mass, "kg", |m| m.parameters.leg_inertia.leg_mass, |m, v| m.parameters.leg_inertia.leg_mass = v),
        ("legs.leg.cgDistance", "Distance of each leg's centre of mass from its pivot C, on C->F (A3)", i.leg_cg_from_c, "m", |m| m.parameters.leg_inertia.leg_cg_from_c, |m, v| m.parameters.leg_inertia.leg_cg_from_c = v),
        ("legs.leg.inertia", "Moment of inertia of each leg with its wheel about its pivot C (A3)", i.leg_inertia_about_c, "kg.m2", |m| m.parameters.leg_inertia.leg_inertia_about_c, |m, v| m.parameters.leg_inertia.leg_inertia_about_c = v),
        ("legs.rotaryStructure.mass", "Mass of each rotary structure BDE (A3)", i.rotary_mass, "kg", |m| m.parameters.leg_inertia.rotary_mass, |m, v| m.parameters.leg_inertia.rotary_mass = v),
        ("legs.rotaryStructure.cgDistance", "Distance of each rotary structure's centre of mass from D, on D->E (A3)", i.rotary_cg_from_d, "m", |m| m.parameters.leg_inertia.rotary_cg_from_d, |m, v| m.parameters.leg_inertia.rotary_cg_from_d = v),
        ("legs.rotaryStructure.inertia", "Moment of inertia of each rotary structure about D (A3)", i.rotary_inertia_about_d, "kg.m2", |m| m.parameters.leg_inertia.rotary_inertia_about_d, |m, v| m.parameters.leg_inertia.rotary_inertia_about_d = v),
        ("legs.endStop.stiffness", "Stiffness of the cylinders' stroke-end stops in legs.mode = 5: F = -k*x - c*dx/dt beyond a stroke end", d.cylinder_stops.stiffness, "N/m", |m| m.parameters.cylinder_stops.stiffness, |m, v| m.parameters.cylinder_stops.stiffness = v),
        ("legs.endStop.damping", "Damping of the cylinders' stroke-end stops while engaged (legs.mode = 5)", d.cylinder_stops.damping, "N.s/m", |m| m.parameters.cylinder_stops.damping, |m, v| m.parameters.cylinder_stops.damping = v),
    ];
    for (name, description, start, unit, get, set) in rows {
        table.real_parameter(
            name,
            description,
            Variability::Fixed,
            real(start).unit_only(unit).min(0.0),
            get,
            set,
        );
    }
    for (leg, name) in LEG_NAMES.iter().enumerate() {
        let index = leg + 1;
        table.real_input(
            &format!("leg[{index}].liftCylinder.appliedForce"),
            &format!("Force the lifting cylinder L1 of leg {index} ({name}) applies between its eyes O and E, positive pushing; used when legs.mode = 5 (force)"),
            real(0.0).unit("N", "kN").range(-CYLINDER_FORCE_RANGE, CYLINDER_FORCE_RANGE),
            move |m| m.inputs.cylinder_forces.get(leg).map_or(0.0, |c| c.lift),
            move |m, v| {
                if let Some(c) = m.inputs.cylinder_forces.get_mut(leg) {
                    c.lift = v;
                }
            },
        );
        table.real_input(
            &format!("leg[{index}].dropCylinder.appliedForce"),
            &format!("Force the dropping cylinder L2 of leg {index} ({name}) applies between its eyes B and A, positive pushing; used when legs.mode = 5 (force)"),
            real(0.0).unit("N", "kN").range(-CYLINDER_FORCE_RANGE, CYLINDER_FORCE_RANGE),
            move |m| m.inputs.cylinder_forces.get(leg).map_or(0.0, |c| c.drop),
            move |m, v| {
                if let Some(c) = m.inputs.cylinder_forces.get_mut(leg) {
                    c.drop = v;
                }
            },
        );
    }
    // Plain fields, read by the shell at their offsets (issue 16).
    let leg_fields = field_path!(ForestryChassis, outputs.legs).each();
    for ((leg, name), fields) in LEG_NAMES.iter().enumerate().zip(leg_fields) {
        let index = leg + 1;
        table.real_output_field(
            &format!("leg[{index}].liftCylinder.lengthRate"),
            &format!("Rate dL1/dt of the lifting cylinder of leg {index} ({name}), positive extending: the velocity conjugate to leg[{index}].liftCylinder.appliedForce"),
            real_unset().unit("m/s", "mm/s"),
            depends.leg_rates(leg),
            fields.then(field_path!(LegOutputs, lift_rate)),
        );
        table.real_output_field(
            &format!("leg[{index}].dropCylinder.lengthRate"),
            &format!("Rate dL2/dt of the dropping cylinder of leg {index} ({name}), positive extending: the velocity conjugate to leg[{index}].dropCylinder.appliedForce"),
            real_unset().unit("m/s", "mm/s"),
            depends.leg_rates(leg),
            fields.then(field_path!(LegOutputs, drop_rate)),
        );
    }
}

/// Largest |leg[i].*Cylinder.appliedForce| accepted (N): 10⁵ N, about 25 times the 4.2 kN a
/// lift cylinder holds at the neutral pose (MODEL.md §4.4), the force of a 50 mm bore at 500 bar.
const CYLINDER_FORCE_RANGE: f64 = 1.0e5;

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
            &format!("Crane mount point relative to J, {axis} in rear-frame axes: where the crane.force/torque inputs and crane.payload.mass act; the point must lie within {MAX_CRANE_MOUNT_REACH} m of J (initialization refuses one farther, off the vehicle)"),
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
    let wheel_fields = field_path!(ForestryChassis, outputs.wheels).each();
    for ((wheel, name), fields) in WHEEL_NAMES.iter().enumerate().zip(wheel_fields) {
        let index = wheel + 1;
        table.real_output_field(
            &format!("wheel[{index}].angularVelocity"),
            &format!("Spin of wheel {index} ({name}) relative to its carrier frame, positive rolling forward (drive.mode = torque; 0 otherwise)"),
            real_unset().unit("rad/s", "deg/s"),
            depends.pose(),
            fields.then(field_path!(WheelOutputs, angular_velocity)),
        );
    }
    // Declared last, so that the value references of every earlier variable keep their numbers.
    declare_force_legs(table, depends);
}

/// The drive torques (N·m per wheel, positive forward) that hold the start of `drive.mode` =
/// torque; zero in the other drive modes. That start is the creep balance with the ideal drive's
/// tyre forces (MODEL.md A13; the notice at initialization says the wheel spins are not part of
/// it), so the torques that hold it are the ones the ideal speed control applies at that state:
/// traction × loaded radius plus the rolling moment (tyre.rs). A master that applies them at
/// t0 starts in balance instead of letting the vehicle roll away on a slope.
pub(super) fn holding_torques(
    chassis: &Chassis,
    state: &ChassisState,
    inputs: &ChassisInputs,
) -> [f64; WHEEL_COUNT] {
    if chassis.parameters.drive != Drive::Torque {
        return [0.0; WHEEL_COUNT];
    }
    let mut ideal = chassis.clone();
    ideal.parameters.drive = Drive::SpeedControlled;
    // The cached evaluation is the torque drive's: evaluate afresh.
    let mut start = *state;
    start.cache = None;
    ideal
        .outputs(&start, inputs)
        .map_or([0.0; WHEEL_COUNT], |outputs| {
            outputs.wheels.map(|wheel| wheel.drive_torque)
        })
}

/// `wheel[i].holdingTorque`, declared after every earlier variable (their value references keep
/// their numbers).
pub(super) fn declare_holding_torques(
    table: &mut VariableTable<ForestryChassis>,
    depends: &ChassisDependencies,
) {
    for (wheel, name) in WHEEL_NAMES.iter().enumerate() {
        let index = wheel + 1;
        table.real_output(
            &format!("wheel[{index}].holdingTorque"),
            &format!("drive.mode = torque: the wheel[{index}].driveTorque ({name}) that holds the start (the creep balance with the ideal drive's tyre forces, on a slope the torque against rolling away), computed at initialization; apply it from t0 to start in balance; 0 in the other drive modes"),
            real_unset().unit_only("N.m"),
            // Fixed at initialization: no run-time known reaches them.
            crate::fmi2::variables::dependencies(
                crate::fmi2::variables::depends_on(&[]),
                depends.equilibrium(),
            ),
            move |m| m.holding_torques.get(wheel).copied().unwrap_or(0.0),
        );
    }
}

#[cfg(test)]
mod tests {
    use crate::fmi2::{Access, Diagnostics, FmuModel, ModelError, Severity};
    use crate::fmus::forestry_chassis::ForestryChassis;

    struct Quiet;

    impl Diagnostics for Quiet {
        fn report(&mut self, _severity: Severity, _message: &str) {}
    }

    fn initialized_with(name: &str, value: f64) -> Result<(), ModelError> {
        let mut model = crate::fmi2::instance::fresh_model::<ForestryChassis>();
        match ForestryChassis::variables()
            .by_name(name)
            .map(|v| &v.access)
        {
            Some(Access::Real(_, Some(set))) => set(&mut model, value),
            _ => panic!("{name} is not a settable Real"),
        }
        model.initialize(&mut Quiet)
    }

    fn set(model: &mut ForestryChassis, name: &str, value: f64) {
        match ForestryChassis::variables()
            .by_name(name)
            .map(|v| &v.access)
        {
            Some(Access::Real(_, Some(set))) => set(model, value),
            Some(Access::Integer(_, Some(set))) => set(model, value as i32),
            _ => panic!("{name} is not a settable Real or Integer"),
        }
    }

    fn get(model: &mut ForestryChassis, name: &str) -> f64 {
        model.update_outputs();
        match ForestryChassis::variables()
            .by_name(name)
            .map(|v| &v.access)
        {
            Some(Access::Real(get, _)) => get(model),
            _ => panic!("{name} is not a Real"),
        }
    }

    /// Speed of J at the start, speed and distance after `seconds` in drive.mode = torque at
    /// drive.speed = 0 on a 10° grade, the wheels driven by the holding torques times `share`;
    /// and those torques.
    fn on_the_grade(share: f64, seconds: f64) -> (f64, f64, f64, [f64; 6]) {
        let mut model = crate::fmi2::instance::fresh_model::<ForestryChassis>();
        set(&mut model, "drive.mode", 2.0);
        set(&mut model, "drive.speed", 0.0);
        set(&mut model, "terrain.grade", 10_f64.to_radians());
        if let Err(e) = model.initialize(&mut Quiet) {
            panic!("{e:?}");
        }
        let holding: [f64; 6] =
            std::array::from_fn(|i| get(&mut model, &format!("wheel[{}].holdingTorque", i + 1)));
        for (i, torque) in holding.iter().enumerate() {
            set(
                &mut model,
                &format!("wheel[{}].driveTorque", i + 1),
                share * torque,
            );
        }
        let start_speed = get(&mut model, "speed");
        let step = 0.0075;
        let steps = (seconds / step).round() as u32;
        for k in 0..steps {
            if let Err(e) = model.advance(f64::from(k) * step, step, &mut Quiet) {
                panic!("{e:?}");
            }
        }
        let (speed, distance) = (get(&mut model, "speed"), get(&mut model, "distance"));
        (start_speed, speed, distance, holding)
    }

    #[test]
    fn the_holding_torques_keep_the_creep_balance_on_a_10_degree_grade() {
        let (creep, held_speed, held_distance, holding) = on_the_grade(1.0, 3.0);
        let (_, free_speed, free_distance, _) = on_the_grade(0.0, 3.0);
        println!(
            "holding torques {holding:?} N.m; start (creep) speed {creep:e} m/s; after 3 s \
             held: speed {held_speed:e} m/s, distance {held_distance:e} m; with zero torques: \
             speed {free_speed:e} m/s, distance {free_distance:e} m"
        );
        // Uphill is +x: the torques push forward, against rolling back.
        assert!(holding.iter().all(|t| *t > 0.0), "{holding:?}");
        assert!(free_distance < -0.5, "zero torques: {free_distance} m");
        // "At rest" is the creep balance's steady creep (the paper's tyre has no static
        // friction: holding a slope takes slip, 3.5 cm/s back here); the torques keep it
        // steady, within 5 % of the start's speed and distance, instead of a roll-away.
        assert!(creep.abs() < 0.05, "creep {creep} m/s");
        assert!(
            (held_speed - creep).abs() < 0.05 * creep.abs(),
            "held: {held_speed} m/s against {creep}"
        );
        assert!(
            (held_distance - 3.0 * creep).abs() < 0.05 * (3.0 * creep).abs(),
            "held: {held_distance} m against {}",
            3.0 * creep
        );
    }

    /// A mount in millimetres instead of metres fails initialization (the shell answers
    /// fmi2Error for `ModelError::Invalid`), naming the variable; one on the frame passes.
    #[test]
    fn a_crane_mount_out_of_reach_fails_initialization_naming_it() {
        assert_eq!(initialized_with("crane.mount.x", -2.4), Ok(()));
        match initialized_with("crane.mount.y", 735.0) {
            Err(ModelError::Invalid(message)) => assert!(
                message.starts_with("crane.mount.y = 735 is out of range")
                    && message.contains("within 5 m of J"),
                "{message}"
            ),
            other => panic!("{other:?}"),
        }
    }
}
