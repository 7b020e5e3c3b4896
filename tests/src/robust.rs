//! Shared pieces of the robustness suite (issue 5, `tests/tests/robust_*.rs`, `leaks.rs`):
//! the list of FMUs every check runs on, the test-only probe FMU, a generic input schedule for
//! replay checks, and the process's resident memory.
//!
//! Adding an FMU to the whole suite is one line in [`SUBJECTS`].

use std::path::PathBuf;
use std::sync::{Arc, OnceLock};

use crate::description::{ModelDescription, ModelVariable, VariableType};
use crate::fmu::Fmu;
use crate::instance::Instance;
use crate::library::Fmi2Library;
use crate::{locate, Status};

/// An FMU the robustness suite runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Subject {
    /// A packaged FMU under `target/fmu/<model identifier>/` (built by `tools build`).
    Packaged(&'static str),
    /// The test-only probe (`tests/probe-fmu`): `target/release/libprobe_fmu.so`, with its model
    /// description written from its declarations. Its parameters `discardAt` / `panicAt` make a
    /// step discard or panic on purpose.
    Probe,
}

/// Every FMU of the suite; a new FMU is one more line.
pub const SUBJECTS: &[Subject] = &[
    Subject::Packaged(crate::LUFFING_WHEEL_LEG),
    Subject::Packaged("ForestryChassis"),
    Subject::Packaged("LevelingController"),
    Subject::Probe,
];

impl Subject {
    pub fn name(self) -> &'static str {
        match self {
            Subject::Packaged(id) => id,
            Subject::Probe => "Probe",
        }
    }

    /// Load (dlopen) the FMU, or fail the test saying what to build.
    pub fn open(self) -> Arc<Fmu> {
        match self {
            Subject::Packaged(id) => Fmu::open(id),
            Subject::Probe => open_probe(),
        }
    }
}

/// Every subject, loaded.
pub fn all() -> Vec<Arc<Fmu>> {
    SUBJECTS.iter().map(|s| s.open()).collect()
}

/// Every packaged subject (the FMUs this project ships), loaded.
pub fn packaged() -> Vec<Arc<Fmu>> {
    SUBJECTS
        .iter()
        .filter(|s| matches!(s, Subject::Packaged(_)))
        .map(|s| s.open())
        .collect()
}

/// `target/release/libprobe_fmu.so` (or `$PROBE_SO`). `cargo build --release -p probe-fmu` puts
/// it there; `cargo test --workspace --release` builds it as a dependency of this crate and
/// leaves it in `target/release/deps/`, which is used when the first is missing.
pub fn probe_library() -> PathBuf {
    if let Some(path) = std::env::var_os("PROBE_SO") {
        return PathBuf::from(path);
    }
    let fmu_dir = locate::fmu_dir();
    let release = fmu_dir
        .parent()
        .map(PathBuf::from)
        .unwrap_or_else(|| locate::workspace_root().join("target"))
        .join("release");
    let built = release.join("libprobe_fmu.so");
    let dependency = release.join("deps").join("libprobe_fmu.so");
    // `cargo test` rebuilds the copy in deps/ but copies it up to release/ only when the probe
    // is built on its own, so release/ may hold a stale probe from an earlier build: take the
    // newer of the two.
    let modified = |path: &PathBuf| std::fs::metadata(path).and_then(|m| m.modified()).ok();
    match (modified(&built), modified(&dependency)) {
        (Some(up), Some(dep)) if dep > up => dependency,
        (None, Some(_)) => dependency,
        _ => built,
    }
}

/// The probe's model description, written from the same declarations its build script hashed
/// into the GUID of the library.
pub fn probe_description() -> &'static ModelDescription {
    static DESCRIPTION: OnceLock<ModelDescription> = OnceLock::new();
    DESCRIPTION.get_or_init(|| {
        let xml = fmu::fmi2::description::model_description_xml::<probe_fmu::model::Probe>()
            .unwrap_or_else(|e| panic!("the probe's model description: {e}"));
        ModelDescription::parse(&xml)
            .unwrap_or_else(|e| panic!("the probe's model description: {e}"))
    })
}

/// dlopen the probe as an importer would open an unpacked FMU (a temporary tree holds its
/// `modelDescription.xml` and an empty `resources/`).
pub fn open_probe() -> Arc<Fmu> {
    let path = probe_library();
    if !path.is_file() {
        panic!(
            "{} does not exist: run `cargo build --release -p probe-fmu` (or `cargo test \
             --release`) first (same CARGO_TARGET_DIR), or set PROBE_SO",
            path.display()
        );
    }
    let tree = std::env::temp_dir().join(format!("fmu-robust-probe-{}", std::process::id()));
    std::fs::create_dir_all(tree.join("resources")).expect("create the probe's tree");
    let xml = fmu::fmi2::description::model_description_xml::<probe_fmu::model::Probe>()
        .expect("the probe's model description");
    std::fs::write(tree.join("modelDescription.xml"), xml).expect("write the probe's XML");
    let library = Fmi2Library::load(&path).unwrap_or_else(|e| panic!("{e}"));
    Arc::new(Fmu {
        library,
        description: probe_description().clone(),
        tree,
    })
}

