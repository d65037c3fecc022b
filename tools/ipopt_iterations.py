"""IPOPT's iteration counts on the exact_newton example's NLPs, from the same guesses.

The planar quadrotor of `src/models/quadrotor.rs` past its obstacle, discretised as the
example does (N = 30, RK4 with 2 substeps of 0.05 s, the least-squares cost
1/2 sum_k |y_k|_W^2 + 1/2 |y_N|_WN^2, thrusts in [0, 6], the obstacle row at stages 1..N-1
(the stage-0 row reads only the fixed x0 and is dropped, as the SQP drops it)), solved by
IPOPT (CasADi 3.8, exact Hessian, default options, tol 1e-8) from the example's two initial
guesses (at x0 with hover or zero thrust; a path past the obstacle below or above it).
And the cart-pole swing-up of `src/models/problems.rs` (N = 40, RK4 with 2 substeps of
0.05 s, the general cost sum_k l(x_k, u_k) + l_N(x_N) of `cartpole_energy`, the force in
[-40, 40]) from the example's two guesses (the pole turning linearly to pi, or to pi / 2).
Prints iterations and the optimal objective, to set beside the SQP's counts.

    python3 -m venv tools/.venv && tools/.venv/bin/pip install casadi
    tools/.venv/bin/python tools/ipopt_iterations.py
"""

import math

import casadi as ca

N, H, SUB = 30, 0.1, 2
MASS, G, ARM, INERTIA = 0.5, 9.81, 0.2, 0.02
TARGET, OBSTACLE, RADIUS = (2.0, 0.0), (0.0, 0.05), 0.5
W = [10.0, 10.0, 1.0, 1.0, 1.0, 1.0, 0.1, 0.1]
WN = [100.0] * 6
X0 = [-2.0, 0.0, 0.0, 0.0, 0.0, 0.0]
HOVER = MASS * G / 2.0


def f(x, u):
    total = u[0] + u[1]
    return ca.vertcat(
        x[3], x[4], x[5],
        -total * ca.sin(x[2]) / MASS,
        total * ca.cos(x[2]) / MASS - G,
        (u[1] - u[0]) * ARM / INERTIA,
    )


def rk4(x, u, rhs=None, step=H, substeps=SUB):
    """RK4 of `rhs` (the quadrotor's by default) over `step`, in `substeps` substeps."""
    rhs = rhs or f
    h = step / substeps
    for _ in range(substeps):
        k1 = rhs(x, u)
        k2 = rhs(x + h / 2 * k1, u)
        k3 = rhs(x + h / 2 * k2, u)
        k4 = rhs(x + h * k3, u)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def solve(thrust_guess, side=None):
    opti = ca.Opti()
    X = opti.variable(6, N + 1)
    U = opti.variable(2, N)
    cost = 0
    for k in range(N):
        y = ca.vertcat(X[0, k] - TARGET[0], X[1, k] - TARGET[1], X[2:6, k], U[:, k] - HOVER)
        cost += 0.5 * ca.sumsqr(ca.sqrt(ca.DM(W)) * y)
        opti.subject_to(X[:, k + 1] == rk4(X[:, k], U[:, k]))
        opti.subject_to(opti.bounded(0.0, U[:, k], 6.0))
        if k > 0:
            d = (X[0, k] - OBSTACLE[0]) ** 2 + (X[1, k] - OBSTACLE[1]) ** 2
            opti.subject_to(d - RADIUS**2 >= 0)
    yn = ca.vertcat(X[0, N] - TARGET[0], X[1, N] - TARGET[1], X[2:6, N])
    cost += 0.5 * ca.sumsqr(ca.sqrt(ca.DM(WN)) * yn)
    opti.subject_to(X[:, 0] == ca.DM(X0))
    opti.minimize(cost)
    opti.set_initial(X, ca.repmat(ca.DM(X0), 1, N + 1))
    if side is not None:
        # A path past the obstacle on one side, with its velocities (as the example).
        T = N * H
        for k in range(N + 1):
            a = k / N
            opti.set_initial(X[:, k], [-2.0 + 4.0 * a, side * math.sin(math.pi * a), 0.0,
                                       4.0 / T, side * math.pi * math.cos(math.pi * a) / T, 0.0])
    opti.set_initial(U, thrust_guess)
    opti.solver("ipopt", {"print_time": False}, {"tol": 1e-8, "print_level": 0})
    sol = opti.solve()
    return sol.stats()["iter_count"], sol.value(cost)


CP_N, CP_H, CP_SUB = 40, 0.05, 2
M_CART, M_POLE, L_POLE = 1.0, 0.1, 0.8
W_UP, W_P, W_V, W_F = 10.0, 1.0, 0.1, 1e-3


def cartpole_f(x, u):
    s, c = ca.sin(x[1]), ca.cos(x[1])
    den = M_CART + M_POLE * s * s
    return ca.vertcat(
        x[2], x[3],
        (u + M_POLE * s * (L_POLE * x[3] ** 2 + G * c)) / den,
        (-u * c - M_POLE * L_POLE * x[3] ** 2 * c * s - (M_CART + M_POLE) * G * s) / (L_POLE * den),
    )


def cartpole_state_cost(x):
    return W_UP * (1 + ca.cos(x[1])) + W_P * x[0] ** 2 + W_V * (x[2] ** 2 + x[3] ** 2)


def solve_cartpole(turn):
    opti = ca.Opti()
    X = opti.variable(4, CP_N + 1)
    U = opti.variable(1, CP_N)
    cost = 0
    for k in range(CP_N):
        cost += cartpole_state_cost(X[:, k]) + W_F * U[0, k] ** 2
        opti.subject_to(X[:, k + 1] == rk4(X[:, k], U[0, k], cartpole_f, CP_H, CP_SUB))
        opti.subject_to(opti.bounded(-40.0, U[0, k], 40.0))
    cost += 10.0 * cartpole_state_cost(X[:, CP_N])
    opti.subject_to(X[:, 0] == 0)
    opti.minimize(cost)
    for k in range(CP_N + 1):
        opti.set_initial(X[:, k], [0.0, turn * k / CP_N, 0.0, 0.0])
    opti.set_initial(U, 0.0)
    opti.solver("ipopt", {"print_time": False}, {"tol": 1e-8, "print_level": 0})
    sol = opti.solve()
    return sol.stats()["iter_count"], sol.value(cost)


if __name__ == "__main__":
    for name, turn in [("the pole turning to pi", math.pi), ("the pole turning to pi / 2", math.pi / 2)]:
        it, obj = solve_cartpole(turn)
        print(f"IPOPT, cart-pole, guess {name}: {it} iterations, objective {obj:.10e}")
    for name, guess, side in [
        ("hover thrust", HOVER, None),
        ("thrusts zero", 0.0, None),
        ("a path below the obstacle", HOVER, -0.6),
        ("a path above the obstacle", HOVER, 0.6),
    ]:
        it, obj = solve(guess, side)
        print(f"IPOPT, guess {name}: {it} iterations, objective {obj:.10e}")
