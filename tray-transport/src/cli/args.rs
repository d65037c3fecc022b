//! Argument types and value checks shared by the commands: every numeric flag is checked
//! when it is parsed, and a bad value is reported with the flag's name by clap.

use std::path::PathBuf;

use clap::ValueEnum;
use tray_transport::sim::TrajectoryKind;

/// A finite number > 0.
pub fn positive(s: &str) -> Result<f64, String> {
    let v = number(s)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(format!("{v} is not > 0"))
    }
}

/// Three positive lengths in mm, `x,y,z` (an object's edge lengths).
pub fn object_size(s: &str) -> Result<[f64; 3], String> {
    let parts: Vec<&str> = s.split(',').collect();
    if parts.len() != 3 {
        return Err(format!(
            "`{s}`: expected three edge lengths in mm, `x,y,z` (e.g. 40,40,250)"
        ));
    }
    let mut out = [0.0; 3];
    for (o, p) in out.iter_mut().zip(&parts) {
        *o = positive(p.trim()).map_err(|e| format!("`{s}`: {e}"))?;
    }
    Ok(out)
}

/// A tilt limit in degrees, in (0, 90).
pub fn tilt_degrees(s: &str) -> Result<f64, String> {
    let v = number(s)?;
    if v > 0.0 && v < 90.0 {
        Ok(v)
    } else {
        Err(format!("{v} is not in (0, 90) degrees"))
    }
}

/// A planned tilt in degrees, in [0, 90).
pub fn planned_tilt_degrees(s: &str) -> Result<f64, String> {
    let v = number(s)?;
    if (0.0..90.0).contains(&v) {
        Ok(v)
    } else {
        Err(format!("{v} is not in [0, 90) degrees"))
    }
}

/// A finite number >= 0.
pub fn non_negative(s: &str) -> Result<f64, String> {
    let v = number(s)?;
    if v >= 0.0 {
        Ok(v)
    } else {
        Err(format!("{v} is negative"))
    }
}

/// A finite number in (0, 1].
pub fn fraction(s: &str) -> Result<f64, String> {
    let v = number(s)?;
    if v > 0.0 && v <= 1.0 {
        Ok(v)
    } else {
        Err(format!("{v} is not in (0, 1]"))
    }
}

/// A whole number >= 1.
pub fn count(s: &str) -> Result<usize, String> {
    let v: usize = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a whole number"))?;
    if v >= 1 {
        Ok(v)
    } else {
        Err("must be at least 1".into())
    }
}

/// A trajectory name or a CSV file (see [`TrajectoryKind::from_arg`]).
pub fn trajectory(s: &str) -> Result<TrajectoryKind, String> {
    TrajectoryKind::from_arg(s)
}

fn number(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a number"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("{v} is not a finite number"))
    }
}

/// The path and the commanded speed, shared by `simulate` and `plan`.
#[derive(clap::Args, Debug, Clone)]
pub struct PathArgs {
    /// `rectangle`, `lemniscate` or a CSV file of timed waypoints (t, x, y, z[, qw, qx, qy, qz]).
    #[arg(long, default_value = "rectangle", value_parser = trajectory)]
    pub trajectory: TrajectoryKind,
    /// Commanded speed factor: the path speed asked for (2 is twice the nominal timing).
    #[arg(long, default_value_t = 1.0, value_parser = positive)]
    pub speed: f64,
    /// Friction safety factor in (0, 1]: plan with mu_ctrl = factor * mu.
    #[arg(long, default_value_t = 1.0, value_parser = fraction)]
    pub friction_factor: f64,
    /// Output directory (default out/<trajectory>, `plan` writes to its plan/ subfolder).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The object's edge lengths in mm, `x,y,z` (default the paper's 60,60,70); the paper's
    /// mass and mu, the inertia of a solid cuboid of that size.
    #[arg(long, value_parser = object_size)]
    pub object_size: Option<[f64; 3]>,
}

impl PathArgs {
    /// The object: the paper's, or a cuboid of `--object-size`.
    pub fn object(
        &self,
    ) -> Result<tray_transport::object::Cuboid, tray_transport::object::ObjectError> {
        use tray_transport::object::Cuboid;
        let paper = Cuboid::paper();
        match self.object_size {
            None => Ok(paper),
            Some([x, y, z]) => {
                let size = nalgebra::Vector3::new(x, y, z) * 1e-3;
                let mass = paper.mass();
                Cuboid::new(
                    size,
                    mass,
                    Cuboid::solid_inertia(&size, mass),
                    paper.friction_coefficient(),
                )
            }
        }
    }
}

/// How the simulated robot is actuated.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum Mode {
    /// Joint torques from the integrated jerk (eq. (9)).
    Torque,
    /// A joint PD loop on the MPC's plan with its torque fed forward.
    Position,
}

/// Which OCP the MPC solves.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum FormulationArg {
    /// The paper's (Lambda a state): 40 states with the path state.
    Paper,
    /// Lambda eliminated: 24 states, the non-sliding constraint as general constraints per
    /// stage.
    Reduced,
}

/// The contact model of the non-sliding constraint.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum ContactForcesArg {
    /// The paper's: the minimum-norm distribution Lambda >= margin.
    MinimumNorm,
    /// Any distribution: some Lambda >= 0 carries the object wrench (the contact wrench
    /// cone); needs the reduced OCP, chosen by default with it.
    NullSpace,
}

/// The QP backend of the SQP-RTI.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum Backend {
    /// The structured solver ocp-runtime's rule picks for the QP's dimensions: the dual
    /// active set (backed by the Riccati IPM) up to N = 40, the Riccati IPM beyond.
    Auto,
    /// The structured Riccati interior-point solver.
    Riccati,
    /// The dual active-set solver on the condensed QP, warm-started by working set, with the
    /// Riccati IPM for the solves it stops on.
    DualActiveSet,
    /// Clarabel on the sparse QP (reference).
    Clarabel,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checks_name_the_problem() {
        assert_eq!(positive("2.5"), Ok(2.5));
        assert!(positive("0").unwrap_err().contains("not > 0"));
        assert!(positive("inf").unwrap_err().contains("finite"));
        assert!(positive("fast").unwrap_err().contains("not a number"));
        assert!(fraction("1.2").unwrap_err().contains("(0, 1]"));
        assert_eq!(non_negative("0"), Ok(0.0));
        assert!(non_negative("-1").unwrap_err().contains("negative"));
        assert!(count("0").is_err() && count("x").is_err());
        let e = trajectory("square").unwrap_err();
        assert!(e.contains("rectangle, lemniscate"), "{e}");
    }
}
