//! Writing a height function as an ESRI ASCII grid: the example grid shipped in the FMU's
//! resources (`fmu/forestry-chassis/resources/obstacle.asc`, the paper's obstacle) and test
//! fixtures. `cargo run -p fmu --example obstacle_grid` rewrites the example.

use super::super::{Obstacle, Terrain};
use std::fmt::Write;

/// `height(x, y)` sampled at the nodes (cell centres) `west + i·cell_size`, `south + j·cell_size`,
/// as an ESRI ASCII grid with `xllcenter`/`yllcenter` (rows north to south), elevations in 0.1 µm
/// steps (7 decimals).
pub fn write_profile_grid(
    height: impl Fn(f64, f64) -> f64,
    west: f64,
    south: f64,
    columns: usize,
    rows: usize,
    cell_size: f64,
) -> String {
    let mut text = String::new();
    // Writing to a String cannot fail.
    let _ = write!(
        text,
        "ncols {columns}\nnrows {rows}\nxllcenter {west}\nyllcenter {south}\ncellsize {cell_size}\n"
    );
    for row in (0..rows).rev() {
        let y = south + row as f64 * cell_size;
        for column in 0..columns {
            let x = west + column as f64 * cell_size;
            let separator = if column + 1 == columns { "\n" } else { " " };
            // `+ 0.0` turns −0 into 0, so that flat cells print as 0.0000000.
            let _ = write!(text, "{:.7}{separator}", height(x, y) + 0.0);
        }
    }
    text
}

/// The example grid: the paper's obstacle with its default parameters (MODEL.md §6.3: a 100 mm
/// trapezoid, 30° ramps, 150 mm plateau, starting at world x = 1.6438 m, full width) in world
/// coordinates, so that it needs no placement. 2 mm cells from x = 1.2 m to 2.6 m (701 columns),
/// two rows at y = ±1 mm: the grid layer keeps its edge values beyond them, and the
/// obstacle does not vary along y. About 14 kB.
pub fn paper_obstacle_grid() -> String {
    let terrain = Terrain::new(&Obstacle::default());
    write_profile_grid(|x, y| terrain.height(x, y), 1.2, -0.001, 701, 2, 0.002)
}
