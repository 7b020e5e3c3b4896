//! A tiny example model with variables of each kind, and helpers to break it one rule at a time.
#![allow(dead_code)]

use modeldescription::{
    BooleanAttributes, Causality, CoSimulationCapabilities, DefaultExperimentDecl, Dependencies,
    EnumerationAttributes, EnumerationItem, EnumerationType, Initial, IntegerAttributes,
    LogCategoryDecl, ModelInfo, RealAttributes, ScalarType, StringAttributes, Variability,
    VariableDecl, VariableProblem,
};

pub fn info() -> ModelInfo {
    ModelInfo {
        model_name: "Example.Cart".to_owned(),
        model_identifier: "example_cart".to_owned(),
        description: "A cart on a spring, for the modeldescription tests".to_owned(),
        author: "md".to_owned(),
        version: "0.1.0".to_owned(),
        copyright: String::new(),
        license: "MIT OR Apache-2.0".to_owned(),
        generation_tool: "modeldescription tests".to_owned(),
        capabilities: CoSimulationCapabilities {
            needs_execution_tool: false,
            can_handle_variable_communication_step_size: true,
            can_interpolate_inputs: false,
            max_output_derivative_order: 0,
            can_run_asynchronuously: false,
            can_be_instantiated_only_once_per_process: false,
            can_not_use_memory_management_functions: true,
            can_get_and_set_fmu_state: true,
            can_serialize_fmu_state: true,
            provides_directional_derivative: false,
        },
        model_exchange: None,
        log_categories: vec![
            LogCategoryDecl {
                name: "logStatusError".to_owned(),
                description: "Errors".to_owned(),
            },
            LogCategoryDecl {
                name: "logAll".to_owned(),
                description: String::new(),
            },
        ],
        default_experiment: Some(DefaultExperimentDecl {
            start_time: Some(0.0),
            stop_time: Some(10.0),
            tolerance: None,
            step_size: Some(0.001),
        }),
        enumeration_types: vec![EnumerationType {
            name: "DriveMode".to_owned(),
            description: "How the cart is driven".to_owned(),
            items: vec![
                EnumerationItem {
                    name: "force".to_owned(),
                    value: 1,
                    description: "by a force".to_owned(),
                },
                EnumerationItem {
                    name: "speed".to_owned(),
                    value: 2,
                    description: String::new(),
                },
            ],
        }],
    }
}

pub fn real(start: Option<f64>, unit: Option<&str>, display_unit: Option<&str>) -> ScalarType {
    ScalarType::Real(RealAttributes {
        start,
        unit: unit.map(str::to_owned),
        display_unit: display_unit.map(str::to_owned),
        ..RealAttributes::default()
    })
}

#[allow(clippy::too_many_arguments)]
pub fn var(
    name: &str,
    value_reference: u32,
    causality: Causality,
    variability: Variability,
    initial: Option<Initial>,
    ty: ScalarType,
    dependencies: Dependencies,
) -> VariableDecl {
    VariableDecl {
        name: name.to_owned(),
        value_reference,
        description: format!("the {name}"),
        causality,
        variability,
        initial,
        ty,
        initial_dependencies: dependencies.clone(),
        dependencies,
        derivative_of: None,
    }
}

pub fn on(names: &[&str]) -> Dependencies {
    Dependencies::On(names.iter().map(|name| (*name).to_owned()).collect())
}

/// Index (1-based) of each variable is its position here + 1.
pub fn variables() -> Vec<VariableDecl> {
    use Causality as C;
    use Dependencies::Unknown;
    use Variability as V;
    vec![
        var(
            "time",
            0,
            C::Independent,
            V::Continuous,
            None,
            real(None, Some("s"), None),
            Unknown,
        ),
        var(
            "mass",
            1,
            C::Parameter,
            V::Fixed,
            None,
            real(Some(1200.0), Some("kg"), None),
            Unknown,
        ),
        var(
            "stiffness",
            2,
            C::Parameter,
            V::Tunable,
            Some(Initial::Exact),
            real(Some(2.5e4), Some("N/m"), Some("N/mm")),
            Unknown,
        ),
        var(
            "weight",
            3,
            C::CalculatedParameter,
            V::Fixed,
            None,
            real(None, Some("N"), None),
            on(&["mass"]),
        ),
        var(
            "drive_force",
            4,
            C::Input,
            V::Continuous,
            None,
            real(Some(0.0), Some("N"), None),
            Unknown,
        ),
        var(
            "steering_angle",
            5,
            C::Input,
            V::Continuous,
            None,
            ScalarType::Real(RealAttributes {
                start: Some(0.0),
                unit: Some("rad".to_owned()),
                display_unit: Some("deg".to_owned()),
                min: Some(-0.6),
                max: Some(0.6),
                nominal: Some(0.1),
            }),
            Unknown,
        ),
        var(
            "position",
            6,
            C::Output,
            V::Continuous,
            Some(Initial::Calculated),
            real(None, Some("m"), Some("mm")),
            on(&["drive_force"]),
        ),
        var(
            "velocity",
            7,
            C::Output,
            V::Continuous,
            None,
            real(None, Some("m/s"), None),
            Unknown,
        ),
        var(
            "in_contact",
            0,
            C::Output,
            V::Discrete,
            None,
            ScalarType::Boolean(BooleanAttributes::default()),
            on(&[]),
        ),
        var(
            "gravity",
            8,
            C::Local,
            V::Constant,
            None,
            real(Some(9.81), Some("m/s2"), None),
            Unknown,
        ),
        var(
            "drive_mode",
            0,
            C::Parameter,
            V::Fixed,
            None,
            ScalarType::Enumeration(EnumerationAttributes {
                declared_type: "DriveMode".to_owned(),
                start: Some(1),
            }),
            Unknown,
        ),
        var(
            "step_count",
            1,
            C::Output,
            V::Discrete,
            Some(Initial::Exact),
            ScalarType::Integer(IntegerAttributes {
                start: Some(0),
                min: Some(0),
                max: None,
            }),
            on(&[]),
        ),
        var(
            "label",
            0,
            C::Parameter,
            V::Fixed,
            None,
            ScalarType::String(StringAttributes {
                start: Some("cart <A&B> \"1\"".to_owned()),
            }),
            Unknown,
        ),
        var(
            "body.pitch",
            9,
            C::Local,
            V::Continuous,
            Some(Initial::Exact),
            real(Some(0.0), Some("rad"), Some("deg")),
            Unknown,
        ),
    ]
}

/// The example with variable `name` changed by `change`.
pub fn changed(name: &str, change: impl FnOnce(&mut VariableDecl)) -> Vec<VariableDecl> {
    let mut variables = variables();
    let variable = variables
        .iter_mut()
        .find(|v| v.name == name)
        .expect("no such example variable");
    change(variable);
    variables
}

/// The problem `build` reports for `variables`, asserting that it names `name`.
pub fn problem_of(variables: &[VariableDecl], name: &str) -> VariableProblem {
    match modeldescription::build(&info(), variables) {
        Ok(_) => panic!("build accepted a description that breaks a rule for `{name}`"),
        Err(error) => {
            assert_eq!(error.variable(), Some(name), "wrong variable in: {error}");
            assert!(
                error.to_string().contains(name),
                "message does not name the variable: {error}"
            );
            error
                .variable_problem()
                .cloned()
                .expect("a variable problem")
        }
    }
}

pub fn real_attributes(variable: &mut VariableDecl) -> &mut RealAttributes {
    match &mut variable.ty {
        ScalarType::Real(real) => real,
        other => panic!("not a Real: {other:?}"),
    }
}
