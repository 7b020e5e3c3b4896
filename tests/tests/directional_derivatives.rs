//! Exact directional derivatives through the C ABI (issue 15, FMI 2.0.4 section 2.1.9):
//! fmi2GetDirectionalDerivative of LuffingWheelLeg against central differences of the same
//! FMU's fmi2GetDerivatives / fmi2GetReal, at 20 random states per actuation mode and interface
//! chosen away from the switching surfaces (every cylinder at least 2 mm inside its stroke, so
//! no stop engages or releases within the difference step); the argument checks; the states in
//! which the call is legal; and the `providesDirectionalDerivative` flags.

use fmu_tests::description::VariableType;
use fmu_tests::robust::outputs_of_type;
use fmu_tests::{Fmu, Instance, Status, LUFFING_WHEEL_LEG};

const STATES: [&str; 4] = [
    "liftCylinder.length",
    "dropCylinder.length",
    "liftCylinder.rate",
    "dropCylinder.rate",
];
const INPUTS: [&str; 6] = [
    "liftCylinder.velocity",
    "dropCylinder.velocity",
    "wheel.force.x",
    "wheel.force.y",
    "liftCylinder.appliedForce",
    "dropCylinder.appliedForce",
];
const VELOCITY: i32 = 0;
const FORCE: i32 = 1;
/// Random states per mode and interface.
const SAMPLES: usize = 20;

/// Assert that `call` on `instance` answered fmi2OK, showing the log if not.
macro_rules! ok {
    ($instance:expr, $call:expr) => {{
        let status = $call;
        assert_eq!(status, Status::Ok, "{}", $instance.log().dump());
    }};
}

/// A small deterministic generator (xorshift64*), so that a failure is reproducible.
struct Random(u64);

impl Random {
    fn unit(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let bits = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11;
        bits as f64 / (1u64 << 53) as f64
    }

    fn between(&mut self, low: f64, high: f64) -> f64 {
        low + (high - low) * self.unit()
    }
}

/// Lengths at least 2 mm inside the strokes [0.15, 0.25] and [0.32, 0.48] m, rates and inputs
/// of the magnitudes of a working leg (the applied forces near those that hold the leg).
fn random_state(random: &mut Random) -> ([f64; 4], [f64; 6]) {
    let states = [
        random.between(0.152, 0.248),
        random.between(0.322, 0.478),
        random.between(-0.2, 0.2),
        random.between(-0.2, 0.2),
    ];
    let inputs = [
        random.between(-0.1, 0.1),
        random.between(-0.1, 0.1),
        random.between(-500.0, 500.0),
        random.between(-2500.0, -500.0),
        random.between(-3000.0, 6000.0),
        random.between(-3000.0, 6000.0),
    ];
    (states, inputs)
}

fn vrs(instance: &Instance, names: &[&str]) -> Vec<u32> {
    names.iter().map(|name| instance.vr(name)).collect()
}

/// The unknowns of an interface: (value references, names) of the state derivatives (Model
/// Exchange only) and of every Real output.
fn unknowns(fmu: &Fmu, instance: &Instance, with_derivatives: bool) -> (Vec<u32>, Vec<String>) {
    let mut names: Vec<String> = Vec::new();
    if with_derivatives {
        names.extend(STATES.iter().map(|s| format!("der({s})")));
    }
    let outputs = outputs_of_type(fmu, VariableType::Real);
    let by_vr = |vr: u32| {
        fmu.description
            .variables
            .iter()
            .find(|v| v.value_reference == vr)
            .map(|v| v.name.clone())
            .unwrap_or_default()
    };
    names.extend(outputs.iter().map(|vr| by_vr(*vr)));
    let refs = names.iter().map(|name| instance.vr(name)).collect();
    (refs, names)
}

/// A Model Exchange instance in Continuous-Time Mode, free of the stops, in `actuation`.
fn model_exchange(fmu: &std::sync::Arc<Fmu>, actuation: i32) -> Instance {
    let mut instance = fmu.instantiate_model_exchange("directional derivatives");
    let mode = instance.vr("actuation");
    ok!(instance, instance.set_integer(&[mode], &[actuation]));
    ok!(instance, instance.set("liftCylinder.length0", 0.2));
    ok!(instance, instance.set("dropCylinder.length0", 0.4));
    instance.initialize(None);
    let (status, _) = instance.new_discrete_states();
    ok!(instance, status);
    ok!(instance, instance.enter_continuous_time_mode());
    instance
}

/// The unknowns' values at the instance's present states and inputs.
fn values(instance: &mut Instance, unknown_refs: &[u32], with_derivatives: bool) -> Vec<f64> {
    let mut values = Vec::new();
    let skip = if with_derivatives {
        let (status, dx) = instance.get_derivatives(STATES.len());
        ok!(instance, status);
        values.extend(dx);
        STATES.len()
    } else {
        0
    };
    let (status, outputs) = instance.get_real(&unknown_refs[skip..]);
    ok!(instance, status);
    values.extend(outputs);
    values
}

