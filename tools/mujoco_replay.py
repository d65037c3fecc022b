"""Replay a `tray-transport simulate` run in MuJoCo: does the object really stay on the tray?

An independent check of the CLI's own plant (its check of the contact forces against the true
cones at the four corners, and `sim/sliding.rs`, the slide of a point mass with planar Coulomb
friction once that check fails). The logged arm motion is
replayed kinematically; the object is a free rigid box on the tray, simulated by MuJoCo with
stiff contacts and Coulomb friction. Reported per run: the object's largest displacement
(in the tray plane) and rotation relative to the tray, whether a bottom corner lifted by more
than `--tip-mm` (tipping) and whether it fell (left the tray, turned over or lost contact).

The tray's motion: forward kinematics of the logged joint positions through the shipped URDF
(`tray-transport/assets/iiwa14_tray.urdf`, chain base -> tray_surface), not the logged object
pose. Reasons: (1) the logged p_o / rpy_o include the CLI plant's own sliding offset
(`closed_loop.rs` logs object_pose(q) * offset), so in a run that slides they are not the tray;
(2) the log has q and q-dot at every 8 ms sample, both exact plant states, so a cubic Hermite
interpolation in joint space (C1, acceleration piecewise linear, error O(h^2) in acceleration
for a smooth motion) reproduces the tray's acceleration without the spikes that differencing
or linear / slerp interpolation of poses would inject; (3) the chain is 7 revolute z-axes
with fixed URDF origins, 20 lines of numpy.
The FK is checked against the logged object pose where the CLI's plant reports no sliding.

The tray in MuJoCo is NOT a mocap body: MuJoCo gives mocap bodies no velocity, so a contact
sees a moving mocap tray as standing still and its (velocity-based) friction drags the object
back (spurious slip). The tray is a free body of large mass (`--tray-mass`, default 1000 kg),
whose pose and velocity are overwritten before every step and whose joint force is set so that
MuJoCo's semi-implicit Euler step lands exactly on the next prescribed pose: its velocity in a
step is the secant (p(t+dt) - p(t)) / dt, its angular velocity (body frame) log(R^T R') / dt,
and its acceleration the difference of successive secants. The object's reaction on it is a
0.236 / 1000 effect and is undone at the next step.

Time line: the tray holds the run's first pose for `--settle` s (the object settles into
the soft contact; its pose relative to the tray at the end of this phase is the reference),
follows the log, then holds the last pose for `--hold` s (a late slide or fall shows up).

Object: the run's box (default the paper's 60 x 60 x 70 mm, 0.236 kg, mu 0.2; `--object-size`
as given to `simulate`), the inertia of a solid cuboid (`--paper-inertia`: the paper's
diag(4.5375e-5) kg m^2 instead, as the CLI uses for the default object). Box-box contact
(MuJoCo puts its points at the corners of the contact patch) set by an explicit contact pair.

Contact settings (`--settings`, comma-separated, all by default), all at dt = 0.25 ms (`--dt`),
Newton solver, 100 iterations, tolerance 1e-10, solref (2 dt, 1), solimp (0.99, 0.999, 1 mm):
  elliptic      elliptic cone, condim 3, impratio 100 (stiff friction: small creep)
  elliptic-ns   as elliptic plus MuJoCo's noslip post-pass (50 iterations): no creep
  pyramidal     pyramidal cone, condim 3 (impratio 1; no noslip)
  pyramidal-ns  pyramidal cone, condim 3, noslip 50
  condim4       elliptic, impratio 100, condim 4 (torsional friction 1 mm * f_n), noslip 50
  soft          MuJoCo's default contact (solref 0.02 s, default solimp, impratio 1, elliptic):
                what an uncalibrated check would use; shown for how lenient it is
The verdict is `elliptic`: MuJoCo's elliptic cone is the true circular Coulomb cone the CLI's
plant checks (`object/slip.rs`); its static creep is ~1e-4 mm/s at 0.8 of the friction angle.
MuJoCo's pyramidal cone has 4 edges along the contact frame's tangents, which for this box-box
contact are the tray's x / y axes: the controller's own inscribed 4-edge pyramid (friction
|f_x| + |f_y| <= mu f_n), stricter than Coulomb in the diagonal directions. Where a run plans at
that pyramid's edge, whether MuJoCo's (regularised, not best-case) force distribution stays
inside it is marginal: the pyramidal slip then changes by factors with dt, inertia or tray mass.
In sliding, the elliptic cone's friction falls short of mu f_n by an amount proportional to
dt (about 2 % at 0.25 ms: slides come out a little long, never missed).

`--selftest` first runs calibration cases with known answers: the tray at rest level and tilted
at 0.8 and 1.2 times the friction angle atan(mu), and accelerating horizontally from rest at
0.9 and 1.1 mu g (Coulomb: no slip, slip, no slip, slip of (a - mu g) t^2 / 2).

Setup (Python 3.11; tested with mujoco 4.2.0, numpy 2):

    python3 -m venv tools/.venv && tools/.venv/bin/pip install mujoco numpy
    tools/.venv/bin/python tools/mujoco_replay.py --selftest out/rectangle out/tall ...

Each positional argument is a run directory of `simulate --out` (with log.csv). The object is
the one its summary.json records (`object`: size, mass, inertia, mu, the plant's); `=X,Y,Z`
(mm) after the directory overrides the size (the solid cuboid's inertia, `--mass`, `--mu`).
`--csv FILE` writes the table.
"""

