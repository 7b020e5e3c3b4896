//! `<ModelStructure>`: Outputs and InitialUnknowns of the example, computed by hand from the
//! standard's definitions (indices are 1-based positions in `common::variables()`).

mod common;

use common::{changed, info, on, variables};
use modeldescription::schema::{IndexList, Unknown};
use modeldescription::{build, Causality, Dependencies, Initial, Variability};

fn unknown(index: u32, dependencies: Option<&[u32]>) -> Unknown {
    Unknown {
        index,
        dependencies: dependencies.map(|d| IndexList(d.to_vec())),
        dependencies_kind: None,
    }
}

#[test]
fn outputs_are_exactly_the_output_variables_in_index_order() {
    let structure = build(&info(), &variables()).expect("valid").model_structure;
    let outputs = structure.outputs.expect("has outputs").unknowns;
    assert_eq!(
        outputs,
        vec![
            unknown(7, Some(&[5])), // position: On(drive_force)
            unknown(8, None),       // velocity: Unknown
            unknown(9, Some(&[])),  // in_contact: On([]) = depends on nothing
            unknown(12, Some(&[])), // step_count
        ]
    );
    assert_eq!(structure.derivatives, None);
}

#[test]
fn output_dependencies_are_sorted_and_deduplicated_indices() {
    let variables = changed("position", |v| {
        v.dependencies = on(&["steering_angle", "drive_force", "steering_angle", "time"])
    });
    let outputs = build(&info(), &variables)
        .expect("valid")
        .model_structure
        .outputs
        .expect("outputs")
        .unknowns;
    assert_eq!(outputs[0], unknown(7, Some(&[1, 5, 6])));
}

#[test]
fn initial_unknowns_are_calculated_outputs_and_calculated_parameters() {
    let structure = build(&info(), &variables()).expect("valid").model_structure;
    let initial_unknowns = structure
        .initial_unknowns
        .expect("has initial unknowns")
        .unknowns;
    // `common::var` declares the same list for both phases; each is written as declared.
    assert_eq!(
        initial_unknowns,
        vec![
            unknown(4, Some(&[2])), // weight: calculatedParameter, On(mass)
            unknown(7, Some(&[5])), // position: On(drive_force)
            unknown(8, None),       // velocity: Unknown -> attribute omitted
            unknown(9, Some(&[])),  // in_contact: On([]) -> depends on no initial known
        ]
    );
}

#[test]
fn initial_dependencies_are_declared_apart_from_the_run_time_ones() {
    // position reads only its state at run time, but its initial value comes from the
    // parameters mass and stiffness (exact) and the input drive_force; time is a known too.
    let variables = changed("position", |v| {
        v.dependencies = on(&[]);
        v.initial_dependencies = on(&["stiffness", "drive_force", "mass", "time", "mass"]);
    });
    let structure = build(&info(), &variables).expect("valid").model_structure;
    let outputs = structure.outputs.expect("outputs").unknowns;
    assert_eq!(outputs[0], unknown(7, Some(&[])));
    let initial_unknowns = structure.initial_unknowns.expect("some").unknowns;
    assert_eq!(initial_unknowns[1], unknown(7, Some(&[1, 2, 3, 5])));
}

#[test]
fn all_except_lists_every_known_of_its_list_but_the_named_ones() {
    let variables = changed("position", |v| {
        v.dependencies = Dependencies::AllExcept(vec!["steering_angle".to_owned()]);
        v.initial_dependencies =
            Dependencies::AllExcept(vec!["label".to_owned(), "time".to_owned()]);
    });
    let structure = build(&info(), &variables).expect("valid").model_structure;
    // Knowns at communication points: time(1), drive_force(5), steering_angle(6).
    assert_eq!(
        structure.outputs.expect("outputs").unknowns[0],
        unknown(7, Some(&[1, 5]))
    );
    // Initial knowns: time(1), mass(2), stiffness(3), drive_force(5), steering_angle(6),
    // gravity(10, constant), drive_mode(11), step_count(12, exact output), label(13),
    // body.pitch(14, exact local).
    assert_eq!(
        structure.initial_unknowns.expect("some").unknowns[1],
        unknown(7, Some(&[2, 3, 5, 6, 10, 11, 12, 14]))
    );
    // An excluded name must be a known of that list.
    let variables = changed("position", |v| {
        v.dependencies = Dependencies::AllExcept(vec!["mass".to_owned()])
    });
    assert!(build(&info(), &variables).is_err());
}

