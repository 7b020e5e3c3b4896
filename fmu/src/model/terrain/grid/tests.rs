//! The `.asc` reader, interpolation, edges, placement and every error (issue 13).

use super::*;

fn text_grid(text: &str) -> Result<MeasuredGrid, GridError> {
    MeasuredGrid::from_text(text, "test.asc", GridPlacement::default())
}

/// 4 columns × 3 rows, rows north to south, lower-left corner (10, 20), 2 m cells: nodes at
/// x = 11, 13, 15, 17 and y = 21 (south), 23, 25 (north).
const SMALL: &str =
    "ncols 4\nnrows 3\nxllcorner 10\nyllcorner 20\ncellsize 2\nNODATA_value -9999\n\
1 2 3 4\n5 6 7 8\n9 10 11 12\n";

#[test]
fn nodes_are_exact_rows_run_north_to_south_and_corners_shift_half_a_cell() {
    let grid = text_grid(SMALL).unwrap();
    assert_eq!((grid.columns(), grid.rows(), grid.cell_size()), (4, 3, 2.0));
    assert_eq!(grid.node_extent(), ((11.0, 21.0), (17.0, 25.0)));
    // First file row is the north row (y = 25), last the south row (y = 21).
    let expected = [
        [9.0, 10.0, 11.0, 12.0],
        [5.0, 6.0, 7.0, 8.0],
        [1.0, 2.0, 3.0, 4.0],
    ];
    for (row, values) in expected.iter().enumerate() {
        for (column, value) in values.iter().enumerate() {
            let (x, y) = (11.0 + 2.0 * column as f64, 21.0 + 2.0 * row as f64);
            assert_eq!(grid.sample(x, y).height, *value, "node ({x}, {y})");
        }
    }
    // The same grid with centre coordinates and another key order and case.
    let centred =
        "CELLSIZE 2\nyllcenter 21\nNCOLS 4\nXllCenter 11\nnrows 3\n1 2 3 4 5 6\n7 8 9 10 11 12\n";
    let other = text_grid(centred).unwrap();
    for &(x, y) in &[(11.0, 21.0), (12.3, 24.1), (16.9, 22.2), (30.0, -5.0)] {
        assert_eq!(other.sample(x, y), grid.sample(x, y), "({x}, {y})");
    }
}

#[test]
fn a_plane_is_interpolated_exactly_with_its_slopes() {
    let plane = |x: f64, y: f64| 0.5 + 0.03 * x - 0.02 * y;
    let grid = text_grid(&write_profile_grid(plane, 0.0, 0.0, 9, 7, 0.5)).unwrap();
    // Interior (one cell from the edges, where the mirrored ghosts flatten the slope).
    for &(x, y) in &[(1.1, 1.3), (2.25, 1.75), (3.4, 2.45)] {
        let s = grid.sample(x, y);
        assert!((s.height - plane(x, y)).abs() < 2e-6, "({x}, {y})");
        assert!((s.slope_x - 0.03).abs() < 1e-5 && (s.slope_y + 0.02).abs() < 1e-5);
    }
}

#[test]
fn outside_the_grid_the_nearest_edge_value_continues_without_a_step() {
    let grid = text_grid(SMALL).unwrap();
    // West of the grid at the y of a row: that row's west node; beyond a corner: the corner.
    assert_eq!(grid.sample(-100.0, 23.0).height, 5.0);
    assert_eq!(grid.sample(1e6, 1e6).height, 4.0, "north-east corner");
    assert_eq!(grid.sample(-1e6, -1e6).height, 9.0, "south-west corner");
    let beyond = grid.sample(40.0, 22.0);
    let at_edge = grid.sample(17.0, 22.0);
    assert_eq!(beyond.height, at_edge.height);
    assert_eq!(beyond.slope_x, 0.0);
    assert_eq!(
        at_edge.slope_x, 0.0,
        "the edge meets its flat continuation smoothly"
    );
    let just_inside = grid.sample(17.0 - 1e-6, 22.0);
    assert!((just_inside.height - at_edge.height).abs() < 1e-9);
    assert!(just_inside.slope_x.abs() < 1e-5);
    for &(x, y) in &[(f64::NAN, 0.0), (f64::INFINITY, f64::NEG_INFINITY)] {
        assert!(grid.sample(x, y).height.is_finite());
    }
}

