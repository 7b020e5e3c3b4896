//! The aarch64-linux binary of every FMU, as a master on 64-bit Arm Linux sees it (issue 21): the
//! C master tests/wine/fmu_runner.c, cross-compiled for aarch64 with zig's C compiler against
//! glibc 2.17, loads `binaries/aarch64-linux/<id>.so` with dlopen under qemu-user
//! (`qemu-aarch64 -L /usr/aarch64-linux-gnu`, the dynamic loader and glibc of Debian's
//! libc6-arm64-cross) and runs the default experiment, the FMU-state round trip, a reset, bad
//! arguments and an illegal call sequence; the Real outputs after the default experiment must
//! agree with the linux64 binary, run here in-process, by the rule the win64 test uses.
//!
//! Needs zig (ziglang in .venv), qemu-user and libc6-arm64-cross (scripts/toolchains.sh installs
//! them) and FMUs built with aarch64-linux (`cargo run --release -p tools -- build`, whose default
//! includes it).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use std::time::Duration;

use fmu_tests::cross_platform::{
    check_runner_agrees_with_linux64, run_runner, runner_arguments, Experiment, RunnerReport,
};
use fmu_tests::{locate, Fmu};

const FMUS: [&str; 3] = ["LuffingWheelLeg", "ForestryChassis", "LevelingController"];

/// The agreement with linux64 is the win64 test's rule (fmu_tests::cross_platform): both Linux
/// binaries call glibc's libm, so they usually agree to the bit.
/// A hang guard for one runner process (under emulation the checks take tens of seconds).
const RUNNER_TIMEOUT: Duration = Duration::from_secs(1800);

/// The glibc of the runner and the newest symbol version the FMU's `.so` may need.
const GLIBC_BASELINE: (u32, u32) = (2, 17);

fn on_path(program: &str) -> Option<PathBuf> {
    std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|dir| dir.join(program))
            .find(|path| path.is_file())
    })
}

/// `$QEMU_AARCH64`, else `qemu-aarch64` on PATH (Debian: qemu-user).
fn qemu() -> PathBuf {
    std::env::var_os("QEMU_AARCH64")
        .map(PathBuf::from)
        .or_else(|| on_path("qemu-aarch64"))
        .unwrap_or_else(|| {
            panic!(
                "qemu-aarch64 is not installed (Debian: qemu-user; `bash scripts/toolchains.sh` \
                 installs it)"
            )
        })
}

/// The aarch64 sysroot qemu loads the dynamic loader and glibc from: `$AARCH64_SYSROOT`, else
/// Debian's /usr/aarch64-linux-gnu (libc6-arm64-cross).
fn sysroot() -> PathBuf {
    let root = std::env::var_os("AARCH64_SYSROOT")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/usr/aarch64-linux-gnu"));
    assert!(
        root.join("lib").join("ld-linux-aarch64.so.1").exists(),
        "{} has no lib/ld-linux-aarch64.so.1 (Debian: libc6-arm64-cross; \
         `bash scripts/toolchains.sh` installs it)",
        root.display()
    );
    root
}

/// zig's C compiler: `zig` on PATH, else `python -m ziglang` from .venv (scripts/toolchains.sh).
fn zig_cc() -> Command {
    if on_path("zig").is_some() {
        let mut command = Command::new("zig");
        command.arg("cc");
        return command;
    }
    let python = locate::workspace_root()
        .join(".venv")
        .join("bin")
        .join("python");
    let mut command = Command::new(python);
    command.args(["-m", "ziglang", "cc"]);
    command
}

/// The build folder of the runner: next to `target/fmu`.
fn work_dir() -> PathBuf {
    locate::fmu_dir()
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| locate::workspace_root().join("target"))
        .join("aarch64")
}

fn qemu_command(program: &Path) -> Command {
    let mut command = Command::new(qemu());
    command.arg("-L").arg(sysroot()).arg(program);
    command
}

/// The runner, built once for aarch64 with glibc 2.17, and run once without arguments.
fn runner() -> &'static Path {
    static RUNNER: OnceLock<PathBuf> = OnceLock::new();
    RUNNER.get_or_init(|| {
        let dir = work_dir();
        std::fs::create_dir_all(&dir).expect("create the runner's folder");
        let source = locate::workspace_root()
            .join("tests")
            .join("wine")
            .join("fmu_runner.c");
        let exe = dir.join("fmu_runner");
        let target = format!(
            "aarch64-linux-gnu.{}.{}",
            GLIBC_BASELINE.0, GLIBC_BASELINE.1
        );
        let output = zig_cc()
            .args([
                "-target", &target, "-O2", "-Wall", "-Wextra", "-Werror", "-o",
            ])
            .arg(&exe)
            .arg(&source)
            .arg("-ldl")
            .output()
            .unwrap_or_else(|e| {
                panic!("cannot run zig cc (ziglang in .venv; scripts/toolchains.sh): {e}")
            });
        assert!(
            output.status.success(),
            "zig cc for {target} failed:\n{}",
            String::from_utf8_lossy(&output.stderr)
        );
        let usage = qemu_command(&exe)
            .output()
            .expect("run the runner under qemu once");
        assert_eq!(
            usage.status.code(),
            Some(2),
            "the runner without arguments should print its usage and exit 2:\n{}",
            String::from_utf8_lossy(&usage.stderr)
        );
        exe
    })
}

fn library(fmu: &Fmu) -> PathBuf {
    let id = &fmu.description.model_identifier;
    let so = fmu
        .tree
        .join("binaries")
        .join("aarch64-linux")
        .join(format!("{id}.so"));
    assert!(
        so.is_file(),
        "{} is missing: build the FMUs with aarch64-linux (`cargo run --release -p tools -- build`)",
        so.display()
    );
    so
}

