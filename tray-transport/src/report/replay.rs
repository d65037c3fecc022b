//! An animated replay of a closed-loop run: the arm, the tray, the object, its contact
//! forces and the plan's end, seen from the side and from above, as an animated GIF.
//!
//! Drawn from the log alone (the joint positions, the object's pose, the plant-side Lambda,
//! the plan's last stage) and the robot model, so any `log.csv` can be replayed. A GIF needs
//! no viewer and shows in a README; the projections are orthographic (x-z from the side,
//! x-y from above, equal scales).

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use plotters::coord::Shift;
use plotters::prelude::*;

use super::log::LogRow;
use super::plots::{ensure_font, FONT, PALETTE};
use super::ReportError;
use crate::controller::system::{JointVector, TraySystem};
use crate::object::{ContactModel, PaperContactModel};

/// What the replay needs besides the log.
#[derive(Clone, Debug, PartialEq)]
pub struct ReplayConfig {
    /// Title above both views.
    pub title: String,
    /// Frame size (px).
    pub size: (u32, u32),
    /// Log rows per frame (6 at 8 ms: 48 ms of motion a frame).
    pub rows_per_frame: usize,
    /// Display time of a frame (ms); `rows_per_frame * dt` plays in real time.
    pub frame_delay_ms: u32,
    /// Contact-force arrows: metres per newton.
    pub force_scale: f64,
}

impl ReplayConfig {
    /// 1000 x 470 px, every 6th row, 48 ms a frame (real time at 8 ms), 0.25 m/N.
    pub fn new(title: impl Into<String>) -> Self {
        Self {
            title: title.into(),
            size: (1000, 470),
            rows_per_frame: 6,
            frame_delay_ms: 48,
            force_scale: 0.25,
        }
    }
}

/// One frame's geometry in world coordinates (m).
struct Scene {
    arm: Vec<Vector3<f64>>,
    plan: Vec<Vector3<f64>>,
    tray: [Vector3<f64>; 4],
    object_edges: Vec<(Vector3<f64>, Vector3<f64>)>,
    forces: Vec<(Vector3<f64>, Vector3<f64>, bool)>,
}

use crate::sim::sliding::TRAY_HALF_WIDTH as TRAY_HALF;

