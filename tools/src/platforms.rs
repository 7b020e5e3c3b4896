//! The platforms an FMU carries binaries for: their `binaries/<folder>` names (FMI 2.0.4 §2.4),
//! the Rust targets that build them, and the baselines the binaries need.

use std::fmt;

/// One `binaries/<platform>/` folder of an FMU.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Platform {
    /// x86-64 Linux, `binaries/linux64/<id>.so`.
    Linux64,
    /// x86-64 Windows, `binaries/win64/<id>.dll`.
    Win64,
    /// 64-bit Arm Linux, `binaries/aarch64-linux/<id>.so`: FMI 2.0.4 §2.4 names no Arm folder;
    /// `aarch64-linux` is the name FMI 3.0 gives it, the convention of FMI 2.0 FMUs for Arm Linux.
    Aarch64Linux,
}

impl Platform {
    /// Every platform, in the order of the `binaries/` folders.
    pub const ALL: [Platform; 3] = [Platform::Linux64, Platform::Win64, Platform::Aarch64Linux];

    /// What `tools build` builds without `--platforms`.
    pub const DEFAULT: [Platform; 3] = [Platform::Linux64, Platform::Win64, Platform::Aarch64Linux];

    /// The folder below `binaries/`.
    pub fn folder(self) -> &'static str {
        match self {
            Platform::Linux64 => "linux64",
            Platform::Win64 => "win64",
            Platform::Aarch64Linux => "aarch64-linux",
        }
    }

    /// The file name of the shared library inside the folder (FMI 2.0.4 §2.4: `<modelIdentifier>`
    /// with the platform's extension).
    pub fn library_file(self, model_identifier: &str) -> String {
        match self {
            Platform::Linux64 | Platform::Aarch64Linux => format!("{model_identifier}.so"),
            Platform::Win64 => format!("{model_identifier}.dll"),
        }
    }

    /// The path inside the archive, `binaries/<folder>/<file>`.
    pub fn archive_path(self, model_identifier: &str) -> String {
        format!(
            "binaries/{}/{}",
            self.folder(),
            self.library_file(model_identifier)
        )
    }

    /// The Rust target triple.
    pub fn rust_target(self) -> &'static str {
        match self {
            Platform::Linux64 => "x86_64-unknown-linux-gnu",
            Platform::Win64 => "x86_64-pc-windows-gnu",
            Platform::Aarch64Linux => "aarch64-unknown-linux-gnu",
        }
    }

    /// The file name cargo gives the cdylib of crate `crate_name` on this target.
    pub fn cdylib_file(self, crate_name: &str) -> String {
        match self {
            Platform::Linux64 | Platform::Aarch64Linux => format!("lib{crate_name}.so"),
            Platform::Win64 => format!("{crate_name}.dll"),
        }
    }

    /// The oldest systems the binary runs on, in words (README "Platforms").
    pub fn baseline(self) -> &'static str {
        match self {
            Platform::Linux64 => "x86-64 Linux with glibc 2.17 or newer (manylinux2014: RHEL/CentOS 7, Ubuntu 14.04 and later)",
            Platform::Win64 => "x86-64 Windows 10 or newer (64-bit masters; imports only system DLLs)",
            Platform::Aarch64Linux => "64-bit Arm (AArch64) Linux with glibc 2.17 or newer (manylinux2014_aarch64: RHEL/CentOS 7 and later, Ubuntu 14.04 and later, Raspberry Pi OS 64-bit)",
        }
    }

    pub fn parse(name: &str) -> Result<Platform, String> {
        Platform::ALL
            .into_iter()
            .find(|p| p.folder() == name)
            .ok_or_else(|| {
                let known: Vec<&str> = Platform::ALL.iter().map(|p| p.folder()).collect();
                format!("unknown platform {name:?}; known: {}", known.join(", "))
            })
    }
}

impl fmt::Display for Platform {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.folder())
    }
}

/// The platforms as a comma-separated list of folder names.
pub fn list(platforms: &[Platform]) -> String {
    platforms
        .iter()
        .map(|p| p.folder())
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn folders_and_files_follow_the_fmi_layout() {
        assert_eq!(
            Platform::Linux64.archive_path("Chassis"),
            "binaries/linux64/Chassis.so"
        );
        assert_eq!(
            Platform::Win64.archive_path("Chassis"),
            "binaries/win64/Chassis.dll"
        );
        assert_eq!(
            Platform::Aarch64Linux.archive_path("Chassis"),
            "binaries/aarch64-linux/Chassis.so"
        );
        assert_eq!(
            Platform::Aarch64Linux.cdylib_file("forestry_chassis"),
            "libforestry_chassis.so"
        );
        assert_eq!(
            Platform::Win64.cdylib_file("forestry_chassis"),
            "forestry_chassis.dll"
        );
        assert_eq!(
            Platform::Linux64.cdylib_file("forestry_chassis"),
            "libforestry_chassis.so"
        );
    }

    #[test]
    fn parse_reads_the_folder_names_and_names_the_known_ones() {
        for platform in Platform::ALL {
            assert_eq!(Platform::parse(platform.folder()), Ok(platform));
        }
        let error = Platform::parse("win32").unwrap_err();
        assert!(
            error.contains("linux64") && error.contains("win64"),
            "{error}"
        );
    }
}
