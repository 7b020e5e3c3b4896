//! The compilers that build each platform's FMU libraries, as found on this machine, and the
//! release build with them (README "Platforms", docs/testing.md "Platforms").
//!
//! * linux64: `cargo zigbuild --target x86_64-unknown-linux-gnu.2.17` links against zig's glibc
//!   2.17 stubs, so the `.so` needs no glibc symbol newer than 2.17 (manylinux2014) although
//!   Rust's std, built for this host's glibc, would otherwise pull in `pthread_key_create@2.34`.
//!   Without cargo-zigbuild or zig the build falls back to plain cargo and says so: that `.so`
//!   runs only where this host's glibc (or a newer one) is.
//! * win64: Debian's Rust (`/usr/bin/rustc`, `/usr/bin/cargo`, with std's sources) builds std for
//!   `x86_64-pc-windows-gnu` itself (`-Zbuild-std`), linked by mingw-w64's gcc: rustup cannot
//!   download other targets' std here, and Debian ships no prebuilt Windows std.
//! * aarch64-linux: the same Debian Rust building std for `aarch64-unknown-linux-gnu`, run through
//!   cargo-zigbuild (`--target aarch64-unknown-linux-gnu.2.17`) so that zig links it against
//!   glibc 2.17 like linux64.

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use crate::cargo::Workspace;
use crate::platforms::Platform;

/// The glibc every linux binary is linked against (manylinux2014).
pub const GLIBC_BASELINE: &str = "2.17";

/// What installs the missing pieces (the project's scripts do it on a fresh machine).
const INSTALL_HINT: &str =
    "`bash scripts/test.sh` installs them, or `bash scripts/toolchains.sh` alone";

/// The cargo that runs us (`cargo run` sets `CARGO`), else the one on `PATH`.
fn host_cargo() -> OsString {
    std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into())
}

/// Whether `program args` runs and exits 0 (its output is discarded).
fn runs(program: &Path, args: &[&str]) -> bool {
    Command::new(program)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// `program` as found on `PATH` (or as given, if it is a path).
fn on_path(program: &str) -> Option<PathBuf> {
    let candidate = Path::new(program);
    if candidate.components().count() > 1 {
        return candidate.is_file().then(|| candidate.to_owned());
    }
    std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|dir| dir.join(program))
            .find(|path| path.is_file())
    })
}

/// How zig is reached: a `zig` on `PATH`, or the PyPI package `ziglang` in a Python.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Zig {
    OnPath,
    /// `python -m ziglang` (cargo-zigbuild is told this Python with `CARGO_ZIGBUILD_PYTHON_PATH`).
    Python(PathBuf),
}

/// How the linux64 libraries are built.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LinuxBuild {
    Zigbuild(Zig),
    /// Plain `cargo build`; the reason zigbuild could not be used.
    PlainCargo(String),
}

/// zig: on `PATH`, else `ziglang` in the project's virtualenv `.venv` (where scripts/test.sh
/// installs it), else in the `python3` on `PATH`.
fn find_zig(workspace: &Workspace) -> Option<Zig> {
    if on_path("zig").is_some_and(|zig| runs(&zig, &["version"])) {
        return Some(Zig::OnPath);
    }
    let venv_python = workspace.root.join(".venv").join("bin").join("python");
    [Some(venv_python), on_path("python3")]
        .into_iter()
        .flatten()
        .find(|python| runs(python, &["-m", "ziglang", "version"]))
        .map(Zig::Python)
}

/// Whether cargo-zigbuild and zig are there; if not, why.
pub fn linux_build(workspace: &Workspace) -> LinuxBuild {
    if !runs(Path::new(&host_cargo()), &["zigbuild", "--help"]) {
        return LinuxBuild::PlainCargo(format!(
            "cargo-zigbuild is not installed (`cargo install --locked cargo-zigbuild`; {INSTALL_HINT})"
        ));
    }
    match find_zig(workspace) {
        Some(zig) => LinuxBuild::Zigbuild(zig),
        None => LinuxBuild::PlainCargo(format!(
            "zig is not installed (neither `zig` on PATH nor the PyPI package ziglang in .venv or \
             python3; {INSTALL_HINT})"
        )),
    }
}

