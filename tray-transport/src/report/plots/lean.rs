//! The tray's tilt and the friction left along the path: what a tilting tray does with the
//! friction the level one leaves unused.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{
    legend_dashed, legend_line, legend_upper_right as legend, padded, render_log, Chart,
    DrawResult, Figure, CAPTION_SIZE, DESC_SIZE, FONT, LABEL_SIZE, PALETTE, TITLE_SIZE,
};
use crate::report::log::LogRow;
use crate::report::ReportError;

/// Writes the lean figure as `<stem>.png` and `<stem>.svg`, two panels over the path
/// coordinate s: the tray normal's tilt from the reference's \[deg\] (with the controller's
/// tilt limit `max_tilt_deg`, dashed, when it has one), and the plant's true-cone margin
/// min over contacts of mu f_n - ||f_t|| \[N\] (the friction left; the object slides below 0).
/// Returns both paths.
pub fn plot_lean(
    title: &str,
    rows: &[LogRow],
    max_tilt_deg: Option<f64>,
    stem: impl AsRef<Path>,
) -> Result<[PathBuf; 2], ReportError> {
    render_log(
        rows,
        stem.as_ref(),
        (1600, 1000),
        &LeanFigure {
            title,
            rows,
            max_tilt_deg,
        },
    )
}

struct LeanFigure<'a> {
    title: &'a str,
    rows: &'a [LogRow],
    max_tilt_deg: Option<f64>,
}

impl Figure for LeanFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let root = root.titled(self.title, (FONT, TITLE_SIZE))?;
        let panels = root.split_evenly((2, 1));
        let s_max = self.rows.iter().map(|r| r.s).fold(0.0, f64::max).max(1e-6);
        let tilt: Vec<(f64, f64)> = self
            .rows
            .iter()
            .map(|r| (r.s, r.tilt.to_degrees()))
            .collect();
        let margin: Vec<(f64, f64)> = self.rows.iter().map(|r| (r.s, r.slip_margin)).collect();
        let finite_max = |v: &[(f64, f64)]| {
            v.iter()
                .map(|p| p.1)
                .filter(|y| y.is_finite())
                .fold(f64::NEG_INFINITY, f64::max)
        };
        let finite_min = |v: &[(f64, f64)]| {
            v.iter()
                .map(|p| p.1)
                .filter(|y| y.is_finite())
                .fold(f64::INFINITY, f64::min)
        };

        // Tilt, with the limit.
        let t_hi = finite_max(&tilt)
            .max(self.max_tilt_deg.unwrap_or(0.0))
            .max(1.0);
        let mut chart = panel(
            &panels[0],
            "tray tilt from level along the path",
            "tilt [deg]",
            s_max,
            padded(0.0, t_hi),
        )?;
        chart
            .draw_series(LineSeries::new(tilt, PALETTE[3].stroke_width(3)))?
            .label("tilt of the tray normal")
            .legend(legend_line(PALETTE[3], 3));
        if let Some(limit) = self.max_tilt_deg {
            chart
                .draw_series(DashedLineSeries::new(
                    [(0.0, limit), (s_max, limit)],
                    10,
                    6,
                    PALETTE[7].stroke_width(2),
                ))?
                .label(format!("the controller's tilt limit ({limit:.0} deg)"))
                .legend(legend_dashed(PALETTE[7]));
        }
        legend(&mut chart)?;

        // The friction left.
        let (m_lo, m_hi) = (finite_min(&margin).min(0.0), finite_max(&margin).max(1e-3));
        let mut chart = panel(
            &panels[1],
            "friction left: the true-cone margin of the contact forces (plant)",
            "min mu f_n - |f_t| [N]",
            s_max,
            padded(m_lo, m_hi),
        )?;
        chart
            .draw_series(LineSeries::new(margin, PALETTE[0].stroke_width(3)))?
            .label("true-cone margin")
            .legend(legend_line(PALETTE[0], 3));
        let dark = RGBColor(60, 60, 60);
        chart
            .draw_series(DashedLineSeries::new(
                [(0.0, 0.0), (s_max, 0.0)],
                10,
                6,
                dark.stroke_width(2),
            ))?
            .label("0: the object slides below")
            .legend(legend_dashed(dark));
        legend(&mut chart)?;
        Ok(())
    }
}

/// A panel over the path coordinate `0..s_max` with its caption, y label and range, and the
/// mesh drawn.
fn panel<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    caption: &str,
    y_desc: &str,
    s_max: f64,
    y: std::ops::Range<f64>,
) -> Result<Chart<'a, DB>, Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    let mut chart = ChartBuilder::on(area)
        .margin(16)
        .margin_right(30)
        .caption(caption, (FONT, CAPTION_SIZE))
        .x_label_area_size(50)
        .y_label_area_size(90)
        .build_cartesian_2d(0.0..s_max, y)?;
    chart
        .configure_mesh()
        .x_desc("path coordinate s [s of nominal time]")
        .y_desc(y_desc)
        .label_style((FONT, LABEL_SIZE))
        .axis_desc_style((FONT, DESC_SIZE))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;
    Ok(chart)
}
