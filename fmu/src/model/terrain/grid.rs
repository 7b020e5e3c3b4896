//! A measured terrain patch: an ESRI ASCII grid (`.asc`), placed in the world (issue 13).
//!
//! **Format** (the plain-text DEM every GIS exports; ESRI "ASCII raster format", also GDAL's
//! `AAIGrid` driver): a header of `key value` lines, keys case-insensitive and in any order, each
//! once: `ncols`, `nrows`, `xllcorner` or `xllcenter`, `yllcorner` or `yllcenter`, `cellsize`,
//! optionally `NODATA_value`; then `ncols × nrows` elevations separated by white space (line
//! breaks anywhere), rows from north (largest y) to south, each row west to east. With
//! `xllcorner` the grid's lower-left *cell corner* is given, so the first node (cell centre) lies
//! half a cell further in; with `xllcenter` the centre itself.
//!
//! **Choices.** Each cell value is the elevation at the cell's centre; between centres the
//! surface is bicubic (Catmull-Rom, C¹, `bicubic.rs`) so the contact normal does not jump at cell
//! lines. Outside the nodes the layer keeps its nearest edge value (the edge nodes get a zero
//! slope across the edge, so the surface meets its flat continuation smoothly: no cliff).
//! `NODATA` cells are **refused at load** (naming the first one and the count): a hole a wheel may
//! reach has no height, and a silent fill would invent terrain; fill or crop in the GIS.
//! Grids over [`MAX_GRID_CELLS`] cells are refused from the header, before anything is allocated.
//! Non-square cells (GDAL's `dx`/`dy` extension) are refused.
//!
//! **Placement** ([`GridPlacement`]): the map point (origin_x, origin_y) lies at the world
//! origin, the world x axis points along the map bearing `heading` (rad, counter-clockwise from
//! the map's +x), and `datum` is subtracted from the elevations.

mod path;
mod read;
#[cfg(test)]
mod tests;
mod write;

use super::bicubic::{Edges, GridView};
use super::field::{CurvedSample, HeightField, SurfaceSample};
use super::fingerprint::Fingerprint;
use serde::{Deserialize, Serialize};
use std::path::Path;

pub use path::resolve_terrain_file;
pub use write::{paper_obstacle_grid, write_profile_grid};

/// The largest grid accepted (cells): 4 194 304 = 2048², 32 MiB of f64 heights (for example
/// 2 km × 2 km of a 1 m LiDAR DEM, or 200 m × 200 m at 10 cm).
pub const MAX_GRID_CELLS: usize = 2048 * 2048;
/// The largest grid file read (bytes): every cell a value of up to 64 characters plus a
/// separator, and 64 KiB for the header and line ends. Larger files are refused before reading.
pub const MAX_GRID_FILE_BYTES: u64 = MAX_GRID_CELLS as u64 * 65 + 65_536;

/// Where a grid lies in the world.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct GridPlacement {
    /// Map x of the point at the world origin (m, the grid's coordinates).
    pub origin_x: f64,
    /// Map y of the point at the world origin (m).
    pub origin_y: f64,
    /// Map bearing of the world x axis (rad, counter-clockwise from the map's +x).
    pub heading: f64,
    /// Elevation subtracted from every cell (m).
    pub datum: f64,
}

/// What went wrong with a terrain file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GridErrorKind {
    /// The reference cannot name a file (empty, a remote or non-file URI, a relative path
    /// without a resources folder).
    Path,
    /// The file cannot be opened or read.
    Read,
    /// A missing, repeated, unknown or invalid header entry.
    Header,
    /// A cell that is not a finite number.
    Cell,
    /// Fewer or more cells than ncols × nrows.
    CellCount,
    /// A NODATA cell.
    NoData,
    /// More cells than [`MAX_GRID_CELLS`].
    TooLarge,
    /// A non-finite placement parameter.
    Placement,
}

/// An error naming the file, the line (when one is at fault) and the problem.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GridError {
    pub kind: GridErrorKind,
    /// The file as the user named it (or its resolved path).
    pub file: String,
    /// 1-based line of the problem.
    pub line: Option<usize>,
    pub problem: String,
}

impl GridError {
    fn new(kind: GridErrorKind, file: &str, line: Option<usize>, problem: String) -> Self {
        Self {
            kind,
            file: file.to_owned(),
            line,
            problem,
        }
    }
}

impl std::fmt::Display for GridError {
    fn fmt(&self, formatter: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.line {
            Some(line) => write!(
                formatter,
                "terrain file `{}`, line {line}: {}",
                self.file, self.problem
            ),
            None => write!(formatter, "terrain file `{}`: {}", self.file, self.problem),
        }
    }
}