/// Debian's Rust for the targets that build their own std (`-Zbuild-std`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BuildStdToolchain {
    pub rustc: PathBuf,
    pub cargo: PathBuf,
    /// What links the target's libraries.
    pub linker: CrossLinker,
}

/// The linker of a build-std target.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CrossLinker {
    /// A C compiler that links for the target (mingw-w64's gcc for win64).
    Gcc(PathBuf),
    /// cargo-zigbuild with zig, linking against zig's glibc 2.17 stubs (aarch64-linux):
    /// Debian's `aarch64-linux-gnu-gcc` links against its own glibc 2.36 and would lose the
    /// manylinux2014 baseline.
    Zigbuild { cargo_zigbuild: PathBuf, zig: Zig },
}

/// The C compiler that links `platform`'s libraries, where one does.
fn gcc_linker_name(platform: Platform) -> Option<&'static str> {
    match platform {
        Platform::Win64 => Some("x86_64-w64-mingw32-gcc"),
        Platform::Linux64 | Platform::Aarch64Linux => None,
    }
}

/// The packages of the toolchain of `platform` (Debian's, unless said otherwise).
pub fn packages(platform: Platform) -> &'static str {
    match platform {
        Platform::Win64 => "rustc-web cargo-web rust-web-src gcc-mingw-w64-x86-64",
        Platform::Aarch64Linux => {
            "rustc-web cargo-web rust-web-src, plus cargo-zigbuild (crates.io) and ziglang (PyPI)"
        }
        Platform::Linux64 => "(none: rustup's stable toolchain, cargo-zigbuild and ziglang)",
    }
}

/// The `cargo-zigbuild` executable: on `PATH`, else in `$CARGO_HOME/bin` (`~/.cargo/bin`), where
/// `cargo install` puts it.
fn find_cargo_zigbuild() -> Option<PathBuf> {
    let cargo_home = std::env::var_os("CARGO_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|home| PathBuf::from(home).join(".cargo")));
    on_path("cargo-zigbuild")
        .or_else(|| cargo_home.map(|home| home.join("bin").join("cargo-zigbuild")))
        .filter(|path| runs(path, &["--version"]))
}

/// Debian's rustc and cargo (`FMU_BUILD_STD_RUSTC` / `FMU_BUILD_STD_CARGO` override them), std's
/// sources in that rustc's sysroot, and the target's linker; or what is missing.
pub fn build_std_toolchain(
    workspace: &Workspace,
    platform: Platform,
) -> Result<BuildStdToolchain, String> {
    let chosen = |variable: &str, default: &str| {
        std::env::var_os(variable)
            .map(PathBuf::from)
            .unwrap_or_else(|| PathBuf::from(default))
    };
    let rustc = chosen("FMU_BUILD_STD_RUSTC", "/usr/bin/rustc");
    let cargo = chosen("FMU_BUILD_STD_CARGO", "/usr/bin/cargo");
    let mut missing = Vec::new();
    if !runs(&rustc, &["--version"]) {
        missing.push(format!("{} (Debian package rustc-web)", rustc.display()));
    }
    if !runs(&cargo, &["--version"]) {
        missing.push(format!("{} (cargo-web)", cargo.display()));
    }
    if missing.is_empty() {
        let sysroot = Command::new(&rustc)
            .args(["--print", "sysroot"])
            .output()
            .ok()
            .map(|o| PathBuf::from(String::from_utf8_lossy(&o.stdout).trim()));
        let has_sources = sysroot.as_ref().is_some_and(|root| {
            root.join("lib/rustlib/src/rust/library/Cargo.lock")
                .is_file()
        });
        if !has_sources {
            missing.push("std's sources in rustc's sysroot (rust-web-src)".to_owned());
        }
    }
    let linker = match gcc_linker_name(platform) {
        Some(name) => {
            let found = on_path(name).map(CrossLinker::Gcc);
            if found.is_none() {
                missing.push(format!("{name} on PATH"));
            }
            found
        }
        None => {
            let cargo_zigbuild = find_cargo_zigbuild();
            if cargo_zigbuild.is_none() {
                missing.push("cargo-zigbuild (`cargo install --locked cargo-zigbuild`)".to_owned());
            }
            let zig = find_zig(workspace);
            if zig.is_none() {
                missing.push(
                    "zig (neither `zig` on PATH nor the PyPI package ziglang in .venv or python3)"
                        .to_owned(),
                );
            }
            cargo_zigbuild
                .zip(zig)
                .map(|(cargo_zigbuild, zig)| CrossLinker::Zigbuild {
                    cargo_zigbuild,
                    zig,
                })
        }
    };
    match linker {
        Some(linker) if missing.is_empty() => Ok(BuildStdToolchain {
            rustc,
            cargo,
            linker,
        }),
        _ => Err(format!(
            "the {platform} toolchain is missing: {} (install: {}; {INSTALL_HINT}); \
             `tools build --platforms linux64` builds the Linux x86-64 binaries only",
            missing.join(", "),
            packages(platform)
        )),
    }
}

/// A built library and how it was made.
#[derive(Debug, Clone)]
pub struct Built {
    /// The cargo output folder holding `platform.cdylib_file(crate)` for every crate built.
    pub dir: PathBuf,
    /// The command, as shown to the user.
    pub command: String,
}

fn run(mut command: Command, shown: String) -> Result<(), String> {
    eprintln!("running `{shown}`");
    let status = command
        .status()
        .map_err(|e| format!("cannot run `{shown}`: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!(
            "`{shown}` failed ({status}); the compiler's messages are above"
        ))
    }
}