#[test]
fn placement_puts_the_origin_rotates_by_the_heading_and_subtracts_the_datum() {
    // A plane in UTM-sized map coordinates: z = 412 + 0.05·(mx − mx0) + 0.02·(my − my0).
    let (mx0, my0) = (500_000.0, 5_400_000.0);
    let plane = |mx: f64, my: f64| 412.0 + 0.05 * (mx - mx0) + 0.02 * (my - my0);
    let text = write_profile_grid(plane, mx0 - 20.0, my0 - 20.0, 81, 81, 0.5);
    let heading = 30f64.to_radians();
    let placement = GridPlacement {
        origin_x: mx0 + 1.0,
        origin_y: my0 - 2.0,
        heading,
        datum: 400.0,
    };
    let grid = MeasuredGrid::from_text(&text, "utm.asc", placement).unwrap();
    let (c, s) = (heading.cos(), heading.sin());
    for &(x, y) in &[(0.0, 0.0), (3.0, 0.0), (0.0, 3.0), (-7.3, 4.4)] {
        let (mx, my) = (
            placement.origin_x + x * c - y * s,
            placement.origin_y + x * s + y * c,
        );
        let sample = grid.sample(x, y);
        assert!(
            (sample.height - (plane(mx, my) - 400.0)).abs() < 1e-5,
            "({x}, {y})"
        );
        // World slopes: the map gradient (0.05, 0.02) seen along the rotated world axes.
        assert!((sample.slope_x - (0.05 * c + 0.02 * s)).abs() < 1e-6);
        assert!((sample.slope_y - (-0.05 * s + 0.02 * c)).abs() < 1e-6);
    }
    // The world origin is the map origin point: 412 + 0.05 − 0.04 − 400.
    assert!((grid.sample(0.0, 0.0).height - 12.01).abs() < 1e-5);
    assert_eq!(grid.memory_bytes(), 81 * 81 * 8 + grid.source().len());
    // The fingerprint tells a reloaded grid from a changed file or placement.
    let again = MeasuredGrid::from_text(&text, "utm.asc", placement).unwrap();
    assert_eq!(again.fingerprint(), grid.fingerprint());
    let moved = GridPlacement {
        datum: 401.0,
        ..placement
    };
    let other = MeasuredGrid::from_text(&text, "utm.asc", moved).unwrap();
    assert_ne!(other.fingerprint(), grid.fingerprint());
    let edited = MeasuredGrid::from_text(&text.replacen("412.", "413.", 1), "utm.asc", placement);
    assert_ne!(edited.unwrap().fingerprint(), grid.fingerprint());
}

/// The error for `text`, with its kind, line and a fragment of its message checked.
fn expect_error(text: &str, kind: GridErrorKind, line: Option<usize>, needle: &str) {
    let error = text_grid(text).unwrap_err();
    let message = error.to_string();
    println!("{message}");
    assert_eq!(error.kind, kind, "{message}");
    assert_eq!(error.line, line, "{message}");
    assert!(message.contains(needle), "`{needle}` not in: {message}");
    assert!(message.contains("test.asc"), "{message}");
}

