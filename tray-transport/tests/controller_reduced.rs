//! The reduced formulation's Lambda map against the object dynamics and against the paper's
//! 37-state prediction: same x_0, same inputs, the two predicted Lambda agree to first
//! order in time (value and rate at t = 0, an O(t^2) difference after); and TrayMpc's
//! offset-free feedback of the measured Lambda.

use ocp_runtime::qp::RiccatiIpm;
use ocp_runtime::{DiscreteDynamics, Erk};
use tray_transport::controller::ocp::{self, tray, LAMBDA, N_LAMBDA, Q, QD, TAU};
use tray_transport::controller::ocp_reduced::{self, param_offsets, tray_reduced};
use tray_transport::controller::{
    ControllerSettings, Formulation, JointVector, ParameterBuilder, PathMode, SystemState, TrayMpc,
    TraySystem, NQ,
};
use tray_transport::ik::level_start_configuration;
use tray_transport::object::Cuboid;
use tray_transport::sim::{desired_trajectory, TrajectoryKind};

/// A moving, loaded state of the arm: the system evaluated there, (tau, q, q-dot) and an
/// input u = tau-dot.
struct Case {
    system: TraySystem,
    builder: ParameterBuilder,
    state: SystemState,
    q: JointVector,
    qd: JointVector,
    tau: JointVector,
    u: [f64; ocp::NU],
}

fn case(settings: &ControllerSettings) -> Case {
    let system = TraySystem::iiwa14(Cuboid::paper()).unwrap();
    let builder = ParameterBuilder::new(&system, settings).unwrap();
    let mut ws = system.workspace();
    let q = JointVector::from_column_slice(&tray_transport::ik::START_CONFIGURATION);
    let qd = JointVector::from_fn(|i, _| 0.4 * (i as f64 + 0.7).sin());
    let state = system.evaluate(&mut ws, &q, &qd).unwrap();
    let tau = state.combined.gravity_vector + JointVector::from_fn(|i, _| 2.0 * (i as f64).cos());
    let u = std::array::from_fn(|i| 40.0 * (1.3 * i as f64 + 0.2).sin());
    Case {
        system,
        builder,
        state,
        q,
        qd,
        tau,
        u,
    }
}

/// The reduced state (tau, q, q-dot) at the path's start (s = s-dot = s-ddot = 0).
fn reduced_state(c: &Case) -> [f64; ocp_reduced::NX] {
    let mut x = [0.0; ocp_reduced::NX];
    for j in 0..NQ {
        x[TAU + j] = c.tau[j];
        x[Q + j] = c.q[j];
        x[QD + j] = c.qd[j];
    }
    x
}

