//! `tray-transport plan`: the time-optimal path parameterisation (TOPP-RA) of a path for
//! this robot and object, in every contact model, with its profile figure.

use std::io::Write;
use std::path::{Path, PathBuf};

use tray_transport::controller::mpc::PATH_GRID_REFINEMENT;
use tray_transport::controller::{ControllerSettings, ParameterBuilder, PathReference, TraySystem};
use tray_transport::object::{ContactModel, PaperContactModel};
use tray_transport::path::TrayPath;
use tray_transport::planner::{
    plan, ArmLimits, ConstraintFamily, ContactCondition, PlannerSettings, TimeOptimalProfile,
};
use tray_transport::report::{plot_profile, ProfileSeries};
use tray_transport::sim::Scenario;
use tray_transport::trajectory::Trajectory;

use super::args::PathArgs;

/// Plan the time-optimal timing of a path (TOPP-RA) and write plan.json, profile.csv,
/// path.csv and the profile figure.
#[derive(clap::Args, Debug)]
pub struct PlanArgs {
    #[command(flatten)]
    pub path: PathArgs,
    /// The tilt of the tray (deg) for the tilting bound: the time the path would take if
    /// the tray could tilt up to this far towards the gravito-inertial force (an upper
    /// bound on the speed: the force part of the object wrench only, the level path's
    /// joint limits), in [0, 90).
    #[arg(long, default_value_t = 30.0, value_parser = super::args::non_negative)]
    pub max_tilt: f64,
    /// Edges of each friction pyramid for one more case of the cone condition ("some
    /// Lambda >= 0 exists" with k-edge pyramids, inscribed in the true cones): 4 (the
    /// paper's, no extra case), 6, 8, 12 or 16.
    #[arg(long, default_value_t = 4, value_parser = cone_edges)]
    pub cone_edges: usize,
}

/// `--cone-edges`: one of the pyramid sizes the planner is built for.
fn cone_edges(s: &str) -> Result<usize, String> {
    let k: usize = s.parse().map_err(|_| format!("`{s}` is not a count"))?;
    if [4, 6, 8, 12, 16].contains(&k) {
        Ok(k)
    } else {
        Err(format!("{k} edges: use 4, 6, 8, 12 or 16"))
    }
}

/// The cone condition's rows for `k`-edge pyramids on `cuboid`'s contacts.
fn cone_rows(
    cuboid: &tray_transport::object::Cuboid,
    k: usize,
) -> Result<Option<tray_transport::planner::ContactRows>, Box<dyn std::error::Error>> {
    let cone = ContactCondition::ConeExists { margin: 0.0 };
    Ok(match k {
        4 => cone.rows(&ContactModel::<4, 16>::new(cuboid)?)?,
        6 => cone.rows(&ContactModel::<6, 24>::new(cuboid)?)?,
        8 => cone.rows(&ContactModel::<8, 32>::new(cuboid)?)?,
        12 => cone.rows(&ContactModel::<12, 48>::new(cuboid)?)?,
        16 => cone.rows(&ContactModel::<16, 64>::new(cuboid)?)?,
        _ => return Err(format!("{k} edges: use 4, 6, 8, 12 or 16").into()),
    })
}

/// One planned case.
struct Case {
    name: &'static str,
    what: String,
    profile: TimeOptimalProfile,
}

