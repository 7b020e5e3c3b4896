//! The win64 binary of every FMU, as a Windows master sees it (issue 21): a C program
//! cross-compiled with mingw-w64 (tests/wine/fmu_runner.c) loads `binaries/win64/<id>.dll` with
//! LoadLibraryW under Wine and runs the default experiment, the FMU-state round trip, a reset,
//! bad arguments and an illegal call sequence; the Real outputs after the default experiment
//! must agree with the linux64 binary, run here in-process, within 1e-9 relative.
//!
//! Needs mingw-w64 and Wine (scripts/toolchains.sh installs them) and FMUs built with win64
//! (`cargo run --release -p tools -- build`, whose default includes it).
//!
//! Wine 8.0 lacks bcryptprimitives.dll, which Rust's std imports (ProcessPrng; Windows 10 and
//! later ship it): a test-only stand-in forwarding to BCryptGenRandom
//! (tests/wine/bcryptprimitives.c) is built next to the runner. It is never put into an FMU.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use fmu_tests::description::VariableType;
use fmu_tests::{locate, Fmu, Status};

const FMUS: [&str; 3] = ["LuffingWheelLeg", "ForestryChassis", "LevelingController"];

/// The agreement issue 21 asks of linux64 and win64 after the default experiment.
const RELATIVE_TOLERANCE: f64 = 1e-9;
/// The absolute part of the agreement, in SI units (1 pm, 1 prad, 1 pm/s², 1 pN): after 15 s the
/// chassis has settled, and its accelerations and vertical velocities are round-off residuals of
/// 1e-10 .. 1e-9 whose last digits depend on the platform's libm (msvcrt's and glibc's `sin`,
/// `atan2`, `exp` differ in the last bit); relative to themselves those differ by up to 5e-5.
/// Two values agree when |a − b| ≤ 1e-9·max(|a|, |b|) + 1e-12, as numpy's `isclose` counts it.
const ABSOLUTE_TOLERANCE: f64 = 1e-12;
/// Outputs at least this large (SI) are "significant": the worst relative difference is reported
/// over these; smaller ones are residuals, reported by their absolute difference.
const SIGNIFICANT: f64 = 1e-6;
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

struct Experiment {
    start: f64,
    stop: f64,
    step: f64,
}

fn default_experiment(fmu: &Fmu) -> Experiment {
    let element = fmu
        .description
        .root
        .child("DefaultExperiment")
        .expect("every FMU declares a DefaultExperiment");
    let read = |name: &str| element.attribute(name).and_then(|v| v.parse::<f64>().ok());
    Experiment {
        start: read("startTime").unwrap_or(0.0),
        stop: read("stopTime").expect("DefaultExperiment stopTime"),
        step: read("stepSize").expect("DefaultExperiment stepSize"),
    }
}

/// The step count both runs use (the runner rounds the same way).
fn step_count(experiment: &Experiment) -> u32 {
    ((experiment.stop - experiment.start) / experiment.step + 0.5) as u32
}

/// The Real outputs after the default experiment, through the linux64 `.so` in this process.
fn linux64_outputs(fmu: &std::sync::Arc<Fmu>, experiment: &Experiment, vrs: &[u32]) -> Vec<f64> {
    let mut instance = fmu.instantiate("linux64 reference");
    assert_eq!(
        instance.setup_experiment(None, experiment.start, Some(experiment.stop)),
        Status::Ok
    );
    assert_eq!(instance.enter_initialization_mode(), Status::Ok);
    assert_eq!(instance.exit_initialization_mode(), Status::Ok);
    for i in 0..step_count(experiment) {
        let time = experiment.start + f64::from(i) * experiment.step;
        assert_eq!(
            instance.do_step(time, experiment.step),
            Status::Ok,
            "{}",
            instance.log().dump()
        );
    }
    let (status, values) = instance.get_real(vrs);
    assert_eq!(status, Status::Ok);
    values
}

/// What the runner printed.
struct RunnerReport {
    version: String,
    outputs: Vec<f64>,
    checks: Vec<(String, String)>,
}