import argparse
import csv
import json
import math
import os
import sys
import xml.etree.ElementTree as ET

import mujoco
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
URDF = os.path.join(HERE, "..", "tray-transport", "assets", "iiwa14_tray.urdf")
G = 9.81
PAPER_SIZE = (0.060, 0.060, 0.070)
PAPER_MASS = 0.236
PAPER_MU = 0.2
PAPER_INERTIA = 4.5375e-5
TRAY_HALF = (0.1, 0.1, 0.008)  # the URDF's 0.2 x 0.2 x 0.016 m tray, top face at tray_surface


# ----------------------------------------------------------------------------------------
# Kinematics
# ----------------------------------------------------------------------------------------

def rpy_matrix(r, p, y):
    """URDF / nalgebra roll-pitch-yaw: R = Rz(y) Ry(p) Rx(r)."""
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def load_chain(path=URDF, tip="tray_surface"):
    """The serial chain base -> tip as a list of (4x4 origin, is_revolute, axis)."""
    root = ET.parse(path).getroot()
    by_child = {j.find("child").get("link"): j for j in root.findall("joint")}
    chain, link = [], tip
    while link in by_child:
        j = by_child[link]
        o = j.find("origin")
        xyz = [float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()]
        rpy = [float(v) for v in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
        T = np.eye(4)
        T[:3, :3] = rpy_matrix(*rpy)
        T[:3, 3] = xyz
        ax = j.find("axis")
        axis = np.array([float(v) for v in ax.get("xyz").split()]) if ax is not None else None
        rev = j.get("type") in ("revolute", "continuous")
        if rev and not np.allclose(axis, [0, 0, 1]):
            raise ValueError(f"joint {j.get('name')}: only z axes are supported")
        chain.append((T, rev))
        link = j.find("parent").get("link")
    chain.reverse()
    if sum(r for _, r in chain) != 7:
        raise ValueError("expected 7 revolute joints")
    return chain


def fk(chain, q):
    """Tray-surface poses for joint positions q (N, 7): positions (N, 3), rotations (N, 3, 3)."""
    n = q.shape[0]
    T = np.tile(np.eye(4), (n, 1, 1))
    i = 0
    for origin, rev in chain:
        T = T @ origin
        if rev:
            c, s = np.cos(q[:, i]), np.sin(q[:, i])
            Rz = np.zeros((n, 4, 4))
            Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1] = c, -s, s, c
            Rz[:, 2, 2] = Rz[:, 3, 3] = 1.0
            T = T @ Rz
            i += 1
    return T[:, :3, 3].copy(), T[:, :3, :3].copy()