#[test]
fn approx_outputs_are_initial_unknowns_and_exact_outputs_are_knowns() {
    let variables = changed("velocity", |v| {
        v.initial = Some(Initial::Approx);
        common::real_attributes(v).start = Some(0.0);
    });
    let structure = build(&info(), &variables).expect("valid").model_structure;
    let indices: Vec<u32> = structure
        .initial_unknowns
        .expect("some")
        .unknowns
        .iter()
        .map(|u| u.index)
        .collect();
    assert_eq!(indices, vec![4, 7, 8, 9]);

    let mut variables = changed("position", |v| {
        v.initial = Some(Initial::Exact);
        common::real_attributes(v).start = Some(0.0);
    });
    // position (7) is now a known itself: an initial unknown may name it.
    if let Some(weight) = variables.iter_mut().find(|v| v.name == "weight") {
        weight.initial_dependencies = on(&["position"]);
    }
    let structure = build(&info(), &variables).expect("valid").model_structure;
    let unknowns = structure.initial_unknowns.expect("some").unknowns;
    assert_eq!(
        unknowns.iter().map(|u| u.index).collect::<Vec<_>>(),
        vec![4, 8, 9]
    );
    assert_eq!(unknowns[0], unknown(4, Some(&[7])));
}

#[test]
fn no_outputs_and_no_initial_unknowns_omit_the_lists() {
    let variables: Vec<_> = variables()
        .into_iter()
        .filter(|v| {
            !matches!(
                v.causality,
                Causality::Output | Causality::CalculatedParameter
            )
        })
        .collect();
    let structure = build(&info(), &variables).expect("valid").model_structure;
    assert_eq!(structure.outputs, None);
    assert_eq!(structure.initial_unknowns, None);
    let xml =
        modeldescription::to_xml(&build(&info(), &variables).expect("valid")).expect("writes");
    assert!(xml.contains("<ModelStructure/>"), "{xml}");
}

#[test]
fn locals_and_parameters_are_not_in_the_structure() {
    let mut variables = variables();
    variables.push(common::var(
        "spring_force",
        20,
        Causality::Local,
        Variability::Continuous,
        None,
        common::real(None, Some("N"), None),
        Dependencies::Unknown,
    ));
    let structure = build(&info(), &variables).expect("valid").model_structure;
    let listed = |list: Option<modeldescription::schema::UnknownList>| {
        list.map(|l| l.unknowns.iter().any(|u| u.index == 15))
    };
    assert_eq!(listed(structure.outputs), Some(false));
    assert_eq!(listed(structure.initial_unknowns), Some(false));
}

/// The example with a state derivative `der(position)` (Model Exchange) appended as index 15.
fn with_derivative(state: &str, dependencies: &[&str]) -> Vec<modeldescription::VariableDecl> {
    let mut variables = variables();
    let mut derivative = common::var(
        "der(position)",
        99,
        Causality::Local,
        Variability::Continuous,
        Some(Initial::Calculated),
        common::real(None, Some("m/s"), None),
        on(dependencies),
    );
    derivative.derivative_of = Some(state.to_owned());
    derivative.initial_dependencies = Dependencies::Unknown;
    variables.push(derivative);
    variables
}

#[test]
fn derivatives_list_the_state_derivatives_and_states_become_knowns() {
    let mut variables = with_derivative("position", &["position", "drive_force"]);
    // With `position` a state, an output may depend on it.
    if let Some(velocity) = variables.iter_mut().find(|v| v.name == "velocity") {
        velocity.dependencies = on(&["position"]);
    }
    let description = build(&info(), &variables).expect("valid");
    let structure = description.model_structure;
    assert_eq!(
        structure.derivatives.expect("derivatives").unknowns,
        vec![unknown(15, Some(&[5, 7]))]
    );
    let outputs = structure.outputs.expect("outputs").unknowns;
    assert_eq!(outputs[1], unknown(8, Some(&[7])));
    // The calculated derivative is an initial unknown (FMI 2.0 section 2.2.8, case 3).
    let initial = structure
        .initial_unknowns
        .expect("initial unknowns")
        .unknowns;
    assert!(initial.iter().any(|u| u.index == 15));
    let derivative = &description.model_variables.variables[14];
    match &derivative.ty {
        modeldescription::schema::VariableType::Real(real) => assert_eq!(real.derivative, Some(7)),
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_derivative_of_no_continuous_real_is_refused() {
    for state in ["label", "in_contact", "no_such_variable"] {
        let variables = with_derivative(state, &[]);
        assert_eq!(
            common::problem_of(&variables, "der(position)"),
            modeldescription::VariableProblem::NotAContinuousState {
                state: state.to_owned()
            }
        );
    }
    // Without the derivative, an output may not depend on another output.
    let variables = changed("velocity", |v| v.dependencies = on(&["position"]));
    assert!(build(&info(), &variables).is_err());
}
