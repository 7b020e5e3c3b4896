//! `LuffingWheelLeg.fmu`: one luffing wheel-leg (MODEL.md §1–4) as an FMI 2.0 Co-Simulation FMU.
//!
//! Two actuation modes (parameter `actuation`):
//! * **velocity** (0): the cylinders follow `*.velocity` with hard stroke stops (MODEL.md §7.2,
//!   L̇ = 0 while saturated). The integration is exact for inputs held over a step, so no
//!   sub-steps are needed. The force outputs are the inverse dynamics of §4.4: the forces that
//!   produce the motion under the wheel force, the leg's weight and its inertia. Inputs are
//!   constant over a step (`canInterpolateInputs = false`), so L̈ = 0 between communication
//!   points; the velocity terms (L̇ᵀ·∂²q/∂L²·L̇) are included exactly.
//! * **force** (1): `*.appliedForce`, the wheel force and gravity drive the §4.4 dynamics forward
//!   (RK4 in cylinder coordinates, sub-steps ≤ `solver.maxStep`). A cylinder on a stop is rigidly
//!   blocked while the stop must push back; arrival is a plastic impact. The force outputs are
//!   then the total forces in the cylinders (applied + stop reaction).
//!
//! Both interfaces, Co-Simulation and Model Exchange, in one binary: the ODE form (states,
//! derivatives, stop events) is in `luffing_wheel_leg_ode.rs`.

use std::cell::OnceCell;

use modeldescription::{Dependencies, ModelInfo, RealAttributes, Variability};
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use super::info::{enumeration, project_model_info};
use crate::fmi2::ode::declare_derivatives;
use crate::fmi2::variables::{
    dependencies, depends_on, real, real_unset, RealAttributesExt, TableCell,
};
use crate::fmi2::{Diagnostics, FmuModel, ModelError, ModelExchange, VariableTable};
use crate::model::leg::{
    advance_force_driven_with, cylinder_forces, stop_response, LegGeometry, LegInertia,
    LegJacobian, LegKinematics, LegLoads, LegMotion, LegPose, Stops, Stroke, StrokeEnd,
};
use crate::model::scalar::Real;

/// Values of the `actuation` enumeration.
const VELOCITY: i32 = 0;
const FORCE: i32 = 1;

const LIFT: &str = "liftCylinder";
const DROP: &str = "dropCylinder";

/// What the getters read besides the state: computed when a getter first needs it after a step
/// or a setter (issue 16: the pose, the Jacobian and the force-mode stop response cost more
/// than the force-mode step itself, and a hydraulic master reads only the lengths).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Outputs {
    pose: LegPose,
    jacobian: LegJacobian,
    wheel_velocity: Vector2<f64>,
    forces: Vector2<f64>,
}

/// One luffing wheel-leg instance: parameters, inputs, state and cached outputs (no heap data).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LuffingWheelLeg {
    geometry: LegGeometry,
    inertia: LegInertia,
    lift_length0: f64,
    drop_length0: f64,
    gravity: f64,
    actuation: i32,
    max_step: f64,
    lift_velocity: f64,
    drop_velocity: f64,
    wheel_force: Vector2<f64>,
    applied_forces: Vector2<f64>,
    /// Cylinder lengths and (in force mode) rates.
    motion: LegMotion,
    /// The stop each cylinder sits on, so that each arrival is reported once.
    stops: Stops,
    /// The mechanism's derived constants (sines, C, C→D), for force mode's sub-steps: made once
    /// per geometry instead of once per sub-step (issue 16: their transcendental calls were
    /// ≈ 500 of the ≈ 2900 instructions of a 0.1 ms force-mode step).
    kinematics: LegKinematics,
    initialized: bool,
    /// Derived from the fields above, so not part of the serialized state.
    #[serde(skip)]
    outputs: OnceCell<Outputs>,
}

/// The FMI names of the fields that [`LegGeometry::validate`] and [`LegInertia::validate`] report.
const FIELD_NAMES: [(&str, &str); 16] = [
    ("fixed_side_od", "geometry.OD"),
    ("rotary_arm_de", "geometry.DE"),
    ("rotary_arm_db", "geometry.DB"),
    ("leg_ca", "geometry.CA"),
    ("leg_cf", "geometry.CF"),
    ("angle_doc", "geometry.angleDOC"),
    ("angle_odc", "geometry.angleODC"),
    ("angle_bde", "geometry.angleBDE"),
    ("lift_stroke", "liftCylinder.minLength/maxLength"),
    ("drop_stroke", "dropCylinder.minLength/maxLength"),
    ("leg_mass", "leg.mass"),
    ("leg_cg_from_c", "leg.cgDistance"),
    ("leg_inertia_about_c", "leg.inertia"),
    ("rotary_mass", "rotaryStructure.mass"),
    ("rotary_cg_from_d", "rotaryStructure.cgDistance"),
    ("rotary_inertia_about_d", "rotaryStructure.inertia"),
];

fn with_fmi_names(message: &str) -> String {
    FIELD_NAMES
        .iter()
        .fold(message.to_owned(), |text, (field, name)| {
            text.replace(field, name)
        })
}

/// The rate a cylinder moves at under a velocity command: 0 while a stop blocks it (generic
/// over the scalar for the partial derivatives).
fn effective_rate<T: Real>(stroke: &Stroke, length: T, velocity: T) -> T {
    if (length >= stroke.max && velocity > 0.0) || (length <= stroke.min && velocity < 0.0) {
        T::from(0.0)
    } else {
        velocity
    }
}

/// One velocity-driven cylinder over `dt`: the new length and the stop it is pushed against.
fn integrate_velocity(
    stroke: &Stroke,
    length: f64,
    velocity: f64,
    dt: f64,
) -> (f64, Option<StrokeEnd>) {
    let target = length + velocity * dt;
    if target >= stroke.max && velocity > 0.0 {
        (stroke.max, Some(StrokeEnd::Max))
    } else if target <= stroke.min && velocity < 0.0 {
        (stroke.min, Some(StrokeEnd::Min))
    } else {
        (stroke.clamp(target), None)
    }
}

/// The stop state after a move: pushed against a stop, still resting on one, or free.
fn next_stop(
    stroke: &Stroke,
    previous: Option<StrokeEnd>,
    length: f64,
    pushed: Option<StrokeEnd>,
) -> Option<StrokeEnd> {
    pushed.or(previous.filter(|side| length == side.length(stroke)))
}

fn report_arrival(
    diagnostics: &mut dyn Diagnostics,
    cylinder: &str,
    side: StrokeEnd,
    stroke: &Stroke,
    time: f64,
) {
    // Held on the stop as designed: a notice (fmi2OK), see docs/fmi-shell.md "Statuses".
    diagnostics.notice(&format!(
        "{cylinder} reached its {} length {} m (stroke {} … {} m) at t = {time:.6} s; it is \
         held at the hard stop (MODEL.md §7.2)",
        side.name(),
        side.length(stroke),
        stroke.min,
        stroke.max
    ));
}

impl LuffingWheelLeg {
    fn stroke(&self, index: usize) -> Stroke {
        if index == 0 {
            self.geometry.lift_stroke
        } else {
            self.geometry.drop_stroke
        }
    }

    fn gravity_vector(&self) -> Vector2<f64> {
        // +Y of the leg frame points down (MODEL.md §1.3).
        Vector2::new(0.0, self.gravity)
    }