/// Writes the replay of `rows` (a run of `system`, the plant's object and friction
/// coefficient `plant_mu`) to `file` (GIF). Allocates the frames' geometry; not for a
/// control loop.
pub fn replay_gif(
    rows: &[LogRow],
    system: &TraySystem,
    plant_mu: f64,
    config: &ReplayConfig,
    file: impl AsRef<Path>,
) -> Result<PathBuf, ReportError> {
    let file = file.as_ref().to_path_buf();
    if rows.is_empty() {
        return Err(ReportError::EmptyLog);
    }
    ensure_font(&file)?;
    let contacts: PaperContactModel =
        ContactModel::from_points(system.cuboid().contact_points(), plant_mu).map_err(|e| {
            ReportError::Plot {
                path: file.clone(),
                message: format!("contact model: {e}"),
            }
        })?;
    let mut ws = system.workspace();
    let step = config.rows_per_frame.max(1);
    let frames: Vec<&LogRow> = rows.iter().step_by(step).collect();
    let scenes: Vec<Scene> = frames
        .iter()
        .map(|r| scene(r, system, &contacts, config.force_scale, &mut ws))
        .collect();
    let path: Vec<Vector3<f64>> = rows.iter().map(|r| Vector3::from(r.p_o_des)).collect();
    // One box for every frame: the arm, the plan, the force arrows and the path, padded.
    let (mut lo, mut hi) = (
        Vector3::repeat(f64::INFINITY),
        Vector3::repeat(f64::NEG_INFINITY),
    );
    for p in scenes
        .iter()
        .flat_map(|s| {
            s.arm
                .iter()
                .chain(&s.plan)
                .chain(s.forces.iter().map(|f| &f.1))
        })
        .chain(&path)
    {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let pad = 0.08;
    let (lo, hi) = (lo.add_scalar(-pad), hi.add_scalar(pad));
    let fail = |e: Box<dyn std::error::Error>| ReportError::Plot {
        path: file.clone(),
        message: e.to_string(),
    };
    let root = BitMapBackend::gif(&file, config.size, config.frame_delay_ms)
        .map_err(|e| fail(Box::new(e)))?
        .into_drawing_area();
    for (r, s) in frames.iter().zip(&scenes) {
        draw_frame(&root, r, s, &path, (&lo, &hi), &config.title).map_err(fail)?;
        root.present().map_err(|e| fail(Box::new(e)))?;
    }
    Ok(file)
}

/// The arm's joint origins (base, joints, the tray centre), the plan's, the tray's corners,
/// the object's edges and its contact forces.
fn scene(
    r: &LogRow,
    system: &TraySystem,
    contacts: &PaperContactModel,
    force_scale: f64,
    ws: &mut crate::robot::Workspace<{ crate::controller::system::NQ }>,
) -> Scene {
    let chain = system.chain();
    let mut arm_of = |q: &[f64; 7]| -> (Vec<Vector3<f64>>, Isometry3<f64>) {
        let q = JointVector::from_column_slice(q);
        let mut pts = vec![Vector3::zeros()];
        pts.extend(
            chain
                .forward_kinematics(ws, &q)
                .iter()
                .map(|p| p.translation.vector),
        );
        let tray = chain.frame_placement(ws, &q, system.tray_frame(), &Isometry3::identity());
        pts.push(tray.translation.vector);
        (pts, tray)
    };
    let (arm, tray) = arm_of(&r.q);
    let (plan, _) = arm_of(&r.plan_q);
    let corner = |x: f64, y: f64| (tray * Point3::new(x, y, 0.0)).coords;
    let tray_corners = [
        corner(TRAY_HALF, TRAY_HALF),
        corner(-TRAY_HALF, TRAY_HALF),
        corner(-TRAY_HALF, -TRAY_HALF),
        corner(TRAY_HALF, -TRAY_HALF),
    ];
    let object = Isometry3::from_parts(
        Translation3::from(Vector3::from(r.p_o)),
        UnitQuaternion::from_euler_angles(r.rpy_o[0], r.rpy_o[1], r.rpy_o[2]),
    );
    let h = 0.5 * system.cuboid().size();
    let box_corner =
        |i: usize| (object * Point3::new(sgn(i, 0) * h.x, sgn(i, 1) * h.y, sgn(i, 2) * h.z)).coords;
    let mut object_edges = Vec::with_capacity(12);
    for i in 0..8 {
        for bit in 0..3 {
            let j = i | (1 << bit);
            if j != i {
                object_edges.push((box_corner(i), box_corner(j)));
            }
        }
    }
    let lambda = nalgebra::SVector::<f64, 16>::from_column_slice(&r.lambda);
    let forces = contacts.contact_forces(&lambda);
    let k = r.lambda.len() / 4;
    let points = contacts.points();
    let forces = (0..4)
        .map(|c| {
            let f = Vector3::new(forces[3 * c], forces[3 * c + 1], forces[3 * c + 2]);
            let at = (object * Point3::from(points[c])).coords;
            let negative = r.lambda[c * k..(c + 1) * k].iter().any(|l| *l < 0.0);
            (at, at + object.rotation * f * force_scale, negative)
        })
        .collect();
    Scene {
        arm,
        plan,
        tray: tray_corners,
        object_edges,
        forces,
    }
}

/// -1 or +1: bit `b` of corner index `i`.
fn sgn(i: usize, b: usize) -> f64 {
    if i & (1 << b) != 0 {
        1.0
    } else {
        -1.0
    }
}

type DrawResult = Result<(), Box<dyn std::error::Error>>;

fn draw_frame<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    r: &LogRow,
    s: &Scene,
    path: &[Vector3<f64>],
    (lo, hi): (&Vector3<f64>, &Vector3<f64>),
    title: &str,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let state = ["nominal", "slowing", "stopping", "stopped"]
        .get(r.safety as usize)
        .copied()
        .unwrap_or("?");
    let root = root.titled(
        &format!(
            "{title}   t = {:.2} s   s = {:.2}   ds/dt = {:.2}   safety net: {state}",
            r.time, r.s, r.s_dot
        ),
        (FONT, 19),
    )?;
    let views = root.split_evenly((1, 2));
    // Side view (x, z) and top view (x, y), equal scales within a view.
    for (view, area) in views.iter().enumerate() {
        let pick = |v: &Vector3<f64>| if view == 0 { (v.x, v.z) } else { (v.x, v.y) };
        let (x0, x1) = (lo.x, hi.x);
        let (y0, y1) = if view == 0 {
            (lo.z, hi.z)
        } else {
            (lo.y, hi.y)
        };
        // Equal scales: widen the shorter span to the panel's aspect.
        let (w, h) = area.dim_in_pixel();
        let aspect = f64::from(w) / f64::from(h.max(1));
        let (sx, sy) = (x1 - x0, y1 - y0);
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let (sx, sy) = if sx / sy > aspect {
            (sx, sx / aspect)
        } else {
            (sy * aspect, sy)
        };
        let mut chart = ChartBuilder::on(area)
            .margin(10)
            .caption(
                if view == 0 {
                    "side view (x-z)"
                } else {
                    "top view (x-y)"
                },
                (FONT, 20),
            )
            .x_label_area_size(35)
            .y_label_area_size(45)
            .build_cartesian_2d(
                (cx - 0.5 * sx)..(cx + 0.5 * sx),
                (cy - 0.5 * sy)..(cy + 0.5 * sy),
            )?;
        chart
            .configure_mesh()
            .x_desc("x [m]")
            .y_desc(if view == 0 { "z [m]" } else { "y [m]" })
            .label_style((FONT, 14))
            .light_line_style(RGBColor(240, 240, 240))
            .draw()?;
        chart.draw_series(LineSeries::new(
            path.iter().map(pick),
            RGBColor(150, 150, 150).stroke_width(1),
        ))?;
        chart.draw_series(LineSeries::new(
            s.plan.iter().map(pick),
            PALETTE[0].mix(0.45).stroke_width(5),
        ))?;
        chart.draw_series(LineSeries::new(
            s.arm.iter().map(pick),
            RGBColor(90, 90, 100).stroke_width(7),
        ))?;
        chart.draw_series(
            s.arm
                .iter()
                .map(|p| Circle::new(pick(p), 4, BLACK.filled())),
        )?;
        let mut tray: Vec<(f64, f64)> = s.tray.iter().map(pick).collect();
        tray.push(tray[0]);
        chart.draw_series(LineSeries::new(tray, PALETTE[1].stroke_width(3)))?;
        for (a, b) in &s.object_edges {
            chart.draw_series(LineSeries::new([pick(a), pick(b)], BLACK.stroke_width(2)))?;
        }
        for (a, b, negative) in &s.forces {
            let color = if *negative { PALETTE[3] } else { PALETTE[2] };
            chart.draw_series(LineSeries::new([pick(a), pick(b)], color.stroke_width(4)))?;
        }
    }
    Ok(())
}
