//! The ESRI ASCII grid reader: a streaming tokenizer (memory bounded by the grid, not by the
//! file's lines) and the header and cell rules of `grid.rs`.

use super::{GridError, GridErrorKind, MAX_GRID_CELLS};
use std::io::BufRead;

/// The longest token accepted (bytes); a longer one is not a number any GIS writes.
const MAX_TOKEN: usize = 64;

/// A grid as read, before placement.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct RawGrid {
    pub columns: usize,
    pub rows: usize,
    pub cell_size: f64,
    pub west_x: f64,
    pub south_y: f64,
    /// Row-major from the south row.
    pub heights: Vec<f64>,
}

struct Token {
    text: String,
    line: usize,
}

/// White-space separated tokens with their 1-based line numbers.
struct Tokens<'a, R> {
    reader: R,
    source: &'a str,
    line: usize,
    pending: Option<Token>,
    at_start: bool,
}

impl<'a, R: BufRead> Tokens<'a, R> {
    fn new(reader: R, source: &'a str) -> Self {
        Self {
            reader,
            source,
            line: 1,
            pending: None,
            at_start: true,
        }
    }

    fn error(&self, kind: GridErrorKind, line: usize, problem: String) -> GridError {
        GridError::new(kind, self.source, Some(line), problem)
    }

    fn read_error(&self, error: &std::io::Error) -> GridError {
        self.error(
            GridErrorKind::Read,
            self.line,
            format!("cannot read the file: {error}"),
        )
    }

    fn peek(&mut self) -> Result<Option<&Token>, GridError> {
        if self.pending.is_none() {
            self.pending = self.scan()?;
        }
        Ok(self.pending.as_ref())
    }

    fn next(&mut self) -> Result<Option<Token>, GridError> {
        match self.pending.take() {
            Some(token) => Ok(Some(token)),
            None => self.scan(),
        }
    }

    fn scan(&mut self) -> Result<Option<Token>, GridError> {
        let mut bytes: Vec<u8> = Vec::new();
        let mut line = self.line;
        loop {
            let buffer = match self.reader.fill_buf() {
                Ok(buffer) => buffer,
                Err(error) if error.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(error) => return Err(self.read_error(&error)),
            };
            if buffer.is_empty() {
                break;
            }
            let mut used = 0;
            let mut done = false;
            let mut skip = 0;
            if self.at_start {
                // A UTF-8 byte-order mark, as some Windows editors write.
                if buffer.starts_with(&[0xEF, 0xBB, 0xBF]) {
                    skip = 3;
                }
                self.at_start = false;
            }
            for &byte in buffer.iter().skip(skip) {
                used += 1;
                if byte.is_ascii_whitespace() {
                    if !bytes.is_empty() {
                        // Leave the line break for the next token's line count.
                        if byte == b'\n' {
                            used -= 1;
                        }
                        done = true;
                        break;
                    }
                    if byte == b'\n' {
                        self.line += 1;
                    }
                } else {
                    if bytes.is_empty() {
                        line = self.line;
                    }
                    if bytes.len() == MAX_TOKEN {
                        return Err(self.error(
                            GridErrorKind::Cell,
                            line,
                            format!("a value longer than {MAX_TOKEN} characters"),
                        ));
                    }
                    bytes.push(byte);
                }
            }
            self.reader.consume(used + skip);
            if done {
                break;
            }
        }
        if bytes.is_empty() {
            return Ok(None);
        }
        let text = String::from_utf8(bytes).map_err(|_| {
            self.error(
                GridErrorKind::Cell,
                line,
                "a value that is not text (invalid UTF-8)".to_owned(),
            )
        })?;
        Ok(Some(Token { text, line }))
    }
}

/// The header keys (lower case).
const KEYS: [&str; 8] = [
    "ncols",
    "nrows",
    "xllcorner",
    "xllcenter",
    "yllcorner",
    "yllcenter",
    "cellsize",
    "nodata_value",
];

#[derive(Default)]
struct Header {
    /// (value, line) per key of [`KEYS`].
    entries: [Option<(String, usize)>; 8],
}

impl Header {
    fn get(&self, key: &str) -> Option<&(String, usize)> {
        KEYS.iter()
            .position(|k| *k == key)
            .and_then(|i| self.entries.get(i))
            .and_then(Option::as_ref)
    }
}