    fn velocity_rates(&self) -> Vector2<f64> {
        let lengths = self.motion.lengths;
        Vector2::new(
            effective_rate(&self.geometry.lift_stroke, lengths.x, self.lift_velocity),
            effective_rate(&self.geometry.drop_stroke, lengths.y, self.drop_velocity),
        )
    }

    fn loads(&self) -> LegLoads {
        LegLoads {
            cylinder_forces: self.applied_forces,
            wheel_force: self.wheel_force,
            gravity: self.gravity_vector(),
        }
    }

    fn set_start_length(&mut self, index: usize, length: f64) {
        if index == 0 {
            self.lift_length0 = length;
        } else {
            self.drop_length0 = length;
        }
        // Before initialization the outputs show the start pose.
        if !self.initialized {
            self.motion.lengths = Vector2::new(self.lift_length0, self.drop_length0);
        }
    }

    /// The derived outputs at the current state, computed on first use.
    fn outputs(&self) -> &Outputs {
        self.outputs.get_or_init(|| self.compute_outputs())
    }

    fn compute_outputs(&self) -> Outputs {
        let lengths = self.motion.lengths;
        let pose = self.geometry.pose(lengths.x, lengths.y);
        let jacobian = self.geometry.jacobian(&pose, lengths.x, lengths.y);
        let (rates, forces) = if self.actuation == FORCE {
            let forces = stop_response(&self.geometry, &self.inertia, &self.motion, &self.loads())
                .map(|(response, _)| response.forces)
                .unwrap_or(Vector2::repeat(f64::NAN));
            (self.motion.rates, forces)
        } else {
            let rates = self.velocity_rates();
            let (lift_force, drop_force) = cylinder_forces(
                &self.geometry,
                &self.inertia,
                &pose,
                lengths,
                rates,
                Vector2::zeros(),
                self.wheel_force,
                self.gravity_vector(),
            );
            (rates, Vector2::new(lift_force, drop_force))
        };
        Outputs {
            pose,
            jacobian,
            wheel_velocity: jacobian.wheel_velocity(rates),
            forces,
        }
    }

    fn check_parameters(&self) -> Result<(), ModelError> {
        let invalid = |message: String| Err(ModelError::Invalid(message));
        if let Err(message) = self.geometry.validate() {
            return invalid(with_fmi_names(&message));
        }
        if let Err(message) = self.inertia.validate() {
            return invalid(with_fmi_names(&message));
        }
        let starts = [
            (LIFT, self.lift_length0, self.geometry.lift_stroke),
            (DROP, self.drop_length0, self.geometry.drop_stroke),
        ];
        for (cylinder, length, stroke) in starts {
            if !stroke.contains(length) {
                return invalid(format!(
                    "{cylinder}.length0 = {length} m is outside the stroke [{cylinder}.minLength, \
                     {cylinder}.maxLength] = [{}, {}] m",
                    stroke.min, stroke.max
                ));
            }
        }
        if !self.gravity.is_finite() {
            return invalid(format!("gravity = {} m/s2 must be finite", self.gravity));
        }
        if !(self.max_step.is_finite() && self.max_step > 0.0) {
            return invalid(format!(
                "solver.maxStep = {} s must be finite and positive",
                self.max_step
            ));
        }
        match self.actuation {
            VELOCITY => {}
            FORCE if !self.inertia.has_inertia() => {
                return invalid(format!(
                    "actuation = force needs leg.inertia > 0 and rotaryStructure.inertia > 0 \
                     (they are {} and {} kg.m2)",
                    self.inertia.leg_inertia_about_c, self.inertia.rotary_inertia_about_d
                ));
            }
            FORCE => {}
            other => {
                return invalid(format!(
                    "actuation = {other} is not 0 (velocity) or 1 (force)"
                ))
            }
        }
        let inputs = [
            ("liftCylinder.velocity", self.lift_velocity),
            ("dropCylinder.velocity", self.drop_velocity),
            ("wheel.force.x", self.wheel_force.x),
            ("wheel.force.y", self.wheel_force.y),
            ("liftCylinder.appliedForce", self.applied_forces.x),
            ("dropCylinder.appliedForce", self.applied_forces.y),
        ];
        for (name, value) in inputs {
            if !value.is_finite() {
                return invalid(format!("{name} = {value} must be finite"));
            }
        }
        Ok(())
    }

    fn advance_velocity(&mut self, time: f64, dt: f64, diagnostics: &mut dyn Diagnostics) {
        let velocities = [self.lift_velocity, self.drop_velocity];
        let lengths = [self.motion.lengths.x, self.motion.lengths.y];
        let mut new_lengths = lengths;
        let mut new_stops = self.stops;
        for (index, (((length, velocity), new_length), stop)) in lengths
            .iter()
            .zip(velocities)
            .zip(new_lengths.iter_mut())
            .zip(new_stops.iter_mut())
            .enumerate()
        {
            let stroke = self.stroke(index);
            let (moved, pushed) = integrate_velocity(&stroke, *length, velocity, dt);
            let previous = *stop;
            *new_length = moved;
            *stop = next_stop(&stroke, previous, moved, pushed);
            if let Some(side) = pushed.filter(|side| previous != Some(*side)) {
                // Arrival time of the linear motion, for the message.
                let arrival = time + ((side.length(&stroke) - length) / velocity).clamp(0.0, dt);
                let name = if index == 0 { LIFT } else { DROP };
                report_arrival(diagnostics, name, side, &stroke, arrival);
            }
        }
        let [lift, drop] = new_lengths;
        self.motion.lengths = Vector2::new(lift, drop);
        self.motion.rates = Vector2::zeros();
        self.stops = new_stops;
    }

    fn advance_force(
        &mut self,
        time: f64,
        dt: f64,
        diagnostics: &mut dyn Diagnostics,
    ) -> Result<(), ModelError> {
        // `kinematics` is made from `geometry` wherever that can change: at initialization (the
        // geometry is of variability fixed) and for a deserialized state; a restored
        // fmi2FMUstate carries both from one instance.
        let step = advance_force_driven_with(
            &self.kinematics,
            &self.inertia,
            &self.motion,
            &self.loads(),
            dt,
        )
        .map_err(|reason| ModelError::Discard(format!("at t = {time} s: {reason}")))?;
        for (index, (old, new)) in self.stops.iter().zip(step.stops).enumerate() {
            if let Some(side) = new.filter(|side| *old != Some(*side)) {
                let name = if index == 0 { LIFT } else { DROP };
                report_arrival(diagnostics, name, side, &self.stroke(index), time + dt);
            }
        }
        self.motion = step.motion;
        self.stops = step.stops;
        Ok(())
    }
}

fn length_attributes(start: f64) -> RealAttributes {
    real(start).unit("m", "mm").min(0.0)
}

fn angle_attributes(start: f64) -> RealAttributes {
    real(start)
        .unit("rad", "deg")
        .range(0.0, std::f64::consts::PI)
}

// Groups of parameters for the initial dependencies (`<InitialUnknowns>`): the outputs at the end
// of initialization are the closed forms of MODEL.md §2-§4 at the start lengths, so each names
// the parameters its formula reads.