fn run_under_qemu(fmu: &Fmu, experiment: &Experiment, vrs: &[u32]) -> RunnerReport {
    let resources = format!("file://{}", fmu.tree.join("resources").display());
    let mut command = qemu_command(runner());
    command
        .arg(library(fmu))
        .args(runner_arguments(fmu, experiment, vrs, resources));
    run_runner(&fmu.description.model_identifier, command, RUNNER_TIMEOUT)
}

fn check_fmu(id: &str) {
    check_runner_agrees_with_linux64(id, "aarch64-linux", run_under_qemu);
}

#[test]
fn luffing_wheel_leg_aarch64_runs_under_qemu_like_linux64() {
    check_fmu(FMUS[0]);
}

#[test]
fn forestry_chassis_aarch64_runs_under_qemu_like_linux64() {
    check_fmu(FMUS[1]);
}

#[test]
fn leveling_controller_aarch64_runs_under_qemu_like_linux64() {
    check_fmu(FMUS[2]);
}

fn readelf(args: &[&str], file: &Path) -> String {
    let output = Command::new("readelf")
        .args(args)
        .arg(file)
        .output()
        .expect("run readelf (binutils)");
    assert!(
        output.status.success(),
        "readelf {args:?} {}: {}",
        file.display(),
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8_lossy(&output.stdout).into_owned()
}

/// The `GLIBC_x.y[.z]` versions a readelf listing names, as (major, minor).
fn glibc_versions(listing: &str) -> Vec<(u32, u32)> {
    listing
        .split(|c: char| c.is_whitespace() || c == '(' || c == ')' || c == '@')
        .filter_map(|word| word.strip_prefix("GLIBC_"))
        .filter_map(|version| {
            let mut parts = version.split('.').map(|p| p.parse::<u32>().ok());
            Some((parts.next()??, parts.next()??))
        })
        .collect()
}

#[test]
fn glibc_versions_are_read_from_readelf_lines() {
    let listing = "  0x0010:   Name: GLIBC_2.17  Flags: none  Version: 3\n\
                   12: 0000000000000000  0 FUNC GLOBAL DEFAULT UND memcpy@GLIBC_2.34 (4)\n\
                   13: 0000000000000000  0 FUNC GLOBAL DEFAULT UND x@GLIBC_PRIVATE\n";
    assert_eq!(glibc_versions(listing), [(2, 17), (2, 34)]);
}

/// The libraries every aarch64 glibc system has; an FMU's `.so` may need nothing else.
const SYSTEM_LIBRARIES: [&str; 7] = [
    "libc.so.6",
    "libm.so.6",
    "libdl.so.2",
    "libpthread.so.0",
    "librt.so.1",
    "libgcc_s.so.1",
    "ld-linux-aarch64.so.1",
];

#[test]
fn the_libraries_are_aarch64_elf_need_glibc_2_17_and_carry_the_guid() {
    for id in FMUS {
        let fmu = Fmu::open(id);
        let so = library(&fmu);
        let header = readelf(&["-h"], &so);
        let machine = header
            .lines()
            .find_map(|l| l.trim().strip_prefix("Machine:"))
            .map(str::trim)
            .unwrap_or("");
        assert_eq!(machine, "AArch64", "{id}: ELF machine");
        assert!(header.contains("ELF64"), "{id}: not a 64-bit ELF");
        assert!(header.contains("DYN"), "{id}: not a shared object");

        let versions = readelf(&["-W", "-V"], &so);
        let glibc = glibc_versions(&versions);
        let newest = glibc
            .iter()
            .max()
            .unwrap_or_else(|| panic!("{id}: readelf -V lists no GLIBC_ versions"));
        assert!(
            *newest <= GLIBC_BASELINE,
            "{id}.so needs glibc {}.{} (newer than {}.{}):\n{versions}",
            newest.0,
            newest.1,
            GLIBC_BASELINE.0,
            GLIBC_BASELINE.1
        );

        let dynamic = readelf(&["-W", "-d"], &so);
        let needed: Vec<&str> = dynamic
            .lines()
            .filter(|l| l.contains("(NEEDED)"))
            .filter_map(|l| l.split('[').nth(1)?.split(']').next())
            .collect();
        assert!(!needed.is_empty(), "{id}: readelf -d lists no NEEDED");
        let foreign: Vec<&&str> = needed
            .iter()
            .filter(|name| !SYSTEM_LIBRARIES.contains(name))
            .collect();
        assert!(
            foreign.is_empty(),
            "{id}: needs {foreign:?} (all: {needed:?})"
        );

        let bytes = std::fs::read(&so).unwrap_or_else(|e| panic!("{}: {e}", so.display()));
        let guid = fmu.description.guid.as_bytes();
        assert!(
            bytes.windows(guid.len()).any(|w| w == guid),
            "{id}: the GUID of modelDescription.xml is not compiled into the library"
        );
        for entry in std::fs::read_dir(so.parent().expect("binaries/aarch64-linux"))
            .expect("list aarch64-linux")
        {
            let name = entry.expect("entry").file_name();
            assert_eq!(
                name.to_string_lossy(),
                format!("{id}.so"),
                "{id}: binaries/aarch64-linux holds more than the FMU's library"
            );
        }
        println!(
            "{id}.so: AArch64, newest GLIBC_{}.{}, needs {}",
            newest.0,
            newest.1,
            needed.join(", ")
        );
    }
}
