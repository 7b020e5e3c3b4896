//! Model Exchange through the C ABI (issue 15): the calling sequence of FMI 2.0.4 section 3.2.3
//! driven by hand on LuffingWheelLeg (instantiate → set-up → initialization → event iteration →
//! continuous-time mode → derivatives → completed integrator step → a state event at a stroke
//! stop → terminate), with a small explicit integrator playing the importer; argument checks
//! and illegal calls; ForestryChassis driven the same way through a tyre touchdown on the
//! obstacle with an FMU-state round trip; and the Co-Simulation-only FMU refusing
//! `fmi2ModelExchange`.

use fmu_tests::fmi2::{self, MODEL_EXCHANGE_FUNCTIONS};
use fmu_tests::{Fmu, Instance, Status, LUFFING_WHEEL_LEG};

const NX: usize = 4;
const NZ: usize = 4;

fn ok(instance: &Instance, status: Status) {
    assert_eq!(status, Status::Ok, "{}", instance.log().dump());
}

/// Instantiate as Model Exchange, set the start values with `configure`, initialize and run the
/// event iteration; the instance is then in Continuous-Time Mode.
fn started(configure: impl FnOnce(&mut Instance)) -> Instance {
    started_as(LUFFING_WHEEL_LEG, configure)
}

/// [`started`] for the FMU `id`.
fn started_as(id: &str, configure: impl FnOnce(&mut Instance)) -> Instance {
    let fmu = Fmu::open(id);
    let mut instance = fmu.instantiate_model_exchange("me sequence");
    configure(&mut instance);
    let status = instance.setup_experiment(Some(1e-6), 0.0, None);
    ok(&instance, status);
    let status = instance.enter_initialization_mode();
    ok(&instance, status);
    let status = instance.exit_initialization_mode();
    ok(&instance, status);
    // Event iteration: one round (the models' updates are idempotent); no time event.
    let (status, info) = instance.new_discrete_states();
    ok(&instance, status);
    assert_eq!(info.new_discrete_states_needed, fmi2::FALSE);
    assert_eq!(info.terminate_simulation, fmi2::FALSE);
    assert_eq!(info.next_event_time_defined, fmi2::FALSE);
    let status = instance.enter_continuous_time_mode();
    ok(&instance, status);
    instance
}

/// The importer's side: explicit Euler steps of `h` until `end` or the first state event
/// (an indicator changing between > 0 and ≤ 0); returns the time reached and whether an event
/// was found.
fn integrate(instance: &mut Instance, time: &mut f64, end: f64, h: f64) -> bool {
    let (status, mut z) = instance.get_event_indicators(NZ);
    ok(instance, status);
    while *time < end - 1e-12 {
        let (status, x) = instance.get_continuous_states(NX);
        ok(instance, status);
        let (status, dx) = instance.get_derivatives(NX);
        ok(instance, status);
        *time += h;
        let x: Vec<f64> = x.iter().zip(&dx).map(|(x, d)| x + h * d).collect();
        let status = instance.set_time(*time);
        ok(instance, status);
        let status = instance.set_continuous_states(&x);
        ok(instance, status);
        let (status, next) = instance.get_event_indicators(NZ);
        ok(instance, status);
        let (status, enter, terminate) = instance.completed_integrator_step();
        ok(instance, status);
        assert!(!enter && !terminate, "no step events");
        let crossed = z.iter().zip(&next).any(|(a, b)| (*a > 0.0) != (*b > 0.0));
        z = next;
        if crossed {
            return true;
        }
    }
    false
}