fn read_header<R: BufRead>(tokens: &mut Tokens<'_, R>) -> Result<Header, GridError> {
    let mut header = Header::default();
    while let Some(token) = tokens.peek()? {
        let (text, line) = (token.text.clone(), token.line);
        let key = text.to_ascii_lowercase();
        let Some(index) = KEYS.iter().position(|k| *k == key) else {
            if key == "dx" || key == "dy" {
                return Err(tokens.error(
                    GridErrorKind::Header,
                    line,
                    format!(
                        "`{text}`: non-square cells are not supported; resample the grid to \
                         square cells (one `cellsize`)"
                    ),
                ));
            }
            let starts_like_a_number = key
                .bytes()
                .next()
                .is_some_and(|b| b.is_ascii_digit() || b == b'-' || b == b'+' || b == b'.');
            if starts_like_a_number || header_complete(&header) {
                break;
            }
            return Err(tokens.error(
                GridErrorKind::Header,
                line,
                format!(
                    "unknown header key `{text}` (expected ncols, nrows, xllcorner or \
                     xllcenter, yllcorner or yllcenter, cellsize, NODATA_value)"
                ),
            ));
        };
        let _ = tokens.next()?;
        let value = match tokens.next()? {
            Some(value) if value.line == line => value.text,
            _ => {
                return Err(tokens.error(
                    GridErrorKind::Header,
                    line,
                    format!("header key `{key}` has no value on its line"),
                ))
            }
        };
        let Some(slot) = header.entries.get_mut(index) else {
            break;
        };
        if let Some((_, first)) = slot {
            return Err(tokens.error(
                GridErrorKind::Header,
                line,
                format!("header key `{key}` given twice (first on line {first})"),
            ));
        }
        *slot = Some((value, line));
    }
    Ok(header)
}

fn header_complete(header: &Header) -> bool {
    ["ncols", "nrows", "cellsize"]
        .iter()
        .all(|k| header.get(k).is_some())
        && (header.get("xllcorner").is_some() || header.get("xllcenter").is_some())
        && (header.get("yllcorner").is_some() || header.get("yllcenter").is_some())
}

