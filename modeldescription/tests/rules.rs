//! One test per rule: each breaks the valid example in one place and expects the named refusal.

mod common;

use common::{changed, info, problem_of, real_attributes, variables};
use modeldescription::{
    build, combination_allowed, effective_initial, Causality, Dependencies, DescriptionError,
    EnumerationAttributes, Initial, IntegerAttributes, ModelProblem, ScalarType, StringAttributes,
    TypeProblem, Variability, VariableProblem as P,
};

const CAUSALITIES: [Causality; 6] = [
    Causality::Parameter,
    Causality::CalculatedParameter,
    Causality::Input,
    Causality::Output,
    Causality::Local,
    Causality::Independent,
];
const VARIABILITIES: [Variability; 5] = [
    Variability::Constant,
    Variability::Fixed,
    Variability::Tunable,
    Variability::Discrete,
    Variability::Continuous,
];

/// FMI 2.0 section 2.2.7, transcribed as a grid: rows = variability (constant, fixed, tunable,
/// discrete, continuous), columns = causality (parameter, calculatedParameter, input, output,
/// local, independent). Letter = allowed with that initial case, '-' = forbidden.
const TABLE: [&str; 5] = ["---AA-", "AB--B-", "AB--B-", "--DCC-", "--DCCE"];

fn case(causality: usize, variability: usize) -> char {
    TABLE[variability].as_bytes()[causality] as char
}

#[test]
fn combination_table_matches_the_standard() {
    for (v, variability) in VARIABILITIES.into_iter().enumerate() {
        for (c, causality) in CAUSALITIES.into_iter().enumerate() {
            assert_eq!(
                combination_allowed(causality, variability),
                case(c, v) != '-',
                "{causality:?} / {variability:?}"
            );
        }
    }
}

#[test]
fn initial_values_and_defaults_match_the_standard() {
    use Initial::{Approx, Calculated, Exact};
    for (v, variability) in VARIABILITIES.into_iter().enumerate() {
        for (c, causality) in CAUSALITIES.into_iter().enumerate() {
            let (allowed, default): (&[Initial], Option<Initial>) = match case(c, v) {
                'A' => (&[Exact], Some(Exact)),
                'B' => (&[Approx, Calculated], Some(Calculated)),
                'C' => (&[Exact, Approx, Calculated], Some(Calculated)),
                'D' | 'E' => (&[], None),
                _ => {
                    let refused = effective_initial(causality, variability, None);
                    assert_eq!(
                        refused,
                        Err(P::ForbiddenCombination {
                            causality,
                            variability
                        })
                    );
                    continue;
                }
            };
            assert_eq!(
                effective_initial(causality, variability, None),
                Ok(default),
                "{causality:?}/{variability:?}"
            );
            for initial in [Exact, Approx, Calculated] {
                let result = effective_initial(causality, variability, Some(initial));
                if allowed.contains(&initial) {
                    assert_eq!(result, Ok(Some(initial)));
                } else {
                    assert_eq!(
                        result,
                        Err(P::InitialNotAllowed {
                            causality,
                            variability,
                            initial
                        })
                    );
                }
            }
        }
    }
}

#[test]
fn forbidden_combination_is_refused_by_build() {
    let variables = changed("mass", |v| v.variability = Variability::Continuous);
    assert_eq!(
        problem_of(&variables, "mass"),
        P::ForbiddenCombination {
            causality: Causality::Parameter,
            variability: Variability::Continuous
        }
    );
    let variables = changed("drive_force", |v| v.variability = Variability::Tunable);
    assert!(matches!(
        problem_of(&variables, "drive_force"),
        P::ForbiddenCombination { .. }
    ));
}

#[test]
fn initial_not_allowed_is_refused_by_build() {
    let variables = changed("mass", |v| v.initial = Some(Initial::Calculated));
    assert!(matches!(
        problem_of(&variables, "mass"),
        P::InitialNotAllowed {
            initial: Initial::Calculated,
            ..
        }
    ));
    let variables = changed("drive_force", |v| v.initial = Some(Initial::Exact));
    assert!(matches!(
        problem_of(&variables, "drive_force"),
        P::InitialNotAllowed { .. }
    ));
    let variables = changed("weight", |v| v.initial = Some(Initial::Exact));
    assert!(matches!(
        problem_of(&variables, "weight"),
        P::InitialNotAllowed { .. }
    ));
}

