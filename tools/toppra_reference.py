#!/usr/bin/env python3
"""Time-optimal path parameterisation of the tray's rectangle by the `toppra` package.

Writes tray-transport/tests/fixtures/toppra_rectangle.json, which `cargo test -p tray-transport
--test planner_toppra` compares the project's own TOPP-RA planner against. The tests never run
Python.

Independent of the project except for the joint path itself: the script takes the path the CLI
exports (`tray-transport plan --trajectory rectangle` writes path.csv: s, q, q', q'' on a 2 ms
grid of nominal time; every 4th point is used, the controller's 8 ms grid) and computes
everything else on its own:

- the dynamics with Pinocchio from the URDF, the paper's object (60 x 60 x 70 mm, 0.236 kg,
  I = diag(4.5375e-5) kg m^2, centre of mass 35 mm above the tray surface) appended to the last
  link: joint torques by RNEA, the object's body wrench by Newton-Euler in its frame;
- the contact model in numpy: the four bottom corners, k = 4 inscribed pyramid edges with
  mu = 0.2, the grasp matrix, the minimum-norm map (G F-hat)^+ and the faces of the contact
  wrench cone by brute force (every 5 of the 16 edge wrenches that span a hyperplane with all
  others on one side);
- toppra's TOPPRA with collocated constraints: joint velocities (URDF limits), joint torques
  (URDF limits less D v for the viscous damping D, as the project's planner), s-dot <= 20, and
  the contact condition as a SecondOrderConstraint on the object wrench: minimum-norm Lambda >= 0
  (F = -(G F-hat)^+) or the cone (F = the faces).

Usage (from the repository root):
    python3 -m venv .venv && .venv/bin/pip install toppra pin
    cargo run --release -p tray-transport -- plan --trajectory rectangle --out /tmp/plan
    .venv/bin/python tools/toppra_reference.py /tmp/plan/path.csv
"""

import itertools
import json
import os
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import toppra as ta
import toppra.algorithm as algo
import toppra.constraint as constraint

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
URDF = os.path.join(ROOT, "tray-transport", "assets", "iiwa14_tray.urdf")
OUT = os.path.join(ROOT, "tray-transport", "tests", "fixtures", "toppra_rectangle.json")
STRIDE = 4
MASS, INERTIA, SIZE, MU, EDGES = 0.236, 4.5375e-5, (0.06, 0.06, 0.07), 0.2, 4
MAX_PATH_SPEED = 20.0
GRAVITY = np.array([0.0, 0.0, -9.81])


def read_path(csv_path):
    data = np.loadtxt(csv_path, delimiter=",", skiprows=1)[::STRIDE]
    return data[:, 0], data[:, 1:8], data[:, 8:15], data[:, 15:22]


class SampledPath(ta.interpolator.AbstractGeometricPath):
    """The exported joint path, exact at its grid points (toppra evaluates nothing else)."""

    def __init__(self, s, q, dq, ddq):
        self.s, self.q, self.dq, self.ddq = s, q, dq, ddq

    def __call__(self, ss, order=0):
        table = (self.q, self.dq, self.ddq)[order]
        idx = np.rint(np.asarray(ss) / (self.s[1] - self.s[0])).astype(int)
        assert np.allclose(self.s[idx], ss, atol=1e-12), "only grid points are sampled"
        return table[idx]

    @property
    def dof(self):
        return 7

    @property
    def path_interval(self):
        return np.array([self.s[0], self.s[-1]])

    @property
    def waypoints(self):
        return self.s, self.q


class PathSpeedCap(constraint.LinearConstraint):
    """x = s-dot^2 <= MAX_PATH_SPEED^2, the project planner's cap."""

    def __init__(self):
        super().__init__()
        self.dof = 7
        self.discretization_type = constraint.DiscretizationType.Collocation

    def compute_constraint_params(self, path, gridpoints):
        xbound = np.zeros((len(gridpoints), 2))
        xbound[:, 1] = MAX_PATH_SPEED**2
        return None, None, None, None, None, None, xbound


def robot():
    """The arm with the object appended to its last joint, its object frame, the limits."""
    model = pin.buildModelFromUrdf(URDF)
    tray = model.getFrameId("tray_surface")
    frame = model.frames[tray]
    placement = frame.placement * pin.SE3(np.eye(3), np.array([0.0, 0.0, SIZE[2] / 2]))
    model.appendBodyToJoint(
        frame.parentJoint, pin.Inertia(MASS, np.zeros(3), INERTIA * np.eye(3)), placement
    )
    obj = model.addFrame(
        pin.Frame("object", frame.parentJoint, tray, placement, pin.FrameType.OP_FRAME)
    )
    damping = []
    for joint in ET.parse(URDF).getroot().iter("joint"):
        if joint.get("type") in ("revolute", "continuous", "prismatic"):
            dyn = joint.find("dynamics")
            damping.append(float(dyn.get("damping", 0.0)) if dyn is not None else 0.0)
    return model, obj, np.array(damping)


