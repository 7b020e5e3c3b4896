//! Running cargo: where the workspace and its target directory are (the builds of the FMU
//! libraries are in `toolchain`).

use std::path::PathBuf;
use std::process::Command;

/// The workspace root and the target directory, as cargo itself reports them (this honours
/// `CARGO_TARGET_DIR` and `.cargo/config.toml`).
#[derive(Debug, Clone)]
pub struct Workspace {
    pub root: PathBuf,
    pub target_dir: PathBuf,
    /// Package names of the workspace members.
    pub members: Vec<String>,
}

impl Workspace {
    pub fn has_member(&self, package: &str) -> bool {
        self.members.iter().any(|m| m == package)
    }

    /// `target/fmu`: the unpacked FMU trees and the `.fmu` archives.
    pub fn fmu_dir(&self) -> PathBuf {
        self.target_dir.join("fmu")
    }
}

/// The cargo that runs us (`cargo run` sets `CARGO`), else the one on `PATH`.
fn cargo() -> Command {
    Command::new(std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into()))
}

/// Ask `cargo metadata` for the workspace layout.
pub fn workspace() -> Result<Workspace, String> {
    let output = cargo()
        .args(["metadata", "--format-version", "1", "--no-deps"])
        .output()
        .map_err(|e| format!("cannot run `cargo metadata`: {e}"))?;
    if !output.status.success() {
        return Err(format!(
            "`cargo metadata` failed ({}):\n{}",
            output.status,
            String::from_utf8_lossy(&output.stderr)
        ));
    }
    let metadata: serde_json::Value = serde_json::from_slice(&output.stdout)
        .map_err(|e| format!("`cargo metadata` printed no JSON: {e}"))?;
    let path_field = |field: &str| {
        metadata
            .get(field)
            .and_then(|v| v.as_str())
            .map(PathBuf::from)
            .ok_or_else(|| format!("`cargo metadata` did not report `{field}`"))
    };
    let members = metadata
        .get("packages")
        .and_then(|p| p.as_array())
        .map(|packages| {
            packages
                .iter()
                .filter_map(|p| p.get("name").and_then(|n| n.as_str()).map(str::to_owned))
                .collect()
        })
        .unwrap_or_default();
    Ok(Workspace {
        root: path_field("workspace_root")?,
        target_dir: path_field("target_directory")?,
        members,
    })
}
