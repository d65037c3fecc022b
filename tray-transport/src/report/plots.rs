//! Figures of a closed-loop run, drawn with plotters as PNG and SVG.
//!
//! - [`plot_tracking`]: the paper's Figs. 4/5 layout, three stacked panels sharing the time
//!   axis: top e_p \[mm\] (left axis) and e_o \[deg\] (right axis), middle all Lambda components
//!   (coloured by contact, the constraint Lambda >= 0 as a dashed line), bottom q-dot of the
//!   7 joints with their +-limits dashed in the joint's colour, shaded where a bound is
//!   active. q-dot is labelled dq/dt: the font renders no combining dot.
//! - [`plot_path`]: desired vs actual object path in two projections (top view x-y, side
//!   view x-z), equal scale on both axes, start/end point and direction of travel marked.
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

const FONT: &str = "sans-serif";
static FONT_BYTES: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// Tableau-10 colours: distinguishable, print and colour-blind friendly enough.
const PALETTE: [RGBColor; 10] = [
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

fn ensure_font(path: &Path) -> Result<(), ReportError> {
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

type DrawResult = Result<(), Box<dyn Error>>;

/// A figure that can be drawn on any plotters backend.
trait Figure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static;
}

/// Draws a figure into `<stem>.png` and `<stem>.svg`; returns both paths.
fn render(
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
    if rows.is_empty() {
        return Err(ReportError::EmptyLog);
    }
    render(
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
    if rows.is_empty() {
        return Err(ReportError::EmptyLog);
    }
    render(
        stem.as_ref(),
        config.path_size,
        &PathFigure { rows, config },
    )
}

/// Range `[lo, hi]` padded by 8 % of its span (of max(|lo|, |hi|, 1) if lo == hi).
fn padded(lo: f64, hi: f64) -> std::ops::Range<f64> {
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

fn legend_line(color: RGBColor, width: u32) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(width))
}

fn legend_dashed(color: RGBColor) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    // A short solid stub reads as dashed next to the long dashes of the series.
    move |(x, y)| PathElement::new(vec![(x, y), (x + 10, y)], color.stroke_width(2))
}

const TITLE_SIZE: u32 = 34;
const CAPTION_SIZE: u32 = 26;
const LABEL_SIZE: u32 = 20;
const DESC_SIZE: u32 = 22;
const LEGEND_SIZE: u32 = 19;

struct TrackingFigure<'a> {
    rows: &'a [LogRow],
    config: &'a PlotConfig,
}