/// Where the cylinders are at t0.
const START_LENGTHS: [&str; 2] = ["liftCylinder.length0", "dropCylinder.length0"];
/// θ1 (eq 1): the lifting cylinder in the triangle O–D–E.
const THETA1: [&str; 3] = ["liftCylinder.length0", "geometry.OD", "geometry.DE"];
/// The fixed triangle (law of sines for OC and CD).
const FIXED_TRIANGLE: [&str; 3] = ["geometry.OD", "geometry.angleDOC", "geometry.angleODC"];
/// Everything the leg angles θ2, γ, φ read (all of Table 1 but CF, which only places F).
const LINKAGE: [&str; 7] = [
    "geometry.OD",
    "geometry.DE",
    "geometry.DB",
    "geometry.CA",
    "geometry.angleDOC",
    "geometry.angleODC",
    "geometry.angleBDE",
];
const WHEEL_ARM: [&str; 1] = ["geometry.CF"];
/// A cylinder on its stop has no rate (velocity mode) and a stop reaction (force mode).
const STROKES: [&str; 5] = [
    "liftCylinder.minLength",
    "liftCylinder.maxLength",
    "dropCylinder.minLength",
    "dropCylinder.maxLength",
    "actuation",
];
const VELOCITY_INPUTS: [&str; 2] = ["liftCylinder.velocity", "dropCylinder.velocity"];
/// The loads of the inverse (velocity mode) or forward (force mode) dynamics of §4.4.
const LOADS: [&str; 4] = [
    "wheel.force.x",
    "wheel.force.y",
    "liftCylinder.appliedForce",
    "dropCylinder.appliedForce",
];

/// The continuous states (Model Exchange): the outputs' run-time dependencies name them.
const LENGTH_STATES: [&str; 2] = ["liftCylinder.length", "dropCylinder.length"];
const RATE_STATES: [&str; 2] = ["liftCylinder.rate", "dropCylinder.rate"];

/// Dependencies on every name of `groups`.
fn on_groups(groups: &[&[&str]]) -> Dependencies {
    depends_on(&groups.concat())
}