impl std::error::Error for GridError {}

/// A loaded grid: immutable, shared by an instance and its FMU-state copies.
#[derive(Clone, PartialEq)]
pub struct MeasuredGrid {
    source: String,
    columns: usize,
    rows: usize,
    cell_size: f64,
    /// Map coordinates of the south-west node (the centre of the south-west cell).
    west_x: f64,
    south_y: f64,
    /// Elevations minus the datum (m), row-major from the south row: `heights[row · columns + column]`.
    heights: Vec<f64>,
    placement: GridPlacement,
    /// cos and sin of the heading.
    heading_cos: f64,
    heading_sin: f64,
    /// Grid coordinates (in cells from the south-west node) of the world origin.
    origin_u: f64,
    origin_v: f64,
}

impl std::fmt::Debug for MeasuredGrid {
    fn fmt(&self, formatter: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        formatter
            .debug_struct("MeasuredGrid")
            .field("source", &self.source)
            .field("columns", &self.columns)
            .field("rows", &self.rows)
            .field("cell_size", &self.cell_size)
            .field("placement", &self.placement)
            .finish()
    }
}

impl MeasuredGrid {
    /// Reads the grid at `path` (resolve a user's reference first with
    /// [`resolve_terrain_file`]) and places it.
    pub fn load(path: &Path, placement: GridPlacement) -> Result<MeasuredGrid, GridError> {
        let name = path.display().to_string();
        check_placement(&placement, &name)?;
        let refuse = |problem: String| GridError::new(GridErrorKind::Read, &name, None, problem);
        // A regular file of bounded size only: a named pipe or a device would block the
        // importer's call, and a huge file would make its cost grow with the input.
        let metadata = std::fs::metadata(path).map_err(|error| {
            refuse(if error.kind() == std::io::ErrorKind::NotFound {
                "no such file".to_owned()
            } else {
                format!("cannot read it: {error}")
            })
        })?;
        if !metadata.is_file() {
            return Err(refuse("not a regular file".to_owned()));
        }
        if metadata.len() > MAX_GRID_FILE_BYTES {
            return Err(refuse(format!(
                "{} bytes is more than the {MAX_GRID_FILE_BYTES} a grid of at most \
                 {MAX_GRID_CELLS} cells needs",
                metadata.len()
            )));
        }
        let file = std::fs::File::open(path)
            .map_err(|error| refuse(format!("cannot open it: {error}")))?;
        // `take`: a file that grows while it is read still stops at the bound.
        let bounded = std::io::Read::take(file, MAX_GRID_FILE_BYTES);
        let raw = read::read_grid(std::io::BufReader::new(bounded), &name)?;
        Ok(Self::place(raw, name, placement))
    }

    /// Parses grid text (`source` names it in errors) and places it.
    pub fn from_text(
        text: &str,
        source: &str,
        placement: GridPlacement,
    ) -> Result<MeasuredGrid, GridError> {
        check_placement(&placement, source)?;
        let raw = read::read_grid(text.as_bytes(), source)?;
        Ok(Self::place(raw, source.to_owned(), placement))
    }

    fn place(raw: read::RawGrid, source: String, placement: GridPlacement) -> MeasuredGrid {
        let heights = raw
            .heights
            .into_iter()
            .map(|height| height - placement.datum)
            .collect();
        MeasuredGrid {
            source,
            columns: raw.columns,
            rows: raw.rows,
            cell_size: raw.cell_size,
            west_x: raw.west_x,
            south_y: raw.south_y,
            heights,
            placement,
            heading_cos: placement.heading.cos(),
            heading_sin: placement.heading.sin(),
            // Differences of map coordinates first: UTM-sized numbers keep their precision.
            origin_u: (placement.origin_x - raw.west_x) / raw.cell_size,
            origin_v: (placement.origin_y - raw.south_y) / raw.cell_size,
        }
    }

    /// The file the grid came from.
    pub fn source(&self) -> &str {
        &self.source
    }

    pub fn columns(&self) -> usize {
        self.columns
    }

    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Cell size (m).
    pub fn cell_size(&self) -> f64 {
        self.cell_size
    }

    pub fn placement(&self) -> GridPlacement {
        self.placement
    }

    /// A 64-bit fingerprint of the grid's dimensions, registration, placement and every height's
    /// bits (FNV-1a): a grid reloaded from the parameters (after deserializing a state) can be
    /// checked to be the one the state was saved with (the file may have changed since).
    pub fn fingerprint(&self) -> u64 {
        let start = Fingerprint::new()
            .word(self.columns as u64)
            .word(self.rows as u64)
            .word(self.cell_size.to_bits())
            .word(self.west_x.to_bits())
            .word(self.south_y.to_bits())
            .word(self.placement.origin_x.to_bits())
            .word(self.placement.origin_y.to_bits())
            .word(self.placement.heading.to_bits())
            .word(self.placement.datum.to_bits());
        self.heights
            .iter()
            .fold(start, |print, height| print.word(height.to_bits()))
            .value()
    }

