//! The project's command-line tools as a library: the FMU table, the cargo build of the FMU
//! cdylibs, packaging into `.fmu` archives, the generated documentation, and the scenario runner
//! (`reproduce`, `simulate`) with its FMI importer, CSV files, figures and report.
//!
//! `src/main.rs` is only the command-line front end; the integration tests call these functions.

pub mod cargo;
pub mod csv;
pub mod describe;
pub mod docs;
pub mod field;
pub mod figures;
pub mod fmus;
pub mod importer;
pub mod leveling;
pub mod metrics;
pub mod package;
pub mod platforms;
pub mod plot;
pub mod readme;
pub mod report;
pub mod reproduce;
pub mod scenarios;
pub mod simulate;
pub mod ssp;
pub mod toolchain;
