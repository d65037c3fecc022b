//! The `tray-transport` binary as a user runs it: every numeric flag's bad value is refused
//! up front with the flag named and no panic, an unknown trajectory lists the valid names,
//! and `plan` writes its outputs.

use std::process::Command;

fn run(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_tray-transport"))
        .args(args)
        .output()
        .expect("the binary runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// (flag, bad value, what the message must say).
const BAD_SIMULATE: &[(&str, &str, &str)] = &[
    ("--speed", "0", "not > 0"),
    ("--object-size", "40,40", "three edge lengths"),
    ("--object-size", "40,-1,250", "not > 0"),
    ("--object-size", "40,x,250", "not a number"),
    ("--speed", "-1.5", "not > 0"),
    ("--speed", "nan", "not a finite number"),
    ("--speed", "fast", "not a number"),
    ("--speed", "inf", "not a finite number"),
    ("--friction-factor", "1.2", "(0, 1]"),
    ("--friction-factor", "0", "(0, 1]"),
    ("--horizon", "0", "at least 1"),
    ("--horizon", "ten", "whole number"),
    ("--plant-mu-factor", "0", "not > 0"),
    ("--plant-mass-factor", "-1", "not > 0"),
    ("--wrench-noise", "-0.1", "negative"),
    ("--ft-dropout-steps", "0", "at least 1"),
    ("--ft-dropout-period", "0", "not > 0"),
    ("--lambda-filter-gain", "0", "(0, 1]"),
    ("--planner-fraction", "1.5", "(0, 1]"),
    ("--w-q", "-1", "negative"),
    ("--w-qd", "x", "not a number"),
    ("--w-tau", "-1", "negative"),
    ("--w-lambda", "-1", "negative"),
    ("--w-u", "-1", "negative"),
    ("--w-tilt", "-1", "negative"),
    ("--w-speed", "-1", "negative"),
    ("--w-terminal", "-1", "negative"),
    ("--slack-l1", "-1", "negative"),
    ("--slack-l2", "-1", "negative"),
    ("--lambda-margin", "-0.01", "negative"),
    ("--velocity-bound-first-stage", "0", "at least 1"),
    ("--pd-bandwidth", "0", "not > 0"),
    ("--pd-lookahead", "-1", "invalid value"),
    ("--max-time", "0", "not > 0"),
    ("--max-time", "-2", "not > 0"),
    ("--tilt", "0", "not in (0, 90) degrees"),
    ("--tilt", "95", "not in (0, 90) degrees"),
    ("--tilt", "x", "not a number"),
    ("--planned-tilt", "-1", "not in [0, 90) degrees"),
];

#[test]
fn bad_flag_values_are_refused_with_the_flag_named() {
    for &(flag, value, says) in BAD_SIMULATE {
        let arg = format!("{flag}={value}");
        let (ok, _, err) = run(&["simulate", &arg]);
        assert!(!ok, "{arg} was accepted");
        assert!(
            err.contains(flag),
            "{arg}: the message does not name the flag: {err}"
        );
        assert!(err.contains(says), "{arg}: expected `{says}` in: {err}");
        assert!(!err.contains("panicked"), "{arg}: {err}");
    }
    for &(flag, value, says) in &BAD_SIMULATE[..6] {
        let arg = format!("{flag}={value}");
        let (ok, _, err) = run(&["plan", &arg]);
        assert!(
            !ok && err.contains(flag) && err.contains(says),
            "plan {arg}: {err}"
        );
    }
}

#[test]
fn a_setting_checked_against_another_names_it() {
    // Valid on its own, beyond the horizon together.
    let (ok, _, err) = run(&[
        "simulate",
        "--horizon",
        "5",
        "--velocity-bound-first-stage",
        "6",
    ]);
    assert!(!ok);
    assert!(
        err.contains("velocity_bound_first_stage") && err.contains("1..=horizon"),
        "{err}"
    );
}

#[test]
fn an_unknown_trajectory_lists_the_valid_names() {
    for cmd in ["simulate", "plan"] {
        let (ok, _, err) = run(&[cmd, "--trajectory", "square"]);
        assert!(!ok);
        assert!(
            err.contains("unknown trajectory `square`") && err.contains("rectangle, lemniscate"),
            "{err}"
        );
        assert!(!err.contains("cannot read waypoint file"), "{err}");
    }
}

#[test]
fn plan_writes_its_outputs() {
    let dir = std::env::temp_dir().join(format!("tray-plan-{}", std::process::id()));
    let (ok, out, err) = run(&[
        "plan",
        "--trajectory",
        "lemniscate",
        "--speed",
        "2",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(
        out.contains("T_min") && out.contains("commanded speed x2"),
        "{out}"
    );
    for file in [
        "plan.json",
        "profile.csv",
        "path.csv",
        "profile.png",
        "profile.svg",
    ] {
        let meta = std::fs::metadata(dir.join(file)).unwrap_or_else(|_| panic!("{file} missing"));
        assert!(meta.len() > 100, "{file} is nearly empty");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("plan.json")).unwrap()).unwrap();
    let t = |k: &str| json["t_min"][k]["t_min_s"].as_f64().unwrap();
    // Tighter contact conditions take longer; the cone allows more than the minimum norm.
    assert!(
        t("arm_limits") < t("cone") && t("cone") < t("minimum_norm"),
        "{json}"
    );
    assert!(t("minimum_norm") <= t("controller"), "{json}");
    // The tilting bound (30 deg by default) relaxes the cone, and the arm still limits it.
    assert!(
        t("arm_limits") <= t("tilt_bound") && t("tilt_bound") < t("cone"),
        "{json}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// More pyramid edges relax the cone condition (8 edges contain the paper's 4), and an
/// unsupported count is refused with the flag and the allowed values named.
#[test]
fn more_pyramid_edges_plan_faster_and_odd_counts_are_refused() {
    let dir = std::env::temp_dir().join(format!("tray-plan-edges-{}", std::process::id()));
    let (ok, out, err) = run(&[
        "plan",
        "--trajectory",
        "rectangle",
        "--cone-edges",
        "8",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(out.contains("8-edge pyramids (108 faces)"), "{out}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("plan.json")).unwrap()).unwrap();
    let t = |k: &str| json["t_min"][k]["t_min_s"].as_f64().unwrap();
    assert!(
        t("arm_limits") < t("cone_k") && t("cone_k") < t("cone"),
        "{json}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
    let (ok, _, err) = run(&["plan", "--cone-edges", "5"]);
    assert!(
        !ok && err.contains("--cone-edges") && err.contains("use 4, 6, 8, 12 or 16"),
        "{err}"
    );
}

#[test]
fn a_tilt_bound_out_of_range_is_refused_with_its_value() {
    let (ok, _, err) = run(&["plan", "--trajectory", "rectangle", "--max-tilt", "95"]);
    assert!(!ok);
    assert!(
        err.contains("tilt bound must be in [0, 90) degrees, got 95"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    let (ok, _, err) = run(&["plan", "--max-tilt=-3"]);
    assert!(!ok && err.contains("--max-tilt"), "{err}");
}

#[test]
fn simulate_then_replay_writes_the_run_and_its_animation() {
    let dir = std::env::temp_dir().join(format!("tray-replay-{}", std::process::id()));
    let d = dir.to_str().unwrap();
    let (ok, out, err) = run(&[
        "simulate",
        "--trajectory",
        "lemniscate",
        "--speed",
        "2",
        "--max-time",
        "0.4",
        "--out",
        d,
    ]);
    assert!(ok, "{err}");
    // A shortened run: it says so.
    assert!(
        out.contains("NOT completed") && out.contains("object: held"),
        "{out}"
    );
    for file in [
        "log.csv",
        "summary.json",
        "tracking.png",
        "path.svg",
        "speed.png",
        "lean.png",
        "lean.svg",
    ] {
        assert!(dir.join(file).exists(), "{file} missing");
    }
    let (ok, out, err) = run(&["replay", d, "--rows-per-frame", "10"]);
    assert!(ok, "{err}");
    assert!(out.contains("5 frames of 50 log rows"), "{out}");
    let gif = std::fs::read(dir.join("replay.gif")).unwrap();
    assert!(
        gif.starts_with(b"GIF89a") && gif.len() > 10_000,
        "{} bytes",
        gif.len()
    );
    let (ok, _, err) = run(&["replay", "/nonexistent/run"]);
    assert!(!ok && err.contains("/nonexistent/run/log.csv"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn null_space_contact_forces_need_the_reduced_ocp() {
    let dir = std::env::temp_dir().join(format!("tray_cli_null_space_{}", std::process::id()));
    let dir_s = dir.to_str().unwrap();
    let (ok, _, err) = run(&[
        "simulate",
        "--trajectory",
        "rectangle",
        "--formulation",
        "paper",
        "--contact-forces",
        "null-space",
        "--out",
        dir_s,
    ]);
    assert!(!ok);
    assert!(
        err.contains("contact_forces") && err.contains("Reduced") && !err.contains("NaN"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--cone-edges 8` runs the null-space rows of the eight-edge pyramids (the reduced OCP,
/// the null-space forces by default, the summary says so); other counts, and eight edges
/// with the minimum-norm rows, are refused with what was wrong.
#[test]
fn eight_edge_pyramids_are_said_and_other_counts_refused() {
    let dir = std::env::temp_dir().join(format!("tray_cli_edges_{}", std::process::id()));
    let d = dir.to_str().unwrap();
    let (ok, out, err) = run(&[
        "simulate",
        "--speed",
        "3",
        "--cone-edges",
        "8",
        "--max-time",
        "0.3",
        "--out",
        d,
    ]);
    assert!(ok, "{err}");
    assert!(
        out.contains("reduced OCP, contact forces free in the null space (8-edge pyramids)"),
        "{out}"
    );
    let (ok, _, err) = run(&["simulate", "--cone-edges", "6", "--out", d]);
    assert!(
        !ok && err.contains("6 edges") && err.contains("4 and 8"),
        "{err}"
    );
    let (ok, _, err) = run(&[
        "simulate",
        "--cone-edges",
        "8",
        "--contact-forces",
        "minimum-norm",
        "--formulation",
        "reduced",
        "--out",
        d,
    ]);
    assert!(
        !ok && err.contains("cone_edges") && err.contains("NullSpace"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--tilt` runs the reduced OCP with the tray tilting and, unless told otherwise, the
/// contact forces free in the null space (the summary says so), and
/// `--planned-tilt` needs `--tilt` and may not exceed it (the ranges of both are in
/// `BAD_SIMULATE`).
#[test]
fn a_tilting_tray_is_said_and_bad_tilts_are_refused() {
    let dir = std::env::temp_dir().join(format!("tray_cli_tilt_{}", std::process::id()));
    let d = dir.to_str().unwrap();
    let (ok, out, err) = run(&[
        "simulate",
        "--trajectory",
        "rectangle",
        "--speed",
        "3",
        "--tilt",
        "30",
        "--max-time",
        "0.6",
        "--out",
        d,
    ]);
    assert!(ok, "{err}");
    assert!(
        out.contains("reduced OCP, contact forces free in the null space")
            && out.contains(
                "tray tilting up to 30 deg (envelope planned at the object's lean angle), matrices per stage"
            )
            && out.contains("object: held"),
        "{out}"
    );
    let (ok, out, err) = run(&[
        "simulate",
        "--tilt",
        "30",
        "--contact-forces",
        "minimum-norm",
        "--held-parameters",
        "--max-time",
        "0.1",
        "--out",
        d,
    ]);
    assert!(ok, "{err}");
    assert!(
        out.contains("reduced OCP, tray tilting")
            && !out.contains("null space")
            && !out.contains("matrices per stage"),
        "{out}"
    );
    let (ok, _, err) = run(&[
        "simulate",
        "--tilt",
        "20",
        "--planned-tilt",
        "25",
        "--out",
        d,
    ]);
    assert!(
        !ok && err.contains("--planned-tilt 25 is above --tilt 20"),
        "{err}"
    );
    let (ok, _, err) = run(&["simulate", "--planned-tilt", "10", "--out", d]);
    assert!(!ok && err.contains("--tilt"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
