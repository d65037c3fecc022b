//! Every supported f64 method through the macro: Jacobians against dual numbers and finite
//! differences at random points, and the documented behaviour at non-smooth and undefined
//! points.

use num_dual::{Dual64, DualNum};
use ocp_runtime::check_model;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[ocp_derive::ocp]
pub mod funcs {
    pub struct State {
        pub a: f64,
        pub b: f64,
    }
    pub struct Input {
        pub c: f64,
    }

    const HALF: f64 = 0.5;

    pub fn dynamics(x: &State, u: &Input) -> State {
        State {
            a: x.a.tan() + x.b.exp() * u.c.tanh() - (x.a * x.a + 1.0).ln(),
            b: x.b.abs().powf(u.c) + x.a.atan2(x.b) * HALF,
        }
    }

    pub fn stage_residual(x: &State, u: &Input) -> [f64; 4] {
        [
            x.a.min(x.b),
            x.a.max(u.c),
            x.b.powi(3) / u.c,
            (x.a * x.a).sqrt(),
        ]
    }

    pub fn terminal_residual(x: &State) -> [f64; 2] {
        [x.a.abs(), x.b.sqrt()]
    }
}

fn dual_cols(f: impl Fn([Dual64; 3]) -> Vec<Dual64>, z: [f64; 3]) -> Vec<[f64; 3]> {
    let mut rows = Vec::new();
    for j in 0..3 {
        let zd = std::array::from_fn(|k| Dual64::new(z[k], if k == j { 1.0 } else { 0.0 }));
        for (i, v) in f(zd).into_iter().enumerate() {
            if rows.len() <= i {
                rows.push([0.0; 3]);
            }
            rows[i][j] = v.eps;
        }
    }
    rows
}

#[test]
fn every_method_differentiates_exactly() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for _ in 0..50 {
        let x = [rng.random_range(-1.2..1.2), rng.random_range(0.2..2.0)];
        let u = [rng.random_range(0.3..2.0)];
        let report = check_model(&funcs::Model, &x, &u, &[]).unwrap();
        assert!(report.within(1e-5), "at {x:?}, {u:?}:\n{report}");

        let (_, jx, ju) = funcs::dynamics_jacobian(&x, &u, &[]);
        let dual = dual_cols(
            |z| {
                let (a, b, c) = (z[0], z[1], z[2]);
                vec![
                    a.tan() + b.exp() * c.tanh() - (a * a + 1.0).ln(),
                    b.powd(c) + a.atan2(b) * 0.5, // b > 0 here, so |b| = b
                ]
            },
            [x[0], x[1], u[0]],
        );
        for i in 0..2 {
            for j in 0..3 {
                let got = if j < 2 { jx[i][j] } else { ju[i][0] };
                let want = dual[i][j];
                assert!(
                    (got - want).abs() <= 1e-12 * (1.0 + want.abs()),
                    "({i}, {j}): {got} vs {want}"
                );
            }
        }
    }
}

#[test]
fn non_smooth_points_take_the_documented_one_sided_derivative() {
    // min/max at a tie: the derivative of `self` (the first argument).
    let (y, jx, ju) = funcs::stage_residual_jacobian(&[0.7, 0.7], &[0.7], &[]);
    assert_eq!(y[0], 0.7);
    assert_eq!((jx[0][0], jx[0][1]), (1.0, 0.0));
    assert_eq!((jx[1][0], ju[1][0]), (1.0, 0.0));
    // Off the tie: the selected argument.
    let (_, jx, ju) = funcs::stage_residual_jacobian(&[0.9, 0.2], &[1.5], &[]);
    assert_eq!((jx[0][0], jx[0][1]), (0.0, 1.0));
    assert_eq!((jx[1][0], ju[1][0]), (0.0, 1.0));
    // abs at +0.0: signum(0.0) = +1, the right derivative.
    let (_, jn) = funcs::terminal_residual_jacobian(&[0.0, 1.0], &[]);
    assert_eq!(jn[0][0], 1.0);
    let (_, jn) = funcs::terminal_residual_jacobian(&[-2.0, 1.0], &[]);
    assert_eq!(jn[0][0], -1.0);
}

#[test]
fn undefined_derivatives_are_what_f64_gives() {
    // d sqrt(b) / d b at 0 is 0.5 / sqrt(0) = +inf.
    let (y, jn) = funcs::terminal_residual_jacobian(&[1.0, 0.0], &[]);
    assert_eq!(y[1], 0.0);
    assert_eq!(jn[1][1], f64::INFINITY);
    // d (b^3 / c) / d c at c = 0 is -(b^3 / c) / c = NaN for b = 0 (0 / 0).
    let (_, _, ju) = funcs::stage_residual_jacobian(&[0.5, 0.0], &[0.0], &[]);
    assert!(ju[2][0].is_nan());
    // sqrt(a * a) at a = 0: 0.5 / 0 * (a + a) = inf * 0 = NaN.
    let (_, jx, _) = funcs::stage_residual_jacobian(&[0.0, 1.0], &[1.0], &[]);
    assert!(jx[3][0].is_nan());
}