/// One line per variable: the table reads as the declaration it is.
#[rustfmt::skip]
fn build_table() -> VariableTable<LuffingWheelLeg> {
    type M = LuffingWheelLeg;
    let defaults = LegGeometry::default();
    let inertia = LegInertia::default();
    let fixed = Variability::Fixed;
    let mut t = VariableTable::new();

    t.real_parameter("liftCylinder.length0", "Start length of the lifting cylinder O–E (L1); neutral pose, MODEL.md A2", fixed, real(0.25).unit("m", "mm"), |m: &M| m.lift_length0, |m, v| m.set_start_length(0, v));
    t.real_parameter("dropCylinder.length0", "Start length of the dropping cylinder B–A (L2); neutral pose, MODEL.md A2", fixed, real(0.38).unit("m", "mm"), |m: &M| m.drop_length0, |m, v| m.set_start_length(1, v));
    t.real_parameter("liftCylinder.minLength", "Shortest length of the lifting cylinder (hard stop)", fixed, length_attributes(defaults.lift_stroke.min), |m: &M| m.geometry.lift_stroke.min, |m, v| m.geometry.lift_stroke.min = v);
    t.real_parameter("liftCylinder.maxLength", "Longest length of the lifting cylinder (hard stop)", fixed, length_attributes(defaults.lift_stroke.max), |m: &M| m.geometry.lift_stroke.max, |m, v| m.geometry.lift_stroke.max = v);
    t.real_parameter("dropCylinder.minLength", "Shortest length of the dropping cylinder (hard stop)", fixed, length_attributes(defaults.drop_stroke.min), |m: &M| m.geometry.drop_stroke.min, |m, v| m.geometry.drop_stroke.min = v);
    t.real_parameter("dropCylinder.maxLength", "Longest length of the dropping cylinder (hard stop)", fixed, length_attributes(defaults.drop_stroke.max), |m: &M| m.geometry.drop_stroke.max, |m, v| m.geometry.drop_stroke.max = v);
    t.real_parameter("geometry.OD", "Fixed-structure side O–D (Table 1)", fixed, length_attributes(defaults.fixed_side_od), |m: &M| m.geometry.fixed_side_od, |m, v| m.geometry.fixed_side_od = v);
    t.real_parameter("geometry.DE", "Rotary-structure arm D–E, lifting-cylinder eye (Table 1)", fixed, length_attributes(defaults.rotary_arm_de), |m: &M| m.geometry.rotary_arm_de, |m, v| m.geometry.rotary_arm_de = v);
    t.real_parameter("geometry.DB", "Rotary-structure arm D–B, dropping-cylinder eye (Table 1)", fixed, length_attributes(defaults.rotary_arm_db), |m: &M| m.geometry.rotary_arm_db, |m, v| m.geometry.rotary_arm_db = v);
    t.real_parameter("geometry.CA", "Leg, pivot C to the dropping-cylinder eye A (Table 1)", fixed, length_attributes(defaults.leg_ca), |m: &M| m.geometry.leg_ca, |m, v| m.geometry.leg_ca = v);
    t.real_parameter("geometry.CF", "Leg, pivot C to the wheel centre F (Table 1)", fixed, length_attributes(defaults.leg_cf), |m: &M| m.geometry.leg_cf, |m, v| m.geometry.leg_cf = v);
    t.real_parameter("geometry.angleDOC", "Angle DOC of the fixed triangle (Table 1)", fixed, angle_attributes(defaults.angle_doc), |m: &M| m.geometry.angle_doc, |m, v| m.geometry.angle_doc = v);
    t.real_parameter("geometry.angleODC", "Angle ODC of the fixed triangle (Table 1)", fixed, angle_attributes(defaults.angle_odc), |m: &M| m.geometry.angle_odc, |m, v| m.geometry.angle_odc = v);
    t.real_parameter("geometry.angleBDE", "Included angle BDE of the rotary structure (Table 1)", fixed, angle_attributes(defaults.angle_bde), |m: &M| m.geometry.angle_bde, |m, v| m.geometry.angle_bde = v);
    t.real_calculated_parameter("geometry.OC", "Fixed-triangle side O–C, from OD and the angles (law of sines)", real_unset().unit("m", "mm"), depends_on(&FIXED_TRIANGLE), |m: &M| m.geometry.side_oc());
    t.real_calculated_parameter("geometry.CD", "Fixed-triangle side C–D, from OD and the angles (law of sines)", real_unset().unit("m", "mm"), depends_on(&FIXED_TRIANGLE), |m: &M| m.geometry.side_cd());
    t.real_parameter("leg.mass", "Mass of leg + wheel, hub and motor (MODEL.md A3)", fixed, real(inertia.leg_mass).unit_only("kg").min(0.0), |m: &M| m.inertia.leg_mass, |m, v| m.inertia.leg_mass = v);
    t.real_parameter("leg.cgDistance", "Distance of the leg's centre of mass from pivot C, on C→F (A3)", fixed, length_attributes(inertia.leg_cg_from_c), |m: &M| m.inertia.leg_cg_from_c, |m, v| m.inertia.leg_cg_from_c = v);
    t.real_parameter("leg.inertia", "Moment of inertia of leg + wheel about pivot C (A3)", fixed, real(inertia.leg_inertia_about_c).unit_only("kg.m2").min(0.0), |m: &M| m.inertia.leg_inertia_about_c, |m, v| m.inertia.leg_inertia_about_c = v);
    t.real_parameter("rotaryStructure.mass", "Mass of the rotary structure BDE (A3)", fixed, real(inertia.rotary_mass).unit_only("kg").min(0.0), |m: &M| m.inertia.rotary_mass, |m, v| m.inertia.rotary_mass = v);
    t.real_parameter("rotaryStructure.cgDistance", "Distance of the rotary structure's centre of mass from D, on D→E (A3)", fixed, length_attributes(inertia.rotary_cg_from_d), |m: &M| m.inertia.rotary_cg_from_d, |m, v| m.inertia.rotary_cg_from_d = v);
    t.real_parameter("rotaryStructure.inertia", "Moment of inertia of the rotary structure about D (A3)", fixed, real(inertia.rotary_inertia_about_d).unit_only("kg.m2").min(0.0), |m: &M| m.inertia.rotary_inertia_about_d, |m, v| m.inertia.rotary_inertia_about_d = v);
    t.real_parameter("gravity", "Gravitational acceleration, along +Y of the leg frame (down)", fixed, real(9.81).unit_only("m/s2"), |m: &M| m.gravity, |m, v| m.gravity = v);
    t.enumeration_parameter("actuation", "What drives the cylinders: velocity inputs (kinematic leg) or applied forces (dynamic leg)", "Actuation", VELOCITY, |m: &M| m.actuation, |m, v| m.actuation = v);
    t.real_parameter("solver.maxStep", "Longest internal step in force mode (velocity mode integrates exactly)", fixed, real(1e-3).unit_only("s").range(1e-6, 1.0), |m: &M| m.max_step, |m, v| m.max_step = v);

    t.real_input("liftCylinder.velocity", "Rod velocity of the lifting cylinder, extension > 0 (velocity mode)", real(0.0).unit("m/s", "mm/s"), |m: &M| m.lift_velocity, |m, v| m.lift_velocity = v);
    t.real_input("dropCylinder.velocity", "Rod velocity of the dropping cylinder, extension > 0 (velocity mode)", real(0.0).unit("m/s", "mm/s"), |m: &M| m.drop_velocity, |m, v| m.drop_velocity = v);
    t.real_input("wheel.force.x", "Ground force on the wheel centre, X of the leg frame", real(0.0).unit_only("N"), |m: &M| m.wheel_force.x, |m, v| m.wheel_force.x = v);
    t.real_input("wheel.force.y", "Ground force on the wheel centre, Y of the leg frame (+Y down: a supporting load is negative)", real(0.0).unit_only("N"), |m: &M| m.wheel_force.y, |m, v| m.wheel_force.y = v);
    t.real_input("liftCylinder.appliedForce", "Force of the lifting cylinder, push > 0 (force mode)", real(0.0).unit_only("N"), |m: &M| m.applied_forces.x, |m, v| m.applied_forces.x = v);
    t.real_input("dropCylinder.appliedForce", "Force of the dropping cylinder, push > 0 (force mode)", real(0.0).unit_only("N"), |m: &M| m.applied_forces.y, |m, v| m.applied_forces.y = v);

    // Direct: the pose reads the states (the lengths) only; the wheel velocity the velocity
    // inputs and the states; the forces every input (velocity mode: rates, wheel force; force
    // mode: applied and wheel forces through the stop reaction) and every state.
    let pose = || depends_on(&LENGTH_STATES);
    let rates = || on_groups(&[&VELOCITY_INPUTS, &LENGTH_STATES, &RATE_STATES]);
    let forces = || on_groups(&[&VELOCITY_INPUTS, &LOADS, &LENGTH_STATES, &RATE_STATES]);
    let length = |state: &str, start: &str| dependencies(depends_on(&[state]), depends_on(&[start]));
    let theta1 = || dependencies(depends_on(&["liftCylinder.length"]), depends_on(&THETA1));
    let angle = || dependencies(pose(), on_groups(&[&START_LENGTHS, &LINKAGE]));
    let wheel = || dependencies(pose(), on_groups(&[&START_LENGTHS, &LINKAGE, &WHEEL_ARM]));
    let velocity = || dependencies(rates(), on_groups(&[&START_LENGTHS, &LINKAGE, &WHEEL_ARM, &STROKES, &VELOCITY_INPUTS]));
    // Every group above and every input: all initial knowns but the force mode's step.
    let force = || dependencies(forces(), Dependencies::AllExcept(vec!["solver.maxStep".to_owned()]));
    let metres = || real_unset().unit("m", "mm");
    let radians = || real_unset().unit("rad", "deg");
    let ratio = || real_unset().unit_only("1");
    t.real_output("liftCylinder.length", "Length of the lifting cylinder O–E (L1)", metres(), length("liftCylinder.length", "liftCylinder.length0"), |m: &M| m.motion.lengths.x);
    t.real_output("dropCylinder.length", "Length of the dropping cylinder B–A (L2)", metres(), length("dropCylinder.length", "dropCylinder.length0"), |m: &M| m.motion.lengths.y);
    t.real_output("theta1", "Rotary-structure angle ODE (MODEL.md eq 1)", radians(), theta1(), |m: &M| m.outputs().pose.theta1);
    t.real_output("theta2", "Angle BCA between C→B and the leg (eq 9)", radians(), angle(), |m: &M| m.outputs().pose.beta);
    t.real_output("gamma", "Angle DCA between C→D and the leg (eq 5)", radians(), angle(), |m: &M| m.outputs().pose.gamma);
    t.real_output("phi", "Leg angle: polar angle of C→F in the leg frame (MODEL.md §2.2)", radians(), angle(), |m: &M| m.outputs().pose.phi);
    t.real_output("wheel.x", "Wheel centre F, X of the leg frame (along O→D)", metres(), wheel(), |m: &M| m.outputs().pose.wheel.x);
    t.real_output("wheel.y", "Wheel centre F, Y of the leg frame (along O→C, down)", metres(), wheel(), |m: &M| m.outputs().pose.wheel.y);
    t.real_output("wheel.vx", "Wheel-centre velocity, X of the leg frame", real_unset().unit("m/s", "mm/s"), velocity(), |m: &M| m.outputs().wheel_velocity.x);
    t.real_output("wheel.vy", "Wheel-centre velocity, Y of the leg frame", real_unset().unit("m/s", "mm/s"), velocity(), |m: &M| m.outputs().wheel_velocity.y);
    t.real_output("jacobian.x_lift", "∂F.x/∂L1 of the coupled Jacobian (MODEL.md §3.4)", ratio(), wheel(), |m: &M| m.outputs().jacobian.wheel_per_lift.x);
    t.real_output("jacobian.y_lift", "∂F.y/∂L1 of the coupled Jacobian (MODEL.md §3.4)", ratio(), wheel(), |m: &M| m.outputs().jacobian.wheel_per_lift.y);
    t.real_output("jacobian.x_drop", "∂F.x/∂L2 of the coupled Jacobian (MODEL.md §3.4)", ratio(), wheel(), |m: &M| m.outputs().jacobian.wheel_per_drop.x);
    t.real_output("jacobian.y_drop", "∂F.y/∂L2 of the coupled Jacobian (MODEL.md §3.4)", ratio(), wheel(), |m: &M| m.outputs().jacobian.wheel_per_drop.y);
    t.real_output("liftCylinder.force", "Force in the lifting cylinder, push > 0 (velocity mode: inverse dynamics of §4.4; force mode: applied + stop reaction)", real_unset().unit_only("N"), force(), |m: &M| m.outputs().forces.x);
    t.real_output("dropCylinder.force", "Force in the dropping cylinder, push > 0 (velocity mode: inverse dynamics of §4.4; force mode: applied + stop reaction)", real_unset().unit_only("N"), force(), |m: &M| m.outputs().forces.y);

    // The rate states of force mode (Model Exchange exposes them; they start at rest).
    t.real_local("liftCylinder.rate", "Rod velocity of the lifting cylinder as a state of force mode (dL1/dt; 0 in velocity mode, where the rod follows liftCylinder.velocity)", real_unset().unit("m/s", "mm/s"), depends_on(&[]), |m: &M| m.motion.rates.x);
    t.real_local("dropCylinder.rate", "Rod velocity of the dropping cylinder as a state of force mode (dL2/dt; 0 in velocity mode, where the rod follows dropCylinder.velocity)", real_unset().unit("m/s", "mm/s"), depends_on(&[]), |m: &M| m.motion.rates.y);
    declare_derivatives(&mut t);
    t
}

