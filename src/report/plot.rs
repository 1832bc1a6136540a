//! Line plots of runs (tracking, error, drive) as SVG and PNG, with plotters.
//!
//! No system fonts: DejaVu Sans is embedded (`fonts/DejaVuSans.ttf`, licence beside it) and
//! registered with plotters' ab_glyph backend as `sans-serif` the first time a plot is drawn. The
//! SVG writes its text as text (a viewer substitutes its own sans-serif); the PNG is rasterised
//! with the embedded font, so it looks the same on every machine.
//!
//! ```no_run
//! use pum_bridge::report::plot::{Series, plot_series};
//!
//! let reference: Vec<(f64, f64)> = (0..1000).map(|k| (k as f64 * 1e-3, (k as f64 * 0.03).sin())).collect();
//! let files = plot_series(
//!     "out/tracking".as_ref(),
//!     "5 Hz sine",
//!     "t (s)",
//!     "position (mm)",
//!     &[Series { name: "reference", points: &reference }],
//! )?;
//! println!("{} {}", files.svg.display(), files.png.display());
//! # Ok::<(), pum_bridge::report::plot::PlotError>(())
//! ```

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use crate::record::atomic_file::{commit, partial_path};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};

/// The embedded font (DejaVu Sans 2.37, Bitstream Vera licence: `fonts/LICENSE-DejaVu.txt`).
static DEJAVU_SANS: &[u8] = include_bytes!("fonts/DejaVuSans.ttf");

/// Family name the plots ask for; the embedded font is registered under it.
pub(crate) const FONT_FAMILY: &str = "sans-serif";

/// Size of every plot, pixels (the SVG's nominal size too).
pub const PLOT_SIZE_PX: (u32, u32) = (1200, 600);

/// Line colours, in series order: the figures' colour-blind-safe Okabe–Ito hues, without their
/// grey.
const PALETTE: &[RGBColor] = super::figure::SERIES_COLOURS.split_at(6).0;

/// Why a plot was not written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// No series has a single finite point.
    #[error("plot `{title}`: no finite data point in {series} series")]
    NoData {
        /// The plot's title.
        title: String,
        /// How many series were given.
        series: usize,
    },
    /// The directory of the plot could not be created.
    #[error("cannot create {}: {source}", dir.display())]
    Directory {
        /// The directory.
        dir: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// plotters failed to draw or to write the file.
    #[error("cannot draw {}: {message}", path.display())]
    Drawing {
        /// The file being drawn.
        path: PathBuf,
        /// plotters' message.
        message: String,
    },
    /// The embedded font was refused by ab_glyph.
    #[error("the embedded DejaVu Sans font could not be registered")]
    Font,
}

/// One line of a plot.
#[derive(Debug, Clone, Copy)]
pub struct Series<'a> {
    /// Legend text.
    pub name: &'a str,
    /// (x, y) points in order; non-finite points are skipped.
    pub points: &'a [(f64, f64)],
}

/// The two files of a plot.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PlotFiles {
    /// `<stem>.svg`.
    pub svg: PathBuf,
    /// `<stem>.png`.
    pub png: PathBuf,
}

/// Draws `series` into `<path_stem>.svg` and `<path_stem>.png` (creating the directory).
pub fn plot_series(
    path_stem: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series<'_>],
) -> Result<PlotFiles, PlotError> {
    register_embedded_font()?;
    let ranges = Ranges::of(series).ok_or_else(|| PlotError::NoData {
        title: title.to_owned(),
        series: series.len(),
    })?;
    let files = PlotFiles::create(path_stem)?;
    let labels = Labels {
        title,
        x_label,
        y_label,
    };
    let drawing_error = |path: &Path| {
        let path = path.to_owned();
        move |e: String| PlotError::Drawing { path, message: e }
    };
    // Each file is drawn beside its name and renamed into place: complete, or absent (a drawing
    // that fails — a full disk — takes its partial file with it).
    let (svg, png) = (partial_path(&files.svg), partial_path(&files.png));
    let drawn = {
        let root = SVGBackend::new(&svg, PLOT_SIZE_PX).into_drawing_area();
        draw(&root, &labels, &ranges, series)
    };
    if let Err(e) = drawn {
        let _ = std::fs::remove_file(&svg);
        return Err(drawing_error(&files.svg)(e));
    }
    commit(&svg, &files.svg).map_err(|e| drawing_error(&files.svg)(e.to_string()))?;
    let drawn = {
        let root = BitMapBackend::new(&png, PLOT_SIZE_PX).into_drawing_area();
        draw(&root, &labels, &ranges, series)
    };
    if let Err(e) = drawn {
        let _ = std::fs::remove_file(&png);
        return Err(drawing_error(&files.png)(e));
    }
    commit(&png, &files.png).map_err(|e| drawing_error(&files.png)(e.to_string()))?;
    Ok(files)
}

impl PlotFiles {
    /// The two files of `stem`, its directory created.
    pub(crate) fn create(stem: &Path) -> Result<PlotFiles, PlotError> {
        if let Some(dir) = stem.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|source| PlotError::Directory {
                dir: dir.to_owned(),
                source,
            })?;
        }
        Ok(PlotFiles {
            svg: with_suffix(stem, ".svg"),
            png: with_suffix(stem, ".png"),
        })
    }
}