#[test]
fn start_is_forbidden_for_calculated_and_independent() {
    let variables = changed("position", |v| real_attributes(v).start = Some(0.0));
    assert!(
        matches!(problem_of(&variables, "position"), P::StartForbidden { because } if because.contains("calculated"))
    );
    // `None` initial of an output defaults to calculated: no start either.
    let variables = changed("velocity", |v| real_attributes(v).start = Some(0.0));
    assert!(matches!(
        problem_of(&variables, "velocity"),
        P::StartForbidden { .. }
    ));
    let variables = changed("time", |v| real_attributes(v).start = Some(0.0));
    assert!(
        matches!(problem_of(&variables, "time"), P::StartForbidden { because } if because.contains("independent"))
    );
}

#[test]
fn start_is_required_for_exact_approx_inputs_constants_and_parameters() {
    let variables = changed("drive_force", |v| real_attributes(v).start = None);
    assert!(
        matches!(problem_of(&variables, "drive_force"), P::StartMissing { because } if because.contains("input"))
    );
    let variables = changed("gravity", |v| real_attributes(v).start = None);
    assert!(matches!(
        problem_of(&variables, "gravity"),
        P::StartMissing { .. }
    ));
    let variables = changed("mass", |v| real_attributes(v).start = None);
    assert!(
        matches!(problem_of(&variables, "mass"), P::StartMissing { because } if because.contains("exact"))
    );
    let variables = changed("label", |v| {
        v.ty = ScalarType::String(StringAttributes { start: None })
    });
    assert!(matches!(
        problem_of(&variables, "label"),
        P::StartMissing { .. }
    ));
    let variables = changed("weight", |v| v.initial = Some(Initial::Approx));
    assert!(
        matches!(problem_of(&variables, "weight"), P::StartMissing { because } if because.contains("approx"))
    );
    let variables = changed("body.pitch", |v| real_attributes(v).start = None);
    assert!(matches!(
        problem_of(&variables, "body.pitch"),
        P::StartMissing { .. }
    ));
}

#[test]
fn value_references_are_unique_per_type() {
    // "stiffness" (Real, vr 2) takes the Real value reference of "mass" (1): refused.
    let variables = changed("stiffness", |v| v.value_reference = 1);
    assert_eq!(
        problem_of(&variables, "stiffness"),
        P::DuplicateValueReference {
            value_reference: 1,
            other: "mass".to_owned()
        }
    );
    // Enumerations share the Integer space: "drive_mode" (vr 0) vs "step_count" moved to 0.
    let variables = changed("step_count", |v| v.value_reference = 0);
    assert!(
        matches!(problem_of(&variables, "step_count"), P::DuplicateValueReference { other, .. } if other == "drive_mode")
    );
    // The example itself reuses 0 across Real, Boolean, Enumeration and String: accepted.
    assert!(build(&info(), &common::variables()).is_ok());
}

#[test]
fn names_are_unique_and_not_empty() {
    let variables = changed("stiffness", |v| v.name = "mass".to_owned());
    assert_eq!(problem_of(&variables, "mass"), P::DuplicateName);
    let variables = changed("stiffness", |v| v.name = String::new());
    assert_eq!(problem_of(&variables, ""), P::EmptyName);
}

#[test]
fn names_follow_the_structured_convention() {
    let variables = changed("stiffness", |v| v.name = "spring stiffness".to_owned());
    assert_eq!(
        problem_of(&variables, "spring stiffness"),
        P::NotStructuredName
    );
    let variables = changed("stiffness", |v| v.name = "der(spring.x,1)".to_owned());
    assert!(build(&info(), &variables).is_ok());
}

#[test]
fn enumeration_type_must_exist_and_start_be_an_item() {
    let enumeration = |declared_type: &str, start| {
        ScalarType::Enumeration(EnumerationAttributes {
            declared_type: declared_type.to_owned(),
            start: Some(start),
        })
    };
    let variables = changed("drive_mode", |v| v.ty = enumeration("NoSuchType", 1));
    assert!(matches!(
        problem_of(&variables, "drive_mode"),
        P::UnknownEnumerationType { .. }
    ));
    let variables = changed("drive_mode", |v| v.ty = enumeration("DriveMode", 3));
    assert!(matches!(
        problem_of(&variables, "drive_mode"),
        P::EnumerationStartNotAnItem { start: 3, .. }
    ));
    let variables = changed("drive_mode", |v| v.ty = enumeration("DriveMode", 2));
    assert!(build(&info(), &variables).is_ok());
}