/// Reads a whole grid (the format and rules of `grid.rs`).
pub(super) fn read_grid<R: BufRead>(reader: R, source: &str) -> Result<RawGrid, GridError> {
    let mut tokens = Tokens::new(reader, source);
    let header = read_header(&mut tokens)?;
    let header_end = tokens.line;
    let missing = |what: &str| {
        GridError::new(
            GridErrorKind::Header,
            source,
            Some(header_end),
            format!("the header has no `{what}` (ESRI ASCII grids start with ncols, nrows, xllcorner or xllcenter, yllcorner or yllcenter, cellsize)"),
        )
    };
    let count = |key: &str| -> Result<(usize, usize), GridError> {
        let (text, line) = header.get(key).ok_or_else(|| missing(key))?;
        match text.parse::<usize>() {
            Ok(value) if value >= 1 => Ok((value, *line)),
            _ => Err(GridError::new(
                GridErrorKind::Header,
                source,
                Some(*line),
                format!("`{key}` is `{text}`, not a whole number ≥ 1"),
            )),
        }
    };
    let number = |key: &str| -> Result<Option<(f64, usize)>, GridError> {
        let Some((text, line)) = header.get(key) else {
            return Ok(None);
        };
        match text.parse::<f64>() {
            Ok(value) if value.is_finite() => Ok(Some((value, *line))),
            _ => Err(GridError::new(
                GridErrorKind::Header,
                source,
                Some(*line),
                format!("`{key}` is `{text}`, not a finite number"),
            )),
        }
    };
    let (columns, columns_line) = count("ncols")?;
    let (rows, rows_line) = count("nrows")?;
    let cells = columns.saturating_mul(rows);
    if cells > MAX_GRID_CELLS {
        return Err(GridError::new(
            GridErrorKind::TooLarge,
            source,
            Some(columns_line.max(rows_line)),
            format!(
                "{columns} × {rows} cells is more than the {MAX_GRID_CELLS} this model accepts; \
                 crop or resample the grid"
            ),
        ));
    }
    let (cell_size, cell_size_line) = number("cellsize")?.ok_or_else(|| missing("cellsize"))?;
    if cell_size <= 0.0 {
        return Err(GridError::new(
            GridErrorKind::Header,
            source,
            Some(cell_size_line),
            format!("`cellsize` is {cell_size}, not positive"),
        ));
    }
    // The first node (cell centre) from a corner or a centre entry, exactly one of them.
    let node = |corner: &str, centre: &str| -> Result<f64, GridError> {
        match (number(corner)?, number(centre)?) {
            (Some((value, _)), None) => Ok(value + 0.5 * cell_size),
            (None, Some((value, _))) => Ok(value),
            (Some(_), Some((_, line))) => Err(GridError::new(
                GridErrorKind::Header,
                source,
                Some(line),
                format!("both `{corner}` and `{centre}` are given; a grid has one of them"),
            )),
            (None, None) => Err(missing(&format!("{corner}` or `{centre}"))),
        }
    };
    let west_x = node("xllcorner", "xllcenter")?;
    let south_y = node("yllcorner", "yllcenter")?;
    let no_data = number_or_nan(&header, "nodata_value", source)?;

    let mut heights = vec![0.0; cells];
    let mut no_data_cells = 0usize;
    let mut first_no_data: Option<(usize, usize, usize)> = None;
    let mut last_line = header_end;
    for index in 0..cells {
        let Some(token) = tokens.next()? else {
            return Err(GridError::new(
                GridErrorKind::CellCount,
                source,
                Some(last_line),
                format!(
                    "the grid ends after {index} values; ncols × nrows = {columns} × {rows} = \
                     {cells} are needed"
                ),
            ));
        };
        last_line = token.line;
        let (file_row, column) = (index / columns, index % columns);
        let value: f64 = token.text.parse().map_err(|_| {
            GridError::new(
                GridErrorKind::Cell,
                source,
                Some(token.line),
                format!(
                    "`{}` (row {}, column {}) is not a number",
                    token.text,
                    file_row + 1,
                    column + 1
                ),
            )
        })?;
        let is_no_data = no_data.is_some_and(|nd| value == nd || (nd.is_nan() && value.is_nan()));
        if is_no_data {
            no_data_cells += 1;
            first_no_data.get_or_insert((token.line, file_row + 1, column + 1));
            continue;
        }
        if !value.is_finite() {
            return Err(GridError::new(
                GridErrorKind::Cell,
                source,
                Some(token.line),
                format!(
                    "`{}` (row {}, column {}) is not a finite number",
                    token.text,
                    file_row + 1,
                    column + 1
                ),
            ));
        }
        // File rows run north to south; stored rows south to north.
        if let Some(slot) = heights.get_mut((rows - 1 - file_row) * columns + column) {
            *slot = value;
        }
    }
    if let Some((line, row, column)) = first_no_data {
        return Err(GridError::new(
            GridErrorKind::NoData,
            source,
            Some(line),
            format!(
                "{no_data_cells} NODATA cells, the first at row {row}, column {column}: a wheel \
                 could reach a cell without a height, so NODATA is refused at load; fill or crop \
                 the grid in the GIS (for example gdal_fillnodata)"
            ),
        ));
    }
    if let Some(extra) = tokens.next()? {
        return Err(GridError::new(
            GridErrorKind::CellCount,
            source,
            Some(extra.line),
            format!(
                "more values than ncols × nrows = {columns} × {rows} = {cells} (the first extra \
                 is `{}`)",
                extra.text
            ),
        ));
    }
    Ok(RawGrid {
        columns,
        rows,
        cell_size,
        west_x,
        south_y,
        heights,
    })
}

/// `NODATA_value` may be any number, NaN included (some exporters write `nan`).
fn number_or_nan(header: &Header, key: &str, source: &str) -> Result<Option<f64>, GridError> {
    let Some((text, line)) = header.get(key) else {
        return Ok(None);
    };
    text.parse::<f64>().map(Some).map_err(|_| {
        GridError::new(
            GridErrorKind::Header,
            source,
            Some(*line),
            format!("`NODATA_value` is `{text}`, not a number"),
        )
    })
}