/// The variable table, freed when the library is unloaded (`FmuModel::release_variables`).
static TABLE: TableCell<LuffingWheelLeg> = TableCell::new();

impl FmuModel for LuffingWheelLeg {
    // `update_outputs` only computes outputs: deferred to the first getter after a step.
    const OUTPUTS_WHEN_READ: bool = true;

    fn info() -> ModelInfo {
        project_model_info(
            "LuffingWheelLeg",
            "One luffing wheel-leg of the FC-3DOF&LW forestry chassis (Zhu, Kan, Li & Kang 2018): \
             coupled kinematics, Jacobians and 2-DOF dynamics, driven by cylinder velocities or \
             forces",
            2.0,
            0.01,
            // Item values 0 and 1 are VELOCITY and FORCE.
            vec![enumeration(
                "Actuation",
                "What drives the two hydraulic cylinders",
                &[
                    (
                        "velocity",
                        "The cylinders follow their velocity inputs (kinematic leg)",
                    ),
                    ("force", "The applied forces drive the leg dynamics"),
                ],
            )],
        )
    }

    fn documentation() -> &'static str {
        DOCUMENTATION
    }

    fn variables() -> &'static VariableTable<Self> {
        TABLE.get_or_init(build_table)
    }

    unsafe fn release_variables() {
        // SAFETY: forwarded contract (the library's finalizer is the one caller).
        unsafe { TABLE.release() }
    }

    fn new() -> Self {
        let geometry = LegGeometry::default();
        let lengths = Vector2::new(0.25, 0.38);
        Self {
            geometry,
            inertia: LegInertia::default(),
            lift_length0: lengths.x,
            drop_length0: lengths.y,
            gravity: 9.81,
            actuation: VELOCITY,
            max_step: 1e-3,
            lift_velocity: 0.0,
            drop_velocity: 0.0,
            wheel_force: Vector2::zeros(),
            applied_forces: Vector2::zeros(),
            motion: LegMotion {
                lengths,
                rates: Vector2::zeros(),
            },
            stops: [None, None],
            kinematics: LegKinematics::new(&geometry),
            initialized: false,
            outputs: OnceCell::new(),
        }
    }

    fn initialize(&mut self, _diagnostics: &mut dyn Diagnostics) -> Result<(), ModelError> {
        self.check_parameters()?;
        self.motion = LegMotion {
            lengths: Vector2::new(self.lift_length0, self.drop_length0),
            rates: Vector2::zeros(),
        };
        self.stops = [None, None];
        self.kinematics = LegKinematics::new(&self.geometry);
        self.initialized = true;
        self.outputs = OnceCell::new();
        Ok(())
    }

    fn after_deserialize(&mut self, _folder: Option<&std::path::Path>) -> Result<(), String> {
        // The bytes may come from anywhere: the constants are remade from the geometry they
        // carry rather than trusted (the same values for a state this FMU serialized).
        self.kinematics = LegKinematics::new(&self.geometry);
        Ok(())
    }

    fn use_tolerance(&mut self, tolerance: Option<f64>, diagnostics: &mut dyn Diagnostics) {
        let Some(tolerance) = tolerance else {
            return;
        };
        diagnostics.notice(&format!(
            "tolerance = {tolerance:e} is accepted and not used: the leg has no error-controlled \
             integrator (velocity mode is exact, force mode takes fixed RK4 sub-steps of at most \
             solver.maxStep)"
        ));
    }

    fn max_substep(&self) -> f64 {
        if self.actuation == FORCE {
            self.max_step
        } else {
            f64::INFINITY
        }
    }

    fn advance(
        &mut self,
        time: f64,
        dt: f64,
        diagnostics: &mut dyn Diagnostics,
    ) -> Result<(), ModelError> {
        self.outputs = OnceCell::new();
        if self.actuation == FORCE {
            self.advance_force(time, dt, diagnostics)
        } else {
            self.advance_velocity(time, dt, diagnostics);
            Ok(())
        }
    }

    fn update_outputs(&mut self) {
        // Recomputed when a getter first reads them.
        self.outputs = OnceCell::new();
    }

    fn model_exchange() -> Option<ModelExchange<Self>> {
        Some(ModelExchange::of())
    }
}

#[path = "luffing_wheel_leg_ode.rs"]
mod ode;
#[path = "luffing_wheel_leg_partials.rs"]
mod partials;

