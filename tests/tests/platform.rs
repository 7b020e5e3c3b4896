//! The shared library as a compliance checker sees it: version strings, exported symbols,
//! dynamic dependencies, the GUID, capability flags and the declared interface (issue 2,
//! "FMI shell requirements").

use std::collections::BTreeSet;
use std::process::Command;

use fmu_tests::fmi2::{CO_SIMULATION_FUNCTIONS, MODEL_EXCHANGE_FUNCTIONS};
use fmu_tests::{Fmu, LUFFING_WHEEL_LEG};

fn tool_output(program: &str, args: &[&str]) -> String {
    let output = Command::new(program)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {program} (install binutils / libc-bin): {e}"));
    assert!(
        output.status.success(),
        "{program} {args:?} failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8_lossy(&output.stdout).into_owned()
}

#[test]
fn version_is_2_0_and_types_platform_is_default() {
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    assert_eq!(fmu.library.version(), "2.0");
    assert_eq!(fmu.library.types_platform(), "default");
}

#[test]
fn exports_exactly_the_fmi_2_0_functions() {
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    let path = fmu.library_path().to_string_lossy().into_owned();
    let listing = tool_output("nm", &["-D", "--defined-only", &path]);
    let exported: BTreeSet<String> = listing
        .lines()
        .filter_map(|line| line.split_whitespace().last())
        .map(str::to_owned)
        .collect();
    // Both interfaces: the whole of fmi2Functions.h (issue 15).
    let expected: BTreeSet<String> = CO_SIMULATION_FUNCTIONS
        .iter()
        .chain(MODEL_EXCHANGE_FUNCTIONS.iter())
        .map(|s| s.to_string())
        .collect();
    let extra: Vec<&String> = exported.difference(&expected).collect();
    let missing: Vec<&String> = expected.difference(&exported).collect();
    assert!(
        extra.is_empty(),
        "symbols other than the fmi2* API are exported: {extra:?}"
    );
    assert!(
        missing.is_empty(),
        "fmi2* functions are missing: {missing:?}"
    );
}

/// The libraries every Linux host has; nothing else may be needed.
const SYSTEM_LIBRARIES: [&str; 8] = [
    "libc.so",
    "libm.so",
    "libdl.so",
    "libpthread.so",
    "librt.so",
    "libgcc_s.so",
    "ld-linux",
    "linux-vdso.so",
];

fn is_system_library(name: &str) -> bool {
    SYSTEM_LIBRARIES
        .iter()
        .any(|prefix| name.starts_with(prefix))
}

#[test]
fn needed_libraries_are_only_system_libraries() {
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    let path = fmu.library_path().to_string_lossy().into_owned();
    let dynamic = tool_output("readelf", &["-d", "-W", &path]);
    let needed: Vec<&str> = dynamic
        .lines()
        .filter(|l| l.contains("(NEEDED)"))
        .filter_map(|l| l.split('[').nth(1).and_then(|rest| rest.split(']').next()))
        .collect();
    assert!(
        !needed.is_empty(),
        "readelf found no NEEDED entries:\n{dynamic}"
    );
    let foreign: Vec<&&str> = needed.iter().filter(|n| !is_system_library(n)).collect();
    assert!(
        foreign.is_empty(),
        "non-system dependencies: {foreign:?} (all: {needed:?})"
    );

    let resolved = tool_output("ldd", &[&path]);
    for line in resolved.lines() {
        let name = line.split_whitespace().next().unwrap_or("");
        let name = name.rsplit('/').next().unwrap_or(name);
        assert!(is_system_library(name), "ldd lists {line:?}");
    }
}

/// Every FMU of the project.
const ALL_FMUS: [&str; 3] = ["LuffingWheelLeg", "ForestryChassis", "LevelingController"];

/// The newest glibc a released `.so` may need: 2.17, the manylinux2014 baseline (RHEL/CentOS 7,
/// Ubuntu 14.04, most HPC clusters), which `tools build` links against with cargo-zigbuild.
const GLIBC_BASELINE: (u32, u32, u32) = (2, 17, 0);

/// The `GLIBC_x.y[.z]` symbol versions an `objdump -T` listing references.
fn glibc_versions(listing: &str) -> Vec<(u32, u32, u32)> {
    listing
        .split(|c: char| c.is_whitespace() || c == '(' || c == ')')
        .filter_map(|word| word.strip_prefix("GLIBC_"))
        .filter_map(|version| {
            let mut parts = version.split('.').map(|p| p.parse::<u32>().ok());
            match (parts.next(), parts.next(), parts.next().unwrap_or(Some(0))) {
                (Some(Some(major)), Some(Some(minor)), Some(patch)) => Some((major, minor, patch)),
                _ => None,
            }
        })
        .collect()
}

#[test]
fn glibc_versions_are_read_from_objdump_lines() {
    let listing =
        "0000000000000000      DF *UND*  0000000000000000 (GLIBC_2.34) pthread_key_create\n\
                   0000000000000000      DF *UND*  0000000000000000  GLIBC_2.2.5 memcpy\n\
                   0000000000000000  w   D  *UND*  0000000000000000  GLIBC_PRIVATE _x\n";
    assert_eq!(glibc_versions(listing), [(2, 34, 0), (2, 2, 5)]);
}

#[test]
fn every_library_needs_no_glibc_newer_than_2_17() {
    for id in ALL_FMUS {
        let fmu = Fmu::open(id);
        let path = fmu.library_path().to_string_lossy().into_owned();
        let listing = tool_output("objdump", &["-T", &path]);
        let versions = glibc_versions(&listing);
        let newest = versions
            .iter()
            .max()
            .unwrap_or_else(|| panic!("{id}: objdump -T lists no GLIBC_ symbol versions"));
        let too_new: Vec<&str> = listing
            .lines()
            .filter(|line| glibc_versions(line).iter().any(|v| *v > GLIBC_BASELINE))
            .collect();
        println!(
            "{id}.so needs glibc {}.{}{}",
            newest.0,
            newest.1,
            if newest.2 > 0 {
                format!(".{}", newest.2)
            } else {
                String::new()
            }
        );
        assert!(
            too_new.is_empty(),
            "{id}.so needs symbols newer than glibc 2.17 (built without cargo-zigbuild?):\n{}",
            too_new.join("\n")
        );
    }
}

#[test]
fn the_library_carries_the_guid_of_its_model_description() {
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    let bytes = std::fs::read(fmu.library_path()).expect("read the .so");
    let guid = fmu.description.guid.as_bytes();
    assert!(!guid.is_empty());
    assert!(
        bytes.windows(guid.len()).any(|w| w == guid),
        "the GUID {} of modelDescription.xml is not compiled into the .so",
        fmu.description.guid
    );
}

#[test]
fn the_project_reader_agrees_with_the_importer_on_the_guid() {
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    let xml = std::fs::read_to_string(fmu.tree.join("modelDescription.xml")).expect("read XML");
    let parsed = modeldescription::from_xml(&xml).expect("modeldescription::from_xml");
    assert_eq!(parsed.guid, fmu.description.guid);
}

#[test]
fn capability_flags_are_the_ones_issue_2_requires() {
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    let d = &fmu.description;
    let co_simulation = d.root.child("CoSimulation").expect("<CoSimulation>");
    assert_eq!(
        co_simulation.attribute("modelIdentifier"),
        Some(LUFFING_WHEEL_LEG)
    );
    assert!(d.capability("canHandleVariableCommunicationStepSize"));
    assert!(d.capability("canNotUseMemoryManagementFunctions"));
    assert!(d.capability("canGetAndSetFMUstate"));
    assert!(d.capability("canSerializeFMUstate"));
    assert!(!d.capability("canBeInstantiatedOnlyOncePerProcess"));
    assert!(!d.capability("needsExecutionTool"));
    assert!(
        !d.capability("canInterpolateInputs"),
        "SetRealInputDerivatives is not provided"
    );
    assert!(
        !d.capability("canRunAsynchronuously"),
        "CancelStep is not provided"
    );
    let derivative_order = co_simulation
        .attribute("maxOutputDerivativeOrder")
        .unwrap_or("0");
    assert_eq!(
        derivative_order, "0",
        "GetRealOutputDerivatives is not provided"
    );
    assert_eq!(d.root.attribute("fmiVersion"), Some("2.0"));
}

#[test]
fn declares_the_variables_issue_2_names() {
    let fmu = Fmu::open(LUFFING_WHEEL_LEG);
    let expect = |names: &[&str], causality: &str| {
        for name in names {
            let variable = fmu.variable(name);
            assert_eq!(variable.causality, causality, "{name}");
        }
    };
    expect(
        &[
            "liftCylinder.velocity",
            "dropCylinder.velocity",
            "wheel.force.x",
            "wheel.force.y",
        ],
        "input",
    );
    expect(
        &[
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
            "jacobian.x_lift",
            "jacobian.y_lift",
            "jacobian.x_drop",
            "jacobian.y_drop",
            "liftCylinder.force",
            "dropCylinder.force",
        ],
        "output",
    );
    expect(
        &["liftCylinder.length0", "dropCylinder.length0", "actuation"],
        "parameter",
    );
    assert_eq!(
        fmu.variable("liftCylinder.length0").start_real(),
        Some(0.25)
    );
    assert_eq!(
        fmu.variable("dropCylinder.length0").start_real(),
        Some(0.38)
    );
    for input in [
        "liftCylinder.velocity",
        "dropCylinder.velocity",
        "wheel.force.x",
        "wheel.force.y",
    ] {
        assert_eq!(fmu.variable(input).start_real(), Some(0.0), "{input}");
    }
    assert_eq!(
        fmu.variable("liftCylinder.length").unit.as_deref(),
        Some("m")
    );
    assert_eq!(fmu.variable("theta1").unit.as_deref(), Some("rad"));
    assert_eq!(
        fmu.variable("liftCylinder.force").unit.as_deref(),
        Some("N")
    );
}