/// Whether `fmu` is the probe (tests that need `discardAt` / `panicAt` use it).
pub fn is_probe(fmu: &Fmu) -> bool {
    fmu.description.model_identifier == "Probe"
}

/// The Real inputs of an FMU, in declaration order.
pub fn real_inputs(fmu: &Fmu) -> Vec<ModelVariable> {
    fmu.description
        .of_causality("input")
        .filter(|v| v.ty == VariableType::Real)
        .cloned()
        .collect()
}

/// The outputs of type `ty` with their names, in the model description's order.
pub fn named_outputs_of_type(fmu: &Fmu, ty: VariableType) -> Vec<(String, u32)> {
    fmu.description
        .of_causality("output")
        .filter(|v| v.ty == ty)
        .map(|v| (v.name.clone(), v.value_reference))
        .collect()
}

/// Every value reference of type `ty` with causality `output`.
pub fn outputs_of_type(fmu: &Fmu, ty: VariableType) -> Vec<u32> {
    fmu.description
        .of_causality("output")
        .filter(|v| v.ty == ty)
        .map(|v| v.value_reference)
        .collect()
}

/// A deterministic, time-varying value for input number `index` at time `time`: its start
/// value plus a small sine that stays inside its declared range.
pub fn input_value(variable: &ModelVariable, index: usize, time: f64) -> f64 {
    let start = variable.start_real().unwrap_or(0.0);
    let span = match (variable.min, variable.max) {
        (Some(min), Some(max)) => {
            0.1 * (max - min)
                .min(2.0 * (start - min))
                .min(2.0 * (max - start))
        }
        _ => 0.01 * start.abs().max(1.0),
    };
    let omega = 1.3 + 0.7 * index as f64;
    let phase = 0.4 * index as f64;
    start + span * (omega * time + phase).sin()
}

/// From communication point `first`, set every Real input by [`input_value`] and step `count`
/// times by `step`; returns every Real output (as bits) after each step.
pub fn replay(instance: &mut Instance, step: f64, first: usize, count: usize) -> Vec<Vec<u64>> {
    let fmu = Arc::clone(instance.fmu());
    let inputs = real_inputs(&fmu);
    let outputs = outputs_of_type(&fmu, VariableType::Real);
    let mut trace = Vec::with_capacity(count);
    for index in first..first + count {
        let time = step * index as f64;
        let vrs: Vec<u32> = inputs.iter().map(|v| v.value_reference).collect();
        let values: Vec<f64> = inputs
            .iter()
            .enumerate()
            .map(|(i, v)| input_value(v, i, time))
            .collect();
        let status = instance.set_real(&vrs, &values);
        assert_eq!(
            status,
            Status::Ok,
            "inputs at t = {time}: {}",
            instance.log().dump()
        );
        let status = instance.do_step(time, step);
        assert!(
            matches!(status, Status::Ok | Status::Warning),
            "fmi2DoStep at t = {time}: {status:?}: {}",
            instance.log().dump()
        );
        let (status, values) = instance.get_real(&outputs);
        assert_eq!(status, Status::Ok, "{}", instance.log().dump());
        trace.push(values.iter().map(|v| v.to_bits()).collect());
    }
    trace
}

/// Instantiate, initialize with the start values and replay `count` steps from t = 0.
pub fn fresh_replay(fmu: &Arc<Fmu>, name: &str, step: f64, count: usize) -> Vec<Vec<u64>> {
    let mut instance = fmu.instantiate(name);
    instance.initialize(None);
    replay(&mut instance, step, 0, count)
}

/// The resident set size of this process in bytes (`/proc/self/statm`, second field, in pages).
pub fn resident_bytes() -> u64 {
    extern "C" {
        fn sysconf(name: std::ffi::c_int) -> std::ffi::c_long;
    }
    const SC_PAGESIZE: std::ffi::c_int = 30; // glibc, Linux
    let statm = std::fs::read_to_string("/proc/self/statm").expect("read /proc/self/statm");
    let pages: u64 = statm
        .split_whitespace()
        .nth(1)
        .and_then(|p| p.parse().ok())
        .expect("resident pages in /proc/self/statm");
    // SAFETY: sysconf only reads a system constant.
    let page = unsafe { sysconf(SC_PAGESIZE) };
    pages * u64::try_from(page).unwrap_or(4096)
}

/// Lower-case letters and digits only, for loose "does the message name X" checks.
pub fn letters(text: &str) -> String {
    text.chars()
        .filter(|c| c.is_ascii_alphanumeric())
        .map(|c| c.to_ascii_lowercase())
        .collect()
}
