//! The win64 binary of every FMU, as a Windows master sees it (issue 21): a C program
//! cross-compiled with mingw-w64 (tests/wine/fmu_runner.c) loads `binaries/win64/<id>.dll` with
//! LoadLibraryW under Wine and runs the default experiment, the FMU-state round trip, a reset,
//! bad arguments and an illegal call sequence; the Real outputs after the default experiment
//! must agree with the linux64 binary, run here in-process, within 1e-9 relative.
//!
//! Needs mingw-w64 and Wine (scripts/toolchains.sh installs them) and FMUs built with win64
//! (`cargo run --release -p tools -- build`, whose default includes it).
//!
//! Rough ground (issue 13): the chassis on a class-D ISO 8608 layer under Wine against linux64.
//! The layer itself is bit-identical (the serialized state the DLL made right after
//! initialization, which carries the layer's fingerprint, deserializes into the linux64 binary,
//! and the outputs read from it are the linux64 ones bit for bit where they do not go through
//! libm); the outputs after the run agree within the cross-platform tolerance, and the test
//! prints how many are bit-identical: the dynamics call `sin`, `cos`, `atan2`, `exp`, whose last
//! bits differ between msvcrt and glibc (see fmu_tests::cross_platform).
//!
//! Wine 8.0 lacks bcryptprimitives.dll, which Rust's std imports (ProcessPrng; Windows 10 and
//! later ship it): a test-only stand-in forwarding to BCryptGenRandom
//! (tests/wine/bcryptprimitives.c) is built next to the runner. It is never put into an FMU.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use std::time::Duration;

use fmu_tests::cross_platform::{
    check_runner_agrees_with_linux64, default_experiment, run_runner, runner_arguments, step_count,
    Experiment, RunnerReport,
};
use fmu_tests::description::VariableType;
use fmu_tests::{locate, Fmu, Instance, Status};

const FMUS: [&str; 3] = ["LuffingWheelLeg", "ForestryChassis", "LevelingController"];

/// The agreement with linux64: 1e-9 relative plus 1e-12 absolute (fmu_tests::cross_platform).
/// A hang guard for one runner process (the checks take seconds).
const RUNNER_TIMEOUT: Duration = Duration::from_secs(900);

const MINGW_GCC: &str = "x86_64-w64-mingw32-gcc";

fn on_path(program: &str) -> Option<PathBuf> {
    std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|dir| dir.join(program))
            .find(|path| path.is_file())
    })
}

/// `$WINE`, else `wine64` or `wine` on PATH, else Debian's /usr/lib/wine/wine64.
fn wine() -> PathBuf {
    if let Some(wine) = std::env::var_os("WINE") {
        return PathBuf::from(wine);
    }
    on_path("wine64")
        .or_else(|| on_path("wine"))
        .or_else(|| Some(PathBuf::from("/usr/lib/wine/wine64")).filter(|p| p.is_file()))
        .unwrap_or_else(|| {
            panic!(
                "Wine is not installed (Debian: wine64; `bash scripts/toolchains.sh` installs it)"
            )
        })
}

/// The build folder of the runner and the Wine prefix: next to `target/fmu`.
fn work_dir() -> PathBuf {
    locate::fmu_dir()
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| locate::workspace_root().join("target"))
        .join("wine")
}

fn compile(args: &[&str]) {
    let output = Command::new(MINGW_GCC)
        .args(args)
        .output()
        .unwrap_or_else(|e| {
            panic!(
                "cannot run {MINGW_GCC} (Debian: gcc-mingw-w64-x86-64; scripts/toolchains.sh): {e}"
            )
        });
    assert!(
        output.status.success(),
        "{MINGW_GCC} {args:?} failed:\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
}

fn wine_command(program: &Path) -> Command {
    let mut command = Command::new(wine());
    command
        .arg(program)
        .env("WINEPREFIX", work_dir().join("prefix"))
        .env("WINEDEBUG", "-all")
        // No Mono or Gecko installer dialogs while the prefix is created.
        .env("WINEDLLOVERRIDES", "mscoree,mshtml=");
    command
}

/// The runner, built once, with the stand-in bcryptprimitives.dll next to it, and a Wine prefix
/// made by running it once (three tests creating one prefix at the same time would race).
fn runner() -> &'static Path {
    static RUNNER: OnceLock<PathBuf> = OnceLock::new();
    RUNNER.get_or_init(|| {
        let dir = work_dir();
        std::fs::create_dir_all(&dir).expect("create the runner's folder");
        let sources = locate::workspace_root().join("tests").join("wine");
        let exe = dir.join("fmu_runner.exe");
        let source = |name: &str| sources.join(name).to_string_lossy().into_owned();
        compile(&[
            "-O2",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-o",
            &exe.to_string_lossy(),
            &source("fmu_runner.c"),
        ]);
        compile(&[
            "-O2",
            "-Wall",
            "-Werror",
            "-shared",
            "-o",
            &dir.join("bcryptprimitives.dll").to_string_lossy(),
            &source("bcryptprimitives.c"),
            &source("bcryptprimitives.def"),
            "-lbcrypt",
        ]);
        let usage = wine_command(&exe)
            .output()
            .expect("run the runner under Wine once");
        assert_eq!(
            usage.status.code(),
            Some(2),
            "the runner without arguments should print its usage and exit 2:\n{}",
            String::from_utf8_lossy(&usage.stderr)
        );
        exe
    })
}