#[test]
fn the_calling_sequence_runs_to_a_stroke_stop_and_terminates() {
    // Velocity mode: the drop cylinder extends at 0.2 m/s from 0.38 m to its 0.48 m stop.
    let mut instance = started(|instance| {
        let status = instance.set("dropCylinder.velocity", 0.2);
        ok(instance, status);
    });
    let (status, nominals) = instance.get_nominals(NX);
    ok(&instance, status);
    assert!(nominals.iter().all(|n| *n > 0.0), "{nominals:?}");
    let (status, x) = instance.get_continuous_states(NX);
    ok(&instance, status);
    assert_eq!(x, vec![0.25, 0.38, 0.0, 0.0]);
    let (status, dx) = instance.get_derivatives(NX);
    ok(&instance, status);
    assert_eq!(
        dx,
        vec![0.0, 0.2, 0.0, 0.0],
        "L1 rests on its maximum with no command"
    );
    let mut time = 0.0;
    let found = integrate(&mut instance, &mut time, 1.0, 1e-3);
    assert!(found, "the stop is reached");
    assert!((time - 0.5).abs() < 2e-3, "at t = {time}");
    // The importer enters Event Mode; the update puts the cylinder back on its stop.
    let status = instance.enter_event_mode();
    ok(&instance, status);
    instance.log().clear();
    let (status, info) = instance.new_discrete_states();
    ok(&instance, status);
    assert_eq!(info.values_of_continuous_states_changed, fmi2::TRUE);
    assert_eq!(info.new_discrete_states_needed, fmi2::FALSE);
    let notices = instance.log().dump();
    assert!(
        notices.contains("dropCylinder reached its maximum"),
        "{notices}"
    );
    let (status, x) = instance.get_continuous_states(NX);
    ok(&instance, status);
    assert_eq!(x[1], 0.48);
    let (status, info) = instance.new_discrete_states();
    ok(&instance, status);
    assert_eq!(
        info.values_of_continuous_states_changed,
        fmi2::FALSE,
        "iteration ends"
    );
    let status = instance.enter_continuous_time_mode();
    ok(&instance, status);
    let (status, dx) = instance.get_derivatives(NX);
    ok(&instance, status);
    assert_eq!(dx, vec![0.0; NX], "held on the stop");
    // Held: integrating further sees no event and does not move.
    let end = time + 0.2;
    assert!(!integrate(&mut instance, &mut time, end, 1e-3));
    assert_eq!(instance.real("dropCylinder.length"), 0.48);
    // A continuous input may be set in Continuous-Time Mode; reversing moves it off at once.
    let status = instance.set("dropCylinder.velocity", -0.1);
    ok(&instance, status);
    let (status, dx) = instance.get_derivatives(NX);
    ok(&instance, status);
    assert_eq!(dx[1], -0.1);
    let status = instance.terminate();
    ok(&instance, status);
}

#[test]
fn force_mode_under_the_importers_integration_reaches_a_stop_with_an_impact() {
    let mut instance = started(|instance| {
        for (name, value) in [
            ("liftCylinder.length0", 0.2),
            ("dropCylinder.length0", 0.4),
            ("wheel.force.y", -1815.0),
            ("dropCylinder.appliedForce", 2500.0),
            ("liftCylinder.appliedForce", 3000.0),
        ] {
            let status = instance.set(name, value);
            ok(instance, status);
        }
        let vr = instance.vr("actuation");
        let status = instance.set_integer(&[vr], &[1]);
        ok(instance, status);
    });
    let mut time = 0.0;
    assert!(
        integrate(&mut instance, &mut time, 1.0, 1e-5),
        "a stop is reached"
    );
    let status = instance.enter_event_mode();
    ok(&instance, status);
    let (status, info) = instance.new_discrete_states();
    ok(&instance, status);
    assert_eq!(info.values_of_continuous_states_changed, fmi2::TRUE);
    let (status, x) = instance.get_continuous_states(NX);
    ok(&instance, status);
    let on_stop = [(0, 0.15), (0, 0.25), (1, 0.32), (1, 0.48)]
        .iter()
        .any(|(i, length)| x[*i] == *length && x[i + 2] == 0.0);
    assert!(on_stop, "a cylinder sits on a stroke end at rest: {x:?}");
    let status = instance.enter_continuous_time_mode();
    ok(&instance, status);
    let end = time + 0.01;
    integrate(&mut instance, &mut time, end, 1e-5);
    let status = instance.terminate();
    ok(&instance, status);
}