/// How a known is moved for the central difference: a state (Model Exchange) or an input.
enum Known {
    State(usize),
    Input(&'static str),
}

fn set_known(instance: &mut Instance, known: &Known, states: &[f64; 4], value: f64) {
    match known {
        Known::State(index) => {
            let mut x = *states;
            x[*index] = value;
            ok!(instance, instance.set_continuous_states(&x));
        }
        Known::Input(name) => ok!(instance, instance.set(name, value)),
    }
}

/// Compare every column ∂unknowns/∂known of fmi2GetDirectionalDerivative with a central
/// difference, entry by entry: each within 10⁻⁶·max(1, |FD|) plus the difference's own
/// rounding bound (64 ulps of the larger value over 2h). So a small entry (∂wheel.x ≈ 0.1) is
/// held as tightly as a large one (∂force ≈ 10⁵): no column's largest entry hides an error of
/// another. Returns the worst |exact − FD| as a fraction of its tolerance.
#[allow(clippy::too_many_arguments)]
fn compare_columns(
    instance: &mut Instance,
    unknown_refs: &[u32],
    unknown_names: &[String],
    knowns: &[(Known, u32, f64)],
    states: &[f64; 4],
    with_derivatives: bool,
    context: &str,
) -> f64 {
    let mut worst: f64 = 0.0;
    for (known, vr, value) in knowns {
        let (status, exact) = instance.get_directional_derivative(unknown_refs, &[*vr], &[1.0]);
        ok!(instance, status);
        // 1 µm, 1 µm/s, 1 mN per kN: the truncation error (of order h²) far below the bound.
        let h = 1e-6 * value.abs().max(1.0);
        set_known(instance, known, states, value + h);
        let plus = values(instance, unknown_refs, with_derivatives);
        set_known(instance, known, states, value - h);
        let minus = values(instance, unknown_refs, with_derivatives);
        set_known(instance, known, states, *value);
        for (((e, p), m), name) in exact.iter().zip(&plus).zip(&minus).zip(unknown_names) {
            let d = (p - m) / (2.0 * h);
            let rounding = 64.0 * f64::EPSILON * p.abs().max(m.abs()) / (2.0 * h);
            let tolerance = 1e-6 * d.abs().max(1.0) + rounding;
            let error = (e - d).abs() / tolerance;
            assert!(
                error <= 1.0,
                "{context}: ∂{name}/∂(vr {vr}) exact {e:e}, central difference {d:e} (tolerance {tolerance:e})"
            );
            worst = worst.max(error);
        }
    }
    worst
}

#[test]
fn model_exchange_derivatives_match_central_differences() {
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    let mut random = Random(0x9E37_79B9_7F4A_7C15);
    for actuation in [FORCE, VELOCITY] {
        let mut instance = model_exchange(&fmu, actuation);
        let (unknown_refs, unknown_names) = unknowns(&fmu, &instance, true);
        assert_eq!(unknown_refs.len(), 4 + 16);
        let mut worst: f64 = 0.0;
        for sample in 0..SAMPLES {
            let (states, inputs) = random_state(&mut random);
            ok!(instance, instance.set_continuous_states(&states));
            ok!(
                instance,
                instance.set_real(&vrs(&instance, &INPUTS), &inputs)
            );
            let mut knowns: Vec<(Known, u32, f64)> = Vec::new();
            for (index, name) in STATES.iter().enumerate() {
                knowns.push((Known::State(index), instance.vr(name), states[index]));
            }
            for (name, value) in INPUTS.iter().zip(inputs) {
                knowns.push((Known::Input(name), instance.vr(name), value));
            }
            let context = format!("ME, actuation {actuation}, sample {sample}, x = {states:?}");
            worst = worst.max(compare_columns(
                &mut instance,
                &unknown_refs,
                &unknown_names,
                &knowns,
                &states,
                true,
                &context,
            ));
            // Linearity: a combined seed is the sum of the columns.
            let known_refs: Vec<u32> = knowns.iter().map(|(_, vr, _)| *vr).collect();
            let seed: Vec<f64> = (0..known_refs.len())
                .map(|_| random.between(-1.0, 1.0))
                .collect();
            let (status, combined) =
                instance.get_directional_derivative(&unknown_refs, &known_refs, &seed);
            ok!(instance, status);
            let mut sum = vec![0.0; unknown_refs.len()];
            for (vr, s) in known_refs.iter().zip(&seed) {
                let (status, column) =
                    instance.get_directional_derivative(&unknown_refs, &[*vr], &[1.0]);
                ok!(instance, status);
                for (total, c) in sum.iter_mut().zip(column) {
                    *total += s * c;
                }
            }
            for (c, s) in combined.iter().zip(&sum) {
                assert!((c - s).abs() <= 1e-9 * s.abs().max(1.0), "{c} vs {s}");
            }
        }
        println!("Model Exchange, actuation {actuation}: worst error {worst:.3} of the tolerance");
    }
}

#[test]
fn co_simulation_outputs_match_central_differences_in_the_inputs() {
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    let mut random = Random(0xD1B5_4A32_D192_ED03);
    for actuation in [FORCE, VELOCITY] {
        let mut worst: f64 = 0.0;
        for sample in 0..SAMPLES {
            let (states, inputs) = random_state(&mut random);
            let mut instance = fmu.instantiate("directional derivatives");
            let mode = instance.vr("actuation");
            ok!(instance, instance.set_integer(&[mode], &[actuation]));
            ok!(instance, instance.set("liftCylinder.length0", states[0]));
            ok!(instance, instance.set("dropCylinder.length0", states[1]));
            instance.initialize(None);
            let input_refs = vrs(&instance, &INPUTS);
            ok!(instance, instance.set_real(&input_refs, &inputs));
            // One short step: the force-mode leg moves off rest (rates ≠ 0), still far from
            // its stops (≤ 0.2 m/s² · … over 1 ms is well under the 2 mm margin).
            ok!(instance, instance.do_step(0.0, 1e-3));
            let (unknown_refs, unknown_names) = unknowns(&fmu, &instance, false);
            let knowns: Vec<(Known, u32, f64)> = INPUTS
                .iter()
                .zip(inputs)
                .map(|(name, value)| (Known::Input(name), instance.vr(name), value))
                .collect();
            let context = format!("CS, actuation {actuation}, sample {sample}");
            worst = worst.max(compare_columns(
                &mut instance,
                &unknown_refs,
                &unknown_names,
                &knowns,
                &states,
                false,
                &context,
            ));
        }
        println!("Co-Simulation, actuation {actuation}: worst error {worst:.3} of the tolerance");
    }
}

#[test]
fn the_initial_unknowns_have_derivatives_in_the_inputs_in_initialization_mode() {
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    let mut instance = fmu.instantiate("initialization");
    ok!(instance, instance.set("liftCylinder.length0", 0.2));
    ok!(instance, instance.setup_experiment(None, 0.0, None));
    ok!(instance, instance.enter_initialization_mode());
    ok!(instance, instance.set("wheel.force.y", -1800.0));
    let force = instance.vr("dropCylinder.force");
    let load = instance.vr("wheel.force.y");
    let (status, exact) = instance.get_directional_derivative(&[force], &[load], &[1.0]);
    ok!(instance, status);
    let h = 1e-3;
    ok!(instance, instance.set("wheel.force.y", -1800.0 + h));
    let plus = instance.real("dropCylinder.force");
    ok!(instance, instance.set("wheel.force.y", -1800.0 - h));
    let minus = instance.real("dropCylinder.force");
    let difference = (plus - minus) / (2.0 * h);
    assert!(
        difference.abs() > 0.1,
        "the load moves the force: {difference}"
    );
    assert!((exact[0] - difference).abs() <= 1e-6 * difference.abs().max(1.0));
    // A start value is an initial known, but derivatives with respect to parameters are not
    // provided: refused, with the reason.
    let start = instance.vr("liftCylinder.length0");
    let (status, _) = instance.get_directional_derivative(&[force], &[start], &[1.0]);
    instance.assert_error(
        status,
        &["fmi2GetDirectionalDerivative", "not a known", "parameters"],
    );
}

#[test]
fn arguments_are_checked() {
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    let output = "liftCylinder.force";
    // Each case on a fresh Model Exchange instance: (unknowns, knowns, seed, message parts).
    type Case = (&'static str, &'static str, f64, &'static [&'static str]);
    let cases: [Case; 5] = [
        (
            "wheel.force.x",
            "wheel.force.y",
            1.0,
            &["`wheel.force.x`", "not an unknown"],
        ),
        (
            "gravity",
            "wheel.force.y",
            1.0,
            &["`gravity`", "not an unknown"],
        ),
        (output, "gravity", 1.0, &["`gravity`", "not a known"]),
        (output, "phi", 1.0, &["`phi`", "not a known"]),
        (output, "wheel.force.y", f64::NAN, &["dvKnown", "finite"]),
    ];
    for (unknown, known, seed, needles) in cases {
        let mut instance = model_exchange(&fmu, FORCE);
        let (u, k) = (instance.vr(unknown), instance.vr(known));
        let (status, _) = instance.get_directional_derivative(&[u], &[k], &[seed]);
        instance.assert_error(status, needles);
    }
    // Unknown value references.
    let mut instance = model_exchange(&fmu, FORCE);
    let (status, _) = instance.get_directional_derivative(&[99_999], &[], &[]);
    instance.assert_error(status, &["99999", "vUnknown_ref"]);
    let mut instance = model_exchange(&fmu, FORCE);
    let u = instance.vr(output);
    let (status, _) = instance.get_directional_derivative(&[u], &[99_999], &[1.0]);
    instance.assert_error(status, &["99999", "vKnown_ref"]);
    // NULL arrays with non-zero counts.
    for which in 0..4 {
        let instance = model_exchange(&fmu, FORCE);
        let (u, k) = (instance.vr(output), instance.vr("wheel.force.y"));
        let seed = [1.0];
        let mut out = [f64::NAN];
        let null_u: *const u32 = std::ptr::null();
        let null_s: *const f64 = std::ptr::null();
        let null_o: *mut f64 = std::ptr::null_mut();
        // SAFETY: every non-NULL array holds the one element its count says.
        let status = fmu_tests::instance::checked(unsafe {
            (fmu.library.get_directional_derivative)(
                instance.component(),
                if which == 0 { null_u } else { &u },
                1,
                if which == 1 { null_u } else { &k },
                1,
                if which == 2 { null_s } else { seed.as_ptr() },
                if which == 3 { null_o } else { out.as_mut_ptr() },
            )
        });
        let name = ["vUnknown_ref", "vKnown_ref", "dvKnown", "dvUnknown"][which];
        instance.assert_error(status, &[name, "NULL"]);
    }
    // Co-Simulation: the state derivatives are no unknowns and the states no knowns.
    let mut instance = fmu.instantiate("co-simulation");
    instance.initialize(None);
    let (d, x) = (
        instance.vr("der(liftCylinder.length)"),
        instance.vr("wheel.force.y"),
    );
    let (status, _) = instance.get_directional_derivative(&[d], &[x], &[1.0]);
    instance.assert_error(status, &["der(liftCylinder.length)", "Co-Simulation"]);
    let mut instance = fmu.instantiate("co-simulation");
    instance.initialize(None);
    let (u, x) = (instance.vr(output), instance.vr("liftCylinder.length"));
    let (status, _) = instance.get_directional_derivative(&[u], &[x], &[1.0]);
    instance.assert_error(status, &["liftCylinder.length", "not a known"]);
    // Empty lists are a valid call.
    let mut instance = model_exchange(&fmu, FORCE);
    let (status, _) = instance.get_directional_derivative(&[], &[], &[]);
    ok!(instance, status);
}

