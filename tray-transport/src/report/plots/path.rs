//! The desired vs actual object path in two projections.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{
    legend_dashed, legend_line, legend_upper_right, DrawResult, Figure, PlotConfig, CAPTION_SIZE,
    DESC_SIZE, FONT, LABEL_SIZE, PALETTE, TITLE_SIZE,
};
use crate::report::log::LogRow;

pub(super) struct PathFigure<'a> {
    pub(super) rows: &'a [LogRow],
    pub(super) config: &'a PlotConfig,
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
            legend_upper_right(&mut chart)?;
        }
        Ok(())
    }
}
