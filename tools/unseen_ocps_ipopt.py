"""IPOPT's optima of the three OCPs of `tests/unseen_ocps.rs`, as the fixture that test reads.

Each model of `src/models/vanderpol.rs`, `two_link.rs` and `parking.rs` is written again
here with CasADi and discretised exactly as the SQP discretises it: multiple shooting with
RK4 (the same substeps) over N intervals, the least-squares cost
1/2 sum_{k<N} |y_k - y_ref|_W^2 + 1/2 |y_N - yN_ref|_WN^2 (the SQP's 1/2 convention) or
the general cost sum_{k<N} l(x_k, u_k) + l_N(x_N), x_0 fixed, input bounds at stages 0..N-1,
path constraints at stages 0..N-1 except, at stage 0, rows that read no input (the SQP
drops them: they only read the fixed x_0), and the terminal constraints at stage N. Each
NLP is solved by IPOPT (exact Hessian, tol 1e-10, bound_relax_factor 0 so that the
constraints hold exactly as in the SQP, otherwise default options) from the initial guess
the test gives the SQP. The fixture holds every problem's data (the test checks that it
solves the same instance), IPOPT's iterations, objective, final primal and dual
infeasibility (as IPOPT reports them), and the optimal states and inputs.

    python3 -m venv tools/.venv && tools/.venv/bin/pip install casadi   # tested with casadi 3.8
    tools/.venv/bin/python tools/unseen_ocps_ipopt.py      # writes tests/fixtures/unseen_ocps_ipopt.json
    cargo test --release -p ocp-toolkit --test unseen_ocps

`--guess FILE` starts each NLP from the states and inputs of FILE instead (a JSON object
with, per problem name, `x` and `u` as in the fixture) and prints the results without
writing the fixture: how to check that a different optimum of the SQP is one of IPOPT's
too.
"""

import json
import math
import pathlib
import sys

import casadi as ca

FIXTURE = pathlib.Path(__file__).resolve().parent.parent / "tests" / "fixtures" / "unseen_ocps_ipopt.json"
TOL = 1e-10


def rk4(f, x, u, dt, substeps):
    h = dt / substeps
    for _ in range(substeps):
        k1 = f(x, u)
        k2 = f(x + h / 2 * k1, u)
        k3 = f(x + h / 2 * k2, u)
        k4 = f(x + h * k3, u)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


# --- Van der Pol ------------------------------------------------------------------------

VDP = {
    "n": 20,
    "dt": 0.5,
    "substeps": 4,
    "x0": [0.0, 1.0],
    # 1/2 W (x1^2 + x2^2 + u^2) per stage with W = 2 dt: dt (x1^2 + x2^2 + u^2).
    "w": [1.0, 1.0, 1.0],
    "w_n": [2.0, 2.0],
    "u_bounds": [[-1.0], [1.0]],
    "x1_lower": -0.25,
}


def vdp_f(x, u):
    return ca.vertcat((1 - x[1] ** 2) * x[0] - x[1] + u[0], x[0])


def vanderpol(guess):
    d = VDP
    n = d["n"]
    opti = ca.Opti()
    X = opti.variable(2, n + 1)
    U = opti.variable(1, n)
    cost = 0
    for k in range(n):
        y = ca.vertcat(X[0, k], X[1, k], U[0, k])
        cost += 0.5 * ca.sumsqr(ca.sqrt(ca.DM(d["w"])) * y)
        opti.subject_to(X[:, k + 1] == rk4(vdp_f, X[:, k], U[:, k], d["dt"], d["substeps"]))
        opti.subject_to(opti.bounded(d["u_bounds"][0][0], U[0, k], d["u_bounds"][1][0]))
        if k > 0:  # the stage-0 row reads only x_0: dropped
            opti.subject_to(X[0, k] >= d["x1_lower"])
    opti.subject_to(X[0, n] >= d["x1_lower"])  # the terminal row
    cost += 0.5 * ca.sumsqr(ca.sqrt(ca.DM(d["w_n"])) * X[:, n])
    opti.subject_to(X[:, 0] == ca.DM(d["x0"]))
    return opti, X, U, cost, guess or {"x": [d["x0"]] * (n + 1), "u": [[0.0]] * n}