/// Runs the command.
pub fn plan_command(args: &PlanArgs) -> Result<(), Box<dyn std::error::Error>> {
    let kind = &args.path.trajectory;
    let system = TraySystem::iiwa14(args.path.object()?)?;
    let Scenario {
        q_start: q0,
        nominal,
    } = Scenario::new(&system, kind)?;
    let settings = ControllerSettings {
        friction_factor: args.path.friction_factor,
        commanded_speed: args.path.speed,
        ..ControllerSettings::default()
    };
    settings.validate()?;
    let chain = system.chain();
    let step = settings.dt / PATH_GRID_REFINEMENT as f64;
    let path = TrayPath::new(&system, &nominal, &q0, step, &chain.damping())?;
    let physical = ArmLimits {
        velocity: chain.velocity_limits(),
        torque: chain.effort_limits(),
        damping: chain.damping(),
    };
    let contacts: PaperContactModel = ContactModel::new(system.cuboid())?;
    let planner = PlannerSettings::default();
    let mut cases = Vec::new();
    for (name, condition) in [
        ("arm_limits", ContactCondition::None),
        (
            "minimum_norm",
            ContactCondition::MinimumNorm { margin: 0.0 },
        ),
        ("cone", ContactCondition::ConeExists { margin: 0.0 }),
        (
            "tilt_bound",
            ContactCondition::Tilting {
                max_tilt: args.max_tilt.to_radians(),
            },
        ),
    ] {
        let rows = condition.rows(&contacts)?;
        let profile = plan(&path, &physical, rows.as_ref(), &planner)?;
        let what = match condition {
            ContactCondition::Tilting { .. } => format!(
                "tilt up to {} deg, a bound (force within the tilt + atan mu, level joint limits), URDF velocity and torque limits, mu = {}",
                args.max_tilt,
                system.cuboid().friction_coefficient()
            ),
            _ => format!(
                "{}, URDF velocity and torque limits, mu = {}",
                condition.name(),
                system.cuboid().friction_coefficient()
            ),
        };
        cases.push(Case {
            name,
            what,
            profile,
        });
    }
    if args.cone_edges != 4 {
        let k = args.cone_edges;
        let rows = cone_rows(system.cuboid(), k)?;
        let faces = rows.as_ref().map_or(0, |r| r.rows.len());
        let profile = plan(&path, &physical, rows.as_ref(), &planner)?;
        cases.push(Case {
            name: "cone_k",
            what: format!(
                "some Lambda >= 0 exists, {k}-edge pyramids ({faces} faces), URDF velocity and torque limits, mu = {}",
                system.cuboid().friction_coefficient()
            ),
            profile,
        });
    }
    let params = ParameterBuilder::new(&system, &settings)?;
    let reference = PathReference::new(&system, path.clone(), &params, &settings)?;
    cases.push(Case {
        name: "controller",
        what: format!(
            "the controller's: minimum-norm Lambda >= {} N at mu_ctrl = {}, {} of the velocity limits",
            settings.lambda_margin,
            system.cuboid().friction_coefficient() * settings.friction_factor,
            settings.velocity_limit_fraction
        ),
        profile: reference.profile().clone(),
    });

    println!(
        "{}: nominal duration {:.3} s (grid of {} points, {:.1} ms of s)",
        kind.name(),
        nominal.duration(),
        path.joints().len(),
        1e3 * path.joints().step()
    );
    println!("| constraints | T_min [s] | velocity | torque | contact | path-speed cap |");
    println!("|---|---|---|---|---|---|");
    for c in &cases {
        let shares = c.profile.binding_shares();
        let share = |f: ConstraintFamily| {
            shares
                .iter()
                .find(|(g, _)| *g == f)
                .map_or(0.0, |(_, v)| 100.0 * v)
        };
        println!(
            "| {} | {:.3} | {:.0} % | {:.0} % | {:.0} % | {:.0} % |",
            c.what,
            c.profile.duration(),
            share(ConstraintFamily::Velocity),
            share(ConstraintFamily::Torque),
            share(ConstraintFamily::Contact),
            share(ConstraintFamily::PathSpeed),
        );
    }
    let commanded = reference.commanded_time(args.path.speed);
    println!(
        "commanded speed x{}: {:.3} s at the nominal timing, {:.3} s capped at {} of the controller's profile",
        args.path.speed,
        nominal.duration() / args.path.speed,
        commanded,
        settings.planner_speed_fraction
    );

    let out = args
        .path
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(kind.name()).join("plan"));
    std::fs::create_dir_all(&out)?;
    write_json(
        &out,
        kind.name(),
        &nominal,
        &cases,
        commanded,
        args.path.speed,
    )?;
    write_profiles(&out.join("profile.csv"), &cases)?;
    write_path(&out.join("path.csv"), &path)?;
    let mut series: Vec<ProfileSeries> = cases
        .iter()
        .enumerate()
        .map(|(i, c)| ProfileSeries {
            label: format!("{} ({:.2} s)", c.what, c.profile.duration()),
            points: c
                .profile
                .grid()
                .iter()
                .copied()
                .zip(c.profile.speeds())
                .collect(),
            color: [7, 0, 1, 4, 3, 5][i % 6],
            dashed: false,
        })
        .collect();
    series.push(ProfileSeries {
        label: format!("commanded speed x{}", args.path.speed),
        points: vec![(0.0, args.path.speed), (path.length(), args.path.speed)],
        color: 2,
        dashed: true,
    });
    plot_profile(
        &format!("{}: time-optimal path speed (TOPP-RA)", kind.name()),
        &series,
        out.join("profile"),
    )?;
    println!(
        "output in {} (plan.json, profile.csv, path.csv, profile.png/.svg)",
        out.display()
    );
    Ok(())
}