def contact_model():
    """(G F-hat)^+ and the wrench cone's faces H (H w <= 0 inside)."""
    hx, hy, hz = (d / 2 for d in SIZE)
    points = [(hx, hy, -hz), (-hx, hy, -hz), (-hx, -hy, -hz), (hx, -hy, -hz)]
    scale = 1.0 / np.sqrt(1.0 + MU**2)
    gens = []
    for p in points:
        for j in range(EDGES):
            th = 2.0 * np.pi * j / EDGES
            f = scale * np.array([MU * np.cos(th), MU * np.sin(th), 1.0])
            gens.append(np.concatenate([f, np.cross(p, f)]))
    ge = np.array(gens).T  # 6 x 16
    pinv = np.linalg.pinv(ge)
    faces = []
    cols = ge.T / np.linalg.norm(ge.T, axis=1, keepdims=True)
    for subset in itertools.combinations(range(len(gens)), 5):
        m = cols[list(subset)]
        if np.linalg.matrix_rank(m, tol=1e-9) < 5:
            continue
        h = np.linalg.svd(m)[2][-1]
        side = cols @ h
        if np.all(side <= 1e-9):
            pass
        elif np.all(side >= -1e-9):
            h = -h
        else:
            continue
        if not any(np.allclose(h, f, atol=1e-9) for f in faces):
            faces.append(h)
    return pinv, np.array(faces)


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    s, q, dq, ddq = read_path(sys.argv[1])
    model, obj, damping = robot()
    data = model.createData()
    pinv, faces = contact_model()

    def torque(qq, qd, qdd):
        return pin.rnea(model, data, qq, qd, qdd)

    def wrench(qq, qd, qdd):
        pin.forwardKinematics(model, data, qq, qd, qdd)
        pin.updateFramePlacements(model, data)
        rot = data.oMf[obj].rotation
        v = pin.getFrameVelocity(model, data, obj, pin.LOCAL)
        a = pin.getFrameClassicalAcceleration(model, data, obj, pin.LOCAL)
        w = v.angular
        force = MASS * (a.linear - rot.T @ GRAVITY)
        moment = INERTIA * a.angular + np.cross(w, INERTIA * w)
        return np.concatenate([force, moment])

    vlim = model.velocityLimit
    tau_lim = model.effortLimit - damping * vlim
    colloc = constraint.DiscretizationType.Collocation
    base = [
        constraint.JointVelocityConstraint(vlim),
        constraint.JointTorqueConstraint(
            torque, np.vstack([-tau_lim, tau_lim]).T, np.zeros(7), discretization_scheme=colloc
        ),
        PathSpeedCap(),
    ]
    contacts = {
        "arm_limits": None,
        "minimum_norm": (-pinv, np.zeros(pinv.shape[0])),
        "cone": (faces, np.zeros(faces.shape[0])),
    }
    path = SampledPath(s, q, dq, ddq)
    cases = {}
    for name, c in contacts.items():
        constraints = list(base)
        if c is not None:
            f, g = c
            constraints.append(
                constraint.SecondOrderConstraint(
                    wrench, lambda _q, f=f: f, lambda _q, g=g: g, 7, discretization_scheme=colloc
                )
            )
        inst = algo.TOPPRA(constraints, path, gridpoints=s, solver_wrapper="seidel")
        sdd, sd, _ = inst.compute_parameterization(0, 0)[:3]
        sd = np.maximum(np.asarray(sd), 0.0)
        dt = 2.0 * np.diff(s) / (sd[:-1] + sd[1:])
        cases[name] = {"duration_s": float(np.sum(dt)), "s_dot": sd.tolist()}
        print(f"{name}: T = {np.sum(dt):.4f} s")
    out = {
        "generator": "tools/toppra_reference.py",
        "toppra_version": ta.__version__ if hasattr(ta, "__version__") else "0.6",
        "pinocchio_version": pin.__version__,
        "path": "the rectangle's joint path from `tray-transport plan`, every 4th point",
        "faces": len(faces),
        "s": s.tolist(),
        "q": q.tolist(),
        "dq": dq.tolist(),
        "ddq": ddq.tolist(),
        "cases": cases,
    }
    with open(OUT, "w") as fh:
        json.dump(out, fh)
        fh.write("\n")
    print(f"wrote {os.path.relpath(OUT, ROOT)} ({len(s)} grid points, {len(faces)} cone faces)")


if __name__ == "__main__":
    main()