#[test]
fn the_call_is_legal_in_the_states_of_the_tables() {
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    let call = |instance: &mut Instance| {
        let (u, k) = (
            instance.vr("liftCylinder.force"),
            instance.vr("wheel.force.y"),
        );
        instance.get_directional_derivative(&[u], &[k], &[1.0]).0
    };
    // Model Exchange: not in Instantiated; in Initialization, Event, Continuous-Time Mode and
    // Terminated; not in Error.
    let mut instance = fmu.instantiate_model_exchange("legality");
    let status = call(&mut instance);
    instance.assert_error(status, &["illegal call"]);
    let mut instance = fmu.instantiate_model_exchange("legality");
    ok!(instance, instance.setup_experiment(None, 0.0, None));
    ok!(instance, instance.enter_initialization_mode());
    ok!(instance, call(&mut instance));
    ok!(instance, instance.exit_initialization_mode());
    ok!(instance, call(&mut instance)); // Event Mode
    ok!(instance, instance.enter_continuous_time_mode());
    ok!(instance, call(&mut instance));
    ok!(instance, instance.terminate());
    ok!(instance, call(&mut instance));
    let status = instance.do_step(0.0, 1e-3); // a CS function: Error
    assert_eq!(status, Status::Error);
    let status = call(&mut instance);
    instance.assert_error(status, &["illegal call"]);
    // Co-Simulation: in Step Complete; not in Instantiated.
    let mut instance = fmu.instantiate("legality");
    let status = call(&mut instance);
    instance.assert_error(status, &["illegal call"]);
    let mut instance = fmu.instantiate("legality");
    instance.initialize(None);
    ok!(instance, call(&mut instance));
    ok!(instance, instance.do_step(0.0, 1e-3));
    ok!(instance, call(&mut instance));
}

#[test]
fn the_flag_says_which_fmus_provide_it() {
    for (model, provides) in [
        (LUFFING_WHEEL_LEG, true),
        ("ForestryChassis", true),
        ("LevelingController", false),
    ] {
        let fmu = Fmu::open(model);
        for element in ["CoSimulation", "ModelExchange"] {
            let flag = fmu
                .description
                .root
                .child(element)
                .and_then(|e| e.attribute("providesDirectionalDerivative"));
            if let Some(flag) = flag.or(provides.then_some("missing")) {
                assert_eq!(flag == "true", provides, "{model} <{element}>: {flag}");
            }
        }
        if !provides {
            let mut instance = fmu.instantiate("flag");
            instance.initialize(None);
            let status = instance.get_directional_derivative(&[], &[], &[]).0;
            instance.assert_error(
                status,
                &[
                    "fmi2GetDirectionalDerivative",
                    "providesDirectionalDerivative=\"false\"",
                ],
            );
        }
    }
}

// ----- ForestryChassis ---------------------------------------------------------------------

const CHASSIS: &str = "ForestryChassis";
/// The chassis' continuous states (model/chassis/ode.rs).
const CHASSIS_STATES: usize = 49;
/// Random states per chassis configuration and interface.
const CHASSIS_SAMPLES: usize = 20;

/// The chassis' continuous states in the order of their derivatives' declarations (the state
/// vector's).
fn chassis_state_names(fmu: &Fmu) -> Vec<String> {
    let names: Vec<String> = fmu
        .description
        .variables
        .iter()
        .filter_map(|v| v.name.strip_prefix("der(")?.strip_suffix(')'))
        .map(str::to_owned)
        .collect();
    assert_eq!(names.len(), CHASSIS_STATES);
    names
}

/// A chassis configuration: its name and the integer, Real and String parameters it sets
/// before initializing.
struct Setup {
    name: &'static str,
    integers: &'static [(&'static str, i32)],
    reals: &'static [(&'static str, f64)],
    strings: &'static [(&'static str, &'static str)],
    /// Model Exchange: the range the distance clock (state 25) is drawn from (`None`: kept).
    distances: Option<(f64, f64)>,
}