#[test]
fn every_malformed_header_is_named_with_its_line() {
    use GridErrorKind::Header;
    let tail = "xllcorner 0\nyllcorner 0\ncellsize 1\n1 2\n3 4\n";
    expect_error(&format!("ncols 2\n{tail}"), Header, Some(5), "no `nrows`");
    expect_error(
        &format!("ncols 2\nnrows 2\nncols 2\n{tail}"),
        Header,
        Some(3),
        "given twice (first on line 1)",
    );
    expect_error(
        &format!("ncols 2\nnrows 2\nbogus 1\n{tail}"),
        Header,
        Some(3),
        "unknown header key `bogus`",
    );
    expect_error(
        &format!("ncols 2.5\nnrows 2\n{tail}"),
        Header,
        Some(1),
        "not a whole number",
    );
    expect_error(
        &format!("ncols 0\nnrows 2\n{tail}"),
        Header,
        Some(1),
        "not a whole number",
    );
    expect_error(
        &format!("ncols\n2\nnrows 2\n{tail}"),
        Header,
        Some(1),
        "no value on its line",
    );
    expect_error(
        "ncols 2\nnrows 2\nxllcorner 0\nxllcenter 0\nyllcorner 0\ncellsize 1\n1 2\n3 4\n",
        Header,
        Some(4),
        "both `xllcorner` and `xllcenter`",
    );
    expect_error(
        "ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize -1\n1 2\n3 4\n",
        Header,
        Some(5),
        "not positive",
    );
    expect_error(
        "ncols 2\nnrows 2\nxllcorner nan\nyllcorner 0\ncellsize 1\n1 2\n3 4\n",
        Header,
        Some(3),
        "not a finite number",
    );
    expect_error(
        "ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ndx 1\ndy 2\n1 2\n3 4\n",
        Header,
        Some(5),
        "non-square cells",
    );
    expect_error("", Header, Some(1), "no `ncols`");
}

#[test]
fn every_bad_cell_and_a_wrong_count_are_named_with_their_line() {
    let header = "ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\nnodata_value -9999\n";
    expect_error(
        &format!("{header}1 2 3\n4 x5 6\n"),
        GridErrorKind::Cell,
        Some(8),
        "`x5` (row 2, column 2) is not a number",
    );
    expect_error(
        &format!("{header}1 2 3\n4 NaN 6\n"),
        GridErrorKind::Cell,
        Some(8),
        "not a finite number",
    );
    expect_error(
        &format!("{header}1 2 3\n4 inf 6\n"),
        GridErrorKind::Cell,
        Some(8),
        "not a finite number",
    );
    expect_error(
        &format!("{header}1 2 3\n4 5\n"),
        GridErrorKind::CellCount,
        Some(8),
        "ends after 5 values",
    );
    expect_error(
        &format!("{header}1 2 3\n4 5 6\n7\n"),
        GridErrorKind::CellCount,
        Some(9),
        "more values than",
    );
    expect_error(
        &format!("{header}1 2 -9999\n4 -9999 6\n"),
        GridErrorKind::NoData,
        Some(7),
        "2 NODATA cells, the first at row 1, column 3",
    );
    expect_error(
        &format!("{header}1 2 3\n4 {} 6\n", "7".repeat(100)),
        GridErrorKind::Cell,
        Some(8),
        "longer than 64",
    );
    // A NaN NODATA_value makes NaN cells NODATA.
    let nan_header = header.replace("-9999", "nan");
    expect_error(
        &format!("{nan_header}1 2 3\n4 NaN 6\n"),
        GridErrorKind::NoData,
        Some(8),
        "1 NODATA cells",
    );
}

#[test]
fn oversized_grids_are_refused_from_the_header_before_allocating() {
    // 10⁸ cells declared, none given: the size error comes first, nothing is allocated.
    expect_error(
        "ncols 10000\nnrows 10000\nxllcorner 0\nyllcorner 0\ncellsize 1\n",
        GridErrorKind::TooLarge,
        Some(2),
        "more than the 4194304",
    );
    expect_error(
        &format!(
            "ncols {}\nnrows {}\nxllcorner 0\nyllcorner 0\ncellsize 1\n",
            usize::MAX,
            3
        ),
        GridErrorKind::TooLarge,
        Some(2),
        "crop or resample",
    );
}