impl Figure for TrackingFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let rows = self.rows;
        let cfg = self.config;
        root.fill(&WHITE)?;
        let root = root.titled(&cfg.title, (FONT, TITLE_SIZE))?;
        let panels = root.split_evenly((3, 1));
        let (t0, t1) = (rows[0].time, rows[rows.len() - 1].time);
        let t_range = t0..t1.max(t0 + 1e-6);

        // Top: e_p [mm] on the left axis, e_o [deg] on the right axis.
        let ep_max = rows.iter().map(|r| 1e3 * r.e_p).fold(0.0, f64::max);
        let eo_max = rows.iter().map(|r| r.e_o.to_degrees()).fold(0.0, f64::max);
        let mut top = ChartBuilder::on(&panels[0])
            .margin(12)
            .margin_right(24)
            .caption(
                "tracking error  \u{2130} = (e_p, e_o)",
                (FONT, CAPTION_SIZE),
            )
            .x_label_area_size(50)
            .y_label_area_size(105)
            .right_y_label_area_size(105)
            .build_cartesian_2d(t_range.clone(), 0.0..(1.1 * ep_max).max(1e-2))?
            .set_secondary_coord(t_range.clone(), 0.0..(1.1 * eo_max).max(1e-2));
        top.configure_mesh()
            .x_desc("time [s]")
            .y_desc("e_p [mm]")
            .label_style((FONT, LABEL_SIZE))
            .axis_desc_style((FONT, DESC_SIZE))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        top.configure_secondary_axes()
            .y_desc("e_o [deg]")
            .label_style((FONT, LABEL_SIZE))
            .axis_desc_style((FONT, DESC_SIZE))
            .draw()?;
        let (c_p, c_o) = (PALETTE[0], PALETTE[3]);
        top.draw_series(LineSeries::new(
            rows.iter().map(|r| (r.time, 1e3 * r.e_p)),
            c_p.stroke_width(3),
        ))?
        .label("e_p [mm] (left axis)")
        .legend(legend_line(c_p, 3));
        top.draw_secondary_series(LineSeries::new(
            rows.iter().map(|r| (r.time, r.e_o.to_degrees())),
            c_o.stroke_width(3),
        ))?
        .label("e_o [deg] (right axis)")
        .legend(legend_line(c_o, 3));
        top.configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .label_font((FONT, LEGEND_SIZE))
            .draw()?;

        // Middle: all Lambda components, coloured by contact.
        let n_lambda = rows[0].lambda.len();
        let (lmin, lmax) = rows
            .iter()
            .flat_map(|r| r.lambda.iter())
            .fold((0.0_f64, 0.0_f64), |(a, b), &l| (a.min(l), b.max(l)));
        let mut mid = ChartBuilder::on(&panels[1])
            .margin(12)
            .margin_right(24 + 105)
            .caption(
                format!("contact force coefficients \u{039b} ({n_lambda} components)"),
                (FONT, CAPTION_SIZE),
            )
            .x_label_area_size(50)
            .y_label_area_size(105)
            .build_cartesian_2d(t_range.clone(), padded(lmin, lmax))?;
        mid.configure_mesh()
            .x_desc("time [s]")
            .y_desc("\u{039b} [N]")
            .label_style((FONT, LABEL_SIZE))
            .axis_desc_style((FONT, DESC_SIZE))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        let k = cfg.cone_edges;
        for j in 0..n_lambda {
            let group = j.checked_div(k).unwrap_or(j);
            let color = PALETTE[group % PALETTE.len()];
            let series = mid.draw_series(LineSeries::new(
                rows.iter()
                    .map(|r| (r.time, r.lambda.get(j).copied().unwrap_or(f64::NAN))),
                color.stroke_width(2),
            ))?;
            if k > 0 && j % k == 0 {
                series
                    .label(format!(
                        "contact {} (\u{03bb}_{}..\u{03bb}_{})",
                        group + 1,
                        j,
                        j + k - 1
                    ))
                    .legend(legend_line(color, 3));
            } else if k == 0 {
                series
                    .label(format!("\u{03bb}_{j}"))
                    .legend(legend_line(color, 3));
            }
        }
        mid.draw_series(DashedLineSeries::new(
            [(t_range.start, 0.0), (t_range.end, 0.0)],
            12,
            8,
            BLACK.stroke_width(2),
        ))?
        .label("\u{039b} \u{2265} 0 (non-sliding)")
        .legend(legend_dashed(BLACK));
        mid.configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .label_font((FONT, LEGEND_SIZE))
            .draw()?;

        // Bottom: joint velocities with their limits.
        let qd_lim = cfg.q_dot_max.iter().copied().fold(0.0, f64::max);
        let qd_obs = rows
            .iter()
            .flat_map(|r| r.q_dot.iter())
            .fold(0.0_f64, |a, v| a.max(v.abs()));
        let y = 1.12 * qd_lim.max(qd_obs).max(1e-3);
        let mut bot = ChartBuilder::on(&panels[2])
            .margin(12)
            .margin_right(24 + 105)
            .caption(
                "joint velocities dq/dt (dashed: \u{00b1} limits)",
                (FONT, CAPTION_SIZE),
            )
            .x_label_area_size(50)
            .y_label_area_size(105)
            .build_cartesian_2d(t_range.clone(), -y..y)?;
        bot.configure_mesh()
            .x_desc("time [s]")
            .y_desc("dq/dt [rad/s]")
            .label_style((FONT, LABEL_SIZE))
            .axis_desc_style((FONT, DESC_SIZE))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        // Shade where a joint is at its velocity bound (the constraint binds).
        let active = |r: &LogRow| {
            r.q_dot
                .iter()
                .zip(&cfg.q_dot_max)
                .any(|(v, m)| v.abs() >= (1.0 - cfg.velocity_bound_tolerance) * m)
        };
        let shade = RGBColor(255, 190, 90).mix(0.35);
        let mut intervals = Vec::new();
        let mut open: Option<f64> = None;
        for (k, r) in rows.iter().enumerate() {
            let next = rows.get(k + 1).map_or(r.time, |n| n.time);
            match (active(r), open) {
                (true, None) => open = Some(r.time),
                (false, Some(a)) => {
                    intervals.push((a, r.time));
                    open = None;
                }
                _ => {}
            }
            if k + 1 == rows.len() {
                if let Some(a) = open {
                    intervals.push((a, next));
                }
            }
        }
        let shaded = bot.draw_series(
            intervals
                .iter()
                .map(|&(a, b)| Rectangle::new([(a, -y), (b, y)], shade.filled())),
        )?;
        if !intervals.is_empty() {
            shaded.label("velocity bound active").legend(move |(x, y)| {
                Rectangle::new([(x, y - 7), (x + 24, y + 7)], shade.filled())
            });
        }
        for (i, &color) in PALETTE.iter().enumerate().take(N_JOINTS) {
            bot.draw_series(LineSeries::new(
                rows.iter().map(|r| (r.time, r.q_dot[i])),
                color.stroke_width(2),
            ))?
            .label(format!("joint {}", i + 1))
            .legend(legend_line(color, 3));
            let lim = cfg.q_dot_max[i];
            for sign in [1.0, -1.0] {
                bot.draw_series(DashedLineSeries::new(
                    [(t_range.start, sign * lim), (t_range.end, sign * lim)],
                    10,
                    7,
                    color.stroke_width(2),
                ))?;
            }
        }
        bot.configure_series_labels()
            .position(emptiest_corner(rows, &t_range, y))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .label_font((FONT, LEGEND_SIZE))
            .draw()?;
        Ok(())
    }
}