/// `/a/b` as Wine's drive Z: sees it.
fn windows_path(path: &Path) -> String {
    format!("Z:{}", path.to_string_lossy().replace('/', "\\"))
}

fn run_under_wine(fmu: &Fmu, experiment: &Experiment, vrs: &[u32]) -> RunnerReport {
    run_under_wine_with(fmu, experiment, vrs, &[])
}

/// The runner under Wine with Integer start values `settings` (value reference, value).
fn run_under_wine_with(
    fmu: &Fmu,
    experiment: &Experiment,
    vrs: &[u32],
    settings: &[(u32, i32)],
) -> RunnerReport {
    let id = &fmu.description.model_identifier;
    let dll = fmu
        .tree
        .join("binaries")
        .join("win64")
        .join(format!("{id}.dll"));
    assert!(
        dll.is_file(),
        "{} is missing: build the FMUs with win64 (`cargo run --release -p tools -- build`)",
        dll.display()
    );
    let resources = format!(
        "file:///{}",
        windows_path(&fmu.tree.join("resources")).replace('\\', "/")
    );
    let mut command = wine_command(runner());
    command
        .arg(windows_path(&dll))
        .args(runner_arguments(fmu, experiment, vrs, resources));
    if !settings.is_empty() {
        let list: Vec<String> = settings.iter().map(|(vr, v)| format!("{vr}={v}")).collect();
        command.arg(list.join(","));
    }
    run_runner(id, command, RUNNER_TIMEOUT)
}

fn check_fmu(id: &str) {
    check_runner_agrees_with_linux64(id, "win64", run_under_wine);
}

#[test]
fn luffing_wheel_leg_win64_runs_under_wine_like_linux64() {
    check_fmu(FMUS[0]);
}

#[test]
fn forestry_chassis_win64_runs_under_wine_like_linux64() {
    check_fmu(FMUS[1]);
}

#[test]
fn leveling_controller_win64_runs_under_wine_like_linux64() {
    check_fmu(FMUS[2]);
}

/// The DLLs every Windows 10 (and later) host has; an FMU's DLL may import nothing else.
const WINDOWS_SYSTEM_DLLS: [&str; 9] = [
    "kernel32.dll",
    "msvcrt.dll",
    "ntdll.dll",
    "userenv.dll",
    "ws2_32.dll",
    "bcryptprimitives.dll",
    "advapi32.dll",
    "api-ms-win-core-synch-l1-2-0.dll",
    "bcrypt.dll",
];

#[test]
fn the_dlls_import_only_system_dlls_carry_the_guid_and_no_test_shim_is_packaged() {
    for id in FMUS {
        let fmu = Fmu::open(id);
        let dll = fmu
            .tree
            .join("binaries")
            .join("win64")
            .join(format!("{id}.dll"));
        let bytes = std::fs::read(&dll).unwrap_or_else(|e| panic!("{}: {e}", dll.display()));
        assert_eq!(&bytes[..2], b"MZ", "{id}: not a PE file");
        let guid = fmu.description.guid.as_bytes();
        assert!(
            bytes.windows(guid.len()).any(|w| w == guid),
            "{id}: the GUID of modelDescription.xml is not compiled into the DLL"
        );
        let output = Command::new("x86_64-w64-mingw32-objdump")
            .args(["-p", &dll.to_string_lossy()])
            .output()
            .expect("run x86_64-w64-mingw32-objdump (binutils-mingw-w64-x86-64)");
        assert!(output.status.success());
        let listing = String::from_utf8_lossy(&output.stdout);
        let imports: Vec<String> = listing
            .lines()
            .filter_map(|l| l.trim().strip_prefix("DLL Name:"))
            .map(|name| name.trim().to_ascii_lowercase())
            .collect();
        assert!(!imports.is_empty(), "{id}: objdump found no imports");
        let foreign: Vec<&String> = imports
            .iter()
            .filter(|name| !WINDOWS_SYSTEM_DLLS.contains(&name.as_str()))
            .collect();
        assert!(
            foreign.is_empty(),
            "{id}: the DLL imports non-system DLLs {foreign:?} (all: {imports:?})"
        );
        for entry in std::fs::read_dir(dll.parent().expect("binaries/win64")).expect("list win64") {
            let name = entry.expect("entry").file_name();
            assert_eq!(
                name.to_string_lossy(),
                format!("{id}.dll"),
                "{id}: binaries/win64 holds more than the FMU's DLL"
            );
        }
        println!("{id}.dll imports {}", imports.join(", "));
    }
}