def hermite(t_log, x, xd, t):
    """Cubic Hermite interpolation of x (N, d) with derivatives xd at times t (clamped)."""
    t = np.clip(t, t_log[0], t_log[-1])
    k = np.clip(np.searchsorted(t_log, t, side="right") - 1, 0, len(t_log) - 2)
    h = t_log[k + 1] - t_log[k]
    s = ((t - t_log[k]) / h)[:, None]
    h = h[:, None]
    h00 = 2 * s**3 - 3 * s**2 + 1
    h10 = s**3 - 2 * s**2 + s
    h01 = -2 * s**3 + 3 * s**2
    h11 = s**3 - s**2
    return h00 * x[k] + h10 * h * xd[k] + h01 * x[k + 1] + h11 * h * xd[k + 1]


def rot_log(R):
    """Rotation vectors of rotation matrices R (N, 3, 3)."""
    tr = np.clip((np.trace(R, axis1=1, axis2=2) - 1) / 2, -1.0, 1.0)
    ang = np.arccos(tr)
    v = np.stack([R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0], R[:, 1, 0] - R[:, 0, 1]], axis=1)
    small = ang < 1e-6
    fac = np.where(small, 0.5 + ang**2 / 12, ang / (2 * np.sin(np.where(small, 1.0, ang))))
    return v * fac[:, None]


def mat_to_quat(R):
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, R.reshape(9))
    return q


# ----------------------------------------------------------------------------------------
# Scene
# ----------------------------------------------------------------------------------------

SETTINGS = {
    "elliptic": dict(cone="elliptic", impratio=100, noslip=0, condim=3),
    "elliptic-ns": dict(cone="elliptic", impratio=100, noslip=50, condim=3),
    "pyramidal": dict(cone="pyramidal", impratio=1, noslip=0, condim=3),
    "pyramidal-ns": dict(cone="pyramidal", impratio=1, noslip=50, condim=3),
    "condim4": dict(cone="elliptic", impratio=100, noslip=50, condim=4, torsion=1e-3),
    "soft": dict(cone="elliptic", impratio=1, noslip=0, condim=3, soft=True),
}


def scene_xml(size, mass, inertia, mu, setting, dt, tray_mass):
    s = SETTINGS[setting]
    hx, hy, hz = (0.5 * v for v in size)
    if s.get("soft"):
        solref, solimp = "0.02 1", "0.9 0.95 0.001 0.5 2"
    else:
        solref, solimp = f"{2 * dt:g} 1", "0.99 0.999 0.001 0.5 2"
    tors = s.get("torsion", 0.0)
    ti = tray_mass / 12.0
    return f"""
<mujoco model="tray_replay">
  <option timestep="{dt:g}" gravity="0 0 {-G}" integrator="Euler" solver="Newton"
          iterations="100" tolerance="1e-10" ls_iterations="50" cone="{s['cone']}"
          impratio="{s['impratio']:g}" noslip_iterations="{s['noslip']}" noslip_tolerance="1e-10">
    <flag warmstart="enable"/>
  </option>
  <worldbody>
    <body name="tray" pos="0 0 1">
      <freejoint name="tray_free"/>
      <inertial pos="0 0 0" mass="{tray_mass:g}"
                diaginertia="{ti * (0.04 + 0.016**2):g} {ti * (0.04 + 0.016**2):g} {ti * 0.08:g}"/>
      <geom name="tray_geom" type="box" size="{TRAY_HALF[0]} {TRAY_HALF[1]} {TRAY_HALF[2]}"
            pos="0 0 {-TRAY_HALF[2]}" contype="0" conaffinity="0" rgba="0.6 0.6 0.6 1"/>
    </body>
    <body name="object" pos="0 0 1.1">
      <freejoint name="object_free"/>
      <inertial pos="0 0 0" mass="{mass:g}" diaginertia="{inertia[0]:.9g} {inertia[1]:.9g} {inertia[2]:.9g}"/>
      <geom name="object_geom" type="box" size="{hx:g} {hy:g} {hz:g}" contype="0" conaffinity="0"
            rgba="0.8 0.3 0.2 1"/>
    </body>
  </worldbody>
  <contact>
    <pair geom1="tray_geom" geom2="object_geom" condim="{s['condim']}"
          friction="{mu:g} {mu:g} {tors * mu:g} 0 0" solref="{solref}" solimp="{solimp}" margin="0"/>
  </contact>
</mujoco>
"""


# ----------------------------------------------------------------------------------------
# Simulation
# ----------------------------------------------------------------------------------------

