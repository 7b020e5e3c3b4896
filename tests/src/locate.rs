//! Where the built FMUs are (the test vectors are compiled in: `oracle`).

use std::path::{Path, PathBuf};

/// The workspace root (this crate lives in `<root>/tests`).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."))
}

/// `target/fmu`: `$FMU_DIR` if set; else the `fmu` folder of the target directory this test
/// binary was built into (`<target>/<profile>/deps/<test>`), which is where
/// `cargo run --release -p tools -- build` writes when run with the same target directory.
pub fn fmu_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("FMU_DIR") {
        return PathBuf::from(dir);
    }
    if let Ok(exe) = std::env::current_exe() {
        for ancestor in exe.ancestors().skip(1) {
            if ancestor.join("fmu").is_dir() && ancestor.join("release").is_dir() {
                return ancestor.join("fmu");
            }
        }
    }
    workspace_root().join("target").join("fmu")
}

/// The unpacked FMU tree `target/fmu/<model_identifier>/`, or an explanation of what to run.
pub fn fmu_tree(model_identifier: &str) -> Result<PathBuf, String> {
    let dir = fmu_dir().join(model_identifier);
    if dir.join("modelDescription.xml").is_file() {
        Ok(dir)
    } else {
        Err(format!(
            "{} does not exist: run `cargo run --release -p tools -- build` first \
             (with the same CARGO_TARGET_DIR, or set FMU_DIR)",
            dir.join("modelDescription.xml").display()
        ))
    }
}
