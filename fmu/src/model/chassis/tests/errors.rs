//! The errors' messages: the FMU hands them to the importer as the reason of an `fmi2Error` or
//! `fmi2Discard` (`fmus/forestry_chassis.rs`), so each must say what went wrong, and when.

use super::*;

#[test]
fn each_chassis_error_says_what_went_wrong() {
    assert_eq!(
        ChassisError::invalid(1.25, "a wheel sank below the ground").to_string(),
        "at t = 1.25 s: a wheel sank below the ground"
    );
    assert_eq!(
        ChassisError::Equilibrium("no static balance within 50 iterations".to_owned()).to_string(),
        "initial equilibrium: no static balance within 50 iterations"
    );
    let parameter = ParameterError {
        name: "tyre.friction",
        value: -0.3,
        range: "> 0",
    };
    assert_eq!(
        parameter.to_string(),
        "tyre.friction = -0.3 is out of range: must be > 0"
    );
    assert_eq!(
        ChassisError::from(parameter.clone()).to_string(),
        parameter.to_string()
    );
}

/// A parameter the validation refuses is named in the error the FMU reports.
#[test]
fn a_refused_parameter_is_named_with_its_value() {
    let mut parameters = ChassisParameters::default();
    parameters.tyre.friction = -0.3;
    match Chassis::new(&parameters) {
        Err(error) => {
            let message = ChassisError::Parameter(error.clone()).to_string();
            assert_eq!(error.name, "tyre.friction");
            assert!(
                message.starts_with(&format!("{} = -0.3 is out of range", error.name)),
                "{message}"
            );
        }
        Ok(_) => panic!("tyre.friction = -0.3 was accepted"),
    }
}