/// The rough-ground run: class D (`terrain.roughness.class` = 4), the default seed, over the
/// first `ROUGH_SECONDS` of the default experiment (the chassis drives 0.42 m of rough ground,
/// in about 20 s of Wine).
const ROUGH_CLASS_D: i32 = 4;
const ROUGH_SECONDS: f64 = 1.0;

/// A linux64 instance of `fmu` with `settings` set in Initialization Mode, initialized for
/// `experiment` (which starts at 0, as the chassis' DefaultExperiment).
fn linux64_initialized(
    fmu: &std::sync::Arc<Fmu>,
    experiment: &Experiment,
    settings: &[(u32, i32)],
) -> Instance {
    assert_eq!(experiment.start, 0.0);
    let mut instance = fmu.instantiate("linux64 rough ground");
    instance.initialize_with(Some(experiment.stop), |instance| {
        for (vr, value) in settings {
            assert_eq!(instance.set_integer(&[*vr], &[*value]), Status::Ok);
        }
    });
    instance
}

/// Names of the outputs whose bits differ, with both values.
fn differing(names: &[String], linux: &[f64], windows: &[f64]) -> Vec<String> {
    names
        .iter()
        .zip(linux.iter().zip(windows))
        .filter(|(_, (l, w))| l.to_bits() != w.to_bits())
        .map(|(name, (l, w))| format!("{name}: linux64 {l:e}, win64 {w:e}"))
        .collect()
}

#[test]
fn rough_ground_class_d_chassis_win64_against_linux64() {
    let fmu = Fmu::open(FMUS[1]);
    let default = default_experiment(&fmu);
    let experiment = Experiment {
        start: default.start,
        stop: default.start + ROUGH_SECONDS,
        step: default.step,
    };
    let class = fmu
        .description
        .variable("terrain.roughness.class")
        .expect("terrain.roughness.class");
    let settings = [(class.value_reference, ROUGH_CLASS_D)];
    let (names, vrs): (Vec<String>, Vec<u32>) = fmu
        .description
        .of_causality("output")
        .filter(|v| v.ty == VariableType::Real)
        .map(|v| (v.name.clone(), v.value_reference))
        .unzip();

    let report = run_under_wine_with(&fmu, &experiment, &vrs, &settings);
    for (name, result) in &report.checks {
        assert_eq!(result, "ok", "rough ground under Wine: check {name}");
    }
    assert!(
        !report.initial_state.is_empty(),
        "the runner printed no initial state"
    );

    // The layer: the DLL's state after initialization is accepted by the linux64 binary, which
    // rebuilds the layer from the parameters in the state and refuses a state whose layer
    // fingerprint differs (tests/tests/terrain_state.rs); read from it, the outputs are those
    // of linux64's own initialization.
    let mut native = linux64_initialized(&fmu, &experiment, &settings);
    let (status, initial_native) = native.get_real(&vrs);
    assert_eq!(status, Status::Ok);
    let mut restored = linux64_initialized(&fmu, &experiment, &settings);
    let (status, state) = restored.deserialize(&report.initial_state);
    assert_eq!(
        status,
        Status::Ok,
        "the win64 state (class-D layer) is refused by linux64: {}",
        restored.log().dump()
    );
    assert_eq!(restored.set_fmu_state(state), Status::Ok);
    let (status, initial_windows) = restored.get_real(&vrs);
    assert_eq!(status, Status::Ok);
    let initial_differences = differing(&names, &initial_native, &initial_windows);
    println!(
        "rough ground class D: win64 initial state accepted by linux64 (layer fingerprint equal); \
         {} of {} Real outputs after initialization bit-identical",
        names.len() - initial_differences.len(),
        names.len()
    );
    for line in &initial_differences {
        println!("  after initialization: {line}");
    }

    // The run: the same steps natively.
    for i in 0..step_count(&experiment) {
        let time = experiment.start + f64::from(i) * experiment.step;
        assert_eq!(
            native.do_step(time, experiment.step),
            Status::Ok,
            "{}",
            native.log().dump()
        );
    }
    let (status, final_native) = native.get_real(&vrs);
    assert_eq!(status, Status::Ok);
    let final_differences = differing(&names, &final_native, &report.outputs);
    println!(
        "rough ground class D after {ROUGH_SECONDS} s: {} of {} Real outputs bit-identical",
        names.len() - final_differences.len(),
        names.len()
    );
    let mut worst = (0.0_f64, String::new());
    for ((name, l), w) in names.iter().zip(&final_native).zip(&report.outputs) {
        let relative = (l - w).abs() / l.abs().max(w.abs()).max(1e-300);
        if l.abs().max(w.abs()) >= 1e-6 && relative > worst.0 {
            worst = (relative, name.clone());
        }
    }
    println!(
        "  worst relative difference (outputs >= 1e-6): {:.3e} ({})",
        worst.0, worst.1
    );
    for (name, (l, w)) in names.iter().zip(final_native.iter().zip(&report.outputs)) {
        assert!(
            (l - w).abs() <= 1e-9 * l.abs().max(w.abs()) + 1e-12,
            "rough ground class D: {name} differs beyond 1e-9 relative: linux64 {l:e}, win64 {w:e}"
        );
    }
}