/// Flat ground with the paper's obstacle ahead (default P3: wheel-schedule legs), external
/// cylinder velocities with the wheel-torque drive, the obstacle moved under the chassis (wheels
/// on its polyline: the section contacts' dual path), the base plane tilted (grade and cross
/// slope), ISO 8608 class C rough ground, and terrain-following legs previewing the obstacle
/// 0.3 m ahead (Model Exchange: the front wheel's preview anywhere from its ramp to its far
/// edge's arc, 0 to 0.45 m past its start; Co-Simulation: the 20 samples' 1.5 s drive over it),
/// force-driven legs (`force_legs_near_holding`) and the shipped obstacle grid
/// (`grid_setup_offset`).
const CHASSIS_SETUPS: [Setup; 8] = [
    Setup {
        name: "flat, scheduled legs",
        integers: &[],
        reals: &[],
        strings: &[],
        distances: None,
    },
    Setup {
        name: "flat, external legs, torque drive",
        integers: &[("legs.mode", 1), ("drive.mode", 2)],
        reals: &[],
        strings: &[],
        distances: None,
    },
    Setup {
        name: "on the obstacle",
        integers: &[],
        reals: &[("obstacle.x", -1.5)],
        strings: &[],
        distances: None,
    },
    Setup {
        name: "graded and cross-sloped",
        integers: &[],
        reals: &[("terrain.grade", 0.1), ("terrain.crossSlope", 0.05)],
        strings: &[],
        distances: None,
    },
    Setup {
        name: "rough class C",
        integers: &[
            ("terrain.roughness.class", 3),
            ("terrain.roughness.seed", 7),
        ],
        reals: &[],
        strings: &[],
        distances: None,
    },
    Setup {
        name: "terrain-following legs",
        integers: &[("legs.mode", 4)],
        reals: &[("obstacle.x", 0.3)],
        strings: &[],
        distances: Some((0.3, 0.75)),
    },
    Setup {
        name: "force-driven legs",
        integers: &[("legs.mode", 5)],
        reals: &[],
        strings: &[],
        distances: None,
    },
    Setup {
        name: "grid obstacle",
        integers: &[],
        reals: &[("obstacle.height", 0.0), ("terrain.file.originX", 1.35)],
        strings: &[("terrain.file", "obstacle.asc")],
        distances: None,
    },
];

/// Whether `setup` drives the legs by the applied cylinder forces (legs.mode = 5).
fn force_driven(setup: &Setup) -> bool {
    setup.integers.contains(&("legs.mode", 5))
}

/// With force-driven legs: each applied cylinder force (`inputs`, in the order of
/// `input_names`) the holding force the chassis reports now plus up to ±300 N, so the legs
/// work as a master holding them would make them (the inputs' 0 would let them fold onto their
/// stops).
fn force_legs_near_holding(
    instance: &mut Instance,
    input_names: &[String],
    inputs: &mut [f64],
    random: &mut Random,
) {
    for (name, value) in input_names.iter().zip(inputs.iter_mut()) {
        if let Some(leg_cylinder) = name.strip_suffix(".appliedForce") {
            let holding = instance.vr(&format!("{leg_cylinder}.force"));
            let (status, held) = instance.get_real(&[holding]);
            ok!(instance, status);
            *value = held[0] + random.between(-300.0, 300.0);
        }
    }
}

/// With force-driven legs (Model Exchange): the legs' coordinates (states 32 + 4·leg: θ1, φ,
/// θ̇1, φ̇) moved off the start, whose lift cylinders rest exactly on their stroke end (the
/// default neutral L1 = 0.25 m, a switching surface of the end stop): θ1 by one Newton step
/// on L1(θ1) to 1 to 5 mm inside the stroke, leg 3's lift cylinder 0.2 to 0.5 mm onto its stop
/// (the stop's spring-damper law differentiated), φ by ±0.01 rad, the rates ±0.05 rad/s.
fn move_force_legs(instance: &mut Instance, x: &mut [f64], random: &mut Random) {
    const LIFT_STROKE_END: f64 = 0.25;
    for leg in 0..4 {
        let theta1 = 32 + 4 * leg;
        let length = instance.vr(&format!("leg[{}].liftCylinder.length", leg + 1));
        let lift_at = |instance: &mut Instance, x: &[f64], offset: f64| {
            let mut probe = x.to_vec();
            probe[theta1] += offset;
            ok!(instance, instance.set_continuous_states(&probe));
            let (status, value) = instance.get_real(&[length]);
            ok!(instance, status);
            value[0]
        };
        let slope = (lift_at(instance, x, 1e-5) - lift_at(instance, x, -1e-5)) / 2e-5;
        let target = if leg == 2 {
            LIFT_STROKE_END + random.between(0.2e-3, 0.5e-3)
        } else {
            LIFT_STROKE_END - random.between(1e-3, 5e-3)
        };
        x[theta1] += (target - lift_at(instance, x, 0.0)) / slope;
        x[theta1 + 1] += random.between(-0.01, 0.01);
        x[theta1 + 2] = random.between(-0.05, 0.05);
        x[theta1 + 3] = random.between(-0.05, 0.05);
    }
}

/// The shipped obstacle grid (`resources/obstacle.asc`, 2 mm cells) placed 0.25 m ahead
/// (`terrain.file.originX` = 1.35 m, the built-in obstacle flattened): Model Exchange moves the
/// chassis forward by 0.15 to 0.5 m, so that the front wheels stand anywhere from the ramp's
/// foot to the plateau (the ramp's rounded edges curve at ≈ 300 1/m); Co-Simulation's 1.5 s
/// drive takes them over it.
fn grid_setup_offset(setup: &Setup, random: &mut Random) -> f64 {
    if setup.name.starts_with("grid") {
        random.between(0.15, 0.5)
    } else {
        0.0
    }
}

/// Curved ground (rough, a grid): its closest points are converged to a tolerance, not to
/// rounding, so the column-wise bound applies (`compare_chassis_columns`).
fn on_curved_ground(setup: &Setup) -> bool {
    setup.name.starts_with("rough") || setup.name.starts_with("grid")
}

fn configure(instance: &mut Instance, setup: &Setup) {
    for (name, value) in setup.integers {
        let vr = instance.vr(name);
        ok!(instance, instance.set_integer(&[vr], &[*value]));
    }
    for (name, value) in setup.reals {
        ok!(instance, instance.set(name, *value));
    }
    for (name, value) in setup.strings {
        let vr = instance.vr(name);
        ok!(instance, instance.set_string(&[vr], &[value]));
    }
}

/// The value references of the six wheels' `wheel[i].contact` flags: a difference stencil that
/// changes one of them crosses a switch (`chassis_values`).
fn wheel_contact_refs(instance: &Instance) -> Vec<u32> {
    (1..=6)
        .map(|i| instance.vr(&format!("wheel[{i}].contact")))
        .collect()
}