/// The reduced parameters with offset `d`.
fn reduced_params(c: &Case, d: &[f64; N_LAMBDA]) -> [f64; ocp_reduced::NP] {
    let mut p = [0.0; ocp_reduced::NP];
    c.builder.fill_reduced(
        &c.state,
        &c.q,
        (&mut p[..param_offsets::H_X]).try_into().unwrap(),
    );
    p[param_offsets::LAMBDA_OFFSET..param_offsets::LAMBDA_OFFSET + N_LAMBDA].copy_from_slice(d);
    p
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// At the linearisation point Lambda(x) (d = 0) is the minimum-norm distribution of the
/// wrench the object needs for the model's acceleration, and moving q alone changes it by
/// the turn of gravity in {O}.
#[test]
fn lambda_map_is_the_wrench_of_the_model_acceleration() {
    let settings = ControllerSettings::default();
    let c = case(&settings);
    let x = reduced_state(&c);
    let p = reduced_params(&c, &[0.0; N_LAMBDA]);
    let lambda = ocp_reduced::contact_coefficients(&x, &p);
    let damping = c.system.chain().damping();
    let qdd = c
        .state
        .combined
        .joint_acceleration(&(c.tau - damping.component_mul(&c.qd)), &c.qd);
    let expected = c
        .builder
        .contacts()
        .lambda_from_wrench(&c.state.combined.object_wrench(&qdd, &c.qd));
    let err = max_abs_diff(&lambda, expected.as_slice());
    assert!(
        err < 1e-9 * (1.0 + expected.amax()),
        "Lambda(x) off by {err:e}"
    );
    assert!(expected.amax() > 0.1, "a loaded case");

    // q + dq at frozen dynamics: only n_o(q) changes, to first order (the rest of the
    // wrench's change with q is what the paper's assumption freezes; n_o's own second-order
    // term is ~|dq| relative).
    let dq = JointVector::from_fn(|i, _| 1e-3 * (i as f64 + 1.0).cos());
    let mut x2 = x;
    for j in 0..NQ {
        x2[Q + j] += dq[j];
    }
    let lambda2 = ocp_reduced::contact_coefficients(&x2, &p);
    let mut ws = c.system.workspace();
    let moved = c.system.evaluate(&mut ws, &(c.q + dq), &c.qd).unwrap();
    let dn = moved.combined.object.gravity_vector - c.state.combined.object.gravity_vector;
    let predicted = c.builder.contacts().lambda_from_wrench(&dn);
    assert!(predicted.amax() > 1e-4, "dq must turn the tray");
    for i in 0..N_LAMBDA {
        let change = lambda2[i] - lambda[i];
        assert!(
            (change - predicted[i]).abs() < 2e-3 * predicted.amax(),
            "Lambda_{i}: {change} vs gravity turn {}",
            predicted[i]
        );
    }
}

/// Without damping in the prediction, the paper's extended state started at Lambda_0 =
/// Lambda(x_0) + d and the reduced state with offset d predict the same Lambda and the
/// same rate at t = 0, and differ by O(t^2) along the same inputs.
#[test]
fn predictions_agree_with_the_paper_formulation_to_first_order() {
    let settings = ControllerSettings {
        compensate_damping: false,
        ..ControllerSettings::default()
    };
    let c = case(&settings);
    let d: [f64; N_LAMBDA] = std::array::from_fn(|i| 0.05 * (i as f64 - 7.0));
    let xr = reduced_state(&c);
    let pr = reduced_params(&c, &d);
    let mut pp = [0.0; ocp::NP];
    c.builder.fill(
        &c.state,
        &c.qd,
        (&mut pp[..ocp::param_offsets::REFERENCE])
            .try_into()
            .unwrap(),
    );
    let lambda0 = ocp_reduced::contact_coefficients(&xr, &pr);
    let mut xp = [0.0; ocp::NX];
    xp[..ocp_reduced::NX_ARM].copy_from_slice(&xr[..ocp_reduced::NX_ARM]);
    xp[LAMBDA..LAMBDA + N_LAMBDA].copy_from_slice(&lambda0);

    // Rates at t = 0: dLambda/dx f(x, u) of the reduced model vs the paper's Lambda-dot.
    let (hx, _) = ocp_reduced::lambda_map(&pr);
    let fr = tray_reduced::dynamics(
        &tray_reduced::State::from_array(&xr),
        &tray_reduced::Input::from_array(&c.u),
        &tray_reduced::Params::from_array(&pr),
    )
    .to_array();
    let fp = tray::dynamics(
        &tray::State::from_array(&xp),
        &tray::Input::from_array(&c.u),
        &tray::Params::from_array(&pp),
    )
    .to_array();
    let rate_reduced: [f64; N_LAMBDA] =
        std::array::from_fn(|i| (0..ocp_reduced::NX_ARM).map(|j| hx[i][j] * fr[j]).sum());
    let rate_paper = &fp[LAMBDA..LAMBDA + N_LAMBDA];
    let scale = rate_paper.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(scale > 1.0, "the case must move Lambda (rate {scale} N/s)");
    let rate_err = max_abs_diff(&rate_reduced, rate_paper);
    assert!(rate_err < 1e-9 * scale, "rates differ by {rate_err:e} N/s");
    assert_eq!(
        max_abs_diff(&fr[..ocp_reduced::NX_ARM], &fp[..ocp_reduced::NX_ARM]),
        0.0
    );

    // Along the same constant input over t: the difference shrinks like t^2.
    let diff_at = |t: f64| {
        let (mut xr1, mut xp1) = ([0.0; ocp_reduced::NX], [0.0; ocp::NX]);
        let mut erk_r = Erk::<tray_reduced::Model>::rk4(t, 4).unwrap();
        erk_r.simulate(&tray_reduced::Model, &xr, &c.u, &pr, &mut xr1);
        let mut erk_p = Erk::<tray::Model>::rk4(t, 4).unwrap();
        erk_p.simulate(&tray::Model, &xp, &c.u, &pp, &mut xp1);
        let lr = ocp_reduced::contact_coefficients(&xr1, &pr);
        let moved = max_abs_diff(&xp1[LAMBDA..LAMBDA + N_LAMBDA], &lambda0);
        (max_abs_diff(&lr, &xp1[LAMBDA..LAMBDA + N_LAMBDA]), moved)
    };
    let (e1, moved1) = diff_at(0.008);
    let (e2, _) = diff_at(0.004);
    let (e3, _) = diff_at(0.002);
    assert!(
        e1 < 0.1 * moved1,
        "8 ms: difference {e1:e} vs change {moved1:e}"
    );
    for (a, b) in [(e1, e2), (e2, e3)] {
        let ratio = a / b;
        assert!(
            (3.0..5.0).contains(&ratio),
            "halving t divides the difference by {ratio} ({a:e} -> {b:e}), not ~4"
        );
    }
}

/// With the damping compensated the paper's rates leave out the damping its q-ddot
/// includes: the rates at t = 0 differ by exactly (G F-hat)^+ (A D q-ddot + K M~^-1 D q-dot)
/// (the module docs of `ocp_reduced`), K without D.
#[test]
fn with_damping_the_rates_differ_by_the_damping_term() {
    let settings = ControllerSettings::default();
    let c = case(&settings);
    let xr = reduced_state(&c);
    let pr = reduced_params(&c, &[0.0; N_LAMBDA]);
    let mut pp = [0.0; ocp::NP];
    c.builder.fill(
        &c.state,
        &c.qd,
        (&mut pp[..ocp::param_offsets::REFERENCE])
            .try_into()
            .unwrap(),
    );
    let mut xp = [0.0; ocp::NX];
    xp[..ocp_reduced::NX_ARM].copy_from_slice(&xr[..ocp_reduced::NX_ARM]);
    let (hx, _) = ocp_reduced::lambda_map(&pr);
    let fr = tray_reduced::dynamics(
        &tray_reduced::State::from_array(&xr),
        &tray_reduced::Input::from_array(&c.u),
        &tray_reduced::Params::from_array(&pr),
    )
    .to_array();
    let fp = tray::dynamics(
        &tray::State::from_array(&xp),
        &tray::Input::from_array(&c.u),
        &tray::Params::from_array(&pp),
    )
    .to_array();
    let cd = &c.state.combined;
    let dmp = c.system.chain().damping();
    assert!(dmp.amax() > 0.0, "the URDF has joint damping");
    let dmat = nalgebra::SMatrix::<f64, NQ, NQ>::from_diagonal(&dmp);
    let mo = &cd.object.mass_matrix;
    let a = mo * cd.body_jacobian * cd.mass_matrix_inverse;
    let k = mo * cd.body_jacobian_dot + cd.object.coriolis_matrix * cd.body_jacobian
        - a * cd.coriolis_matrix;
    let qdd =
        cd.mass_matrix_inverse * (c.tau - (cd.coriolis_matrix + dmat) * c.qd - cd.gravity_vector);
    let expected = c.builder.contacts().grasp_edges_pinv()
        * (a * dmat * qdd + k * cd.mass_matrix_inverse * dmat * c.qd);
    for i in 0..N_LAMBDA {
        let rate_reduced: f64 = (0..ocp_reduced::NX_ARM).map(|j| hx[i][j] * fr[j]).sum();
        let diff = fp[LAMBDA + i] - rate_reduced;
        assert!(
            (diff - expected[i]).abs() < 1e-9 * (1.0 + expected.amax()),
            "Lambda_{i}: paper - reduced rate {diff} vs damping term {}",
            expected[i]
        );
    }
    assert!(expected.amax() > 1e-6, "the damping term is not zero here");
}

/// The measured Lambda matters in the reduced formulation as in the paper's: fed a
/// measurement below the model's Lambda, TrayMpc's offset d is exactly the difference (the
/// first measurement, unfiltered), the predicted Lambda(x_0) is the measurement, and the plan
/// reacts (a different u_0, the predicted Lambda at stage 1 shifted towards d).
#[test]
fn the_measured_lambda_enters_the_reduced_plan_as_an_offset() {
    let system = TraySystem::iiwa14(Cuboid::paper()).unwrap();
    let q0 = level_start_configuration(&system).unwrap();
    let mut ws = system.workspace();
    let start = system.object_pose(&mut ws, &q0);
    let traj = desired_trajectory(&TrajectoryKind::Rectangle, &start, 1.0).unwrap();
    let settings = ControllerSettings {
        formulation: Formulation::Reduced,
        path_mode: PathMode::FixedTime,
        ..ControllerSettings::default()
    };
    let make = || {
        TrayMpc::along(&system, &traj, &q0, settings, |qp| {
            RiccatiIpm::new(&qp.dims, ocp_runtime::qp::IpmSettings::real_time())
        })
        .unwrap()
    };
    let s0 = 0.32; // the first blended corner, at the nominal speed
    let x_model = make().reference().arm_state(s0, 1.0, 0.0);
    let mut x_low = x_model;
    let shift: [f64; N_LAMBDA] = std::array::from_fn(|j| if j % 4 == 0 { -0.3 } else { 0.0 });
    for j in 0..N_LAMBDA {
        x_low[LAMBDA + j] += shift[j];
    }
    let (mut a, mut b) = (make(), make());
    a.initialize(&x_model, s0).unwrap();
    b.initialize(&x_low, s0).unwrap();
    let ua = a.step(&x_model).unwrap();
    let ub = b.step(&x_low).unwrap();
    assert!(
        ua.status.is_success() && ub.status.is_success(),
        "{:?} {:?}",
        ua.status,
        ub.status
    );
    // x* carries Lambda* of the reference motion, the model's Lambda at x* of the held
    // matrices: the offsets differ by the shift.
    for j in 0..N_LAMBDA {
        let d = b.lambda_offset()[j] - a.lambda_offset()[j];
        assert!(
            (d - shift[j]).abs() < 1e-12,
            "offset {j}: {d} vs {}",
            shift[j]
        );
        assert!((b.predicted_state(0)[LAMBDA + j] - x_low[LAMBDA + j]).abs() < 1e-9);
    }
    let du = (ub.tau_dot - ua.tau_dot).amax();
    assert!(
        du > 1e-3 * ua.tau_dot.amax().max(1.0),
        "u_0 ignores the measurement ({du})"
    );
    // The offset persists in the prediction (held over the horizon), partly corrected by
    // the new input within one interval (measured: -0.15 N of -0.3 N).
    for j in (0..N_LAMBDA).step_by(4) {
        let moved = b.predicted_state(1)[LAMBDA + j] - a.predicted_state(1)[LAMBDA + j];
        assert!(
            moved < -0.05 && moved > shift[j] - 0.05,
            "stage-1 Lambda_{j} moved by {moved}, offset {}",
            shift[j]
        );
    }
}
