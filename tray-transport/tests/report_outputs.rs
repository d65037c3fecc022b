//! The report pipeline end to end on synthetic log rows: CSV log round trip, summary JSON,
//! and both figures as non-empty PNG and SVG files.
//!
//! The figures are kept in `$CARGO_TARGET_TMPDIR/report_outputs/` for a look.

use std::path::PathBuf;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use tray_transport::report::{
    plot_path, plot_tracking, read_log, roll_pitch_yaw, tracking_error, LogRow, LogWriter,
    PlotConfig, Summary, SummaryConfig, N_JOINTS,
};
use tray_transport::trajectory::{Rectangle, RectangleParams, Trajectory};

const K: usize = 4;
const N_C: usize = 4;
const Q_DOT_MAX: [f64; N_JOINTS] = [1.48, 1.48, 1.75, 1.31, 2.27, 2.36, 2.36];

/// A plausible run: the rectangle tracked with a 40 ms lag, joint 4 saturating at its bound
/// around the corners, Lambda positive with bumps at the accelerations.
fn synthetic_rows() -> Vec<LogRow> {
    let start = Isometry3::from_parts(
        Translation3::new(0.55, -0.2, 0.75),
        UnitQuaternion::identity(),
    );
    let rect = Rectangle::new(RectangleParams {
        start,
        side_a: 0.5,
        side_b: 0.4,
        ..RectangleParams::default()
    })
    .unwrap();
    let dt = 0.008;
    let steps = (5.0 / dt) as usize;
    (0..=steps)
        .map(|k| {
            let t = k as f64 * dt;
            let des = rect.sample(t);
            let lagged = rect.sample(t - 0.04);
            let tilt = UnitQuaternion::from_axis_angle(
                &Vector3::x_axis(),
                0.15 * (des.velocity - lagged.velocity).norm(),
            );
            let actual = Isometry3::from_parts(
                Translation3::from(
                    lagged.position + Vector3::new(0.0, 0.0, -0.002 * (3.0 * t).sin()),
                ),
                tilt,
            );
            let (e_p, e_o) = tracking_error(&des.pose(), &actual);
            let mut r = LogRow::zeros(K * N_C);
            r.time = t;
            r.p_o_des = des.position.into();
            r.p_o = actual.translation.vector.into();
            r.rpy_o_des = roll_pitch_yaw(&des.orientation);
            r.rpy_o = roll_pitch_yaw(&actual.rotation);
            r.e_p = e_p;
            r.e_o = e_o;
            #[allow(clippy::needless_range_loop)] // four arrays filled per joint
            for i in 0..N_JOINTS {
                let raw =
                    (1.0 + 0.3 * i as f64) * lagged.velocity.norm() * (1.0 + (i as f64 + t).sin());
                r.q_dot[i] =
                    raw.clamp(-Q_DOT_MAX[i], Q_DOT_MAX[i]) * if i % 2 == 0 { 1.0 } else { -1.0 };
                r.q[i] = 0.1 * i as f64 + 0.2 * (t + i as f64).sin();
                r.tau[i] = 10.0 * (i as f64 + 1.0) * (0.5 * t).cos();
                r.tau_dot[i] = 5.0 * (2.0 * t + i as f64).sin();
            }
            let a = des.acceleration;
            r.lambda = (0..K * N_C)
                .map(|j| {
                    let (c, e) = ((j / K) as f64, (j % K) as f64);
                    0.6 + 0.05 * c - 0.04 * (a.x * (e - 1.5) + a.y * (c - 1.5)).clamp(-10.0, 10.0)
                })
                .collect();
            r.solve_time_us = 700.0
                + 150.0 * (0.37 * k as f64).sin().abs()
                + if k % 97 == 0 { 900.0 } else { 0.0 };
            r.qp_iterations = 8 + (k % 5) as u32;
            r.slip_margin = r.lambda_min();
            r.slack = 0.0;
            r
        })
        .collect()
}