/// The corner of the q-dot panel (time range `t`, y in `-y..y`) with the fewest joint
/// velocity samples under the legend's box (the outer quarter of the time axis, the
/// outer 90 % of a half of the y axis), so the legend does not hide a joint at its bound.
/// Ties keep the first of upper right, lower right, upper left, lower left.
fn emptiest_corner(rows: &[LogRow], t: &std::ops::Range<f64>, y: f64) -> SeriesLabelPosition {
    let span = (t.end - t.start).max(f64::MIN_POSITIVE);
    let count = |right: bool, upper: bool| {
        rows.iter()
            .filter(|r| {
                let f = (r.time - t.start) / span;
                if right {
                    f > 0.75
                } else {
                    f < 0.25
                }
            })
            .map(|r| {
                r.q_dot
                    .iter()
                    .filter(|&&v| if upper { v > 0.1 * y } else { v < -0.1 * y })
                    .count()
            })
            .sum::<usize>()
    };
    [
        (SeriesLabelPosition::UpperRight, count(true, true)),
        (SeriesLabelPosition::LowerRight, count(true, false)),
        (SeriesLabelPosition::UpperLeft, count(false, true)),
        (SeriesLabelPosition::LowerLeft, count(false, false)),
    ]
    .into_iter()
    .fold(
        None,
        |best: Option<(SeriesLabelPosition, usize)>, c| match best {
            Some(b) if b.1 <= c.1 => Some(b),
            _ => Some(c),
        },
    )
    .map_or(SeriesLabelPosition::UpperRight, |b| b.0)
}

struct PathFigure<'a> {
    rows: &'a [LogRow],
    config: &'a PlotConfig,
}

