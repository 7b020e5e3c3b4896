//! Every packaged FMU's modelDescription.xml is valid against the FMI 2.0.4 XML schema, vendored
//! as data in tests/data/fmi2-xsd (xmllint, Debian `libxml2-utils`, installed by scripts/test.sh;
//! a missing xmllint fails the test).

use fmu_tests::locate;

const PACKAGED: [&str; 3] = ["LuffingWheelLeg", "ForestryChassis", "LevelingController"];

#[test]
fn every_model_description_is_valid_against_the_fmi_2_0_xsd() {
    let schema = locate::workspace_root().join("tests/data/fmi2-xsd/fmi2ModelDescription.xsd");
    assert!(schema.is_file(), "{} is missing", schema.display());
    for name in PACKAGED {
        let tree = locate::fmu_tree(name).unwrap_or_else(|e| panic!("{e}"));
        let description = tree.join("modelDescription.xml");
        let output = std::process::Command::new("xmllint")
            .arg("--noout")
            .arg("--schema")
            .arg(&schema)
            .arg(&description)
            .output()
            .unwrap_or_else(|e| {
                panic!("xmllint does not run ({e}): install libxml2-utils (scripts/test.sh does)")
            });
        assert!(
            output.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&output.stderr)
        );
    }
}