fn run_under_wine(fmu: &Fmu, experiment: &Experiment, vrs: &[u32]) -> RunnerReport {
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
    let references: Vec<String> = vrs.iter().map(u32::to_string).collect();
    let resources = format!(
        "file:///{}",
        windows_path(&fmu.tree.join("resources")).replace('\\', "/")
    );
    let mut child = wine_command(runner())
        .args([
            windows_path(&dll),
            fmu.description.guid.clone(),
            resources,
            format!("{:e}", experiment.start),
            format!("{:e}", experiment.stop),
            format!("{:e}", experiment.step),
            references.join(","),
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the runner under Wine");
    let started = Instant::now();
    while child.try_wait().expect("wait for the runner").is_none() {
        if started.elapsed() > RUNNER_TIMEOUT {
            let _ = child.kill();
            panic!("{id}: the runner did not finish in {RUNNER_TIMEOUT:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let output = child.wait_with_output().expect("the runner's output");
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    let mut report = RunnerReport {
        version: String::new(),
        outputs: Vec::new(),
        checks: Vec::new(),
    };
    for line in stdout.lines().map(str::trim_end) {
        if let Some(version) = line.strip_prefix("version ") {
            report.version = version.to_owned();
        } else if let Some(values) = line.strip_prefix("outputs") {
            report.outputs = values
                .split_whitespace()
                .map(|hex| {
                    u64::from_str_radix(hex, 16)
                        .map(f64::from_bits)
                        .unwrap_or_else(|e| panic!("{id}: bad output bits {hex:?}: {e}"))
                })
                .collect();
        } else if let Some(check) = line.strip_prefix("check ") {
            let (name, result) = check.split_once(' ').unwrap_or((check, ""));
            report.checks.push((name.to_owned(), result.to_owned()));
        }
    }
    assert!(
        output.status.success(),
        "{id}: the runner failed ({}):\n{stdout}\n{stderr}",
        output.status
    );
    report
}

fn relative_difference(a: f64, b: f64) -> f64 {
    let scale = a.abs().max(b.abs());
    if scale == 0.0 {
        0.0
    } else {
        (a - b).abs() / scale
    }
}

fn agree(a: f64, b: f64) -> bool {
    (a - b).abs() <= RELATIVE_TOLERANCE * a.abs().max(b.abs()) + ABSOLUTE_TOLERANCE
}

fn check_fmu(id: &str) {
    let fmu = Fmu::open(id);
    let experiment = default_experiment(&fmu);
    let outputs: Vec<(String, u32)> = fmu
        .description
        .of_causality("output")
        .filter(|v| v.ty == VariableType::Real)
        .map(|v| (v.name.clone(), v.value_reference))
        .collect();
    assert!(!outputs.is_empty(), "{id} has no Real outputs");
    let vrs: Vec<u32> = outputs.iter().map(|o| o.1).collect();

    let report = run_under_wine(&fmu, &experiment, &vrs);
    assert_eq!(report.version, "2.0", "{id}: fmi2GetVersion under Wine");
    let names: Vec<&str> = report.checks.iter().map(|c| c.0.as_str()).collect();
    assert_eq!(
        names,
        [
            "default",
            "state",
            "reset",
            "bad_arguments",
            "illegal_sequence"
        ],
        "{id}: the runner's checks"
    );
    for (name, result) in &report.checks {
        assert_eq!(result, "ok", "{id}: check {name}");
    }
    assert_eq!(report.outputs.len(), vrs.len(), "{id}: output count");

    let linux = linux64_outputs(&fmu, &experiment, &vrs);
    let compared: Vec<(&str, f64, f64)> = outputs
        .iter()
        .zip(linux.iter().zip(&report.outputs))
        .map(|((name, _), (l, w))| {
            assert!(l.is_finite() && w.is_finite(), "{id}: {name} = {l} / {w}");
            (name.as_str(), *l, *w)
        })
        .collect();
    let worst_by = |significant: bool, measure: fn(f64, f64) -> f64| {
        compared
            .iter()
            .filter(|(_, l, w)| (l.abs().max(w.abs()) >= SIGNIFICANT) == significant)
            .map(|(name, l, w)| (measure(*l, *w), *name, *l, *w))
            .max_by(|a, b| a.0.total_cmp(&b.0))
    };
    let worst_relative = worst_by(true, relative_difference);
    let worst_residual = worst_by(false, |l, w| (l - w).abs());
    let identical = compared
        .iter()
        .filter(|(_, l, w)| l.to_bits() == w.to_bits())
        .count();
    println!(
        "{id}: {} steps of {} s; {} Real outputs, {identical} bit-identical on linux64 and win64",
        step_count(&experiment),
        experiment.step,
        vrs.len(),
    );
    if let Some((difference, name, l, w)) = worst_relative {
        println!(
            "  worst relative difference of the outputs >= {SIGNIFICANT:e}: {difference:.3e} \
             ({name}: linux64 {l:e}, win64 {w:e})"
        );
    }
    if let Some((difference, name, l, w)) = worst_residual {
        println!(
            "  worst absolute difference of the outputs < {SIGNIFICANT:e}: {difference:.3e} \
             ({name}: linux64 {l:e}, win64 {w:e}, relative {:.3e})",
            relative_difference(l, w)
        );
    }
    let disagreeing: Vec<String> = compared
        .iter()
        .filter(|(_, l, w)| !agree(*l, *w))
        .map(|(name, l, w)| format!("{name}: linux64 {l:e}, win64 {w:e}"))
        .collect();
    assert!(
        disagreeing.is_empty(),
        "{id}: outputs differ by more than 1e-9 relative + 1e-12 between linux64 and win64:\n{}",
        disagreeing.join("\n")
    );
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
