//! The paper-style tracking figure (Figs. 4/5): e_p/e_o, Lambda, q-dot.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{
    legend_dashed, legend_line, padded, DrawResult, Figure, PlotConfig, CAPTION_SIZE, DESC_SIZE,
    FONT, LABEL_SIZE, LEGEND_SIZE, PALETTE, TITLE_SIZE,
};
use crate::report::log::{LogRow, N_JOINTS};

pub(super) struct TrackingFigure<'a> {
    pub(super) rows: &'a [LogRow],
    pub(super) config: &'a PlotConfig,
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
        // The plant's true-cone margin (what any force distribution leaves of the friction
        // cones; negative: slip or lift-off) on the right axis.
        let (mmin, mmax) = rows
            .iter()
            .map(|r| r.slip_margin)
            .filter(|m| m.is_finite())
            .fold((0.0_f64, 0.0_f64), |(a, b), m| (a.min(m), b.max(m)));
        let mut mid = ChartBuilder::on(&panels[1])
            .margin(12)
            .margin_right(24)
            .caption(
                format!(
                    "contact force coefficients \u{039b} ({n_lambda} components, minimum norm) and the true-cone margin"
                ),
                (FONT, CAPTION_SIZE),
            )
            .x_label_area_size(50)
            .y_label_area_size(105)
            .right_y_label_area_size(105)
            .build_cartesian_2d(t_range.clone(), padded(lmin, lmax))?
            .set_secondary_coord(t_range.clone(), padded(mmin, mmax));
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
        mid.configure_secondary_axes()
            .y_desc("true-cone margin [N]")
            .label_style((FONT, LABEL_SIZE))
            .axis_desc_style((FONT, DESC_SIZE))
            .draw()?;
        let grey = RGBColor(90, 90, 90);
        mid.draw_secondary_series(LineSeries::new(
            rows.iter().map(|r| (r.time, r.slip_margin)),
            grey.stroke_width(3),
        ))?
        .label("true-cone margin (plant, right axis)")
        .legend(legend_line(grey, 3));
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
