//! SQP-RTI on a model declared with `#[ocp_derive::ocp]` (the cart-pole of the
//! macro's examples, with a soft cart-position limit through its path constraint):
//! the swing-up must succeed as with the hand-written model, and the limit must act.

use std::f64::consts::PI;

use ocp_runtime::qp::{IpmSettings, RiccatiIpm};
use ocp_runtime::sqp_rti::{ConstraintRow, SoftConstraint};
use ocp_runtime::{DiscreteDynamics, Erk, SqpRti, SqpSettings};

#[ocp_derive::ocp]
pub mod cartpole {
    pub struct State {
        pub p: f64,
        pub theta: f64,
        pub v: f64,
        pub omega: f64,
    }
    pub struct Input {
        pub force: f64,
    }
    pub struct Params {
        pub m_cart: f64,
        pub m_pole: f64,
        pub l: f64,
        pub g: f64,
    }

    pub fn dynamics(x: &State, u: &Input, p: &Params) -> State {
        let s = x.theta.sin();
        let c = x.theta.cos();
        let den = p.m_cart + p.m_pole * s * s;
        State {
            p: x.v,
            theta: x.omega,
            v: (u.force + p.m_pole * s * (p.l * x.omega * x.omega + p.g * c)) / den,
            omega: (-u.force * c
                - p.m_pole * p.l * x.omega * x.omega * c * s
                - (p.m_cart + p.m_pole) * p.g * s)
                / (p.l * den),
        }
    }
    pub fn stage_residual(x: &State, u: &Input, _p: &Params) -> [f64; 5] {
        [x.p, x.theta, x.v, x.omega, u.force]
    }
    pub fn terminal_residual(x: &State, _p: &Params) -> [f64; 4] {
        [x.p, x.theta, x.v, x.omega]
    }
    pub fn constraints(x: &State, _u: &Input, _p: &Params) -> [f64; 1] {
        [x.p]
    }
}

/// Runs the swing-up with the cart position softly limited to `track` (infinite: no
/// limit); returns the pole angles, the largest cart excursion and the largest slack
/// the solver reported, with the Riccati IPM backend (large L1 penalty: the exact-penalty
/// regime the tray MPC relies on).
fn swing_up(track: f64) -> (Vec<f64>, f64, f64) {
    const DT: f64 = 0.05;
    let params = cartpole::Params {
        m_cart: 1.0,
        m_pole: 0.1,
        l: 0.8,
        g: 9.81,
    }
    .to_array();
    let soft = [SoftConstraint::new(ConstraintRow::Path(0), 1e5, 1e6)];
    let mut mpc = SqpRti::new(
        cartpole::Model,
        Erk::rk4(DT, 2).unwrap(),
        20,
        &soft,
        SqpSettings::default(),
        |qp| RiccatiIpm::new(&qp.dims, IpmSettings::default()),
    )
    .unwrap();
    mpc.set_params_all(&params).unwrap();
    mpc.set_reference_all(&[0.0, PI, 0.0, 0.0, 0.0]).unwrap();
    mpc.set_terminal_reference(&[0.0, PI, 0.0, 0.0]).unwrap();
    mpc.set_weight_diag_all(&[2e3, 2e3, 2e-2, 2e-2, 2e-2])
        .unwrap();
    mpc.set_terminal_weight_diag(&[2e3, 2e3, 2e-2, 2e-2])
        .unwrap();
    mpc.set_input_bounds_all(&[-80.0], &[80.0]).unwrap();
    mpc.set_path_bounds_all(&[-track], &[track]).unwrap();

    let mut plant = Erk::<cartpole::Model>::rk4(DT, 20).unwrap();
    let (mut x, mut next) = ([0.0; 4], [0.0; 4]);
    let (mut p_max, mut slack_max): (f64, f64) = (0.0, 0.0);
    let mut theta = Vec::new();
    for _ in 0..120 {
        let out = mpc.step(&x).unwrap();
        assert!(out.status.is_success(), "{:?}", out.status);
        let u = [out.u0[0]];
        slack_max = slack_max.max(mpc.stats().max_slack);
        plant.simulate(&cartpole::Model, &x, &u, &params, &mut next);
        x = next;
        p_max = p_max.max(x[0].abs());
        theta.push(x[1]);
    }
    (theta, p_max, slack_max)
}

#[test]
fn macro_declared_cartpole_swings_up_and_a_soft_track_limit_acts() {
    let (theta_free, p_free, slack_free) = swing_up(f64::INFINITY);
    let (theta, p_lim, slack) = swing_up(1.0);
    for t in theta_free[80..].iter().chain(&theta[80..]) {
        assert!((t - PI).abs() < 0.1, "pole not upright: theta = {t}");
    }
    // The free swing-up travels beyond 1 m; with the (stiffly penalised) soft limit the
    // cart stays within a few centimetres of it, and the solver reports the slack.
    assert!(p_free > 1.1, "free swing-up travelled only {p_free}");
    assert!(slack_free < 1e-8, "slack without a limit: {slack_free}");
    assert!(p_lim < 1.05, "soft limit of 1 m: cart went to {p_lim}");
    assert!(slack > 1e-3, "no slack reported: {slack}");
}