#[test]
fn start_within_min_and_max() {
    let variables = changed("steering_angle", |v| real_attributes(v).start = Some(0.7));
    assert!(matches!(
        problem_of(&variables, "steering_angle"),
        P::StartOutOfRange { .. }
    ));
    let variables = changed("steering_angle", |v| {
        real_attributes(v).start = Some(-0.6000001)
    });
    assert!(matches!(
        problem_of(&variables, "steering_angle"),
        P::StartOutOfRange { .. }
    ));
    let variables = changed("steering_angle", |v| real_attributes(v).start = Some(0.6));
    assert!(
        build(&info(), &variables).is_ok(),
        "start == max is allowed"
    );
    let variables = changed("steering_angle", |v| real_attributes(v).min = Some(0.8));
    assert!(matches!(
        problem_of(&variables, "steering_angle"),
        P::MinAboveMax { .. }
    ));
    let integer = |start, min, max| {
        ScalarType::Integer(IntegerAttributes {
            start: Some(start),
            min,
            max,
        })
    };
    let variables = changed("step_count", |v| v.ty = integer(-1, Some(0), None));
    assert!(matches!(
        problem_of(&variables, "step_count"),
        P::StartOutOfRange { .. }
    ));
    let variables = changed("step_count", |v| v.ty = integer(0, Some(2), Some(1)));
    assert!(matches!(
        problem_of(&variables, "step_count"),
        P::MinAboveMax { .. }
    ));
}

#[test]
fn reals_must_be_finite_and_nominal_positive() {
    for (value, attribute) in [
        (f64::NAN, "start"),
        (f64::INFINITY, "min"),
        (f64::NEG_INFINITY, "max"),
        (f64::NAN, "nominal"),
    ] {
        let variables = changed("steering_angle", |v| {
            let real = real_attributes(v);
            match attribute {
                "start" => real.start = Some(value),
                "min" => real.min = Some(value),
                "max" => real.max = Some(value),
                _ => real.nominal = Some(value),
            }
        });
        assert!(
            matches!(problem_of(&variables, "steering_angle"), P::NotFinite { attribute: a, .. } if a == attribute)
        );
    }
    let variables = changed("steering_angle", |v| real_attributes(v).nominal = Some(0.0));
    assert!(matches!(
        problem_of(&variables, "steering_angle"),
        P::NominalNotPositive { .. }
    ));
}

#[test]
fn units_and_display_units_must_be_known() {
    let variables = changed("mass", |v| real_attributes(v).unit = Some("lb".to_owned()));
    assert_eq!(
        problem_of(&variables, "mass"),
        P::UnknownUnit {
            unit: "lb".to_owned()
        }
    );
    let variables = changed("position", |v| {
        real_attributes(v).display_unit = Some("deg".to_owned())
    });
    assert_eq!(
        problem_of(&variables, "position"),
        P::UnknownDisplayUnit {
            unit: "m".to_owned(),
            display_unit: "deg".to_owned()
        }
    );
    let variables = changed("position", |v| real_attributes(v).unit = None);
    assert!(matches!(
        problem_of(&variables, "position"),
        P::DisplayUnitWithoutUnit { .. }
    ));
}

#[test]
fn only_reals_are_continuous_and_only_one_real_independent() {
    let variables = changed("in_contact", |v| v.variability = Variability::Continuous);
    assert_eq!(problem_of(&variables, "in_contact"), P::ContinuousNotReal);
    let mut variables = variables_with_second_time();
    assert_eq!(
        problem_of(&variables, "time2"),
        P::SecondIndependent {
            first: "time".to_owned()
        }
    );
    variables.retain(|v| v.name != "time");
    variables
        .iter_mut()
        .filter(|v| v.name == "time2")
        .for_each(|v| v.ty = ScalarType::Integer(IntegerAttributes::default()));
    assert_eq!(problem_of(&variables, "time2"), P::IndependentNotReal);
}

fn variables_with_second_time() -> Vec<modeldescription::VariableDecl> {
    let mut variables = variables();
    let mut second = variables[0].clone();
    second.name = "time2".to_owned();
    second.value_reference = 99;
    variables.push(second);
    variables
}