/// The chassis' Real inputs (names) and every Real output (refs, names), from the model
/// description.
fn chassis_variables(fmu: &Fmu) -> (Vec<String>, Vec<u32>, Vec<String>) {
    let inputs = fmu
        .description
        .of_causality("input")
        .filter(|v| v.ty == VariableType::Real)
        .map(|v| v.name.clone())
        .collect();
    let outputs: Vec<_> = fmu
        .description
        .of_causality("output")
        .filter(|v| v.ty == VariableType::Real)
        .collect();
    let refs = outputs.iter().map(|v| v.value_reference).collect();
    let names = outputs.iter().map(|v| v.name.clone()).collect();
    (inputs, refs, names)
}

/// Inputs of a working chassis: the drive speed, a small steering angle, cylinder velocities
/// and drive torques of a few per cent of their ranges, a crane load.
fn chassis_input(random: &mut Random, name: &str) -> f64 {
    match name {
        "drive.speed" => random.between(0.2, 0.6),
        "steering.angle" => random.between(-0.05, 0.05),
        _ if name.ends_with("Cylinder.velocity") => random.between(-0.02, 0.02),
        _ if name.ends_with("driveTorque") => random.between(0.0, 10.0),
        _ if name.starts_with("crane.force") => random.between(-500.0, 500.0),
        _ if name.starts_with("crane.torque") => random.between(-200.0, 200.0),
        _ => 0.0,
    }
}

/// The values compared: dx/dt (Model Exchange) then every Real output, and the wheels' contact
/// flags (a switch the stencil must not cross).
fn chassis_values(
    instance: &mut Instance,
    output_refs: &[u32],
    contact_refs: &[u32],
    with_derivatives: bool,
) -> (Vec<f64>, Vec<i32>) {
    let mut values = Vec::new();
    if with_derivatives {
        let (status, dx) = instance.get_derivatives(CHASSIS_STATES);
        ok!(instance, status);
        values.extend(dx);
    }
    let (status, outputs) = instance.get_real(output_refs);
    ok!(instance, status);
    values.extend(outputs);
    let (status, contacts) = instance.get_boolean(contact_refs);
    ok!(instance, status);
    (values, contacts)
}

/// What one column comparison found.
#[derive(Default)]
struct Columns {
    /// The worst |exact − FD| as a fraction of its bound.
    worst: f64,
    compared: usize,
    /// Columns whose stencil crosses a switch (contact flags change, or the differences with
    /// steps h and h/2 disagree): not compared.
    straddling: usize,
}

/// Compare fmi2GetDirectionalDerivative's column for each known with the fourth-order central
/// difference (−f(2h) + 8f(h) − 8f(−h) + f(−2h))/(12h), h = 10⁻⁶·max(1, |known|): the chassis'
/// dynamics is stiff (tyres of 3·10⁵ N/m), where the second-order difference's h² error alone
/// reaches 10⁻⁵ of an entry. A column is compared only away from the switching surfaces: the
/// contact flags the same over the stencil and the differences with h and h/2 agreeing to a
/// quarter of the bound (a contact's onset, a stop, a curved-ground search changing branch in
/// between would part them). Bound per entry: 10⁻⁶·max(1, |FD|) plus the stencil's rounding
/// (64 ulps of its largest value, times 18/(12h)); on curved ground (`entry_wise` false) the
/// issue's bound 10⁻⁶·max(1, ‖FD column‖∞): the f64 model's closest points there are converged
/// to ~10⁻⁸ m, not to rounding, so its differences deviate from the exact derivative by a few
/// 10⁻⁶ of the smaller entries (docs/chassis-model.md, "Partial derivatives").
#[allow(clippy::too_many_arguments)]
fn compare_chassis_columns(
    instance: &mut Instance,
    unknown_refs: &[u32],
    unknown_names: &[String],
    output_refs: &[u32],
    contact_refs: &[u32],
    knowns: &[(Option<usize>, u32, f64)],
    states: &[f64],
    with_derivatives: bool,
    entry_wise: bool,
    context: &str,
    found: &mut Columns,
) {
    let set = |instance: &mut Instance, known: &(Option<usize>, u32, f64), value: f64| match known.0
    {
        Some(index) => {
            let mut x = states.to_vec();
            x[index] = value;
            ok!(instance, instance.set_continuous_states(&x));
        }
        None => ok!(instance, instance.set_real(&[known.1], &[value])),
    };
    let (_, base_contacts) = chassis_values(instance, output_refs, contact_refs, with_derivatives);
    for known in knowns {
        let (_, vr, value) = *known;
        let (status, exact) = instance.get_directional_derivative(unknown_refs, &[vr], &[1.0]);
        ok!(instance, status);
        let h = 1e-6 * value.abs().max(1.0);
        let mut stencil = |step: f64, crossed: &mut bool| -> [Vec<f64>; 4] {
            [2.0, 1.0, -1.0, -2.0].map(|k| {
                set(instance, known, value + k * step);
                let (values, contacts) =
                    chassis_values(instance, output_refs, contact_refs, with_derivatives);
                *crossed |= contacts != base_contacts;
                values
            })
        };
        let mut crossed = false;
        let coarse = stencil(h, &mut crossed);
        let fine = stencil(h / 2.0, &mut crossed);
        set(instance, known, value);
        let quotient = |values: &[Vec<f64>; 4], row: usize, h: f64| {
            let [a, b, c, d] = [0, 1, 2, 3].map(|k| values[k][row]);
            let largest = a.abs().max(b.abs()).max(c.abs()).max(d.abs());
            (
                (-a + 8.0 * b - 8.0 * c + d) / (12.0 * h),
                64.0 * f64::EPSILON * largest * 18.0 / (12.0 * h),
            )
        };
        let rows = unknown_refs.len();
        let differences: Vec<(f64, f64)> = (0..rows).map(|row| quotient(&coarse, row, h)).collect();
        let column_norm = differences.iter().map(|(d, _)| d.abs()).fold(0.0, f64::max);
        let straddles = crossed
            || (0..rows).any(|row| {
                let (d, rounding) = differences[row];
                let (finer, fine_rounding) = quotient(&fine, row, h / 2.0);
                (d - finer).abs() > 0.25e-6 * d.abs().max(1.0) + rounding + fine_rounding
            });
        if straddles {
            found.straddling += 1;
            continue;
        }
        for (row, (e, name)) in exact.iter().zip(unknown_names).enumerate() {
            let (d, rounding) = differences[row];
            let scale = if entry_wise { d.abs() } else { column_norm };
            let bound = 1e-6 * scale.max(1.0) + rounding;
            let error = (e - d).abs() / bound;
            assert!(
                error <= 1.0,
                "{context}: ∂{name}/∂(vr {vr}) exact {e:e}, central difference {d:e} (bound {bound:e})"
            );
            found.worst = found.worst.max(error);
        }
        found.compared += 1;
    }
}