/// The `_nonzeros` evaluations the linearisation uses write the value and exactly the
/// structural non-zeros (equal, bitwise, to the full evaluation's), and nothing else; the
/// full evaluations write every entry (the structural zeros over whatever was there).
#[test]
fn nonzero_jacobians_write_exactly_the_structural_nonzeros() {
    use ocp_runtime::{OcpModel, Sparsity};
    type M = cartpole::Model;
    let m = cartpole::Model;
    let (x, u, p) = ([0.3, -2.0, 0.7, 1.1], [4.0], [1.0, 0.2, 0.5, 9.81]);
    let untouched = |full: &[f64], sparse: &[f64], s: Sparsity, what: &str| {
        for r in 0..s.rows {
            for c in 0..s.cols {
                let (f, g) = (full[r * s.cols + c], sparse[r * s.cols + c]);
                if s.contains(r, c) {
                    assert_eq!(f.to_bits(), g.to_bits(), "{what} ({r}, {c})");
                } else {
                    assert_eq!(f, 0.0, "{what} ({r}, {c}) is a structural zero");
                    assert_eq!(g, 7.5, "{what} ({r}, {c}) was written");
                }
            }
        }
    };
    let (nx, nu, ny, nyn) = (M::NX, M::NU, M::NY, M::NYN);
    let (mut v, mut jx, mut ju) = (vec![0.0; nx], vec![-3.0; nx * nx], vec![-3.0; nx * nu]);
    let (mut v2, mut jx2, mut ju2) = (vec![0.0; nx], vec![7.5; nx * nx], vec![7.5; nx * nu]);
    m.dynamics_jacobian(&x, &u, &p, &mut v, &mut jx, &mut ju);
    m.dynamics_jacobian_nonzeros(&x, &u, &p, &mut v2, &mut jx2, &mut ju2);
    assert_eq!(v, v2);
    untouched(&jx, &jx2, M::DYNAMICS_JAC_X, "f_x");
    untouched(&ju, &ju2, M::DYNAMICS_JAC_U, "f_u");

    let (mut y, mut jx, mut ju) = (vec![0.0; ny], vec![-3.0; ny * nx], vec![-3.0; ny * nu]);
    let (mut y2, mut jx2, mut ju2) = (vec![0.0; ny], vec![7.5; ny * nx], vec![7.5; ny * nu]);
    m.stage_residual_jacobian(&x, &u, &p, &mut y, &mut jx, &mut ju);
    m.stage_residual_jacobian_nonzeros(&x, &u, &p, &mut y2, &mut jx2, &mut ju2);
    assert_eq!(y, y2);
    untouched(&jx, &jx2, M::STAGE_RESIDUAL_JAC_X, "y_x");
    untouched(&ju, &ju2, M::STAGE_RESIDUAL_JAC_U, "y_u");

    let (mut y, mut jx) = (vec![0.0; nyn], vec![-3.0; nyn * nx]);
    let (mut y2, mut jx2) = (vec![0.0; nyn], vec![7.5; nyn * nx]);
    m.terminal_residual_jacobian(&x, &p, &mut y, &mut jx);
    m.terminal_residual_jacobian_nonzeros(&x, &p, &mut y2, &mut jx2);
    assert_eq!(y, y2);
    untouched(&jx, &jx2, M::TERMINAL_RESIDUAL_JAC_X, "yN_x");
}

/// A point mass in the plane kept outside a unit disc by a hard path constraint on the
/// state alone, with a terminal constraint on its distance from the disc's centre.
#[ocp_runtime::ocp]
pub mod obstacle {
    pub struct State {
        pub px: f64,
        pub py: f64,
        pub vx: f64,
        pub vy: f64,
    }
    pub struct Input {
        pub ax: f64,
        pub ay: f64,
    }
    pub fn dynamics(x: &State, u: &Input) -> State {
        State {
            px: x.vx,
            py: x.vy,
            vx: u.ax,
            vy: u.ay,
        }
    }
    pub fn stage_residual(x: &State, u: &Input) -> [f64; 6] {
        [x.px - 2.0, x.py, x.vx, x.vy, u.ax, u.ay]
    }
    pub fn terminal_residual(x: &State) -> [f64; 4] {
        [x.px - 2.0, x.py, x.vx, x.vy]
    }
    pub fn constraints(x: &State, _u: &Input) -> [f64; 1] {
        [x.px * x.px + x.py * x.py]
    }
    pub fn terminal_constraints(x: &State) -> [f64; 1] {
        [x.px * x.px + x.py * x.py]
    }
}