fn package_args(packages: &[&str]) -> Vec<String> {
    packages
        .iter()
        .flat_map(|p| ["-p".to_owned(), (*p).to_owned()])
        .collect()
}

/// Build the release cdylibs of `packages` for linux64, the way `how` says.
pub fn build_linux64(
    workspace: &Workspace,
    packages: &[&str],
    how: &LinuxBuild,
) -> Result<Built, String> {
    let mut command = Command::new(host_cargo());
    command.current_dir(&workspace.root);
    let target = Platform::Linux64.rust_target();
    let (mut args, dir) = match how {
        LinuxBuild::Zigbuild(zig) => {
            if let Zig::Python(python) = zig {
                command.env("CARGO_ZIGBUILD_PYTHON_PATH", python);
            }
            // zig's compiled glibc stubs and compiler-rt stay in its default cache
            // (~/.cache/zig), outside the clone: built once per machine, reused by CI's runs.
            (
                vec![
                    "zigbuild".to_owned(),
                    "--release".to_owned(),
                    "--target".to_owned(),
                    format!("{target}.{GLIBC_BASELINE}"),
                ],
                workspace.target_dir.join(target).join("release"),
            )
        }
        LinuxBuild::PlainCargo(_) => (
            vec!["build".to_owned(), "--release".to_owned()],
            workspace.target_dir.join("release"),
        ),
    };
    args.extend(package_args(packages));
    command.args(&args);
    let shown = format!("cargo {}", args.join(" "));
    run(command, shown.clone())?;
    Ok(Built {
        dir,
        command: shown,
    })
}

/// Where the build-std builds go: `FMU_CROSS_TARGET_DIR` if set (CI points it at a cache outside
/// the fresh clone, so that std and the dependencies for the other targets are built once per
/// machine, not once per run), else cargo's target directory.
pub fn cross_target_dir(workspace: &Workspace) -> PathBuf {
    std::env::var_os("FMU_CROSS_TARGET_DIR")
        .filter(|dir| !dir.is_empty())
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace.target_dir.clone())
}