/// At most this share of the columns may straddle a switch (else the states are too close to
/// one and the test would compare little).
const STRADDLING_SHARE: f64 = 0.05;

impl Columns {
    /// Asserts that few columns straddled a switch and prints the figures of `interface`.
    fn check_and_report(&self, interface: &str, setup: &Setup) {
        let total = self.compared + self.straddling;
        assert!(
            self.straddling as f64 <= STRADDLING_SHARE * total as f64,
            "{interface}, {}: {} of {total} columns straddle a switch",
            setup.name,
            self.straddling
        );
        println!(
            "ForestryChassis {interface}, {}: {} columns compared, {} straddling, worst {:.3} \
             of the bound",
            setup.name, self.compared, self.straddling, self.worst
        );
    }
}

#[test]
fn chassis_model_exchange_derivatives_match_central_differences() {
    let fmu = Fmu::open(CHASSIS);
    let (input_names, output_refs, output_names) = chassis_variables(&fmu);
    let mut random = Random(0x5851_F42D_4C95_7F2D);
    for setup in &CHASSIS_SETUPS {
        let mut instance = fmu.instantiate_model_exchange("chassis derivatives");
        configure(&mut instance, setup);
        instance.initialize(None);
        let (status, _) = instance.new_discrete_states();
        ok!(instance, status);
        ok!(instance, instance.enter_continuous_time_mode());
        let (status, start) = instance.get_continuous_states(CHASSIS_STATES);
        ok!(instance, status);
        // The states in the order of their derivatives' declarations (the state vector's),
        // checked against fmi2GetContinuousStates.
        let state_names = chassis_state_names(&fmu);
        let state_refs: Vec<u32> = state_names.iter().map(|n| instance.vr(n)).collect();
        let (status, by_name) = instance.get_real(&state_refs);
        ok!(instance, status);
        assert_eq!(by_name, start, "the state vector's order");
        let mut unknown_names: Vec<String> =
            state_names.iter().map(|s| format!("der({s})")).collect();
        unknown_names.extend(output_names.iter().cloned());
        let unknown_refs: Vec<u32> = unknown_names.iter().map(|n| instance.vr(n)).collect();
        let contact_refs = wheel_contact_refs(&instance);
        let mut found = Columns::default();
        for sample in 0..CHASSIS_SAMPLES {
            // Off the start: the pose a little moved, the velocities of a driving chassis.
            let mut x = start.clone();
            x[2] += random.between(-0.001, 0.001);
            for angle in &mut x[7..9] {
                *angle += random.between(-0.005, 0.005);
            }
            for velocity in &mut x[9..17] {
                *velocity += random.between(-0.03, 0.03);
            }
            if let Some((low, high)) = setup.distances {
                x[25] = random.between(low, high);
            }
            if force_driven(setup) {
                move_force_legs(&mut instance, &mut x, &mut random);
            }
            x[0] += grid_setup_offset(setup, &mut random);
            ok!(instance, instance.set_continuous_states(&x));
            let mut inputs: Vec<f64> = input_names
                .iter()
                .map(|name| chassis_input(&mut random, name))
                .collect();
            if force_driven(setup) {
                force_legs_near_holding(&mut instance, &input_names, &mut inputs, &mut random);
            }
            let input_refs: Vec<u32> = input_names.iter().map(|n| instance.vr(n)).collect();
            ok!(instance, instance.set_real(&input_refs, &inputs));
            let mut knowns: Vec<(Option<usize>, u32, f64)> = state_names
                .iter()
                .enumerate()
                .map(|(index, name)| (Some(index), instance.vr(name), x[index]))
                .collect();
            knowns.extend(
                input_refs
                    .iter()
                    .zip(&inputs)
                    .map(|(vr, v)| (None, *vr, *v)),
            );
            let context = format!("ME, {}, sample {sample}", setup.name);
            compare_chassis_columns(
                &mut instance,
                &unknown_refs,
                &unknown_names,
                &output_refs,
                &contact_refs,
                &knowns,
                &x,
                true,
                !on_curved_ground(setup),
                &context,
                &mut found,
            );
        }
        found.check_and_report("ME", setup);
    }
}

#[test]
fn chassis_co_simulation_outputs_match_central_differences_in_the_inputs() {
    let fmu = Fmu::open(CHASSIS);
    let (input_names, output_refs, output_names) = chassis_variables(&fmu);
    let mut random = Random(0xA076_1D64_78BD_642F);
    for setup in &CHASSIS_SETUPS {
        let mut instance = fmu.instantiate("chassis derivatives");
        configure(&mut instance, setup);
        instance.initialize(None);
        let input_refs: Vec<u32> = input_names.iter().map(|n| instance.vr(n)).collect();
        let contact_refs = wheel_contact_refs(&instance);
        let mut found = Columns::default();
        let mut time = 0.0;
        for sample in 0..CHASSIS_SAMPLES {
            // Each sample at another communication point: 10 steps of 7.5 ms with its inputs.
            let mut inputs: Vec<f64> = input_names
                .iter()
                .map(|name| chassis_input(&mut random, name))
                .collect();
            if force_driven(setup) {
                force_legs_near_holding(&mut instance, &input_names, &mut inputs, &mut random);
            }
            ok!(instance, instance.set_real(&input_refs, &inputs));
            for _ in 0..10 {
                ok!(instance, instance.do_step(time, 0.0075));
                time += 0.0075;
            }
            let knowns: Vec<(Option<usize>, u32, f64)> = input_refs
                .iter()
                .zip(&inputs)
                .map(|(vr, v)| (None, *vr, *v))
                .collect();
            let context = format!("CS, {}, sample {sample}", setup.name);
            compare_chassis_columns(
                &mut instance,
                &output_refs,
                &output_names,
                &output_refs,
                &contact_refs,
                &knowns,
                &[],
                false,
                !on_curved_ground(setup),
                &context,
                &mut found,
            );
        }
        found.check_and_report("CS", setup);
    }
}

#[test]
fn the_chassis_refuses_what_it_does_not_differentiate_with_the_reason() {
    let fmu = Fmu::open(CHASSIS);
    // Initialization Mode: answered (the start's derivative in the inputs), except with respect
    // to a parameter.
    let mut instance = fmu.instantiate("initialization");
    ok!(instance, instance.setup_experiment(None, 0.0, None));
    ok!(instance, instance.enter_initialization_mode());
    let (u, k) = (instance.vr("joint.pitch"), instance.vr("drive.speed"));
    let (status, _) = instance.get_directional_derivative(&[u], &[k], &[1.0]);
    ok!(instance, status);
    let parameter = instance.vr("joint.designHeight");
    let (status, _) = instance.get_directional_derivative(&[u], &[parameter], &[1.0]);
    instance.assert_error(
        status,
        &["Initialization Mode", "not a known", "parameters"],
    );
}