/// A hard path row that reads no input is a constant of the measured state at stage 0:
/// it is left out there, so a state measured just inside the obstacle (a plant a hair
/// off the plan) does not make the QP infeasible; from stage 1 on the row holds (the
/// linearisation of `|p|^2 >= 1` is conservative, so the plan is outside exactly).
#[test]
fn a_state_only_hard_row_does_not_bind_the_measured_state() {
    use ocp_runtime::qp::{DasSettings, DualActiveSet};
    let mut mpc = SqpRti::new(
        obstacle::Model,
        Erk::rk4(0.1, 1).unwrap(),
        15,
        &[],
        SqpSettings::default(),
        |qp| DualActiveSet::new(&qp.dims, DasSettings::default()),
    )
    .unwrap();
    mpc.set_weight_diag_all(&[1.0, 1.0, 0.1, 0.1, 0.01, 0.01])
        .unwrap();
    mpc.set_terminal_weight_diag(&[10.0, 10.0, 1.0, 1.0])
        .unwrap();
    mpc.set_path_bounds_all(&[1.0], &[f64::INFINITY]).unwrap();
    // On the disc's boundary at (-1, 0), moving right into it, 3.6e-7 inside.
    let r = 1.0 - 3.6e-7;
    let x0 = [-r, 0.0, 0.5, 0.0];
    mpc.initialize(&x0, &[0.0, 0.0]).unwrap();
    for _ in 0..5 {
        let out = mpc.step(&x0).unwrap();
        assert!(out.status.is_success(), "{:?}", out.status);
    }
    // Path rows exist at stages 0..N-1 (none at the terminal node).
    for k in 1..15 {
        let x = mpc.state_plan(k);
        let r2 = x[0] * x[0] + x[1] * x[1];
        assert!(
            r2 >= 1.0 - 1e-6,
            "stage {k} inside the obstacle: r^2 = {r2}"
        );
    }
}

/// The terminal constraint `|p_N|^2 <= 1.5^2` (the target, at distance 2, is outside it):
/// its Jacobian is exact, the plan without it ends outside, the converged plan meets it,
/// hard or soft.
#[test]
fn terminal_constraints_hold_at_the_last_node() {
    use ocp_runtime::qp::{DasSettings, DualActiveSet};
    use ocp_runtime::ShiftMode;
    let report =
        ocp_runtime::check_model(&obstacle::Model, &[0.3, -1.2, 0.5, 0.7], &[0.1, 0.2], &[])
            .unwrap();
    assert!(report.within(1e-6), "{report}");
    assert_eq!(<obstacle::Model as ocp_runtime::OcpModel>::NHN, 1);
    let x0 = [-1.5, 0.2, 0.5, 0.0];
    let final_r2 = |soft: &[SoftConstraint], bound: f64| {
        let settings = SqpSettings {
            shift: ShiftMode::Keep,
            ..SqpSettings::default()
        };
        let mut mpc = SqpRti::new(
            obstacle::Model,
            Erk::rk4(0.1, 1).unwrap(),
            15,
            soft,
            settings,
            |qp| DualActiveSet::new(&qp.dims, DasSettings::default()),
        )
        .unwrap();
        mpc.set_weight_diag_all(&[1.0, 1.0, 0.1, 0.1, 0.01, 0.01])
            .unwrap();
        mpc.set_terminal_weight_diag(&[10.0, 10.0, 1.0, 1.0])
            .unwrap();
        mpc.set_terminal_path_bounds(&[f64::NEG_INFINITY], &[bound])
            .unwrap();
        mpc.initialize(&x0, &[0.0, 0.0]).unwrap();
        for _ in 0..30 {
            let out = mpc.step(&x0).unwrap();
            assert!(out.status.is_success(), "{:?}", out.status);
        }
        let x = mpc.state_plan(15);
        x[0] * x[0] + x[1] * x[1]
    };
    let free = final_r2(&[], f64::INFINITY);
    assert!(free > 3.0, "the unconstrained plan ends at r^2 = {free}");
    let hard = final_r2(&[], 2.25);
    assert!((hard - 2.25).abs() < 1e-8, "hard: r^2 = {hard}");
    let soft = [SoftConstraint::new(
        ConstraintRow::TerminalPath(0),
        1e4,
        0.0,
    )];
    let softened = final_r2(&soft, 2.25);
    assert!(
        (softened - 2.25).abs() < 1e-6,
        "soft (exact penalty): r^2 = {softened}"
    );
    // Wrong lengths are errors.
    let mut mpc = SqpRti::new(
        obstacle::Model,
        Erk::rk4(0.1, 1).unwrap(),
        5,
        &[],
        SqpSettings::default(),
        |qp| DualActiveSet::new(&qp.dims, DasSettings::default()),
    )
    .unwrap();
    assert!(mpc
        .set_terminal_path_bounds(&[0.0, 1.0], &[1.0, 2.0])
        .is_err());
}
