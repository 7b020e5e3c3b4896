//! Line plots as PNG files (plotters' bitmap backend): a figure of one or more panels, each with
//! labelled axes, a legend and optional shaded time bands.
//!
//! Text is rendered with DejaVu Sans embedded in the binary (`tools/assets/DejaVuSans.ttf`,
//! Bitstream Vera licence in `tools/assets/DejaVuSans-LICENSE.txt`) through plotters' `ab_glyph`
//! backend, so a machine without fontconfig or system fonts draws the same figures.

use std::path::Path;
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};

const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
const FAMILY: &str = "sans-serif";
/// Height of one legend row in pixels (15 px text).
const LEGEND_ROW: f64 = 19.0;

/// A tick label in the shortest form (`5`, `2.5`, `0.25`), without rounding noise.
fn tick(value: &f64) -> String {
    let rounded = (value * 1e6).round() / 1e6;
    if rounded == 0.0 {
        "0".to_owned()
    } else {
        format!("{rounded}")
    }
}

/// Register the embedded font once per process.
fn font() -> Result<(), String> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            register_font(FAMILY, FontStyle::Normal, FONT)
                .map_err(|_| "the embedded DejaVu Sans font does not parse".to_owned())
        })
        .clone()
}

/// One curve.
#[derive(Debug, Clone)]
pub struct Series {
    pub label: String,
    pub color: RGBColor,
    /// Line width in pixels.
    pub width: u32,
    pub points: Vec<(f64, f64)>,
}

/// A shaded interval of the x axis (for example a crossing window).
#[derive(Debug, Clone)]
pub struct Band {
    pub from: f64,
    pub to: f64,
    pub label: String,
    pub color: RGBColor,
}

/// One set of axes.
#[derive(Debug, Clone, Default)]
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    pub bands: Vec<Band>,
    /// Fixed axis ranges; `None` = from the data (x exactly, y with a margin).
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
    /// No legend (the title or the figure says what the curves are).
    pub hide_legend: bool,
}

/// Panels in a grid of `columns` columns under one title.
#[derive(Debug, Clone)]
pub struct Figure {
    pub title: String,
    pub panels: Vec<Panel>,
    pub columns: usize,
    /// Width and height in pixels.
    pub size: (u32, u32),
}

/// Colours that stay apart for the colour-blind (Okabe & Ito 2008).
pub const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 0, 0),
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
];

/// The smallest and largest finite value, widened by 6 % (or by 1 when they coincide).
fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (low, high) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !low.is_finite() {
        return (0.0, 1.0);
    }
    if high - low < 1e-12 {
        return (low - 1.0, high + 1.0);
    }
    let pad = 0.06 * (high - low);
    (low - pad, high + pad)
}

fn draw_panel(area: &DrawingArea<BitMapBackend<'_>, Shift>, panel: &Panel) -> Result<(), String> {
    let error = |e: DrawingAreaErrorKind<_>| format!("plotting `{}`: {e}", panel.title);
    let points = || panel.series.iter().flat_map(|s| s.points.iter());
    // Time axes span the data exactly; values get a margin.
    let (x_min, x_max) = panel.x_range.unwrap_or_else(|| {
        let low = points().map(|p| p.0).fold(f64::INFINITY, f64::min);
        let high = points().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max);
        if low.is_finite() && high > low {
            (low, high)
        } else {
            range(points().map(|p| p.0))
        }
    });
    let (y_min, y_data_max) = panel.y_range.unwrap_or_else(|| {
        range(
            points()
                .filter(|p| p.0 >= x_min && p.0 <= x_max)
                .map(|p| p.1),
        )
    });
    // Head room for the legend (upper left), so that it never hides a curve: the legend's
    // height as a fraction of the plotting area, added above the data.
    let entries = if panel.hide_legend {
        0
    } else {
        panel.series.len() + panel.bands.iter().filter(|b| !b.label.is_empty()).count()
    };
    let plot_height = f64::from(area.dim_in_pixel().1).max(200.0) - 130.0;
    let legend_fraction = if entries == 0 {
        0.0
    } else {
        ((entries as f64 * LEGEND_ROW + 16.0) / plot_height).min(0.6)
    };
    let y_max = y_data_max + (y_data_max - y_min) * legend_fraction / (1.0 - legend_fraction);
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, (FAMILY, 22))
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(78)
        .build_cartesian_2d(x_min..x_max, y_min..y_max)
        .map_err(error)?;
    chart
        .configure_mesh()
        .x_desc(&panel.x_label)
        .y_desc(&panel.y_label)
        .axis_desc_style((FAMILY, 18))
        .label_style((FAMILY, 15))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(205, 205, 205))
        .x_labels(16)
        .y_labels(8)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .draw()
        .map_err(error)?;
    for band in &panel.bands {
        let fill = band.color.mix(0.18).filled();
        let color = band.color;
        let drawn = chart
            .draw_series(std::iter::once(Rectangle::new(
                [(band.from, y_min), (band.to, y_max)],
                fill,
            )))
            .map_err(error)?;
        // An unlabelled band is explained elsewhere (e.g. the figure title).
        if !band.label.is_empty() {
            drawn.label(&band.label).legend(move |(x, y)| {
                Rectangle::new([(x, y - 6), (x + 20, y + 6)], color.mix(0.3).filled())
            });
        }
    }
    for series in &panel.series {
        let style = series.color.stroke_width(series.width);
        chart
            .draw_series(LineSeries::new(series.points.iter().copied(), style))
            .map_err(error)?
            .label(&series.label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
    }
    if panel.hide_legend {
        return Ok(());
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font((FAMILY, 15))
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(150, 150, 150))
        .draw()
        .map_err(error)?;
    Ok(())
}

/// Draw `figure` into the PNG file `path`.
pub fn draw(figure: &Figure, path: &Path) -> Result<(), String> {
    font()?;
    let error = |e: DrawingAreaErrorKind<_>| format!("{}: {e}", path.display());
    let (width, height) = figure.size;
    // Drawn into an RGB buffer and encoded here: plotters' own file encoder pulls in the whole
    // `image` crate (JPEG, BMP, ...) for one PNG.
    let mut pixels = vec![0_u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, figure.size).into_drawing_area();
        root.fill(&WHITE).map_err(error)?;
        let body = root.titled(&figure.title, (FAMILY, 28)).map_err(error)?;
        let columns = figure.columns.max(1);
        let rows = figure.panels.len().div_ceil(columns).max(1);
        for (area, panel) in body
            .split_evenly((rows, columns))
            .iter()
            .zip(&figure.panels)
        {
            draw_panel(area, panel)?;
        }
        root.present().map_err(error)?;
    }
    write_png(path, figure.size, &pixels)
}

/// Writes 8-bit RGB `pixels` of `size` as a PNG file.
fn write_png(path: &Path, (width, height): (u32, u32), pixels: &[u8]) -> Result<(), String> {
    let error = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let file = std::fs::File::create(path).map_err(|e| error(&e))?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(|e| error(&e))?;
    writer.write_image_data(pixels).map_err(|e| error(&e))?;
    writer.finish().map_err(|e| error(&e))
}