    /// Map coordinates of the south-west and north-east nodes (cell centres).
    pub fn node_extent(&self) -> ((f64, f64), (f64, f64)) {
        (
            (self.west_x, self.south_y),
            (
                self.west_x + (self.columns - 1) as f64 * self.cell_size,
                self.south_y + (self.rows - 1) as f64 * self.cell_size,
            ),
        )
    }
}

fn check_placement(placement: &GridPlacement, source: &str) -> Result<(), GridError> {
    let fields = [
        ("originX", placement.origin_x),
        ("originY", placement.origin_y),
        ("heading", placement.heading),
        ("datum", placement.datum),
    ];
    match fields.iter().find(|(_, value)| !value.is_finite()) {
        Some((name, value)) => Err(GridError::new(
            GridErrorKind::Placement,
            source,
            None,
            format!("the placement's {name} is {value}, not a finite number"),
        )),
        None => Ok(()),
    }
}

impl MeasuredGrid {
    /// The grid's heights as a bicubic view.
    fn view(&self) -> GridView<'_, f64> {
        GridView {
            heights: &self.heights,
            columns: self.columns,
            rows: self.rows,
            edges: Edges::MirroredEdge,
        }
    }

    /// Grid coordinates (cells from the south-west node) of world (x, y): rotated by the
    /// heading, then shifted by the origin.
    fn grid_coordinates(&self, x: f64, y: f64) -> (f64, f64) {
        let (c, s) = (self.heading_cos, self.heading_sin);
        (
            self.origin_u + (x * c - y * s) / self.cell_size,
            self.origin_v + (x * s + y * c) / self.cell_size,
        )
    }
}

impl HeightField for MeasuredGrid {
    fn sample(&self, x: f64, y: f64) -> SurfaceSample {
        let (c, s) = (self.heading_cos, self.heading_sin);
        let (u, v) = self.grid_coordinates(x, y);
        let grid = self.view().sample(u, v);
        // Map slopes per cell back to world slopes per metre: ∇_world = Rᵀ ∇_map.
        let (map_slope_x, map_slope_y) =
            (grid.slope_x / self.cell_size, grid.slope_y / self.cell_size);
        SurfaceSample {
            height: grid.height,
            slope_x: map_slope_x * c + map_slope_y * s,
            slope_y: -map_slope_x * s + map_slope_y * c,
        }
    }

    fn memory_bytes(&self) -> usize {
        self.heights.capacity() * std::mem::size_of::<f64>() + self.source.capacity()
    }

    /// The Catmull-Rom patches' second derivatives, in the world frame: with
    /// (u, v) = origin + R·(x, y)/h, R = [[c, −s], [s, c]], the gradient is Rᵀ∇_map/h and the
    /// Hessian RᵀH_map R/h². On a cell line the cell on the side of the larger map coordinate
    /// gives them (they jump there; the surface is C¹), beyond the grid's last node the flat
    /// continuation (0 across).
    fn curved_sample(&self, x: f64, y: f64) -> Option<CurvedSample> {
        let (c, s) = (self.heading_cos, self.heading_sin);
        let (u, v) = self.grid_coordinates(x, y);
        let grid = self.view().curved(u, v);
        let per_metre = 1.0 / self.cell_size;
        let per_square_metre = per_metre * per_metre;
        let (gx, gy) = (grid.slope_x * per_metre, grid.slope_y * per_metre);
        let (hxx, hxy, hyy) = (
            grid.curvature_xx * per_square_metre,
            grid.curvature_xy * per_square_metre,
            grid.curvature_yy * per_square_metre,
        );
        // RᵀHR for R's columns (c, s) and (−s, c).
        let hessian = |a: (f64, f64), b: (f64, f64)| {
            a.0 * (hxx * b.0 + hxy * b.1) + a.1 * (hxy * b.0 + hyy * b.1)
        };
        let (first, second) = ((c, s), (-s, c));
        Some(CurvedSample {
            height: grid.height,
            slope_x: gx * c + gy * s,
            slope_y: -gx * s + gy * c,
            curvature_xx: hessian(first, first),
            curvature_xy: hessian(first, second),
            curvature_yy: hessian(second, second),
            smooth_reach: grid.smooth_reach * self.cell_size,
        })
    }
}