#[test]
fn wrong_arguments_are_refused_with_a_message() {
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    type Case = (
        &'static str,
        fn(&mut Instance) -> Status,
        &'static [&'static str],
    );
    let cases: [Case; 6] = [
        (
            "nx too small",
            |i| i.get_derivatives(3).0,
            &["fmi2GetDerivatives", "nx", "3", "4"],
        ),
        (
            "nz too large",
            |i| i.get_event_indicators(5).0,
            &["fmi2GetEventIndicators", "ni", "5"],
        ),
        (
            "x of the wrong length",
            |i| i.set_continuous_states(&[0.2; 5]),
            &["nx", "5"],
        ),
        (
            "x not finite",
            |i| i.set_continuous_states(&[0.25, f64::NAN, 0.0, 0.0]),
            &["dropCylinder.length", "not finite"],
        ),
        (
            "time not finite",
            |i| i.set_time(f64::INFINITY),
            &["fmi2SetTime", "not finite"],
        ),
        (
            "nominals of the wrong length",
            |i| i.get_nominals(2).0,
            &["nx", "2"],
        ),
    ];
    for (case, call, needles) in cases {
        let mut instance = started(|_| {});
        let status = call(&mut instance);
        let message = instance.assert_error(status, needles);
        assert!(!message.is_empty(), "{case}");
        // Any fmi2Error puts the instance in Error: only the listed calls remain.
        let status = instance.enter_continuous_time_mode();
        instance.assert_error(status, &["illegal call", "Error"]);
    }
    // NULL arrays with n > 0 are refused, not dereferenced.
    let instance = started(|_| {});
    let me = fmu.model_exchange();
    // SAFETY: NULL arrays on purpose; the FMU must refuse them.
    let statuses = unsafe {
        [
            (me.get_derivatives)(instance.component(), std::ptr::null_mut(), NX),
            (me.set_continuous_states)(instance.component(), std::ptr::null(), NX),
            (me.new_discrete_states)(instance.component(), std::ptr::null_mut()),
        ]
    };
    assert_eq!(
        statuses[0],
        Status::Error as i32,
        "{}",
        instance.log().dump()
    );
    assert!(instance.log().dump().contains("NULL"));
    // The first refusal put the instance in Error, where the other two are illegal: refused.
    assert!(
        statuses.iter().all(|s| *s == Status::Error as i32),
        "{statuses:?}"
    );
    for call in 1..3 {
        let mut instance = started(|_| {});
        if call == 2 {
            let status = instance.enter_event_mode();
            ok(&instance, status);
        }
        // SAFETY: NULL arrays on purpose; the FMU must refuse them.
        let status = unsafe {
            match call {
                1 => (me.set_continuous_states)(instance.component(), std::ptr::null(), NX),
                _ => (me.new_discrete_states)(instance.component(), std::ptr::null_mut()),
            }
        };
        assert_eq!(status, Status::Error as i32);
        assert!(
            instance.log().dump().contains("NULL"),
            "{}",
            instance.log().dump()
        );
    }
}

