//! Figures of a closed-loop run, drawn with plotters as PNG and SVG.
//!
//! - [`plot_tracking`]: the paper's Figs. 4/5 layout, three stacked panels sharing the time
//!   axis: top e_p \[mm\] (left axis) and e_o \[deg\] (right axis), middle all Lambda components
//!   (coloured by contact, the constraint Lambda >= 0 as a dashed line), bottom q-dot of the
//!   7 joints with their +-limits dashed in the joint's colour, shaded where a bound is
//!   active. q-dot is labelled dq/dt: the font renders no combining dot.
//! - [`plot_path`]: desired vs actual object path in two projections (top view x-y, side
//!   view x-z), equal scale on both axes, start/end point and direction of travel marked.
//! - [`plot_lean`]: the tray's tilt and the friction left (the true-cone margin) along the
//!   path coordinate.
//!
//! Text is rendered with DejaVu Sans, embedded with `include_bytes!` and registered once as
//! plotters' "sans-serif" (ab_glyph feature), so no system font is needed.

use std::error::Error;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::log::{LogRow, N_JOINTS};
use super::ReportError;

mod lean;
mod path;
mod profile;
mod tracking;

pub use lean::plot_lean;
use path::PathFigure;
pub use profile::{plot_profile, ProfileSeries};
use tracking::TrackingFigure;

pub(super) const FONT: &str = "sans-serif";
pub(super) static FONT_BYTES: &[u8] = include_bytes!("../../../assets/DejaVuSans.ttf");

/// Tableau-10 colours: distinguishable, print and colour-blind friendly enough.
pub(super) const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// What the figures need besides the log rows.
#[derive(Clone, Debug, PartialEq)]
pub struct PlotConfig {
    /// Figure title, e.g. "Rectangle, 4.5 s, torque mode".
    pub title: String,
    /// Joint velocity limits q-dot_max [rad/s], drawn as dashed +-bounds.
    pub q_dot_max: [f64; N_JOINTS],
    /// Friction cone edges k per contact: Lambda components are coloured by contact
    /// (component j belongs to contact j / k). 0 colours every component on its own.
    pub cone_edges: usize,
    /// A joint's velocity bound counts as active (shaded) when |q-dot_i| >= (1 - tolerance)
    /// q-dot_max_i; the same rule as [`super::SummaryConfig`]. Default 0.01.
    pub velocity_bound_tolerance: f64,
    /// Bitmap size \[px\] of the tracking figure (the SVG uses the same size in user units).
    pub tracking_size: (u32, u32),
    /// Bitmap size \[px\] of the path figure.
    pub path_size: (u32, u32),
}

impl PlotConfig {
    /// A configuration with the default figure sizes (1600 x 1500, 1600 x 800).
    pub fn new(title: impl Into<String>, q_dot_max: [f64; N_JOINTS], cone_edges: usize) -> Self {
        Self {
            title: title.into(),
            q_dot_max,
            cone_edges,
            velocity_bound_tolerance: 0.01,
            tracking_size: (1600, 1500),
            path_size: (1600, 800),
        }
    }
}

pub(super) fn ensure_font(path: &Path) -> Result<(), ReportError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(ReportError::Plot {
            path: path.to_path_buf(),
            message: "embedded DejaVu Sans font could not be registered".into(),
        })
    }
}

pub(super) type DrawResult = Result<(), Box<dyn Error>>;

/// A figure that can be drawn on any plotters backend.
pub(super) trait Figure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static;
}

/// [`render`] for a figure of a run's log `rows`: an empty log is refused.
pub(super) fn render_log(
    rows: &[LogRow],
    stem: &Path,
    size: (u32, u32),
    figure: &impl Figure,
) -> Result<[PathBuf; 2], ReportError> {
    if rows.is_empty() {
        return Err(ReportError::EmptyLog);
    }
    render(stem, size, figure)
}

/// Draws a figure into `<stem>.png` and `<stem>.svg`; returns both paths.
pub(super) fn render(
    stem: &Path,
    size: (u32, u32),
    figure: &impl Figure,
) -> Result<[PathBuf; 2], ReportError> {
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    ensure_font(&png)?;
    let fail = |path: &Path, e: Box<dyn Error>| ReportError::Plot {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    {
        let root = BitMapBackend::new(&png, size).into_drawing_area();
        figure.draw(&root).map_err(|e| fail(&png, e))?;
        root.present().map_err(|e| fail(&png, e.into()))?;
    }
    {
        let root = SVGBackend::new(&svg, size).into_drawing_area();
        figure.draw(&root).map_err(|e| fail(&svg, e))?;
        root.present().map_err(|e| fail(&svg, e.into()))?;
    }
    Ok([png, svg])
}

/// Writes the paper-style tracking figure (e_p/e_o, Lambda, q-dot) as `<stem>.png` and
/// `<stem>.svg`; returns both paths.
pub fn plot_tracking(
    rows: &[LogRow],
    config: &PlotConfig,
    stem: impl AsRef<Path>,
) -> Result<[PathBuf; 2], ReportError> {
    render_log(
        rows,
        stem.as_ref(),
        config.tracking_size,
        &TrackingFigure { rows, config },
    )
}

/// Writes the desired vs actual path figure (x-y and x-z projections) as `<stem>.png` and
/// `<stem>.svg`; returns both paths.
pub fn plot_path(
    rows: &[LogRow],
    config: &PlotConfig,
    stem: impl AsRef<Path>,
) -> Result<[PathBuf; 2], ReportError> {
    render_log(
        rows,
        stem.as_ref(),
        config.path_size,
        &PathFigure { rows, config },
    )
}

/// Range `[lo, hi]` padded by 8 % of its span (of max(|lo|, |hi|, 1) if lo == hi).
pub(super) fn padded(lo: f64, hi: f64) -> std::ops::Range<f64> {
    let (lo, hi) = if lo.is_finite() && hi.is_finite() {
        (lo, hi)
    } else {
        (0.0, 1.0)
    };
    let span = if hi > lo {
        hi - lo
    } else {
        hi.abs().max(lo.abs()).max(1.0)
    };
    (lo - 0.08 * span)..(hi + 0.08 * span)
}

pub(super) fn legend_line(
    color: RGBColor,
    width: u32,
) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(width))
}

pub(super) fn legend_dashed(color: RGBColor) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    // A short solid stub reads as dashed next to the long dashes of the series.
    move |(x, y)| PathElement::new(vec![(x, y), (x + 10, y)], color.stroke_width(2))
}

/// A chart over two `f64` axes.
pub(super) type Chart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// The series legend of `chart` in its upper right corner, on a translucent white box.
pub(super) fn legend_upper_right<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(160, 160, 160))
        .label_font((FONT, LEGEND_SIZE))
        .draw()?;
    Ok(())
}

pub(super) const TITLE_SIZE: u32 = 34;
pub(super) const CAPTION_SIZE: u32 = 26;
pub(super) const LABEL_SIZE: u32 = 20;
pub(super) const DESC_SIZE: u32 = 22;
pub(super) const LEGEND_SIZE: u32 = 19;
