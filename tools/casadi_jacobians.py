#!/usr/bin/env python3
"""Generates CasADi's C code for the tray OCPs' Jacobians, to benchmark against ocp-derive's.

The two tray models of tray-transport (`controller/ocp.rs`: 40 states with the path state, the
paper's 37 arm states; `controller/ocp_reduced.rs`: 24 states, 21 arm states) written again
with CasADi SX, the same arguments in the same flat layout (struct fields in declaration
order, arrays row-major). For each model: the dynamics with their Jacobians in x and u, the
stage residual with its Jacobians, and for the reduced model the constraints with theirs; each
also with CasADi's sparse Jacobians (non-zeros only).
The output is `bench-casadi/casadi/tray_casadi.c` (CasADi's code generator, `casadi_`
prefix replaced per function name); the Rust benches read the committed file and never need
Python. `bench-casadi`'s tests check the C functions against the generated Rust ones at
random points, so the two implement the same functions.

Usage: python3 -m venv .venv && .venv/bin/pip install casadi && .venv/bin/python tools/casadi_jacobians.py
"""

import os

import casadi as ca

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join(ROOT, "bench-casadi", "casadi")


class Flat:
    """Reads consecutive blocks out of a flat symbol vector."""

    def __init__(self, v):
        self.v, self.i = v, 0

    def vec(self, n):
        r = [self.v[self.i + j] for j in range(n)]
        self.i += n
        return r

    def mat(self, rows, cols):
        return [self.vec(cols) for _ in range(rows)]

    def scalar(self):
        return self.vec(1)[0]


def reference_block(f):
    r = {}
    r["s_bar"] = f.scalar()
    for k in ["q_ref", "dq_ref", "ddq_ref", "tau_a", "tau_b", "tau_c", "tau_d"]:
        r[k] = f.vec(7)
    for k in ["lambda_a", "lambda_b", "lambda_c"]:
        r[k] = f.vec(16)
    r["speed_ref"] = f.scalar()
    return r


def arm_dynamics(tau, qd, minv, c, n):
    h = [tau[i] - n[i] - sum(c[i][j] * qd[j] for j in range(7)) for i in range(7)]
    return [sum(minv[i][j] * h[j] for j in range(7)) for i in range(7)]


def path_errors(tau, q, qd, lam, path, j_tilt, r, task=None, task_rate=None, tilt_ref=(0.0, 0.0)):
    """The path errors; with `task`, `task_rate` (the reduced model's metrics T, T_v) the q
    and q-dot rows are T (q - q*) and T_v (q-dot - q-dot*), and the tilt rows
    J_tilt (q - q*) - t*."""
    ds = path[0] - r["s_bar"]
    sd, sdd = path[1], path[2]
    eq = [q[i] - r["q_ref"][i] - r["dq_ref"][i] * ds for i in range(7)]
    eqd = [qd[i] - (r["dq_ref"][i] + r["ddq_ref"][i] * ds) * sd for i in range(7)]
    e = []
    for i in range(7):
        e.append(tau[i] - (r["tau_a"][i] * sdd + r["tau_b"][i] * sd * sd + r["tau_c"][i] + r["tau_d"][i] * sd))
    if task is None:
        e += eq + eqd
    else:
        e += [sum(task[i][j] * eq[j] for j in range(7)) for i in range(7)]
        e += [sum(task_rate[i][j] * eqd[j] for j in range(7)) for i in range(7)]
    for i in range(16):
        e.append(lam[i] - (r["lambda_a"][i] * sdd + r["lambda_b"][i] * sd * sd + r["lambda_c"][i]))
    for k in range(2):
        e.append(sum(j_tilt[k][j] * eq[j] for j in range(7)) - tilt_ref[k])
    e.append(sd - r["speed_ref"])
    e.append(sdd)
    return e


def stage_residual(e, tau_dot, jerk):
    return e[:37] + list(tau_dot) + e[37:41] + [jerk]