fn write_json(
    out: &Path,
    name: String,
    nominal: &impl Trajectory,
    cases: &[Case],
    commanded: f64,
    speed: f64,
) -> Result<(), Box<dyn std::error::Error>> {
    let mut t_min = serde_json::Map::new();
    for c in cases {
        t_min.insert(
            c.name.to_string(),
            serde_json::json!({
                "constraints": c.what,
                "t_min_s": c.profile.duration(),
                "binding_share": c.profile.binding_shares().iter()
                    .map(|(f, v)| (format!("{f:?}").to_lowercase(), serde_json::json!(v)))
                    .collect::<serde_json::Map<_, _>>(),
            }),
        );
    }
    let json = serde_json::json!({
        "trajectory": name,
        "nominal_duration_s": nominal.duration(),
        "commanded_speed": speed,
        "commanded_time_s": commanded,
        "t_min": t_min,
    });
    std::fs::write(
        out.join("plan.json"),
        serde_json::to_string_pretty(&json)? + "\n",
    )?;
    Ok(())
}

/// s and s-dot of every case on the shared grid.
fn write_profiles(file: &Path, cases: &[Case]) -> Result<(), Box<dyn std::error::Error>> {
    let mut w = csv::Writer::from_path(file)?;
    let mut header = vec!["s".to_string()];
    header.extend(cases.iter().map(|c| format!("s_dot_{}", c.name)));
    header.push("s_dot_controller_envelope".into());
    w.write_record(&header)?;
    let speeds: Vec<Vec<f64>> = cases.iter().map(|c| c.profile.speeds()).collect();
    let last = cases.last().expect("four cases");
    let envelope = last.profile.controllable_speeds();
    for (i, s) in last.profile.grid().iter().enumerate() {
        let mut rec = vec![format!("{s}")];
        rec.extend(speeds.iter().map(|v| format!("{}", v[i])));
        rec.push(format!("{}", envelope[i].1));
        w.write_record(&rec)?;
    }
    w.flush()?;
    Ok(())
}

/// The joint path on its grid: s, q, q', q'' (for the toppra reference of tools/).
fn write_path(file: &Path, path: &TrayPath) -> Result<(), Box<dyn std::error::Error>> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(file)?);
    let mut header = vec!["s".to_string()];
    for name in ["q", "dq", "ddq"] {
        header.extend((0..7).map(|j| format!("{name}_{j}")));
    }
    writeln!(f, "{}", header.join(","))?;
    let j = path.joints();
    for i in 0..j.len() {
        let p = j.at_grid(i);
        let mut rec = vec![format!("{:.17e}", j.grid_point(i))];
        for v in [&p.q, &p.dq, &p.ddq] {
            rec.extend(v.iter().map(|x| format!("{x:.17e}")));
        }
        writeln!(f, "{}", rec.join(","))?;
    }
    f.flush()?;
    Ok(())
}