#[test]
fn files_crlf_and_byte_order_marks_and_a_missing_file() {
    let dir = std::env::temp_dir().join(format!("fmu-grid-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("small.asc");
    let windows_text = format!("\u{feff}{}", SMALL.replace('\n', "\r\n"));
    std::fs::write(&path, windows_text).unwrap();
    let loaded = MeasuredGrid::load(&path, GridPlacement::default()).unwrap();
    assert_eq!(loaded.sample(13.0, 23.0).height, 6.0);
    let missing = dir.join("absent.asc");
    let error = MeasuredGrid::load(&missing, GridPlacement::default()).unwrap_err();
    assert_eq!(error.kind, GridErrorKind::Read);
    assert!(
        error.to_string().contains("absent.asc") && error.to_string().contains("no such file"),
        "{error}"
    );
    let placement = GridPlacement {
        heading: f64::NAN,
        ..GridPlacement::default()
    };
    let error = MeasuredGrid::load(&path, placement).unwrap_err();
    assert_eq!(error.kind, GridErrorKind::Placement);
    assert!(error.to_string().contains("heading is NaN"), "{error}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_shipped_obstacle_grid_is_current_and_is_the_paper_s_obstacle() {
    let shipped = include_str!("../../../../forestry-chassis/resources/obstacle.asc");
    assert_eq!(
        shipped,
        paper_obstacle_grid(),
        "stale: run `cargo run -p fmu --example obstacle_grid`"
    );
    assert!(shipped.len() < 20_000, "{} bytes", shipped.len());
    let grid = text_grid(shipped).unwrap();
    let terrain = super::super::Terrain::new(&super::super::Obstacle::default());
    // At the nodes the grid is the obstacle, on the ramps and flats between them too (cubic
    // convolution reproduces straight lines); only within two cells of a corner, where the slope
    // changes by Δ = tan 30°, does it round the corner, by at most about 0.15·Δ·cellsize.
    let mut worst: f64 = 0.0;
    for i in 0..=2000 {
        let x = 1.0 + i as f64 * 0.0009;
        for y in [-3.0, 0.0, 0.7] {
            let difference = (grid.sample(x, y).height - terrain.height(x, y)).abs();
            worst = worst.max(difference);
        }
    }
    println!("largest height difference of the example grid to the obstacle: {worst:.2e} m");
    assert!(worst < 0.15 * 30f64.to_radians().tan() * 0.002, "{worst}");
    // On the 30° ramp (away from the corners) the slope is tan 30°.
    let ramp = grid.sample(1.73, 0.0);
    assert!(
        (ramp.slope_x - 30f64.to_radians().tan()).abs() < 1e-4,
        "{ramp:?}"
    );
}

/// A folder or a named pipe is not read (a pipe would block the importer's call), and a file
/// over the size a grid of the largest accepted extent needs is refused before it is read.
#[test]
fn only_regular_files_of_bounded_size_are_read() {
    let dir = std::env::temp_dir().join(format!("fmu-grid-kinds-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let error = MeasuredGrid::load(&dir, GridPlacement::default()).unwrap_err();
    assert!(error.to_string().contains("not a regular file"), "{error}");
    #[cfg(unix)]
    {
        let pipe = dir.join("pipe.asc");
        let _ = std::fs::remove_file(&pipe);
        let made = std::process::Command::new("mkfifo").arg(&pipe).status();
        if made.is_ok_and(|status| status.success()) {
            let error = MeasuredGrid::load(&pipe, GridPlacement::default()).unwrap_err();
            assert!(error.to_string().contains("not a regular file"), "{error}");
        }
    }
    let huge = dir.join("huge.asc");
    let file = std::fs::File::create(&huge).unwrap();
    // A sparse file: its length is what counts, nothing is written.
    file.set_len(MAX_GRID_FILE_BYTES + 1).unwrap();
    let error = MeasuredGrid::load(&huge, GridPlacement::default()).unwrap_err();
    assert!(error.to_string().contains("bytes is more than"), "{error}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The grid's second derivatives (world frame, a rotated placement) are the central
/// differences of its slopes inside the cells, its height and slopes are `sample`'s, and on a
/// cell line they are the cell's on the side of the larger map coordinate; beyond the last
/// node across the edge they are 0, and `smooth_reach` is the distance to the nearest cell line.
#[test]
fn second_derivatives_are_the_differences_of_the_slopes() {
    // 7 × 6 nodes of 0.5 m, pseudo-random heights.
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut unit = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let values: Vec<String> = (0..42).map(|_| format!("{:.4}", unit() * 0.3)).collect();
    let text = format!(
        "ncols 7\nnrows 6\nxllcenter 0\nyllcenter 0\ncellsize 0.5\n{}\n",
        values.join(" ")
    );
    let placement = GridPlacement {
        origin_x: 1.4,
        origin_y: 1.1,
        heading: 0.7,
        datum: 0.0,
    };
    let grid = MeasuredGrid::from_text(&text, "curved.asc", placement).unwrap();
    let h = 1e-6;
    let mut compared = 0;
    for _ in 0..400 {
        let (x, y) = (unit() * 3.0 - 1.5, unit() * 3.0 - 1.5);
        let curved = grid.curved_sample(x, y).unwrap();
        let plain = grid.sample(x, y);
        assert!((curved.height - plain.height).abs() < 1e-14, "({x}, {y})");
        assert!((curved.slope_x - plain.slope_x).abs() < 1e-13);
        assert!((curved.slope_y - plain.slope_y).abs() < 1e-13);
        if curved.smooth_reach < 2.0 * h {
            continue;
        }
        let (ex, wx) = (grid.sample(x + h, y), grid.sample(x - h, y));
        let (ny, sy) = (grid.sample(x, y + h), grid.sample(x, y - h));
        let xx = (ex.slope_x - wx.slope_x) / (2.0 * h);
        let yx = (ex.slope_y - wx.slope_y) / (2.0 * h);
        let xy = (ny.slope_x - sy.slope_x) / (2.0 * h);
        let yy = (ny.slope_y - sy.slope_y) / (2.0 * h);
        let tolerance = 1e-6 * (1.0 + curved.curvature_xx.abs().max(curved.curvature_yy.abs()));
        assert!(
            (curved.curvature_xx - xx).abs() < tolerance,
            "xx ({x}, {y})"
        );
        assert!(
            (curved.curvature_yy - yy).abs() < tolerance,
            "yy ({x}, {y})"
        );
        assert!(
            (curved.curvature_xy - xy).abs() < tolerance,
            "xy ({x}, {y})"
        );
        assert!(
            (curved.curvature_xy - yx).abs() < tolerance,
            "yx ({x}, {y})"
        );
        compared += usize::from(curved.curvature_xx.abs() > 1e-3);
    }
    assert!(compared > 100, "{compared}");
    // Unrotated: on the cell line u = 2 (map x = 1) the right cell's second derivative; past
    // the last column's node (map x = 3) across the edge 0, and the reach to the line.
    let unrotated = MeasuredGrid::from_text(&text, "curved.asc", GridPlacement::default()).unwrap();
    let on_line = unrotated.curved_sample(1.0, 1.2).unwrap();
    let right = unrotated.curved_sample(1.0 + 1e-9, 1.2).unwrap();
    assert!((on_line.curvature_xx - right.curvature_xx).abs() < 1e-5);
    assert_eq!(on_line.smooth_reach, 0.0);
    let beyond = unrotated.curved_sample(3.2, 1.2).unwrap();
    assert_eq!(beyond.curvature_xx, 0.0);
    assert_eq!(beyond.curvature_xy, 0.0);
    assert!((beyond.smooth_reach - 0.2).abs() < 1e-12);
    assert_eq!(unrotated.curved_sample(3.0, 1.2).unwrap().curvature_xx, 0.0);
}
