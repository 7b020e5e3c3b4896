//! build → to_xml → from_xml round trips, number and text fidelity, the example's XML.

mod common;

use modeldescription::{build, from_xml, to_xml, FmiModelDescription};

fn example() -> FmiModelDescription {
    build(&common::info(), &common::variables()).expect("the example model is valid")
}

#[test]
fn build_write_read_gives_equal_structs_and_identical_text() {
    let description = example();
    let xml = to_xml(&description).expect("writes");
    let read = from_xml(&xml).expect("reads");
    assert_eq!(read, description);
    assert_eq!(to_xml(&read).expect("writes again"), xml);
}

#[test]
fn xml_starts_with_the_declaration_and_the_fixed_root_attributes() {
    let xml = to_xml(&example()).expect("writes");
    assert!(
        xml.starts_with("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<fmiModelDescription "),
        "{xml}"
    );
    for attribute in [
        "fmiVersion=\"2.0\"",
        "variableNamingConvention=\"structured\"",
        "numberOfEventIndicators=\"0\"",
    ] {
        assert!(xml.contains(attribute), "missing {attribute}");
    }
    assert!(!xml.contains("generationDateAndTime"));
    assert!(
        xml.contains("canGetAndSetFMUstate=\"true\"")
            && xml.contains("needsExecutionTool=\"false\"")
    );
}

#[test]
fn reals_read_back_bit_exactly() {
    let awkward = [
        0.1 + 0.2,
        1.0 / 3.0,
        std::f64::consts::PI,
        180.0 / std::f64::consts::PI,
        1e-300,
        f64::MIN_POSITIVE,
        f64::MAX,
        -2.5e17,
        -0.0,
        123_456_789.123_456_78,
    ];
    for value in awkward {
        let variables = common::changed("mass", |v| common::real_attributes(v).start = Some(value));
        let description = build(&common::info(), &variables).expect("valid");
        let read = from_xml(&to_xml(&description).expect("writes")).expect("reads");
        let start = match &read.model_variables.variables[1].ty {
            modeldescription::schema::VariableType::Real(real) => real.start,
            other => panic!("{other:?}"),
        };
        assert_eq!(start.map(f64::to_bits), Some(value.to_bits()), "{value:e}");
    }
}

#[test]
fn special_characters_in_text_survive() {
    let description = example();
    let xml = to_xml(&description).expect("writes");
    assert!(
        xml.contains("start=\"cart &lt;A&amp;B&gt; &quot;1&quot;\""),
        "{xml}"
    );
    let read = from_xml(&xml).expect("reads");
    let label = read
        .model_variables
        .variables
        .iter()
        .find(|v| v.name == "label")
        .expect("label");
    assert_eq!(
        label.ty,
        modeldescription::schema::VariableType::String(modeldescription::schema::StringVariable {
            declared_type: None,
            start: Some("cart <A&B> \"1\"".to_owned()),
        })
    );
}

#[test]
fn reader_refuses_other_roots_and_versions() {
    let xml = to_xml(&example()).expect("writes");
    let other_version = xml.replacen("fmiVersion=\"2.0\"", "fmiVersion=\"3.0\"", 1);
    assert!(from_xml(&other_version).is_err());
    let other_root = xml.replace("fmiModelDescription", "fmiSomethingElse");
    assert!(from_xml(&other_root).is_err());
    assert!(from_xml("not xml at all <").is_err());
}

#[test]
fn reader_applies_xsd_defaults() {
    let xml = r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="m" guid="{x}">
  <CoSimulation modelIdentifier="m"/>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="3"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure/>
</fmiModelDescription>"#;
    let read = from_xml(xml).expect("reads");
    let variable = &read.model_variables.variables[0];
    assert_eq!(variable.causality, modeldescription::Causality::Local);
    assert_eq!(
        variable.variability,
        modeldescription::Variability::Continuous
    );
    assert!(!read.co_simulation.can_get_and_set_fmu_state);
    assert_eq!(read.model_structure.outputs, None);
}

/// Writes the example to the test tmp dir and validates it against the FMI 2.0.4
/// fmi2ModelDescription.xsd vendored in tests/data/fmi2-xsd (or `FMI2_XSD_DIR`) with xmllint
/// (Debian `libxml2-utils`, installed by scripts/test.sh). A missing validator fails the test.
#[test]
fn example_xml_is_printed_and_schema_checked() {
    let xml = to_xml(&example()).expect("writes");
    println!("{xml}");
    let path =
        std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("example_modelDescription.xml");
    std::fs::write(&path, &xml).expect("writes the file");
    let xsd_dir = std::env::var_os("FMI2_XSD_DIR")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| {
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/fmi2-xsd")
        });
    let schema = xsd_dir.join("fmi2ModelDescription.xsd");
    assert!(schema.is_file(), "{} is missing", schema.display());
    let output = std::process::Command::new("xmllint")
        .arg("--noout")
        .arg("--schema")
        .arg(&schema)
        .arg(&path)
        .output()
        .unwrap_or_else(|e| {
            panic!("xmllint does not run ({e}): install libxml2-utils (scripts/test.sh does)")
        });
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
}