def simulate(tray_p, tray_R, t0_index, dt, size, mass, inertia, mu, setting,
             tray_mass=1000.0, tip_mm=1.0, times=None):
    """The object on a tray following poses (tray_p[k], tray_R[k]) at t_k = k dt.

    The object starts at rest on the tray at its first pose, centred. Metrics are taken
    relative to the object's pose on the tray at index t0_index (after settling).
    Returns a dict of results and per-step arrays.
    """
    model = mujoco.MjModel.from_xml_string(scene_xml(size, mass, inertia, mu, setting, dt, tray_mass))
    data = mujoco.MjData(model)
    n = len(tray_p)
    # secant velocities over [t_k, t_k+1]
    v_lin = np.diff(tray_p, axis=0) / dt                                  # (n-1, 3) world
    w_body = rot_log(np.einsum("kji,kjl->kil", tray_R[:-1], tray_R[1:])) / dt  # body frame
    quats = np.array([mat_to_quat(R) for R in tray_R])
    hz = 0.5 * size[2]
    obj0 = tray_p[0] + tray_R[0] @ np.array([0, 0, hz])
    data.qpos[7:10] = obj0
    data.qpos[10:14] = quats[0]
    corners = np.array([[sx * 0.5 * size[0], sy * 0.5 * size[1], -hz] for sx in (-1, 1) for sy in (-1, 1)])
    nv = model.nv
    acc = np.zeros(nv)
    mvec = np.zeros(nv)
    rel_p = np.zeros((n, 3))
    rel_R = np.zeros((n, 3, 3))
    corner_z = np.zeros((n, 4))
    for k in range(n):
        # prescribed tray state at the start of step k
        data.qpos[0:3] = tray_p[k]
        data.qpos[3:7] = quats[k]
        vk = v_lin[k - 1] if k > 0 else np.zeros(3)
        wk = w_body[k - 1] if k > 0 else np.zeros(3)
        data.qvel[0:3] = vk
        data.qvel[3:6] = wk
        # object pose relative to the tray (at t_k)
        mujoco.mj_kinematics(model, data)
        po = data.xpos[2].copy()
        Ro = data.xmat[2].reshape(3, 3).copy()
        RT = tray_R[k]
        rel_p[k] = RT.T @ (po - tray_p[k])
        rel_R[k] = RT.T @ Ro
        corner_z[k] = (rel_R[k] @ corners.T).T[:, 2] + rel_p[k][2]
        if k == n - 1:
            break
        vn = v_lin[k]
        wn = w_body[k]
        acc[:] = 0.0
        acc[0:3] = (vn - vk) / dt
        acc[3:6] = (wn - wk) / dt
        mujoco.mj_step1(model, data)
        mujoco.mj_mulM(model, data, mvec, acc)
        data.qfrc_applied[:] = 0.0
        data.qfrc_applied[0:6] = mvec[0:6] + data.qfrc_bias[0:6]
        mujoco.mj_step2(model, data)
    # metrics after the settle phase
    ref_p, ref_R, ref_cz = rel_p[t0_index], rel_R[t0_index], corner_z[t0_index]
    d = rel_p[:, :2] - ref_p[:2]
    disp = np.linalg.norm(d, axis=1)
    dR = np.einsum("ji,kjl->kil", ref_R, rel_R)
    rot = np.degrees(np.linalg.norm(rot_log(dR), axis=1))
    lift = (corner_z - ref_cz[None, :]).max(axis=1)
    sink = rel_p[:, 2] - ref_p[2]
    after = slice(t0_index, n)
    t = times if times is not None else (np.arange(n) - t0_index) * dt
    off = (np.abs(rel_p[:, 0]) > TRAY_HALF[0]) | (np.abs(rel_p[:, 1]) > TRAY_HALF[1]) | (rot > 45) | (sink < -0.01)
    kmax = t0_index + int(np.argmax(disp[after]))
    krot = t0_index + int(np.argmax(rot[after]))
    klift = t0_index + int(np.argmax(lift[after]))
    fell = bool(off[after].any())
    first = lambda thr: (float(t[t0_index + int(np.argmax(disp[after] > thr))])
                         if (disp[after] > thr).any() else None)
    return dict(
        max_disp_mm=1e3 * float(disp[after].max()),
        t_max_disp=float(t[kmax]),
        final_disp_mm=1e3 * float(disp[-1]),
        max_rot_deg=float(rot[after].max()),
        t_max_rot=float(t[krot]),
        max_lift_mm=1e3 * float(lift[after].max()),
        t_max_lift=float(t[klift]),
        tipped=bool(lift[after].max() > 1e-3 * tip_mm),
        fell=fell,
        t_fell=float(t[t0_index + int(np.argmax(off[after]))]) if fell else None,
        t_first_01mm=first(1e-4),
        t_first_05mm=first(5e-4),
        settle_sink_mm=1e3 * float(ref_p[2] - hz),
        series=dict(t=t, disp=disp, rot=rot, lift=lift),
    )