#[test]
fn output_dependencies_must_be_inputs() {
    let variables = changed("position", |v| v.dependencies = common::on(&["nowhere"]));
    assert!(
        matches!(problem_of(&variables, "position"), P::UnknownDependency { dependency } if dependency == "nowhere")
    );
    let variables = changed("position", |v| v.dependencies = common::on(&["mass"]));
    assert!(matches!(
        problem_of(&variables, "position"),
        P::DependencyNotAKnown {
            list: "Outputs",
            ..
        }
    ));
    // An initial unknown may only name initial knowns: not an output (calculated)...
    let variables = changed("weight", |v| {
        v.initial_dependencies = common::on(&["velocity"])
    });
    assert!(matches!(
        problem_of(&variables, "weight"),
        P::DependencyNotAKnown {
            list: "InitialUnknowns",
            ..
        }
    ));
    // ...nor a calculated parameter, nor another calculated output.
    for known in ["weight", "in_contact"] {
        let variables = changed("position", |v| {
            v.initial_dependencies = common::on(&[known])
        });
        assert!(
            matches!(
                problem_of(&variables, "position"),
                P::DependencyNotAKnown {
                    list: "InitialUnknowns",
                    ..
                }
            ),
            "{known}"
        );
    }
    // The run-time list of an output stays limited to inputs, whatever the initial one says.
    let variables = changed("position", |v| {
        v.initial_dependencies = common::on(&["mass"]);
        v.dependencies = common::on(&["mass"]);
    });
    assert!(matches!(
        problem_of(&variables, "position"),
        P::DependencyNotAKnown {
            list: "Outputs",
            ..
        }
    ));
    // Dependencies of locals are ignored.
    let variables = changed("body.pitch", |v| {
        v.dependencies = Dependencies::On(vec!["nowhere".to_owned()]);
        v.initial_dependencies = Dependencies::On(vec!["nowhere".to_owned()]);
    });
    assert!(build(&info(), &variables).is_ok());
}

#[test]
fn control_characters_in_text_are_refused() {
    let variables = changed("mass", |v| v.description = "two\nlines".to_owned());
    assert_eq!(
        problem_of(&variables, "mass"),
        P::ControlCharacter {
            attribute: "description"
        }
    );
    let variables = changed("label", |v| {
        v.ty = ScalarType::String(StringAttributes {
            start: Some("a\tb".to_owned()),
        })
    });
    assert_eq!(
        problem_of(&variables, "label"),
        P::ControlCharacter { attribute: "start" }
    );
}

#[test]
fn model_level_rules() {
    let refused = |change: &dyn Fn(&mut modeldescription::ModelInfo)| {
        let mut model = info();
        change(&mut model);
        build(&model, &variables()).expect_err("must be refused")
    };
    assert_eq!(
        refused(&|m| m.model_name.clear()),
        DescriptionError::Model(ModelProblem::EmptyModelName)
    );
    assert!(matches!(
        refused(&|m| m.model_identifier = "9lives".to_owned()),
        DescriptionError::Model(ModelProblem::InvalidModelIdentifier { .. })
    ));
    assert!(matches!(
        refused(&|m| m.model_identifier = "a-b".to_owned()),
        DescriptionError::Model(ModelProblem::InvalidModelIdentifier { .. })
    ));
    assert!(matches!(
        refused(&|m| m.log_categories.push(m.log_categories[0].clone())),
        DescriptionError::Model(ModelProblem::DuplicateLogCategory { .. })
    ));
    assert!(matches!(
        refused(
            &|m| m.default_experiment = Some(modeldescription::DefaultExperimentDecl {
                step_size: Some(0.0),
                ..Default::default()
            })
        ),
        DescriptionError::Model(ModelProblem::InvalidDefaultExperiment {
            attribute: "stepSize",
            ..
        })
    ));
    assert!(matches!(
        refused(
            &|m| m.default_experiment = Some(modeldescription::DefaultExperimentDecl {
                start_time: Some(1.0),
                stop_time: Some(1.0),
                ..Default::default()
            })
        ),
        DescriptionError::Model(ModelProblem::StopNotAfterStart { .. })
    ));
    assert_eq!(
        build(&info(), &[]),
        Err(DescriptionError::Model(ModelProblem::NoVariables))
    );
}

#[test]
fn enumeration_type_rules() {
    let refused = |change: &dyn Fn(&mut modeldescription::ModelInfo)| match build(
        &{
            let mut m = info();
            change(&mut m);
            m
        },
        &variables(),
    ) {
        Err(DescriptionError::EnumerationType { problem, .. }) => problem,
        other => panic!("expected an enumeration type error, got {other:?}"),
    };
    assert_eq!(
        refused(&|m| m.enumeration_types[0].items.clear()),
        TypeProblem::NoItems
    );
    assert_eq!(
        refused(&|m| m.enumeration_types[0].items[1].value = 1),
        TypeProblem::DuplicateItemValue { value: 1 }
    );
    assert!(matches!(
        refused(&|m| m.enumeration_types[0].items[1].name = "force".to_owned()),
        TypeProblem::DuplicateItemName { .. }
    ));
    assert_eq!(
        refused(&|m| m.enumeration_types.push(m.enumeration_types[0].clone())),
        TypeProblem::DuplicateName
    );
    assert_eq!(
        refused(&|m| m.enumeration_types[0].name = "mass".to_owned()),
        TypeProblem::ClashesWithVariable
    );
}