fn out_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("report_outputs");
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn log_summary_and_figures_are_written() {
    let rows = synthetic_rows();
    let dir = out_dir();

    let log_path = dir.join("log.csv");
    let mut w = LogWriter::create(&log_path, K * N_C).unwrap();
    for r in &rows {
        w.write_row(r).unwrap();
    }
    w.flush().unwrap();
    let back = read_log(&log_path).unwrap();
    assert_eq!(back.len(), rows.len());
    assert_eq!(back, rows);

    let summary =
        Summary::from_rows(&back, &SummaryConfig::new(Q_DOT_MAX), Default::default()).unwrap();
    assert!(summary.e_p_max_mm > summary.e_p_rms_mm && summary.e_p_rms_mm > 1.0);
    assert!(summary.lambda_min > 0.0);
    assert!(summary.velocity_bound_active_share > 0.0 && summary.velocity_bound_active_share < 1.0);
    assert_eq!(summary.slip_events, 0);
    assert!(summary.solve_time_us.max >= 1500.0);
    let json = dir.join("summary.json");
    summary.write_json(&json).unwrap();
    assert!(std::fs::read_to_string(&json)
        .unwrap()
        .contains("\"e_p_rms_mm\""));

    let cfg = PlotConfig::new("Synthetic rectangle run, 4.5 s", Q_DOT_MAX, K);
    let tracking = plot_tracking(&rows, &cfg, dir.join("tracking")).unwrap();
    let path = plot_path(&rows, &cfg, dir.join("path")).unwrap();
    for file in tracking.iter().chain(&path) {
        let bytes = std::fs::read(file).unwrap();
        assert!(
            bytes.len() > 10_000,
            "{} is only {} bytes",
            file.display(),
            bytes.len()
        );
        match file.extension().and_then(|e| e.to_str()) {
            Some("png") => assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n"),
            Some("svg") => {
                let text = String::from_utf8(bytes).unwrap();
                assert!(text.contains("<svg") && text.contains("[mm]"));
            }
            other => panic!("unexpected extension {other:?}"),
        }
    }
}

#[test]
fn empty_logs_are_refused() {
    let cfg = PlotConfig::new("empty", Q_DOT_MAX, K);
    let dir = out_dir();
    assert!(plot_tracking(&[], &cfg, dir.join("empty")).is_err());
    assert!(plot_path(&[], &cfg, dir.join("empty")).is_err());
    assert!(!dir.join("empty.png").exists());
}

#[test]
fn lemniscate_path_figure_shows_the_figure_eight() {
    use tray_transport::trajectory::{Lemniscate, LemniscateParams};
    let l = Lemniscate::new(LemniscateParams {
        centre: nalgebra::Point3::new(0.5, 0.0, 0.7),
        ..LemniscateParams::default()
    })
    .unwrap();
    let rows: Vec<LogRow> = (0..=750)
        .map(|k| {
            let t = 0.008 * k as f64;
            let (des, act) = (l.sample(t), l.sample(t - 0.06));
            let mut r = LogRow::zeros(K * N_C);
            r.time = t;
            r.p_o_des = des.position.into();
            r.p_o = act.position.into();
            r.e_p = (des.position - act.position).norm();
            r.lambda = vec![0.6; K * N_C];
            r
        })
        .collect();
    let cfg = PlotConfig::new("Synthetic lemniscate run, 5.5 s", Q_DOT_MAX, K);
    let [png, svg] = plot_path(&rows, &cfg, out_dir().join("lemniscate_path")).unwrap();
    assert!(std::fs::metadata(png).unwrap().len() > 10_000);
    assert!(std::fs::metadata(svg).unwrap().len() > 10_000);
}

#[test]
fn constant_signals_still_plot() {
    // All-zero errors, Lambda and velocities: degenerate axis ranges must not break drawing.
    let rows: Vec<LogRow> = (0..50)
        .map(|k| {
            let mut r = LogRow::zeros(K * N_C);
            r.time = 0.008 * k as f64;
            r
        })
        .collect();
    let cfg = PlotConfig::new("At rest", Q_DOT_MAX, K);
    let dir = out_dir();
    let [png, _] = plot_tracking(&rows, &cfg, dir.join("at_rest_tracking")).unwrap();
    let [png2, _] = plot_path(&rows, &cfg, dir.join("at_rest_path")).unwrap();
    assert!(std::fs::metadata(png).unwrap().len() > 10_000);
    assert!(std::fs::metadata(png2).unwrap().len() > 10_000);
}