/// Registers the embedded font once per process.
pub(crate) fn register_embedded_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED
        .get_or_init(|| register_font(FONT_FAMILY, FontStyle::Normal, DEJAVU_SANS).is_ok());
    if ok { Ok(()) } else { Err(PlotError::Font) }
}

/// `stem` + `suffix`, without `Path::with_extension` eating a dot inside the stem (`e0_0.05`).
fn with_suffix(stem: &Path, suffix: &str) -> PathBuf {
    let mut name = OsString::from(stem.as_os_str());
    name.push(suffix);
    PathBuf::from(name)
}

struct Labels<'a> {
    title: &'a str,
    x_label: &'a str,
    y_label: &'a str,
}

/// Axis ranges over every finite point, the y range padded by 5 %.
struct Ranges {
    x: (f64, f64),
    y: (f64, f64),
}

impl Ranges {
    fn of(series: &[Series<'_>]) -> Option<Self> {
        let finite = series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter(|(x, y)| x.is_finite() && y.is_finite());
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        let mut any = false;
        for &(x, y) in finite {
            any = true;
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        if !any {
            return None;
        }
        // A flat line still needs a non-empty axis.
        let pad = |lo: f64, hi: f64, relative: f64| {
            let span = hi - lo;
            let p = if span > 0.0 {
                span * relative
            } else {
                lo.abs().max(1e-6) * 0.05
            };
            (lo - p, hi + p)
        };
        Some(Ranges {
            x: if x1 > x0 { (x0, x1) } else { pad(x0, x1, 0.0) },
            y: pad(y0, y1, 0.05),
        })
    }
}

/// Tick text with as many decimals as the axis span needs (errors are µm on an mm axis).
fn tick(value: f64, span: f64) -> String {
    let decimals = (2.0 - span.log10().floor()).clamp(0.0, 9.0) as usize;
    format!("{value:.decimals$}")
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    labels: &Labels<'_>,
    ranges: &Ranges,
    series: &[Series<'_>],
) -> Result<(), String> {
    let text = |size: u32| (FONT_FAMILY, size).into_font();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let mut chart = ChartBuilder::on(root)
        .caption(labels.title, text(26))
        .margin(14)
        .x_label_area_size(50)
        .y_label_area_size(90)
        .build_cartesian_2d(ranges.x.0..ranges.x.1, ranges.y.0..ranges.y.1)
        .map_err(|e| e.to_string())?;
    let (x_span, y_span) = (ranges.x.1 - ranges.x.0, ranges.y.1 - ranges.y.0);
    chart
        .configure_mesh()
        .x_desc(labels.x_label)
        .y_desc(labels.y_label)
        .label_style(text(16))
        .axis_desc_style(text(18))
        .x_label_formatter(&|v| tick(*v, x_span))
        .y_label_formatter(&|v| tick(*v, y_span))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| e.to_string())?;
    for (i, s) in series.iter().enumerate() {
        let colour = PALETTE[i % PALETTE.len()];
        let points = s
            .points
            .iter()
            .copied()
            .filter(|(x, y)| x.is_finite() && y.is_finite());
        chart
            // One pixel: plotters joins thicker polylines with miters, and the sharp reversals of a
            // chattering drive turn them into spikes far outside the plot area.
            .draw_series(LineSeries::new(points, colour.stroke_width(1)))
            .map_err(|e| e.to_string())?
            .label(s.name)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 24, y)], colour.stroke_width(3)));
    }
    chart
        .configure_series_labels()
        .label_font(text(16))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| e.to_string())?;
    root.present().map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_an_svg_and_a_png() {
        let dir = tempfile::tempdir().unwrap();
        let wave: Vec<(f64, f64)> = (0..500)
            .map(|k| (k as f64 * 1e-3, 1e-3 * (k as f64 * 0.05).sin()))
            .collect();
        let flat: Vec<(f64, f64)> = vec![(0.0, 2e-4), (0.5, 2e-4), (0.6, f64::NAN)];
        let stem = dir.path().join("nested").join("e0_0.05_error");
        let files = plot_series(
            &stem,
            "error, e0 = 0.05 mm",
            "t (s)",
            "e (mm)",
            &[
                Series {
                    name: "e",
                    points: &wave,
                },
                Series {
                    name: "1 µm",
                    points: &flat,
                },
            ],
        )
        .unwrap();
        assert!(files.svg.ends_with("e0_0.05_error.svg"), "{files:?}");
        let svg = std::fs::read_to_string(&files.svg).unwrap();
        assert!(svg.starts_with("<svg") || svg.starts_with("<?xml"));
        assert!(svg.contains("error, e0 = 0.05 mm") && svg.contains("1 µm"));
        let png = std::fs::read(&files.png).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        assert!(
            png.len() > 10_000,
            "a 1200×600 chart with text: {} bytes",
            png.len()
        );
    }

    #[test]
    fn no_finite_point_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let nan = [(f64::NAN, 1.0)];
        let err = plot_series(
            &dir.path().join("x"),
            "empty",
            "t",
            "y",
            &[Series {
                name: "nan",
                points: &nan,
            }],
        )
        .unwrap_err();
        assert!(matches!(err, PlotError::NoData { series: 1, .. }), "{err}");
    }

    #[test]
    fn ticks_follow_the_span() {
        assert_eq!(tick(0.00123, 0.004), "0.00123");
        assert_eq!(tick(1.5, 4.0), "1.50");
        assert_eq!(tick(250.0, 1000.0), "250");
    }
}
