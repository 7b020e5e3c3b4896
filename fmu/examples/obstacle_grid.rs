//! Writes the example terrain grid shipped in ForestryChassis's resources: the paper's obstacle
//! (default parameters, MODEL.md §6.3) as an ESRI ASCII grid in world coordinates
//! (`fmu::model::terrain::paper_obstacle_grid`). A unit test checks the file is current.
//!
//! `cargo run -p fmu --example obstacle_grid [path]`
//! (default `fmu/forestry-chassis/resources/obstacle.asc`, relative to the workspace root).

use std::path::PathBuf;

fn main() -> std::process::ExitCode {
    let path = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR"))
                .join("forestry-chassis/resources/obstacle.asc")
        });
    match std::fs::write(&path, fmu::model::terrain::paper_obstacle_grid()) {
        Ok(()) => {
            println!("wrote {}", path.display());
            std::process::ExitCode::SUCCESS
        }
        Err(error) => {
            eprintln!("cannot write {}: {error}", path.display());
            std::process::ExitCode::FAILURE
        }
    }
}