/// Build the release cdylibs of `packages` for `platform` with Debian's Rust, building std too.
pub fn build_with_std(
    workspace: &Workspace,
    packages: &[&str],
    platform: Platform,
    toolchain: &BuildStdToolchain,
) -> Result<Built, String> {
    let target = platform.rust_target();
    let target_dir = cross_target_dir(workspace);
    let (mut command, mut args, mut shown) = match &toolchain.linker {
        CrossLinker::Gcc(linker) => {
            let mut command = Command::new(&toolchain.cargo);
            // rustup's proxies must not pick their own toolchain for anything this cargo runs.
            command.env_remove("CARGO");
            let linker_variable = format!(
                "CARGO_TARGET_{}_LINKER",
                target.to_uppercase().replace('-', "_")
            );
            command.env(&linker_variable, linker);
            let args = vec!["build".to_owned(), "--target".to_owned(), target.to_owned()];
            let shown = format!(
                "{linker_variable}={} {}",
                linker.display(),
                toolchain.cargo.display()
            );
            (command, args, shown)
        }
        CrossLinker::Zigbuild {
            cargo_zigbuild,
            zig,
        } => {
            let mut command = Command::new(cargo_zigbuild);
            // cargo-zigbuild runs the cargo that `CARGO` names: Debian's, like the rustc.
            command.env("CARGO", &toolchain.cargo);
            let mut shown = format!("CARGO={}", toolchain.cargo.display());
            if let Zig::Python(python) = zig {
                command.env("CARGO_ZIGBUILD_PYTHON_PATH", python);
                shown = format!("{shown} CARGO_ZIGBUILD_PYTHON_PATH={}", python.display());
            }
            let args = vec![
                "zigbuild".to_owned(),
                "--target".to_owned(),
                format!("{target}.{GLIBC_BASELINE}"),
            ];
            (
                command,
                args,
                format!("{shown} {}", cargo_zigbuild.display()),
            )
        }
    };
    command.current_dir(&workspace.root);
    // `-Zbuild-std` is unstable; Debian's stable rustc accepts it with RUSTC_BOOTSTRAP, which
    // is set for this one build only.
    command.env("RUSTC_BOOTSTRAP", "1");
    command.env("RUSTC", &toolchain.rustc);
    command.env_remove("RUSTUP_TOOLCHAIN");
    command.env("CARGO_TARGET_DIR", &target_dir);
    args.extend([
        "--release".to_owned(),
        "-Zbuild-std=std,panic_unwind".to_owned(),
    ]);
    args.extend(package_args(packages));
    command.args(&args);
    shown = format!(
        "RUSTC_BOOTSTRAP=1 RUSTC={} {shown} {}",
        toolchain.rustc.display(),
        args.join(" ")
    );
    run(command, shown.clone())?;
    Ok(Built {
        dir: target_dir.join(target).join("release"),
        command: shown,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_build_std_toolchain_is_named_with_its_packages_and_the_way_out() {
        let workspace = crate::cargo::workspace().expect("the workspace");
        std::env::set_var("FMU_BUILD_STD_RUSTC", "/nonexistent/rustc");
        let win64 = build_std_toolchain(&workspace, Platform::Win64).unwrap_err();
        let aarch64 = build_std_toolchain(&workspace, Platform::Aarch64Linux).unwrap_err();
        std::env::remove_var("FMU_BUILD_STD_RUSTC");
        for error in [&win64, &aarch64] {
            assert!(error.contains("/nonexistent/rustc"), "{error}");
            assert!(error.contains("--platforms linux64"), "{error}");
        }
        assert!(win64.contains("gcc-mingw-w64-x86-64"), "{win64}");
        assert!(aarch64.contains("aarch64-linux"), "{aarch64}");
        assert!(aarch64.contains("cargo-zigbuild"), "{aarch64}");
    }
}