const DOCUMENTATION: &str = r#"<h2>Model</h2>
<p>One luffing wheel-leg of the FC-3DOF&amp;LW forestry chassis: a fixed triangle O–D–C, a rotary
structure B–D–E turning about D (lifting cylinder O–E, length L1), and the leg C–A–F turning about C
(dropping cylinder B–A, length L2; wheel centre F). Leg frame: origin O, +X along O→D, +Y along O→C,
which points physically down. SI units (m, rad, N); display units mm and deg.</p>
<h3>Kinematics (MODEL.md §2.2)</h3>
<p>θ1 = arccos((OD² + DE² − L1²)/(2·OD·DE)); B = D − DB·(cos(θ1 + ∠BDE), sin(θ1 + ∠BDE));
α = −atan2(CD × CB, CD · CB); θ2 = β = arccos((BC² + CA² − L2²)/(2·BC·CA)); γ = β − α;
φ = γ + polar(C→D); F = C + CF·(cos φ, sin φ).</p>
<h3>Jacobians (§3)</h3>
<p>∂F/∂L1 = CF·(−sin φ, cos φ)·γ′·dθ1/dL1 and ∂F/∂L2 = CF·(−sin φ, cos φ)·dθ2/dL2, with the
non-singular γ′ of §3.2. The coupled Jacobian has rank 1 (F moves on a circle about C).</p>
<h3>Dynamics (§4.4)</h3>
<p>q = (θ1, φ), M = diag(J_D, J_C): M·q̈ = Q_gravity + Q_wheel + (∂L/∂q)ᵀ·F. Velocity mode prescribes
L(t) (hard stroke stops, L̇ = 0 while saturated) and outputs the forces F by inverse dynamics, with
the velocity terms exact and L̈ = 0 within a step. Force mode integrates the same equations forward
(classical Runge–Kutta, cylinder coordinates, sub-steps ≤ solver.maxStep); a cylinder on a stop is
rigidly blocked while the stop pushes back, and arrives with a plastic impact.</p>
<h3>Model Exchange</h3>
<p>The same binary offers Model Exchange: states L1, L2, L̇1, L̇2 (<code>liftCylinder.length</code>,
<code>dropCylinder.length</code>, <code>liftCylinder.rate</code>, <code>dropCylinder.rate</code>),
derivatives from the force-mode dynamics the Co-Simulation steps integrate (velocity mode: the
commanded rates, the rate states stay 0), and four event indicators (each cylinder's upper and
lower stroke end). A cylinder reaching a stop is a state event: in Event Mode it is put on the
stop (force mode: with the plastic impact), and it is released when it leaves (velocity mode) or
when the stop would have to pull (force mode).</p>
<h3>Partial derivatives</h3>
<p><code>fmi2GetDirectionalDerivative</code> is exact in both interfaces
(<code>providesDirectionalDerivative="true"</code>): the derivatives of the state derivatives and
of every output with respect to the states and the inputs, from one evaluation of the same
equations in forward-mode dual numbers (no finite differences). In Co-Simulation the knowns are
the inputs; derivatives with respect to parameters are not provided.</p>
<h3>References</h3>
<p>Y. Zhu, J. Kan, W. Li, F. Kang: A novel forestry chassis with an articulated body with 3 degrees
of freedom and installed luffing wheel-legs. Advances in Mechanical Engineering 10(1), 2018,
doi:10.1177/1687814017747101 (CC BY 4.0). Corrected and completed in the project's MODEL.md.</p>
"#;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmi2::instance::fresh_model;
    use crate::fmi2::{Access, Severity};
    use modeldescription::{Causality, Dependencies, ScalarType};
    use serde_json::Value;

    type M = LuffingWheelLeg;

    #[derive(Default)]
    struct Recorder {
        /// The notices (stroke stops are handled as designed: fmi2OK).
        notices: Vec<String>,
    }

    impl Diagnostics for Recorder {
        fn report(&mut self, severity: Severity, message: &str) {
            assert_ne!(
                severity,
                Severity::Warning,
                "the leg warns of nothing: {message}"
            );
            if severity == Severity::Notice {
                self.notices.push(message.to_owned());
            }
        }
    }

    fn get(model: &M, name: &str) -> f64 {
        match M::variables().by_name(name).map(|v| &v.access) {
            Some(Access::Real(getter, _)) => getter(model),
            _ => f64::NAN,
        }
    }

    fn set(model: &mut M, name: &str, value: f64) {
        let setter = match M::variables().by_name(name).map(|v| &v.access) {
            Some(Access::Real(_, Some(setter))) => Some(setter),
            _ => None,
        };
        assert!(setter.is_some(), "{name} is not a settable Real");
        if let Some(setter) = setter {
            setter(model, value);
        }
    }

    fn set_integer(model: &mut M, name: &str, value: i32) {
        let setter = match M::variables().by_name(name).map(|v| &v.access) {
            Some(Access::Integer(_, Some(setter))) => Some(setter),
            _ => None,
        };
        assert!(setter.is_some(), "{name} is not a settable Integer");
        if let Some(setter) = setter {
            setter(model, value);
        }
    }

    fn initialized(configure: impl FnOnce(&mut M)) -> M {
        let mut model: M = fresh_model();
        configure(&mut model);
        let result = model.initialize(&mut Recorder::default());
        assert_eq!(result, Ok(()));
        model.update_outputs();
        model
    }

    const ISSUE_NAMES: [&str; 35] = [
        "liftCylinder.length0",
        "dropCylinder.length0",
        "geometry.OD",
        "geometry.DE",
        "geometry.DB",
        "geometry.CA",
        "geometry.CF",
        "geometry.angleDOC",
        "geometry.angleODC",
        "geometry.angleBDE",
        "liftCylinder.minLength",
        "liftCylinder.maxLength",
        "dropCylinder.minLength",
        "dropCylinder.maxLength",
        "gravity",
        "solver.maxStep",
        "geometry.OC",
        "geometry.CD",
        "liftCylinder.velocity",
        "dropCylinder.velocity",
        "wheel.force.x",
        "wheel.force.y",
        "liftCylinder.appliedForce",
        "dropCylinder.appliedForce",
        "liftCylinder.length",
        "dropCylinder.length",
        "theta1",
        "theta2",
        "gamma",
        "phi",
        "wheel.x",
        "wheel.y",
        "wheel.vx",
        "wheel.vy",
        "liftCylinder.force",
    ];

    #[test]
    fn table_is_consistent_with_new() {
        let table = M::variables();
        let model = M::new();
        let names: Vec<&str> = table.iter().map(|v| v.decl.name.as_str()).collect();
        for name in ISSUE_NAMES.iter().chain(&[
            "dropCylinder.force",
            "jacobian.x_lift",
            "jacobian.y_lift",
            "jacobian.x_drop",
            "jacobian.y_drop",
            "actuation",
            "leg.mass",
        ]) {
            assert!(names.contains(name), "{name} missing");
        }
        let mut sorted = names.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), names.len(), "duplicate names");
        let inputs: Vec<&str> = table
            .iter()
            .filter(|v| v.decl.causality == Causality::Input)
            .map(|v| v.decl.name.as_str())
            .collect();
        assert_eq!(inputs.len(), 6);
        // The run-time knowns: the inputs and the continuous states (Model Exchange).
        let knowns: Vec<&str> = inputs
            .iter()
            .copied()
            .chain(<M as crate::fmi2::OdeModel>::STATES.iter().map(|s| s.name))
            .collect();
        for variable in table.iter() {
            let decl = &variable.decl;
            let settable = matches!(decl.causality, Causality::Parameter | Causality::Input);
            let has_setter = match &variable.access {
                Access::Real(_, setter) => setter.is_some(),
                Access::Integer(_, setter) => setter.is_some(),
                Access::Boolean(_, setter) => setter.is_some(),
                Access::String(_, setter) => setter.is_some(),
            };
            assert_eq!(settable, has_setter, "{}: setter", decl.name);
            let typed = match (&decl.ty, &variable.access) {
                (ScalarType::Real(attributes), Access::Real(getter, _)) => {
                    if let Some(start) = attributes.start {
                        assert_eq!(
                            getter(&model),
                            start,
                            "{}: start differs from new()",
                            decl.name
                        );
                    }
                    assert!(attributes.unit.is_some(), "{} has no unit", decl.name);
                    true
                }
                (ScalarType::Enumeration(attributes), Access::Integer(getter, _)) => {
                    assert_eq!(Some(getter(&model)), attributes.start, "{}", decl.name);
                    let declared = M::info()
                        .enumeration_types
                        .iter()
                        .any(|t| t.name == attributes.declared_type);
                    assert!(declared, "{}: type {}", decl.name, attributes.declared_type);
                    true
                }
                _ => false,
            };
            assert!(typed, "{}: unexpected type or accessor", decl.name);
            if let Dependencies::On(list) = &decl.dependencies {
                assert!(
                    list.iter().all(|n| knowns.contains(&n.as_str())),
                    "{}",
                    decl.name
                );
            }
        }
        // The calculated parameters are derived, not stored.
        let mut other = M::new();
        set(&mut other, "geometry.angleODC", 40f64.to_radians());
        assert!((get(&other, "geometry.OC") - 0.2 * 40f64.to_radians().tan()).abs() < 1e-15);
        assert!((get(&model, "geometry.CD") - 0.4 / 3f64.sqrt()).abs() < 1e-15);
        // fresh_model (start values through the setters) equals new().
        assert_eq!(fresh_model::<M>(), M::new());
    }

    #[test]
    fn the_model_description_builds() {
        let xml = crate::fmi2::description::model_description_xml::<M>();
        let xml = xml.unwrap_or_else(|error| format!("error: {error}"));
        assert!(xml.contains("modelIdentifier=\"LuffingWheelLeg\""), "{xml}");
        assert!(xml.contains("Actuation"));
    }

    #[test]
    fn velocity_mode_follows_the_closed_form_and_stops() {
        let mut model = initialized(|m| {
            set(m, "liftCylinder.velocity", -0.1);
            set(m, "dropCylinder.velocity", 0.2);
        });
        let mut recorder = Recorder::default();
        let dt = 0.01;
        for step in 0..150 {
            let time = step as f64 * dt;
            assert_eq!(model.advance(time, dt, &mut recorder), Ok(()));
            model.update_outputs();
            let t = time + dt;
            let lift = (0.25 - 0.1 * t).max(0.15);
            let drop = (0.38 + 0.2 * t).min(0.48);
            assert!(
                (get(&model, "liftCylinder.length") - lift).abs() < 1e-12,
                "t = {t}"
            );
            assert!(
                (get(&model, "dropCylinder.length") - drop).abs() < 1e-12,
                "t = {t}"
            );
            // The drop is saturated from t = 0.5 s on; its rate (and so its wheel-speed share) is 0.
            let expected_notices = usize::from(t > 0.5 - 1e-9) + usize::from(t > 1.0 - 1e-9);
            assert_eq!(
                recorder.notices.len(),
                expected_notices,
                "t = {t}: {:?}",
                recorder.notices
            );
        }
        let drop_notice = recorder.notices.first().cloned().unwrap_or_default();
        assert!(drop_notice.contains("dropCylinder") && drop_notice.contains("maximum"));
        assert!(
            drop_notice.contains("0.48") && drop_notice.contains("t = 0.500000 s"),
            "{drop_notice}"
        );
        let lift_notice = recorder.notices.get(1).cloned().unwrap_or_default();
        assert!(lift_notice.contains("liftCylinder") && lift_notice.contains("minimum"));
        // Both saturated: no wheel motion although both velocity inputs are nonzero.
        assert_eq!(get(&model, "wheel.vx"), 0.0);
        assert_eq!(get(&model, "wheel.vy"), 0.0);
    }

    #[test]
    fn a_stop_is_reported_once_per_arrival() {
        let mut model = initialized(|m| set(m, "dropCylinder.velocity", 0.2));
        let mut recorder = Recorder::default();
        let mut time = 0.0;
        let mut run = |model: &mut M, recorder: &mut Recorder, seconds: f64| {
            for _ in 0..(seconds / 0.1).round() as usize {
                assert_eq!(model.advance(time, 0.1, recorder), Ok(()));
                time += 0.1;
            }
        };
        run(&mut model, &mut recorder, 1.0); // arrives at 0.5 s and keeps pushing
        assert_eq!(recorder.notices.len(), 1);
        set(&mut model, "dropCylinder.velocity", 0.0);
        run(&mut model, &mut recorder, 0.3); // rests on the stop
        set(&mut model, "dropCylinder.velocity", 0.2);
        run(&mut model, &mut recorder, 0.3); // pushes again: same event
        assert_eq!(recorder.notices.len(), 1);
        set(&mut model, "dropCylinder.velocity", -0.2);
        run(&mut model, &mut recorder, 0.3); // leaves the stop
        set(&mut model, "dropCylinder.velocity", 0.2);
        run(&mut model, &mut recorder, 0.5); // and comes back: a new event
        assert_eq!(recorder.notices.len(), 2, "{:?}", recorder.notices);
    }

    #[test]
    fn starting_on_a_stop_and_pushing_is_reported() {
        // The neutral pose has L1 at its maximum: pushing further is a stop event.
        let mut model = initialized(|m| set(m, "liftCylinder.velocity", 0.05));
        let mut recorder = Recorder::default();
        assert_eq!(model.advance(0.0, 0.01, &mut recorder), Ok(()));
        assert_eq!(recorder.notices.len(), 1);
        assert!(recorder.notices.iter().all(|w| w.contains("liftCylinder")));
        assert_eq!(get(&model, "liftCylinder.length"), 0.25);
    }

    fn json_field(vector: &Value, name: &str) -> f64 {
        vector.get(name).and_then(Value::as_f64).unwrap_or(f64::NAN)
    }

    #[test]
    fn outputs_match_the_oracles_of_section_10() {
        let vectors: Value = serde_json::from_str(include_str!("../../../spec/test_vectors.json"))
            .unwrap_or(Value::Null);
        let vectors = vectors.as_array().cloned().unwrap_or_default();
        assert_eq!(vectors.len(), 10);
        for vector in &vectors {
            let (lift_mm, drop_mm) = (json_field(vector, "L1"), json_field(vector, "L2"));
            let model = initialized(|m| {
                // §10.3 assumes a massless leg under a 1815 N supporting load.
                for name in [
                    "leg.mass",
                    "leg.inertia",
                    "rotaryStructure.mass",
                    "rotaryStructure.inertia",
                ] {
                    set(m, name, 0.0);
                }
                set(m, "liftCylinder.length0", lift_mm / 1000.0);
                set(m, "dropCylinder.length0", drop_mm / 1000.0);
                set(m, "wheel.force.y", -1815.0);
            });
            let degrees = 180.0 / std::f64::consts::PI;
            let checks = [
                ("theta1", "theta1_deg", degrees),
                ("theta2", "theta2_deg", degrees),
                ("gamma", "gamma_deg", degrees),
                ("phi", "phi_deg", degrees),
                ("wheel.x", "Fx", 1000.0),
                ("wheel.y", "Fy", 1000.0),
                ("jacobian.x_lift", "dFx_dL1", 1.0),
                ("jacobian.y_lift", "dFy_dL1", 1.0),
                ("jacobian.x_drop", "dFx_dL2", 1.0),
                ("jacobian.y_drop", "dFy_dL2", 1.0),
                ("liftCylinder.force", "F1_hold", 1.0),
                ("dropCylinder.force", "F2_hold", 1.0),
                ("liftCylinder.length", "L1", 1000.0),
                ("dropCylinder.length", "L2", 1000.0),
            ];
            for (output, key, scale) in checks {
                let value = get(&model, output) * scale;
                let oracle = json_field(vector, key);
                let error = (value - oracle).abs();
                assert!(
                    error <= 1e-12 + 1e-9 * oracle.abs(),
                    "({lift_mm}, {drop_mm}): {output} = {value}, oracle {oracle}"
                );
            }
        }
    }

    #[test]
    fn initialize_refuses_bad_parameters() {
        type Case = (&'static str, fn(&mut M), &'static [&'static str]);
        let cases: [Case; 7] = [
            (
                "lift start",
                |m| set(m, "liftCylinder.length0", 0.26),
                &["liftCylinder.length0", "0.15", "0.25"],
            ),
            (
                "drop start",
                |m| set(m, "dropCylinder.length0", 0.3),
                &["dropCylinder.length0", "0.32", "0.48"],
            ),
            (
                "geometry",
                |m| set(m, "geometry.CF", -1.0),
                &["geometry.CF"],
            ),
            (
                "stroke",
                |m| set(m, "liftCylinder.maxLength", 0.4),
                &["liftCylinder.minLength/maxLength"],
            ),
            ("gravity", |m| set(m, "gravity", f64::NAN), &["gravity"]),
            ("inertia", |m| set(m, "leg.inertia", 1.0), &["leg.inertia"]),
            (
                "massless force mode",
                |m| {
                    set(m, "rotaryStructure.inertia", 0.0);
                    set(m, "rotaryStructure.mass", 0.0);
                    set_integer(m, "actuation", FORCE);
                },
                &["actuation", "rotaryStructure.inertia"],
            ),
        ];
        for (case, spoil, words) in cases {
            let mut model: M = fresh_model();
            spoil(&mut model);
            let result = model.initialize(&mut Recorder::default());
            let message = match result {
                Err(ModelError::Invalid(message)) => message,
                other => format!("not Invalid: {other:?}"),
            };
            for word in words {
                assert!(message.contains(word), "{case}: {message}");
            }
        }
        let mut model: M = fresh_model();
        set(&mut model, "wheel.force.x", f64::INFINITY);
        assert!(
            matches!(model.initialize(&mut Recorder::default()), Err(ModelError::Invalid(m)) if m.contains("wheel.force.x"))
        );
        let mut model: M = fresh_model();
        set_integer(&mut model, "actuation", 7);
        assert!(
            matches!(model.initialize(&mut Recorder::default()), Err(ModelError::Invalid(m)) if m.contains("actuation"))
        );
    }

    #[test]
    fn a_failed_step_leaves_the_model_unchanged() {
        let mut model = initialized(|m| {
            set_integer(m, "actuation", FORCE);
            set(m, "liftCylinder.length0", 0.2);
            set(m, "dropCylinder.length0", 0.4);
        });
        assert_eq!(model.advance(0.0, 1e-3, &mut Recorder::default()), Ok(()));
        set(&mut model, "dropCylinder.appliedForce", f64::MAX);
        set(&mut model, "liftCylinder.appliedForce", -f64::MAX);
        let before = model.clone();
        let result = model.advance(1e-3, 1e-3, &mut Recorder::default());
        assert!(matches!(result, Err(ModelError::Discard(_))), "{result:?}");
        assert_eq!(model, before);
    }

    #[test]
    fn force_mode_holds_the_velocity_mode_forces() {
        // The static forces of velocity mode, applied in force mode, keep the leg at rest.
        let configure = |m: &mut M| {
            set(m, "liftCylinder.length0", 0.2);
            set(m, "dropCylinder.length0", 0.4);
            set(m, "wheel.force.x", 150.0);
            set(m, "wheel.force.y", -1815.0);
        };
        let kinematic = initialized(configure);
        let (f1, f2) = (
            get(&kinematic, "liftCylinder.force"),
            get(&kinematic, "dropCylinder.force"),
        );
        let mut dynamic = initialized(|m| {
            configure(m);
            set_integer(m, "actuation", FORCE);
            set(m, "liftCylinder.appliedForce", f1);
            set(m, "dropCylinder.appliedForce", f2);
        });
        assert_eq!(dynamic.max_substep(), 1e-3);
        assert_eq!(kinematic.max_substep(), f64::INFINITY);
        let mut recorder = Recorder::default();
        for step in 0..1000 {
            assert_eq!(
                dynamic.advance(step as f64 * 1e-3, 1e-3, &mut recorder),
                Ok(())
            );
        }
        dynamic.update_outputs();
        assert!((get(&dynamic, "liftCylinder.length") - 0.2).abs() < 1e-9);
        assert!((get(&dynamic, "dropCylinder.length") - 0.4).abs() < 1e-9);
        assert!(get(&dynamic, "wheel.vy").abs() < 1e-8);
        assert_eq!(get(&dynamic, "liftCylinder.force"), f1);
        assert!(recorder.notices.is_empty());
        // Unbalanced: the drop cylinder pushes the wheel down to its stop (reported once).
        set(&mut dynamic, "dropCylinder.appliedForce", f2 + 500.0);
        for step in 0..1000 {
            assert_eq!(
                dynamic.advance(1.0 + step as f64 * 1e-3, 1e-3, &mut recorder),
                Ok(())
            );
        }
        dynamic.update_outputs();
        assert_eq!(get(&dynamic, "dropCylinder.length"), 0.48);
        assert_eq!(recorder.notices.len(), 1, "{:?}", recorder.notices);
        assert!(recorder
            .notices
            .iter()
            .all(|w| w.contains("dropCylinder") && w.contains("maximum")));
        // Held on the stop, the cylinder transmits less than it applies (the stop takes the rest).
        let held = get(&dynamic, "dropCylinder.force");
        assert!(held < f2 + 500.0, "{held}");
        // ... and then the transmitted force follows the wheel force directly.
        set(&mut dynamic, "wheel.force.y", -2000.0);
        dynamic.update_outputs();
        assert!(get(&dynamic, "dropCylinder.force") != held);
    }

    #[test]
    fn wheel_velocity_matches_the_motion() {
        let mut model = initialized(|m| {
            set(m, "liftCylinder.length0", 0.2);
            set(m, "liftCylinder.velocity", 0.03);
            set(m, "dropCylinder.velocity", -0.05);
        });
        let (x0, y0) = (get(&model, "wheel.x"), get(&model, "wheel.y"));
        let (vx, vy) = (get(&model, "wheel.vx"), get(&model, "wheel.vy"));
        let dt = 1e-6;
        assert_eq!(model.advance(0.0, dt, &mut Recorder::default()), Ok(()));
        model.update_outputs();
        let (x1, y1) = (get(&model, "wheel.x"), get(&model, "wheel.y"));
        assert!(((x1 - x0) / dt - vx).abs() < 1e-6 && ((y1 - y0) / dt - vy).abs() < 1e-6);
    }

    #[test]
    fn declared_dependencies_are_honest() {
        // An output that does not list an input must not change when only that input changes.
        for actuation in [VELOCITY, FORCE] {
            let base = initialized(|m| {
                set_integer(m, "actuation", actuation);
                set(m, "liftCylinder.length0", 0.2);
                set(m, "dropCylinder.length0", 0.4);
                set(m, "liftCylinder.velocity", 0.01);
                set(m, "dropCylinder.velocity", 0.02);
                set(m, "wheel.force.y", -1000.0);
            });
            let table = M::variables();
            for input in table
                .iter()
                .filter(|v| v.decl.causality == Causality::Input)
            {
                let mut perturbed = base.clone();
                let name = input.decl.name.as_str();
                set(&mut perturbed, name, get(&base, name) + 0.37);
                perturbed.update_outputs();
                let mut changed = 0;
                for output in table
                    .iter()
                    .filter(|v| v.decl.causality == Causality::Output)
                {
                    let listed = match &output.decl.dependencies {
                        Dependencies::On(list) => list.iter().any(|n| n == name),
                        Dependencies::AllExcept(list) => !list.iter().any(|n| n == name),
                        Dependencies::Unknown => true,
                    };
                    let (before, after) = (
                        get(&base, &output.decl.name),
                        get(&perturbed, &output.decl.name),
                    );
                    if before.to_bits() != after.to_bits() {
                        changed += 1;
                        assert!(
                            listed,
                            "mode {actuation}: {} changed with {name}",
                            output.decl.name
                        );
                    }
                }
                // Off the stops, force mode transmits the applied forces only (the wheel force
                // acts through the state); velocity mode ignores the applied forces.
                let drives = match actuation {
                    VELOCITY => !name.ends_with("appliedForce"),
                    _ => name.ends_with("appliedForce"),
                };
                assert_eq!(
                    changed > 0,
                    drives,
                    "mode {actuation}: {name} changed {changed} outputs"
                );
            }
        }
    }

    #[test]
    fn state_round_trips_through_serialization() {
        let mut model = initialized(|m| set(m, "dropCylinder.velocity", 0.2));
        assert_eq!(model.advance(0.0, 0.7, &mut Recorder::default()), Ok(()));
        let bytes = postcard::to_allocvec(&model).unwrap_or_default();
        let back: Result<M, _> = postcard::from_bytes(&bytes);
        assert_eq!(back.ok(), Some(model));
    }
}