def run_object(run):
    """The plant's object of a run from its summary.json (`object`: size, mass, inertia,
    mu), or None for a summary without it."""
    path = os.path.join(run, "summary.json")
    if not os.path.exists(path):
        return None
    with open(path) as f:
        return json.load(f).get("object")


def solid_inertia(size, mass):
    a, b, c = size
    return (mass * (b * b + c * c) / 12, mass * (a * a + c * c) / 12, mass * (a * a + b * b) / 12)


# ----------------------------------------------------------------------------------------
# Runs
# ----------------------------------------------------------------------------------------

def read_log(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    col = lambda name: np.array([float(r[name]) for r in rows])
    t = col("time")
    q = np.stack([col(f"q_{i}") for i in range(7)], axis=1)
    qd = np.stack([col(f"q_dot_{i}") for i in range(7)], axis=1)
    p_o = np.stack([col(f"p_o_{a}") for a in "xyz"], axis=1)
    rpy = np.stack([col(f"rpy_o_{a}") for a in ("roll", "pitch", "yaw")], axis=1)
    return dict(t=t, q=q, qd=qd, p_o=p_o, rpy=rpy, disp=col("object_displacement"),
                margin=col("slip_margin"), tilt=col("tilt"), s_dot=col("s_dot"),
                lam=np.stack([col(k) for k in rows[0] if k.startswith("lambda_")], axis=1))


def tray_motion(log, chain, dt, settle, hold):
    """Tray poses on the simulation grid: settle at the first pose, the log, hold the last.

    A log that ends in motion (an aborted run, e.g. the baseline losing its object) is not
    held: stopping the arm dead would be an acceleration spike the run never had."""
    t_log, q_log, qd_log = log["t"], log["q"], log["qd"]
    if np.abs(qd_log[-1]).max() > 1e-2:
        hold = 0.0
    elif hold > 0.1:
        # the last row still creeps (~1e-4 rad/s): come to rest smoothly within 0.1 s rather
        # than by the velocity step that clamping would be
        t_log = np.append(t_log, t_log[-1] + 0.1)
        q_log = np.vstack([q_log, q_log[-1] + 0.05 * qd_log[-1]])
        qd_log = np.vstack([qd_log, np.zeros(7)])
    t = np.arange(-settle, log["t"][-1] + hold + 0.5 * dt, dt)
    q = hermite(t_log, q_log, qd_log, t)  # clamped outside the knots
    p, R = fk(chain, q)
    t0_index = int(round(settle / dt))
    return t, p, R, t0_index


def check_fk(log, chain, hz):
    """Largest difference (mm, deg) of FK(q) * (0, 0, h/2) against the logged object pose
    over the rows where the CLI's plant reports no sliding."""
    p, R = fk(chain, log["q"])
    po = p + np.einsum("kij,j->ki", R, np.array([0, 0, hz]))
    ok = log["disp"] == 0
    if not ok.any():
        return float("nan"), float("nan")
    Rl = np.array([rpy_matrix(*r) for r in log["rpy"]])
    dR = np.einsum("kji,kjl->kil", Rl, R)
    return (1e3 * float(np.linalg.norm(po - log["p_o"], axis=1)[ok].max()),
            float(np.degrees(np.linalg.norm(rot_log(dR), axis=1)[ok].max())))


def tray_accel_stats(t, p, t0_index, dt, log, chain):
    """Largest tray acceleration (m/s^2) over the log: as replayed (second differences of the
    prescribed positions at dt) and, independently of the interpolation, from central
    differences over 2 x 8 ms of the tray velocity J(q) q-dot at the logged samples (an
    interpolation that filtered the motion would show a smaller replayed maximum, one that
    injected spikes a larger one)."""
    a = np.diff(p, 2, axis=0) / dt**2
    inside = t[1:-1] >= 0
    eps = 1e-6
    pp, _ = fk(chain, log["q"] + eps * log["qd"])
    pm, _ = fk(chain, log["q"] - eps * log["qd"])
    v = (pp - pm) / (2 * eps)
    tl = log["t"]
    a_log = (v[2:] - v[:-2]) / (tl[2:] - tl[:-2])[:, None]
    return float(np.linalg.norm(a[inside], axis=1).max()), float(np.linalg.norm(a_log, axis=1).max())


def selftest(args, settings):
    dt = args.dt
    size, mass, mu = PAPER_SIZE, PAPER_MASS, PAPER_MU
    inertia = solid_inertia(size, mass)
    settle = int(round(args.settle / dt))
    phi = math.atan(mu)
    print("\n== self-test: the paper's box (mu 0.2) on a tray with a known answer (Coulomb)")
    print(f"{'case':38s} {'expected':>14s} " + " ".join(f"{s:>13s}" for s in settings))
    cases = []
    # static tilt about x, held 5 s (tilted before the object is placed)
    for f in (0.0, 0.8, 1.2):
        th = f * phi
        T = 5.0 if f < 1 else 0.5  # the sliding case before it leaves the tray
        n = int(round(T / dt)) + 1
        R = np.tile(rpy_matrix(th, 0, 0), (n, 1, 1))
        p = np.tile([0.6, 0.0, 0.9], (n, 1))
        slide = 0.5 * max(0.0, G * (math.sin(th) - mu * math.cos(th))) * T**2
        # placed on the tilted tray at t = 0: measured from the placed pose (t0 index 0)
        cases.append((f"tilt {math.degrees(th):5.2f} deg ({f:.1f} atan mu), {T:g} s", slide, p, R, 0))
    # level tray accelerating along x from rest for 0.5 s at a, then at constant speed 0.5 s
    for f in (0.9, 1.1):
        a = f * mu * G
        n = settle + int(round(1.0 / dt)) + 1
        tt = np.maximum(0.0, (np.arange(n) - settle) * dt)
        x = np.where(tt < 0.5, 0.5 * a * tt**2, 0.5 * a * 0.25 + a * 0.5 * (tt - 0.5))
        p = np.stack([0.6 + x, 0 * x, 0.9 + 0 * x], axis=1)
        R = np.tile(np.eye(3), (n, 1, 1))
        # Coulomb: slides at relative acceleration a - mu g for 0.5 s, then decelerates to rest
        # at mu g: relative distance (a - mu g) 0.25 / 2 + v_rel^2 / (2 mu g)
        da = a - mu * G
        slide = (0.5 * da * 0.25 + (da * 0.5) ** 2 / (2 * mu * G)) if da > 0 else 0.0
        cases.append((f"level, accelerating {f:.1f} mu g for 0.5 s", slide, p, R, settle))
    for name, expected, p, R, k0 in cases:
        out = []
        for s in settings:
            r = simulate(p, R, k0, dt, size, mass, inertia, mu, s, args.tray_mass, args.tip_mm)
            out.append(f"{r['max_disp_mm']:10.4f} mm")
        print(f"{name:38s} {1e3 * expected:11.4f} mm " + " ".join(f"{o:>13s}" for o in out))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("runs", nargs="*", help="run directories (log.csv), optionally DIR=X,Y,Z (mm)")
    ap.add_argument("--settings", default=",".join(SETTINGS), help="contact settings to compare")
    ap.add_argument("--dt", type=float, default=2.5e-4, help="MuJoCo timestep (s)")
    ap.add_argument("--settle", type=float, default=0.3, help="rest before the log starts (s)")
    ap.add_argument("--hold", type=float, default=0.5, help="rest after the log ends (s)")
    ap.add_argument("--mass", type=float, default=PAPER_MASS, help="object mass (kg)")
    ap.add_argument("--mu", type=float, default=PAPER_MU, help="friction coefficient")
    ap.add_argument("--paper-inertia", action="store_true",
                    help="the paper's diag(4.5375e-5) kg m^2 instead of a solid cuboid's")
    ap.add_argument("--tray-mass", type=float, default=1000.0)
    ap.add_argument("--tip-mm", type=float, default=1.0, help="corner lift counted as tipping (mm)")
    ap.add_argument("--selftest", action="store_true", help="run the calibration cases first")
    ap.add_argument("--csv", help="write the result table to this CSV file")
    ap.add_argument("--series", help="write per-run time series (npz) into this directory")
    args = ap.parse_args()
    settings = [s for s in args.settings.split(",") if s]
    for s in settings:
        if s not in SETTINGS:
            sys.exit(f"unknown setting {s}; known: {', '.join(SETTINGS)}")
    print(f"mujoco {mujoco.__version__}, dt {args.dt * 1e3:g} ms, tray mass {args.tray_mass:g} kg")
    if args.selftest:
        selftest(args, settings)
    chain = load_chain()
    table = []
    for spec in args.runs:
        run, _, sz = spec.partition("=")
        size = tuple(1e-3 * float(v) for v in sz.split(",")) if sz else PAPER_SIZE
        inertia = ((PAPER_INERTIA,) * 3 if args.paper_inertia and not sz
                   else solid_inertia(size, args.mass))
        mass, mu = args.mass, args.mu
        obj = run_object(run)
        if obj is not None and not sz:
            # The plant's object as the run recorded it (perturbation factors included).
            size = tuple(obj["size_m"])
            mass, mu = obj["mass_kg"], obj["friction_coefficient"]
            inertia = tuple(obj["inertia_kg_m2"][i][i] for i in range(3))
        log = read_log(os.path.join(run, "log.csv"))
        name = os.path.basename(os.path.normpath(run))
        e_p, e_o = check_fk(log, chain, 0.5 * size[2])
        t, p, R, t0 = tray_motion(log, chain, args.dt, args.settle, args.hold)
        amax, amax_log = tray_accel_stats(t, p, t0, args.dt, log, chain)
        print(f"\n== {name}: {len(log['t'])} rows to t = {log['t'][-1]:.3f} s, object "
              f"{' x '.join(f'{1e3 * v:g}' for v in size)} mm, {mass:g} kg, mu {mu:g}; "
              f"FK vs logged pose {e_p:.2e} mm / {e_o:.2e} deg; tray |a| max {amax:.2f} m/s^2 "
              f"(from the logged q-dot {amax_log:.2f}); "
              f"CLI plant: slid {1e3 * log['disp'].max():.2f} mm, slip margin min {log['margin'].min():.4f} N")
        for s in settings:
            r = simulate(p, R, t0, args.dt, size, mass, inertia, mu, s,
                         args.tray_mass, args.tip_mm, times=t)
            row = dict(run=name, setting=s, **{k: v for k, v in r.items() if k != "series"},
                       cli_disp_mm=1e3 * log["disp"].max())
            table.append(row)
            fmt = lambda v: "-" if v is None else f"{v:.3f}"
            print(f"  {s:13s} slip max {r['max_disp_mm']:9.3f} mm at t {r['t_max_disp']:6.3f} s "
                  f"(end {r['final_disp_mm']:8.3f}; >0.1 mm from {fmt(r['t_first_01mm'])}, "
                  f">0.5 mm from {fmt(r['t_first_05mm'])})  rot {r['max_rot_deg']:7.3f} deg  "
                  f"corner lift {r['max_lift_mm']:7.3f} mm at {r['t_max_lift']:.3f}  "
                  f"tipped {'YES' if r['tipped'] else 'no'}  fell "
                  f"{'YES at %.3f' % r['t_fell'] if r['fell'] else 'no'}  sink {r['settle_sink_mm']:.3f} mm")
            if args.series:
                os.makedirs(args.series, exist_ok=True)
                np.savez(os.path.join(args.series, f"{name}_{s}.npz"), **r["series"])
    if args.csv and table:
        with open(args.csv, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(table[0]))
            w.writeheader()
            w.writerows(table)


if __name__ == "__main__":
    main()