// ----- ForestryChassis in Initialization Mode ----------------------------------------------

/// The names of the chassis' initial unknowns the test asks for: Model Exchange the state
/// derivatives, the continuous states and every Real output; Co-Simulation the outputs.
fn chassis_initial_unknowns(fmu: &Fmu, model_exchange: bool) -> Vec<String> {
    let (_, _, output_names) = chassis_variables(fmu);
    let mut names = Vec::new();
    if model_exchange {
        let states = chassis_state_names(fmu);
        names.extend(states.iter().map(|s| format!("der({s})")));
        names.extend(states);
    }
    names.extend(output_names);
    names
}

/// The `<InitialUnknowns>` declared dependencies of the variable `name`: the names of the
/// initial knowns it depends on, `None` where the attribute is absent (every known).
fn declared_initial_dependencies(fmu: &Fmu, name: &str) -> Option<Vec<String>> {
    let index = fmu
        .description
        .variables
        .iter()
        .position(|v| v.name == name)?
        + 1;
    let unknown = fmu
        .description
        .root
        .child("ModelStructure")?
        .child("InitialUnknowns")?
        .children_named("Unknown")
        .find(|u| u.attribute("index") == Some(index.to_string().as_str()));
    let Some(unknown) = unknown else {
        panic!("{name} is not declared an initial unknown");
    };
    let dependencies = unknown.attribute("dependencies")?;
    Some(
        dependencies
            .split_whitespace()
            .filter_map(|i| i.parse::<usize>().ok())
            .filter_map(|i| fmu.description.variables.get(i - 1))
            .map(|v| v.name.clone())
            .collect(),
    )
}

/// The initial unknowns (and the wheels' contact flags) of a fresh instance of `setup` with
/// the inputs `inputs`, read in Initialization Mode: the whole initialization (the start's
/// Newton solve) runs again for these inputs.
fn initial_values(
    fmu: &std::sync::Arc<Fmu>,
    setup: &Setup,
    model_exchange: bool,
    inputs: &[(u32, f64)],
    unknown_refs: &[u32],
) -> (Vec<f64>, Vec<i32>) {
    let mut instance = if model_exchange {
        fmu.instantiate_model_exchange("initial values")
    } else {
        fmu.instantiate("initial values")
    };
    configure(&mut instance, setup);
    for (vr, value) in inputs {
        ok!(instance, instance.set_real(&[*vr], &[*value]));
    }
    ok!(instance, instance.setup_experiment(None, 0.0, None));
    ok!(instance, instance.enter_initialization_mode());
    let (status, values) = instance.get_real(unknown_refs);
    ok!(instance, status);
    let contact_refs: Vec<u32> = (1..=6)
        .map(|i| instance.vr(&format!("wheel[{i}].contact")))
        .collect();
    let (status, contacts) = instance.get_boolean(&contact_refs);
    ok!(instance, status);
    (values, contacts)
}

/// The initial test's difference step, relative: h = INITIAL_STEP·max(1, |u|). Wide enough that
/// the start's Newton convergence (residual below 10⁻⁸ N: a creep start's differences at
/// h = 10⁻⁴ carry ~10⁻⁶ of it, the bound itself) stays far below the bound, narrow enough that
/// the stencil's h⁴ error does.
const INITIAL_STEP: f64 = 1e-3;
/// At most this share of the entries may straddle a switch (the differences with h and h/2
/// disagree: a scanner point crossing an obstacle vertex as the steering angle turns the front
/// frame, a contact's onset).
const INITIAL_STRADDLING_SHARE: f64 = 0.01;

/// fmi2GetDirectionalDerivative in Initialization Mode against central differences that re-run
/// the whole initialization at u ± k·h (a fresh instance per point: instantiate, set the
/// inputs, enter Initialization Mode, read), for every Real input and every initial unknown
/// (Model Exchange: states, state derivatives and outputs; Co-Simulation: outputs), in the six
/// configurations of the run-time tests: flat ground (the flat-ground Newton), external legs and
/// the torque drive (the leg velocities and drive torques in the balance, the spins and the
/// holding torques following the inputs), the obstacle under the leg wheels, graded and
/// cross-sloped ground (the steady creep's Newton), rough class C ground and terrain-following
/// legs. Fourth-order stencil with h = [`INITIAL_STEP`]·max(1, |u|); where a column's entries
/// miss the bound, the stencil with h/2 is taken too, and an entry whose two differences
/// disagree by more than a quarter of the bound straddles a switch and is not compared (at most
/// [`INITIAL_STRADDLING_SHARE`] of them). Bound per column: max |exact − FD| ≤
/// 10⁻⁶·max(1, ‖FD‖∞) (issue 15).
fn check_chassis_initial_unknowns(model_exchange: bool, seed: u64) {
    let fmu = Fmu::open(CHASSIS);
    let (input_names, _, _) = chassis_variables(&fmu);
    let mut random = Random(seed);
    for setup in &CHASSIS_SETUPS {
        {
            let interface = if model_exchange { "ME" } else { "CS" };
            let mut instance = if model_exchange {
                fmu.instantiate_model_exchange("initial derivatives")
            } else {
                fmu.instantiate("initial derivatives")
            };
            configure(&mut instance, setup);
            let names = chassis_initial_unknowns(&fmu, model_exchange);
            let declared: std::collections::HashMap<&String, Option<Vec<String>>> = names
                .iter()
                .map(|name| (name, declared_initial_dependencies(&fmu, name)))
                .collect();
            let unknown_refs: Vec<u32> = names.iter().map(|n| instance.vr(n)).collect();
            let inputs: Vec<(u32, f64)> = input_names
                .iter()
                .map(|name| (instance.vr(name), chassis_input(&mut random, name)))
                .collect();
            for (vr, value) in &inputs {
                ok!(instance, instance.set_real(&[*vr], &[*value]));
            }
            ok!(instance, instance.setup_experiment(None, 0.0, None));
            ok!(instance, instance.enter_initialization_mode());
            let (_, base_contacts) =
                initial_values(&fmu, setup, model_exchange, &inputs, &unknown_refs);
            let (mut worst, mut moving, mut compared, mut straddling) = (0.0f64, 0, 0, 0);
            let mut checked_against_declaration = 0;
            for (column, (vr, value)) in inputs.iter().enumerate() {
                let input = &input_names[column];
                let (status, exact) =
                    instance.get_directional_derivative(&unknown_refs, &[*vr], &[1.0]);
                ok!(instance, status);
                let h = INITIAL_STEP * value.abs().max(1.0);
                let difference = |step: f64| -> Vec<f64> {
                    let stencil = [2.0, 1.0, -1.0, -2.0].map(|k| {
                        let mut moved = inputs.clone();
                        moved[column].1 = value + k * step;
                        let (values, contacts) =
                            initial_values(&fmu, setup, model_exchange, &moved, &unknown_refs);
                        assert_eq!(
                            contacts, base_contacts,
                            "{interface}, {}: {input} moved by {step:e} changes a contact",
                            setup.name
                        );
                        values
                    });
                    (0..names.len())
                        .map(|row| {
                            let [a, b, c, d] = [0, 1, 2, 3].map(|k| stencil[k][row]);
                            (-a + 8.0 * b - 8.0 * c + d) / (12.0 * step)
                        })
                        .collect()
                };
                let coarse = difference(h);
                let norm = coarse.iter().map(|d| d.abs()).fold(0.0, f64::max);
                let bound = 1e-6 * norm.max(1.0);
                let misses = exact
                    .iter()
                    .zip(&coarse)
                    .any(|(e, d)| (e - d).abs() > bound);
                let fine = if misses {
                    difference(h / 2.0)
                } else {
                    coarse.clone()
                };
                for (((e, d), finer), name) in exact.iter().zip(&coarse).zip(&fine).zip(&names) {
                    // What is differentiated agrees with the declaration: a nonzero entry is
                    // a declared initial dependency.
                    if *e != 0.0 {
                        if let Some(declared) = &declared[name] {
                            assert!(
                                declared.contains(input),
                                "{interface}, {}: ∂{name}/∂{input} = {e:e}, but {input} is not \
                                 among {name}'s declared <InitialUnknowns> dependencies",
                                setup.name
                            );
                            checked_against_declaration += 1;
                        }
                    }
                    if (d - finer).abs() > 0.25 * bound {
                        straddling += 1;
                        continue;
                    }
                    assert!(
                        (e - d).abs() <= bound,
                        "{interface}, {}: ∂{name}/∂{input} exact {e:e}, central difference \
                         {d:e} (bound {bound:e})",
                        setup.name
                    );
                    worst = worst.max((e - d).abs() / bound);
                    compared += 1;
                }
                moving += usize::from(norm > 1e-6);
            }
            let total = compared + straddling;
            println!(
                "ForestryChassis {interface} Initialization Mode, {}: {} inputs ({moving} move \
                 the start) × {} unknowns, {straddling} of {total} entries straddling, worst \
                 {worst:.3} of the bound; {checked_against_declaration} nonzero entries, each a \
                 declared initial dependency",
                setup.name,
                inputs.len(),
                names.len()
            );
            assert!(moving >= 3, "{}: the inputs move the start", setup.name);
            assert!(
                straddling as f64 <= INITIAL_STRADDLING_SHARE * total as f64,
                "{interface}, {}: {straddling} of {total} entries straddle a switch",
                setup.name
            );
        }
    }
}