def paper():
    x, u, p = ca.SX.sym("x", 40), ca.SX.sym("u", 8), ca.SX.sym("p", 570)
    xs, us, f = Flat(x), Flat(u), Flat(p)
    tau, q, qd, lam, path = xs.vec(7), xs.vec(7), xs.vec(7), xs.vec(16), xs.vec(3)
    tau_dot, jerk = us.vec(7), us.scalar()
    minv, c, n = f.mat(7, 7), f.mat(7, 7), f.vec(7)
    w_u, w_tau, w_0, w_qd = f.mat(16, 7), f.mat(16, 7), f.vec(16), f.mat(16, 7)
    j_tilt = f.mat(2, 7)
    r = reference_block(f)
    assert f.i == 570
    qdd = arm_dynamics(tau, qd, minv, c, n)
    lam_dot = [
        w_0[i] + sum(w_u[i][j] * tau_dot[j] + w_tau[i][j] * tau[j] + w_qd[i][j] * qd[j] for j in range(7))
        for i in range(16)
    ]
    fx = ca.vertcat(*tau_dot, *qd, *qdd, *lam_dot, path[1], path[2], jerk)
    y = ca.vertcat(*stage_residual(path_errors(tau, q, qd, lam, path, j_tilt, r), tau_dot, jerk))
    return x, u, p, fx, y, None


def reduced():
    x, u, p = ca.SX.sym("x", 24), ca.SX.sym("u", 8), ca.SX.sym("p", 1672)
    xs, us, f = Flat(x), Flat(u), Flat(p)
    tau, q, qd, path = xs.vec(7), xs.vec(7), xs.vec(7), xs.vec(3)
    tau_dot, jerk = us.vec(7), us.scalar()
    minv, c, n = f.mat(7, 7), f.mat(7, 7), f.vec(7)
    l_tau, l_q, l_qd = f.mat(16, 7), f.mat(16, 7), f.mat(16, 7)
    l_0, offset = f.vec(16), f.vec(16)
    j_tilt = f.mat(2, 7)
    task, task_rate = f.mat(7, 7), f.mat(7, 7)
    # The general rows: 26 contact rows, then 8 tilt-limit rows.
    h_x, h_u, h_0 = f.mat(34, 21), f.mat(34, 7), f.vec(34)
    r = reference_block(f)
    tilt_ref = f.vec(2)
    assert f.i == 1672
    qdd = arm_dynamics(tau, qd, minv, c, n)
    lam = [
        l_0[i] + offset[i] + sum(l_tau[i][j] * tau[j] + l_q[i][j] * q[j] + l_qd[i][j] * qd[j] for j in range(7))
        for i in range(16)
    ]
    fx = ca.vertcat(*tau_dot, *qd, *qdd, path[1], path[2], jerk)
    y = ca.vertcat(*stage_residual(path_errors(tau, q, qd, lam, path, j_tilt, r, task, task_rate, tilt_ref), tau_dot, jerk))
    h = ca.vertcat(
        *[
            h_0[i] + sum(h_x[i][j] * tau[j] + h_x[i][7 + j] * q[j] + h_x[i][14 + j] * qd[j] + h_u[i][j] * tau_dot[j] for j in range(7))
            for i in range(34)
        ]
    )
    return x, u, p, fx, y, h


def main():
    os.makedirs(OUT, exist_ok=True)
    funcs = []
    for name, build in [("paper", paper), ("reduced", reduced)]:
        x, u, p, fx, y, h = build()
        for what, expr in [("dynamics", fx), ("residual", y), ("constraints", h)]:
            if expr is None:
                continue
            # Dense outputs, row-major like the Rust functions' arrays: value, d/dx, d/du.
            jx, ju = ca.jacobian(expr, x).T, ca.jacobian(expr, u).T
            outs = [ca.densify(expr), ca.densify(jx), ca.densify(ju)]
            funcs.append(ca.Function(f"{name}_{what}_jac", [x, u, p], outs))
            # CasADi's own sparse Jacobians: only the structural non-zeros are written, as
            # ocp-derive's `*_jacobian_nonzeros` do.
            funcs.append(ca.Function(f"{name}_{what}_jac_sparse", [x, u, p], [ca.densify(expr), jx, ju]))
    cg = ca.CodeGenerator("tray_casadi.c", {"with_header": True, "prefix": "tray_"})
    for fn in funcs:
        cg.add(fn)
    cwd = os.getcwd()
    os.chdir(OUT)
    try:
        cg.generate()
    finally:
        os.chdir(cwd)
    print("wrote", os.path.join(OUT, "tray_casadi.c"), "with", [f.name() for f in funcs])


if __name__ == "__main__":
    main()
