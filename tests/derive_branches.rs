//! `if` / `else` in model bodies: piecewise dynamics and residuals through the macro, their
//! values and Jacobians against the same functions written in plain Rust with dual numbers,
//! at random points on every branch, and the one-sided derivative at a switching point.

// The model is written as a user would (index loops, `!` on comparisons), and the
// reference mirrors it line by line.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

use num_dual::{Dual64, DualNum};
use ocp_runtime::check_model;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[ocp_derive::ocp]
pub mod piecewise {
    pub struct State {
        pub v: f64,
        pub q: [f64; 3],
    }
    pub struct Input {
        pub f: f64,
    }
    pub struct Params {
        pub limit: f64,
    }

    const N: usize = 3;

    /// Thrust saturated at +-limit, a friction law with three regimes, and a spring on a
    /// chain whose last element has no right neighbour (a compile-time condition).
    pub fn dynamics(x: &State, u: &Input, p: &Params) -> State {
        let thrust = if u.f > p.limit {
            p.limit
        } else if u.f < -p.limit {
            -p.limit
        } else {
            u.f
        };
        let mut friction = 3.0 * x.v;
        if x.v > 0.1 {
            friction = 0.3 + 0.1 * x.v;
        } else if x.v < -0.1 {
            friction = -0.3 + 0.1 * x.v;
        }
        let mut q = [0.0; 3];
        for i in 0..N {
            let right = if i + 1 < N { x.q[i + 1] } else { 0.0 };
            q[i] = right - x.q[i];
        }
        State {
            v: thrust - friction,
            q,
        }
    }

    /// A dead zone (`&&`), a one-sided penalty (`||`, `!`), and a branch that selects whole
    /// arrays.
    pub fn stage_residual(x: &State, u: &Input) -> [f64; 4] {
        let dead = if x.q[0] > -0.5 && x.q[0] < 0.5 {
            0.0
        } else {
            x.q[0] * x.q[0]
        };
        let outside = if !(x.q[1] >= -1.0) || x.q[1] > 1.0 {
            x.q[1].sin()
        } else {
            0.0
        };
        let pair = if x.v * u.f <= 0.0 {
            [x.v, u.f]
        } else {
            [u.f * 2.0, x.v.exp()]
        };
        [dead, outside, pair[0], pair[1]]
    }
}

/// The same dynamics in plain Rust, generic over the scalar.
fn dynamics_ref<D: DualNum<Primitive = f64> + Copy>(v: D, q: [D; 3], f: D, limit: f64) -> [D; 4] {
    let thrust = if f.re() > limit {
        D::from(limit)
    } else if f.re() < -limit {
        D::from(-limit)
    } else {
        f
    };
    let friction = if v.re() > 0.1 {
        v * 0.1 + 0.3
    } else if v.re() < -0.1 {
        v * 0.1 - 0.3
    } else {
        v * 3.0
    };
    [thrust - friction, q[1] - q[0], q[2] - q[1], -q[2]]
}

fn residual_ref<D: DualNum<Primitive = f64> + Copy>(v: D, q: [D; 3], f: D) -> [D; 4] {
    let dead = if q[0].re() > -0.5 && q[0].re() < 0.5 {
        D::zero()
    } else {
        q[0] * q[0]
    };
    let outside = if !(q[1].re() >= -1.0) || q[1].re() > 1.0 {
        q[1].sin()
    } else {
        D::zero()
    };
    let pair = if (v * f).re() <= 0.0 {
        [v, f]
    } else {
        [f * 2.0, v.exp()]
    };
    [dead, outside, pair[0], pair[1]]
}

/// Columns of the Jacobian of `f` over (v, q, f) by dual numbers.
fn dual_jacobian(f: impl Fn([Dual64; 5]) -> [Dual64; 4], z: [f64; 5]) -> ([f64; 4], [[f64; 5]; 4]) {
    let mut value = [0.0; 4];
    let mut jac = [[0.0; 5]; 4];
    for j in 0..5 {
        let zd = std::array::from_fn(|k| Dual64::new(z[k], if k == j { 1.0 } else { 0.0 }));
        for (i, y) in f(zd).into_iter().enumerate() {
            value[i] = y.re;
            jac[i][j] = y.eps;
        }
    }
    (value, jac)
}