#[test]
fn a_null_instance_is_refused_by_every_model_exchange_function() {
    for id in [LUFFING_WHEEL_LEG, "ForestryChassis", "LevelingController"] {
        // The library stays loaded while `fmu` lives (the pointers below point into it).
        let fmu = Fmu::open(id);
        let me = fmu.model_exchange();
        let null = std::ptr::null_mut();
        let (mut values, mut info) = ([0.0; NX], fmi2::EventInfo::default());
        let (mut enter, mut terminate) = (0, 0);
        // SAFETY: a NULL instance with otherwise valid arguments: refused before any use.
        let statuses = unsafe {
            [
                (me.enter_event_mode)(null),
                (me.new_discrete_states)(null, &mut info),
                (me.enter_continuous_time_mode)(null),
                (me.completed_integrator_step)(null, 1, &mut enter, &mut terminate),
                (me.set_time)(null, 0.0),
                (me.set_continuous_states)(null, values.as_ptr(), NX),
                (me.get_derivatives)(null, values.as_mut_ptr(), NX),
                (me.get_event_indicators)(null, values.as_mut_ptr(), NZ),
                (me.get_continuous_states)(null, values.as_mut_ptr(), NX),
                (me.get_nominals_of_continuous_states)(null, values.as_mut_ptr(), NX),
            ]
        };
        assert!(
            statuses.iter().all(|s| *s == Status::Error as i32),
            "{id}: {statuses:?}"
        );
    }
}

#[test]
fn illegal_calls_of_the_sequence_are_refused() {
    // fmi2SetContinuousStates in Event Mode, fmi2NewDiscreteStates in Continuous-Time Mode,
    // fmi2DoStep on a Model Exchange instance, fmi2EnterEventMode before initialization.
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    let mut instance = fmu.instantiate_model_exchange("illegal");
    let status = instance.enter_event_mode();
    instance.assert_error(
        status,
        &["fmi2EnterEventMode", "illegal call", "Instantiated"],
    );

    let mut instance = started(|_| {});
    let status = instance.enter_event_mode();
    ok(&instance, status);
    let status = instance.set_continuous_states(&[0.25, 0.38, 0.0, 0.0]);
    instance.assert_error(
        status,
        &["fmi2SetContinuousStates", "illegal call", "EventMode"],
    );

    let mut instance = started(|_| {});
    let (status, _) = instance.new_discrete_states();
    instance.assert_error(
        status,
        &[
            "fmi2NewDiscreteStates",
            "illegal call",
            "ContinuousTimeMode",
        ],
    );

    let mut instance = started(|_| {});
    let status = instance.do_step(0.0, 0.01);
    instance.assert_error(
        status,
        &["fmi2DoStep", "Co-Simulation function", "Model Exchange"],
    );

    // An Integer parameter cannot be set in Continuous-Time Mode (footnote 5).
    let mut instance = started(|_| {});
    let vr = instance.vr("actuation");
    let status = instance.set_integer(&[vr], &[1]);
    instance.assert_error(status, &["fmi2SetInteger", "ContinuousTimeMode"]);

    // A Co-Simulation state does not go into a Model Exchange instance.
    let mut cs = fmu.instantiate("cs");
    let (status, state) = cs.get_fmu_state();
    ok(&cs, status);
    let bytes = cs.serialize(state);
    let mut me = fmu.instantiate_model_exchange("me");
    let (status, foreign) = me.deserialize(&bytes);
    ok(&me, status);
    let status = me.set_fmu_state(foreign);
    me.assert_error(status, &["Co-Simulation instance", "Model Exchange"]);
}

#[test]
fn co_simulation_only_fmus_refuse_model_exchange_instances() {
    {
        let id = "LevelingController";
        let fmu = Fmu::open(id);
        assert!(
            fmu.description.root.child("ModelExchange").is_none(),
            "{id}"
        );
        let mut args = fmu.default_args("me");
        args.fmu_type = fmi2::MODEL_EXCHANGE;
        let attempt = fmu.try_instantiate(&args);
        assert!(attempt.instance.is_none(), "{id}");
        let log = attempt.log.dump();
        assert!(
            log.contains("fmi2ModelExchange") && log.contains("Co-Simulation only"),
            "{id}: {log}"
        );
        args.fmu_type = 7;
        let attempt = fmu.try_instantiate(&args);
        assert!(
            attempt.instance.is_none() && attempt.log.dump().contains("7"),
            "{id}"
        );
    }
    // The leg offers both: its XML has both elements, 4 states and 4 event indicators.
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    let me = fmu.description.root.child("ModelExchange");
    assert_eq!(
        me.and_then(|m| m.attribute("modelIdentifier")),
        Some(LUFFING_WHEEL_LEG)
    );
    assert_eq!(
        fmu.description.root.attribute("numberOfEventIndicators"),
        Some("4")
    );
    assert_eq!(MODEL_EXCHANGE_FUNCTIONS.len(), 10);
}

