//! Path speed along the path: s-dot(s) of the time-optimal planner's profiles and of a
//! closed loop, the figure of `tray-transport plan` and of `simulate`.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{
    legend_dashed, legend_line, legend_upper_right, render, DrawResult, Figure, CAPTION_SIZE,
    DESC_SIZE, FONT, LABEL_SIZE, PALETTE, TITLE_SIZE,
};
use crate::report::ReportError;

/// One curve of the figure: (s, s-dot) points, drawn in the palette's colour `color`,
/// solid or dashed.
#[derive(Debug, Clone, PartialEq)]
pub struct ProfileSeries {
    /// Legend text.
    pub label: String,
    /// (s, s-dot) points in the order drawn.
    pub points: Vec<(f64, f64)>,
    /// Index into the palette.
    pub color: usize,
    /// Dashed (bounds, envelopes) rather than solid.
    pub dashed: bool,
}

/// Writes the path-speed figure as `<stem>.png` and `<stem>.svg`; returns both paths. The
/// y axis spans the solid curves (dashed ones are clipped to 1.5 times their maximum).
pub fn plot_profile(
    title: &str,
    series: &[ProfileSeries],
    stem: impl AsRef<Path>,
) -> Result<[PathBuf; 2], ReportError> {
    if series.iter().all(|s| s.points.is_empty()) {
        return Err(ReportError::EmptyLog);
    }
    render(stem.as_ref(), (1600, 700), &ProfileFigure { title, series })
}

struct ProfileFigure<'a> {
    title: &'a str,
    series: &'a [ProfileSeries],
}

impl Figure for ProfileFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE)?;
        let root = root.titled(self.title, (FONT, TITLE_SIZE))?;
        let all = self.series.iter().flat_map(|s| s.points.iter());
        let (s0, s1) = all
            .clone()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.0), b.max(p.0))
            });
        let solid_max = self
            .series
            .iter()
            .filter(|s| !s.dashed)
            .flat_map(|s| s.points.iter().map(|p| p.1))
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max);
        let any_max = all
            .map(|p| p.1)
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max);
        let y_max = if solid_max > 0.0 {
            (1.5 * solid_max).min(any_max.max(solid_max) * 1.05)
        } else {
            any_max * 1.05
        }
        .max(1e-3);
        let x_range = s0.min(s1)..s1.max(s0 + 1e-6);
        let mut chart = ChartBuilder::on(&root)
            .margin(16)
            .margin_right(30)
            .caption(
                "path speed ds/dt along the path (s = the nominal time)",
                (FONT, CAPTION_SIZE),
            )
            .x_label_area_size(55)
            .y_label_area_size(90)
            .build_cartesian_2d(x_range, 0.0..y_max)?;
        chart
            .configure_mesh()
            .x_desc("path coordinate s [s of nominal time]")
            .y_desc("ds/dt")
            .label_style((FONT, LABEL_SIZE))
            .axis_desc_style((FONT, DESC_SIZE))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        for s in self.series {
            let color = PALETTE[s.color % PALETTE.len()];
            let pts = s.points.iter().map(|&(x, y)| (x, y.min(y_max)));
            if s.dashed {
                chart
                    .draw_series(DashedLineSeries::new(pts, 10, 6, color.stroke_width(2)))?
                    .label(s.label.as_str())
                    .legend(legend_dashed(color));
            } else {
                chart
                    .draw_series(LineSeries::new(pts, color.stroke_width(3)))?
                    .label(s.label.as_str())
                    .legend(legend_line(color, 3));
            }
        }
        legend_upper_right(&mut chart)?;
        Ok(())
    }
}