#[test]
fn chassis_initial_unknowns_have_the_derivatives_of_the_start_in_the_inputs_in_model_exchange() {
    check_chassis_initial_unknowns(true, 0x2545_F491_4F6C_DD1D);
}

#[test]
fn chassis_initial_outputs_have_the_derivatives_of_the_start_in_the_inputs_in_co_simulation() {
    check_chassis_initial_unknowns(false, 0x9E37_79B9_7F4A_7C15);
}

/// In Initialization Mode the derivative is that of the start at the inputs as they are at the
/// call (FMI 2.0 section 2.1.9: the provisionally initialized model): an input set after a
/// first call, which computed the start, moves the start, and the next call answers at the new
/// one, bit for bit what an instance with that input set before fmi2EnterInitializationMode
/// answers (graded ground: the steady creep's Newton; both interfaces).
#[test]
fn chassis_initial_derivatives_follow_an_input_set_in_initialization_mode() {
    let fmu = Fmu::open(CHASSIS);
    let setup = &CHASSIS_SETUPS[3];
    for model_exchange in [true, false] {
        let names = chassis_initial_unknowns(&fmu, model_exchange);
        let derivatives = |speed_before: f64, speed_after: Option<f64>| {
            let mut instance = if model_exchange {
                fmu.instantiate_model_exchange("input set in initialization")
            } else {
                fmu.instantiate("input set in initialization")
            };
            configure(&mut instance, setup);
            ok!(instance, instance.set("drive.speed", speed_before));
            ok!(instance, instance.setup_experiment(None, 0.0, None));
            ok!(instance, instance.enter_initialization_mode());
            let unknowns: Vec<u32> = names.iter().map(|n| instance.vr(n)).collect();
            let knowns = [instance.vr("drive.speed"), instance.vr("steering.angle")];
            let (status, first) =
                instance.get_directional_derivative(&unknowns, &knowns, &[1.0, 0.5]);
            ok!(instance, status);
            let Some(speed) = speed_after else {
                return (first.clone(), first);
            };
            ok!(instance, instance.set("drive.speed", speed));
            let (status, second) =
                instance.get_directional_derivative(&unknowns, &knowns, &[1.0, 0.5]);
            ok!(instance, status);
            (first, second)
        };
        let (at_first, after_setting) = derivatives(0.3, Some(0.5));
        let (_, fresh) = derivatives(0.5, None);
        assert!(
            at_first.iter().zip(&after_setting).any(|(a, b)| a != b),
            "the derivative does not depend on the drive speed (the test could not fail)"
        );
        for ((name, after), fresh) in names.iter().zip(&after_setting).zip(&fresh) {
            assert_eq!(
                after.to_bits(),
                fresh.to_bits(),
                "{name}: {after:e} after drive.speed was set in Initialization Mode, {fresh:e} \
                 with it set before (model exchange: {model_exchange})"
            );
        }
    }
}

/// LuffingWheelLeg's continuous states are initial unknowns in Model Exchange (initial
/// "calculated", section 2.2.8) whose declared initial dependencies are parameters only (the
/// start lengths, at rest): their derivatives in the inputs are answered, and are 0.
#[test]
fn the_leg_states_are_initial_unknowns_independent_of_the_inputs() {
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    let mut instance = fmu.instantiate_model_exchange("initial states");
    ok!(instance, instance.setup_experiment(None, 0.0, None));
    ok!(instance, instance.enter_initialization_mode());
    let states = [
        "liftCylinder.length",
        "dropCylinder.length",
        "liftCylinder.rate",
        "dropCylinder.rate",
    ]
    .map(|name| instance.vr(name));
    let load = instance.vr("wheel.force.y");
    let (status, exact) = instance.get_directional_derivative(&states, &[load], &[1.0]);
    ok!(instance, status);
    assert_eq!(exact, vec![0.0; 4]);
    // After initialization a state (that is no output) is a known, not an unknown.
    ok!(instance, instance.exit_initialization_mode());
    let (status, _) = instance.get_directional_derivative(&states[2..3], &[load], &[1.0]);
    instance.assert_error(status, &["fmi2GetDirectionalDerivative", "not an unknown"]);
}