/// `fmi2SetupExperiment`'s tolerance in Model Exchange is the importer's integrator's: the
/// notice says so, not the Co-Simulation one that names the leg's own RK4 sub-steps.
#[test]
fn the_tolerance_notice_names_the_importers_integrator() {
    let instance = started(|_| {});
    let texts: Vec<String> = instance.messages().into_iter().map(|m| m.text).collect();
    assert!(
        texts
            .iter()
            .any(|t| t.contains("tolerance = 1e-6") && t.contains("importer's integrator")),
        "{texts:?}"
    );
    assert!(
        !texts.iter().any(|t| t.contains("solver.maxStep")),
        "{texts:?}"
    );
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    let mut co_simulation = fmu.instantiate("cs tolerance");
    assert_eq!(
        co_simulation.setup_experiment(Some(1e-6), 0.0, None),
        Status::Ok
    );
    assert!(co_simulation
        .messages()
        .iter()
        .any(|m| m.text.contains("solver.maxStep")));
    co_simulation.free();
}

/// The chassis' state and event-indicator counts (the packed configuration and the yaw joint;
/// 30 tyre segments, 18 of the wheels' reach of the obstacle, 16 stroke ends, 2 joint stops,
/// 12 schedule boundaries, the quaternion's drift and the steering limit).
const CHASSIS_NX: usize = 49;
const CHASSIS_NZ: usize = 80;
const TYRE_SEGMENTS: usize = 30;

/// One classical RK4 step of `h` over the chassis' ODE, as an importer takes it.
fn chassis_rk4(instance: &mut Instance, time: f64, h: f64) {
    let (status, x0) = instance.get_continuous_states(CHASSIS_NX);
    ok(instance, status);
    let slope = |instance: &mut Instance, t: f64, x: &[f64]| {
        let status = instance.set_time(t);
        ok(instance, status);
        let status = instance.set_continuous_states(x);
        ok(instance, status);
        let (status, dx) = instance.get_derivatives(CHASSIS_NX);
        ok(instance, status);
        dx
    };
    let stage = |k: &[f64], factor: f64| -> Vec<f64> {
        x0.iter().zip(k).map(|(x, k)| x + factor * h * k).collect()
    };
    let k1 = slope(instance, time, &x0);
    let k2 = slope(instance, time + 0.5 * h, &stage(&k1, 0.5));
    let k3 = slope(instance, time + 0.5 * h, &stage(&k2, 0.5));
    let k4 = slope(instance, time + h, &stage(&k3, 1.0));
    let x1: Vec<f64> = (0..CHASSIS_NX)
        .map(|i| x0[i] + h / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]))
        .collect();
    let status = instance.set_time(time + h);
    ok(instance, status);
    let status = instance.set_continuous_states(&x1);
    ok(instance, status);
}

/// Event Mode at the present time: the event iteration, counted, then Continuous-Time Mode.
fn chassis_event(instance: &mut Instance) -> u32 {
    let status = instance.enter_event_mode();
    ok(instance, status);
    let mut rounds = 0;
    loop {
        rounds += 1;
        let (status, info) = instance.new_discrete_states();
        ok(instance, status);
        assert_eq!(info.terminate_simulation, fmi2::FALSE);
        if info.new_discrete_states_needed == fmi2::FALSE {
            break;
        }
        assert!(rounds < 10, "the event iteration ends");
    }
    let status = instance.enter_continuous_time_mode();
    ok(instance, status);
    rounds
}