impl Figure for PathFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        let rows = self.rows;
        root.fill(&WHITE)?;
        let root = root.titled(
            &format!("{}: desired vs actual object path", self.config.title),
            (FONT, TITLE_SIZE),
        )?;
        let panels = root.split_evenly((1, 2));
        let views: [(usize, usize, &str, &str, &str); 2] = [
            (0, 1, "top view (x-y)", "x [mm]", "y [mm]"),
            (0, 2, "side view (x-z)", "x [mm]", "z [mm]"),
        ];
        for (panel, (a, b, caption, xd, yd)) in panels.iter().zip(views) {
            let des: Vec<(f64, f64)> = rows
                .iter()
                .map(|r| (1e3 * r.p_o_des[a], 1e3 * r.p_o_des[b]))
                .collect();
            let act: Vec<(f64, f64)> = rows
                .iter()
                .map(|r| (1e3 * r.p_o[a], 1e3 * r.p_o[b]))
                .collect();
            // Equal scale on both axes: the window's aspect is the plotting area's.
            let (mut xlo, mut xhi, mut ylo, mut yhi) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
            for &(x, y) in des.iter().chain(&act) {
                xlo = xlo.min(x);
                xhi = xhi.max(x);
                ylo = ylo.min(y);
                yhi = yhi.max(y);
            }
            // Headroom above the path for the legend (upper right).
            yhi += 0.3 * (xhi - xlo).max(yhi - ylo);
            let panel = panel.titled(caption, (FONT, CAPTION_SIZE))?;
            let (w, h) = panel.dim_in_pixel();
            let (margin, margin_right, x_area, y_area) = (16, 32, 55, 95);
            let pw = f64::from(w.saturating_sub(margin + margin_right + y_area).max(1));
            let ph = f64::from(h.saturating_sub(2 * margin + x_area).max(1));
            let mm_per_px = ((xhi - xlo) / pw).max((yhi - ylo) / ph).max(1e-3) * 1.15;
            let (xc, yc) = (0.5 * (xlo + xhi), 0.5 * (ylo + yhi));
            let (hx, hy) = (0.5 * pw * mm_per_px, 0.5 * ph * mm_per_px);
            let mut chart = ChartBuilder::on(&panel)
                .margin(margin)
                .margin_right(margin_right)
                .x_label_area_size(x_area)
                .y_label_area_size(y_area)
                .build_cartesian_2d((xc - hx)..(xc + hx), (yc - hy)..(yc + hy))?;
            chart
                .configure_mesh()
                .x_desc(xd)
                .y_desc(yd)
                .x_labels(8)
                .y_labels(8)
                .x_label_formatter(&|v| format!("{v:.0}"))
                .y_label_formatter(&|v| format!("{v:.0}"))
                .label_style((FONT, LABEL_SIZE))
                .axis_desc_style((FONT, DESC_SIZE))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()?;
            let c_des = RGBColor(60, 60, 60);
            let c_act = PALETTE[0];
            // Actual underneath (wide), desired dashed on top so both stay visible.
            chart
                .draw_series(LineSeries::new(act.iter().copied(), c_act.stroke_width(5)))?
                .label("actual p_o")
                .legend(legend_line(c_act, 5));
            chart
                .draw_series(DashedLineSeries::new(
                    des.iter().copied(),
                    14,
                    8,
                    c_des.stroke_width(2),
                ))?
                .label("desired p_o*")
                .legend(legend_dashed(c_des));
            // Direction arrows on the desired path at 1/8, 3/8, 5/8, 7/8 of the run.
            let length = 22.0 * mm_per_px / 1.15;
            let arrows: Vec<Polygon<(f64, f64)>> = [1, 3, 5, 7]
                .iter()
                .filter_map(|&e| {
                    let i = (e * des.len() / 8).clamp(1, des.len().saturating_sub(2).max(1));
                    let (p0, p1) = (des.get(i - 1)?, des.get(i + 1)?);
                    let (dx, dy) = (p1.0 - p0.0, p1.1 - p0.1);
                    let norm = dx.hypot(dy);
                    if norm < 1e-3 * mm_per_px {
                        return None;
                    }
                    let (ux, uy) = (dx / norm, dy / norm);
                    let (cx, cy) = des[i];
                    let tip = (cx + 0.5 * length * ux, cy + 0.5 * length * uy);
                    let (bx, by) = (cx - 0.5 * length * ux, cy - 0.5 * length * uy);
                    let (px, py) = (-uy * 0.45 * length, ux * 0.45 * length);
                    Some(Polygon::new(
                        vec![tip, (bx + px, by + py), (bx - px, by - py)],
                        c_des.filled(),
                    ))
                })
                .collect();
            if !arrows.is_empty() {
                chart
                    .draw_series(arrows)?
                    .label("direction")
                    .legend(move |(x, y)| {
                        Polygon::new(
                            vec![(x + 22, y), (x + 4, y - 7), (x + 4, y + 7)],
                            c_des.filled(),
                        )
                    });
            }
            chart
                .draw_series(std::iter::once(Circle::new(des[0], 9, BLACK.filled())))?
                .label("start / end")
                .legend(|(x, y)| Circle::new((x + 12, y), 7, BLACK.filled()));
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.85))
                .border_style(RGBColor(160, 160, 160))
                .label_font((FONT, LEGEND_SIZE))
                .draw()?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A joint at its upper bound late in the run pushes the legend to the lower right;
    /// with the lower right busy too it moves left.
    #[test]
    fn legend_avoids_the_data() {
        let rows = |late: f64, late_2: f64| -> Vec<LogRow> {
            (0..100)
                .map(|k| {
                    let mut r = LogRow::zeros(4);
                    r.time = 0.01 * k as f64;
                    if k > 80 {
                        r.q_dot[3] = late;
                        r.q_dot[1] = late_2;
                    }
                    r
                })
                .collect()
        };
        let t = 0.0..0.99;
        assert!(matches!(
            emptiest_corner(&rows(0.0, 0.0), &t, 2.0),
            SeriesLabelPosition::UpperRight
        ));
        assert!(matches!(
            emptiest_corner(&rows(1.3, 0.0), &t, 2.0),
            SeriesLabelPosition::LowerRight
        ));
        assert!(matches!(
            emptiest_corner(&rows(1.3, -1.0), &t, 2.0),
            SeriesLabelPosition::UpperLeft
        ));
    }
}