#[test]
fn branches_match_plain_rust_on_every_side() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let limit = 1.5;
    let mut sides = std::collections::HashSet::new();
    for _ in 0..400 {
        let x: [f64; 4] = [
            rng.random_range(-0.6..0.6),
            rng.random_range(-1.5..1.5),
            rng.random_range(-1.5..1.5),
            rng.random_range(-1.0..1.0),
        ];
        let u = [rng.random_range(-2.5..2.5)];
        let p = [limit];
        let z = [x[0], x[1], x[2], x[3], u[0]];
        sides.insert((
            (u[0] > limit) as u8 + 2 * (u[0] < -limit) as u8,
            (x[0] > 0.1) as u8 + 2 * (x[0] < -0.1) as u8,
            x[1].abs() < 0.5,
            x[2].abs() > 1.0,
        ));

        let (fx, jx, ju) = piecewise::dynamics_jacobian(&x, &u, &p);
        let (want, wjac) =
            dual_jacobian(|z| dynamics_ref(z[0], [z[1], z[2], z[3]], z[4], limit), z);
        let (y, rx, ru) = piecewise::stage_residual_jacobian(&x, &u, &p);
        let (ywant, rjac) = dual_jacobian(|z| residual_ref(z[0], [z[1], z[2], z[3]], z[4]), z);
        for i in 0..4 {
            assert_eq!(fx[i], want[i], "f[{i}] at {z:?}");
            assert_eq!(y[i], ywant[i], "y[{i}] at {z:?}");
            for j in 0..5 {
                let (got, w) = if j < 4 {
                    (jx[i][j], wjac[i][j])
                } else {
                    (ju[i][0], wjac[i][4])
                };
                assert!(
                    (got - w).abs() <= 1e-14,
                    "df[{i}]/dz[{j}] at {z:?}: {got} vs {w}"
                );
                let (got, w) = if j < 4 {
                    (rx[i][j], rjac[i][j])
                } else {
                    (ru[i][0], rjac[i][4])
                };
                assert!(
                    (got - w).abs() <= 1e-14,
                    "dy[{i}]/dz[{j}] at {z:?}: {got} vs {w}"
                );
            }
        }
        // Away from the switching points the derivatives are also the finite differences'.
        let near = |a: f64, b: f64| (a - b).abs() < 1e-4;
        let at_switch = near(u[0].abs(), limit)
            || near(x[0].abs(), 0.1)
            || near(x[1].abs(), 0.5)
            || near(x[2].abs(), 1.0)
            || near(x[0] * u[0], 0.0);
        if !at_switch {
            let report = check_model(&piecewise::Model, &x, &u, &p).unwrap();
            assert!(report.within(1e-5), "at {x:?}, {u:?}:\n{report}");
        }
    }
    // Every regime of the saturation and the friction law was visited.
    let thrust: std::collections::HashSet<u8> = sides.iter().map(|s| s.0).collect();
    let friction: std::collections::HashSet<u8> = sides.iter().map(|s| s.1).collect();
    assert_eq!((thrust.len(), friction.len()), (3, 3));
}

#[test]
fn a_switching_point_takes_the_branch_the_condition_selects() {
    let p = [1.5];
    // u.f = limit exactly: `u.f > limit` is false, so the middle branch (thrust = u.f), whose
    // derivative in u is 1.
    let (f, _, ju) = piecewise::dynamics_jacobian(&[0.5, 0.0, 0.0, 0.0], &[1.5], &p);
    assert_eq!(f[0], 1.5 - (0.3 + 0.05));
    assert_eq!(ju[0][0], 1.0);
    // Just past it: saturated, derivative 0.
    let (_, _, ju) = piecewise::dynamics_jacobian(&[0.5, 0.0, 0.0, 0.0], &[1.5 + 1e-12], &p);
    assert_eq!(ju[0][0], 0.0);
    // v = 0.1 exactly: not `> 0.1`, not `< -0.1`: the linear regime, slope 3.
    let (_, jx, _) = piecewise::dynamics_jacobian(&[0.1, 0.0, 0.0, 0.0], &[0.0], &p);
    assert_eq!(jx[0][0], -3.0);
    // The compile-time branch: the last chain element has no right neighbour.
    let (f, jx, _) = piecewise::dynamics_jacobian(&[0.0, 1.0, 2.0, 4.0], &[0.0], &p);
    assert_eq!(&f[1..], &[1.0, 2.0, -4.0]);
    assert_eq!(jx[3], [0.0, 0.0, 0.0, -1.0]);
    // Structural sparsity is the union of the branches': only the v row reads u, and the
    // chain rows read only q.
    assert_eq!(piecewise::DYNAMICS_JAC_U.nonzeros, &[(0, 0)]);
    let q_rows: Vec<_> = piecewise::DYNAMICS_JAC_X
        .nonzeros
        .iter()
        .filter(|e| e.0 > 0)
        .collect();
    assert!(q_rows.iter().all(|e| e.1 > 0), "{q_rows:?}");
}