fn penetrating(z: &[f64]) -> usize {
    z[..TYRE_SEGMENTS].iter().filter(|gap| **gap <= 0.0).count()
}

#[test]
fn the_chassis_runs_as_model_exchange_through_a_touchdown() {
    // P3 (the defaults) with the obstacle met at 0.5 s instead of 3.8 s. On the distance clock
    // the schedule switches are state events: no time event (checked by `started_as`).
    let mut instance = started_as("ForestryChassis", |instance| {
        let status = instance.set("obstacle.x", 0.42 * 0.5 + 0.0478);
        ok(instance, status);
    });
    let (status, nominals) = instance.get_nominals(CHASSIS_NX);
    ok(&instance, status);
    assert!(nominals.iter().all(|n| *n > 0.0), "{nominals:?}");
    let (status, mut z) = instance.get_event_indicators(CHASSIS_NZ);
    ok(&instance, status);
    assert_eq!(penetrating(&z), 6, "six tyres on the ground: {z:?}");
    // The importer's loop: RK4 steps, indicators after each, an event at every sign change.
    let h = 1e-3;
    let mut time = 0.0;
    let mut saved = None;
    let mut touchdown = None;
    let mut events = 0;
    while time < 1.5 {
        chassis_rk4(&mut instance, time, h);
        time += h;
        let (status, enter, terminate) = instance.completed_integrator_step();
        ok(&instance, status);
        assert!(!enter && !terminate);
        let (status, next) = instance.get_event_indicators(CHASSIS_NZ);
        ok(&instance, status);
        let crossed = z.iter().zip(&next).any(|(a, b)| (*a > 0.0) != (*b > 0.0));
        if crossed {
            events += 1;
            assert_eq!(chassis_event(&mut instance), 1, "one round at t = {time}");
            if penetrating(&next) > 6 && touchdown.is_none() {
                touchdown = Some(time);
            }
            let (status, after) = instance.get_event_indicators(CHASSIS_NZ);
            ok(&instance, status);
            z = after;
        } else {
            z = next;
        }
        if saved.is_none() && (time - 0.25).abs() < 0.5 * h {
            let (status, state) = instance.get_fmu_state();
            ok(&instance, status);
            saved = Some((state, time));
        }
    }
    let touchdown = touchdown.unwrap_or_else(|| panic!("no touchdown; {events} events"));
    assert!(
        (0.3..1.0).contains(&touchdown),
        "touchdown at {touchdown} s"
    );
    assert!(events < 50, "{events} events: contact does not chatter");
    let pitch = instance.real("joint.pitch");
    assert!(
        pitch.abs() > 1e-4,
        "the touchdown pitches the joint: {pitch}"
    );
    // FMU state round trip: back to 0.25 s, the same steps give the same states.
    let (status, end) = instance.get_continuous_states(CHASSIS_NX);
    ok(&instance, status);
    let Some((state, saved_time)) = saved else {
        panic!("no FMU state saved");
    };
    let status = instance.set_fmu_state(state);
    ok(&instance, status);
    let mut time = saved_time;
    let (status, mut z) = instance.get_event_indicators(CHASSIS_NZ);
    ok(&instance, status);
    while time < 1.5 {
        chassis_rk4(&mut instance, time, h);
        time += h;
        let (status, next) = instance.get_event_indicators(CHASSIS_NZ);
        ok(&instance, status);
        if z.iter().zip(&next).any(|(a, b)| (*a > 0.0) != (*b > 0.0)) {
            chassis_event(&mut instance);
            let (status, after) = instance.get_event_indicators(CHASSIS_NZ);
            ok(&instance, status);
            z = after;
        } else {
            z = next;
        }
    }
    let (status, again) = instance.get_continuous_states(CHASSIS_NX);
    ok(&instance, status);
    assert_eq!(again, end);
    let status = instance.terminate();
    ok(&instance, status);
}