# --- Two-link arm -----------------------------------------------------------------------

ARM = {
    "n": 40,
    "dt": 0.05,
    "substeps": 2,
    "x0": [-math.pi / 2, 0.0, 0.0, 0.0],
    # m, l, g, q_ref (the Params layout)
    "params": [1.0, 1.0, 1.0, 0.8, 9.81, math.pi / 4, math.pi / 3],
    "w": [10.0, 10.0, 0.1, 0.1, 1e-3, 1e-3],
    "w_n": [100.0, 100.0, 10.0, 10.0],
    "u_bounds": [[-15.0, -6.0], [15.0, 6.0]],
}


def arm_f(p):
    m1, m2, l1, l2, g = p[0], p[1], p[2], p[3], p[4]

    def f(x, u):
        lc1, lc2 = 0.5 * l1, 0.5 * l2
        i1, i2 = m1 * l1 * l1 / 12, m2 * l2 * l2 / 12
        c2, s2 = ca.cos(x[1]), ca.sin(x[1])
        coupling = m2 * l1 * lc2
        m11 = i1 + i2 + m1 * lc1**2 + m2 * (l1**2 + lc2**2) + 2 * coupling * c2
        m12 = i2 + m2 * lc2**2 + coupling * c2
        m22 = i2 + m2 * lc2**2
        cor1 = -coupling * s2 * (2 * x[2] * x[3] + x[3] ** 2)
        cor2 = coupling * s2 * x[2] ** 2
        cos12 = ca.cos(x[0] + x[1])
        g1 = (m1 * lc1 + m2 * l1) * g * ca.cos(x[0]) + m2 * lc2 * g * cos12
        g2 = m2 * lc2 * g * cos12
        r1, r2 = u[0] - cor1 - g1, u[1] - cor2 - g2
        det = m11 * m22 - m12**2
        return ca.vertcat(x[2], x[3], (m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det)

    return f


def two_link(guess):
    d = ARM
    n, p = d["n"], d["params"]
    f = arm_f(p)
    q_ref = p[5:7]
    opti = ca.Opti()
    X = opti.variable(4, n + 1)
    U = opti.variable(2, n)
    cost = 0
    for k in range(n):
        y = ca.vertcat(X[0, k] - q_ref[0], X[1, k] - q_ref[1], X[2, k], X[3, k], U[:, k])
        cost += 0.5 * ca.sumsqr(ca.sqrt(ca.DM(d["w"])) * y)
        opti.subject_to(X[:, k + 1] == rk4(f, X[:, k], U[:, k], d["dt"], d["substeps"]))
        for i in range(2):
            opti.subject_to(opti.bounded(d["u_bounds"][0][i], U[i, k], d["u_bounds"][1][i]))
    yn = ca.vertcat(X[0, n] - q_ref[0], X[1, n] - q_ref[1], X[2, n], X[3, n])
    cost += 0.5 * ca.sumsqr(ca.sqrt(ca.DM(d["w_n"])) * yn)
    opti.subject_to(X[:, 0] == ca.DM(d["x0"]))
    return opti, X, U, cost, guess or {"x": [d["x0"]] * (n + 1), "u": [[0.0, 0.0]] * n}


# --- Parking unicycle -------------------------------------------------------------------

PARK = {
    "n": 50,
    "dt": 0.1,
    "substeps": 2,
    "x0": [0.0, 0.0, 0.0, 0.0],
    # w_a, w_omega, w_bump, centre, sigma, goal, goal_theta (the Params layout)
    "params": [0.1, 0.1, 1.0, 2.0, 0.1, 0.5, 4.0, 0.0, 0.0],
    "u_bounds": [[-1.0, -1.0], [1.0, 1.0]],
    "lateral": 0.5,
    # the guess: the straight line at constant speed
    "guess_speed": 0.8,
}


def park_f(x, u):
    return ca.vertcat(x[3] * ca.cos(x[2]), x[3] * ca.sin(x[2]), u[1], u[0])


def parking(guess):
    d = PARK
    n, p = d["n"], d["params"]
    w_a, w_om, w_bump, cx, cy, sigma, gx, gy, gth = p
    opti = ca.Opti()
    X = opti.variable(4, n + 1)
    U = opti.variable(2, n)
    cost = 0
    for k in range(n):
        d2 = (X[0, k] - cx) ** 2 + (X[1, k] - cy) ** 2
        cost += w_a * U[0, k] ** 2 + w_om * U[1, k] ** 2 + w_bump * ca.exp(-d2 / (2 * sigma**2))
        opti.subject_to(X[:, k + 1] == rk4(park_f, X[:, k], U[:, k], d["dt"], d["substeps"]))
        for i in range(2):
            opti.subject_to(opti.bounded(d["u_bounds"][0][i], U[i, k], d["u_bounds"][1][i]))
        # reads the input: kept at stage 0 too
        opti.subject_to(opti.bounded(-d["lateral"], X[3, k] * U[1, k], d["lateral"]))
    opti.subject_to(ca.vertcat(X[0, n] - gx, X[1, n] - gy, X[2, n] - gth, X[3, n]) == 0)
    opti.subject_to(X[:, 0] == ca.DM(d["x0"]))
    if guess is None:
        xs = [d["x0"]] + [[gx * k / n, 0.0, 0.0, d["guess_speed"]] for k in range(1, n + 1)]
        guess = {"x": xs, "u": [[0.0, 0.0]] * n}
    return opti, X, U, cost, guess


PROBLEMS = {"vanderpol": (VDP, vanderpol), "two_link": (ARM, two_link), "parking": (PARK, parking)}


def solve(build, guess=None):
    opti, X, U, cost, start = build(guess)
    for k, xk in enumerate(start["x"]):
        opti.set_initial(X[:, k], xk)
    for k, uk in enumerate(start["u"]):
        opti.set_initial(U[:, k], uk)
    opti.minimize(cost)
    opti.solver("ipopt", {"print_time": False}, {"tol": TOL, "bound_relax_factor": 0.0, "print_level": 0})
    sol = opti.solve()
    stats = sol.stats()
    n = U.shape[1]
    # IPOPT's own final residuals (unscaled), from its last iteration's record.
    it = stats["iterations"]
    return {
        "ipopt_iterations": stats["iter_count"],
        "ipopt_status": stats["return_status"],
        "objective": float(sol.value(cost)),
        "inf_pr": float(it["inf_pr"][-1]),
        "inf_du": float(it["inf_du"][-1]),
        "x": [[float(v) for v in ca.DM(sol.value(X[:, k])).full().ravel()] for k in range(n + 1)],
        "u": [[float(v) for v in ca.DM(sol.value(U[:, k])).full().ravel()] for k in range(n)],
    }


def main():
    guesses = None
    if len(sys.argv) == 3 and sys.argv[1] == "--guess":
        guesses = json.loads(pathlib.Path(sys.argv[2]).read_text())
    out = {}
    for name, (data, build) in PROBLEMS.items():
        if guesses is not None and name not in guesses:
            continue
        r = solve(build, None if guesses is None else guesses[name])
        print(f"{name}: {r['ipopt_status']}, {r['ipopt_iterations']} iterations, "
              f"objective {r['objective']:.12e}, inf_pr {r['inf_pr']:.1e}, inf_du {r['inf_du']:.1e}")
        out[name] = {"problem": data, **r}
    if guesses is None:
        out["casadi_version"] = ca.__version__
        FIXTURE.write_text(json.dumps(out, indent=1) + "\n")
        print(f"wrote {FIXTURE}")


if __name__ == "__main__":
    main()
