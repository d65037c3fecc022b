#!/usr/bin/env python3
"""Reference values from Pinocchio for the shipped iiwa 14 + tray URDF.

Writes tray-transport/tests/fixtures/pinocchio_iiwa14.json, which `cargo test` compares against
(tray-transport/tests/robot_pinocchio.rs, tolerance 1e-9). The tests never run Python.

Usage (from the repository root):  pip install pin  &&  python3 tools/pinocchio_reference.py

Pinocchio builds the model from the whole URDF; the file is a single serial chain
base -> link_0 -> ... -> link_7 -> flange -> ft_sensor -> tray -> tray_surface, so its model is the
same as our base/tip chain, with fixed joints merged into link_7 in both. Conventions used:
- "joint_placements": oMi of joint_1 ... joint_7 (= the frames of link_1 ... link_7);
- Jacobians LOCAL_WORLD_ALIGNED (linear velocity of the frame origin and angular velocity, world axes);
- "coriolis_times_velocity" = rnea(q, qd, 0) - computeGeneralizedGravity(q);
- "coriolis_matrix" = computeCoriolisMatrix(q, qd);
- "acceleration_bias" = getFrameClassicalAcceleration(LOCAL_WORLD_ALIGNED) after
  forwardKinematics(q, qd, 0), i.e. J-dot qd;
- "jacobian_time_derivative" = getFrameJacobianTimeVariation(LOCAL_WORLD_ALIGNED).
Every matrix is a list of rows (row-major); poses are {"translation": [3], "rotation": 3x3 rows}.
"""

import json
import os

import numpy as np
import pinocchio as pin

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
URDF = os.path.join(ROOT, "tray-transport", "assets", "iiwa14_tray.urdf")
OUT = os.path.join(ROOT, "tray-transport", "tests", "fixtures", "pinocchio_iiwa14.json")
SEED = 20240613
CASES = 10
# The paper's object: a 70 mm tall cuboid whose centre of mass sits 35 mm above the tray surface.
OBJECT_COM_OFFSET = [0.01, -0.02, 0.035]


def pose(m):
    return {"translation": m.translation.tolist(), "rotation": m.rotation.tolist()}


def rows(a):
    return np.asarray(a).tolist()


def main():
    model = pin.buildModelFromUrdf(URDF)
    assert model.nq == 7 and model.nv == 7
    tray = model.getFrameId("tray_surface")
    frame = model.frames[tray]
    offset = pin.SE3(np.eye(3), np.array(OBJECT_COM_OFFSET))
    obj = model.addFrame(
        pin.Frame("object_com", frame.parentJoint, tray, frame.placement * offset, pin.FrameType.OP_FRAME)
    )
    data = model.createData()
    rng = np.random.default_rng(SEED)
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    cases = []
    for _ in range(CASES):
        q = rng.uniform(0.9 * model.lowerPositionLimit, 0.9 * model.upperPositionLimit)
        qd = rng.uniform(-model.velocityLimit, model.velocityLimit)
        qdd = rng.uniform(-5.0, 5.0, model.nv)
        case = {"q": q.tolist(), "qd": qd.tolist(), "qdd": qdd.tolist()}

        pin.forwardKinematics(model, data, q, qd, np.zeros(model.nv))
        pin.updateFramePlacements(model, data)
        pin.computeJointJacobians(model, data, q)
        case["joint_placements"] = [pose(data.oMi[i]) for i in range(1, model.njoints)]
        frames = {}
        for name, fid in (("tray_surface", tray), ("object_com", obj)):
            frames[name] = {
                "placement": pose(data.oMf[fid]),
                "jacobian": rows(pin.getFrameJacobian(model, data, fid, lwa)),
                "acceleration_bias": pin.getFrameClassicalAcceleration(model, data, fid, lwa).vector.tolist(),
            }
        pin.computeJointJacobiansTimeVariation(model, data, q, qd)
        for name, fid in (("tray_surface", tray), ("object_com", obj)):
            frames[name]["jacobian_time_derivative"] = rows(
                pin.getFrameJacobianTimeVariation(model, data, fid, lwa)
            )
        case["frames"] = frames

        case["mass_matrix"] = rows(pin.crba(model, data, q, pin.Convention.WORLD))
        mass = np.array(case["mass_matrix"])
        mass = np.triu(mass) + np.triu(mass, 1).T
        case["mass_matrix"] = rows(mass)
        gravity = pin.computeGeneralizedGravity(model, data, q).copy()
        case["gravity"] = gravity.tolist()
        case["coriolis_times_velocity"] = (pin.rnea(model, data, q, qd, np.zeros(model.nv)) - gravity).tolist()
        case["coriolis_matrix"] = rows(pin.computeCoriolisMatrix(model, data, q, qd))
        case["rnea"] = pin.rnea(model, data, q, qd, qdd).tolist()
        cases.append(case)

    out = {
        "generator": "tools/pinocchio_reference.py",
        "pinocchio_version": pin.__version__,
        "urdf": "tray-transport/assets/iiwa14_tray.urdf",
        "base": "base",
        "tip": "tray_surface",
        "gravity": model.gravity.linear.tolist(),
        "seed": SEED,
        "object_com_offset": OBJECT_COM_OFFSET,
        "cases": cases,
    }
    with open(OUT, "w") as f:
        json.dump(out, f, indent=1)
        f.write("\n")
    print(f"wrote {len(cases)} cases to {os.path.relpath(OUT, ROOT)}")


if __name__ == "__main__":
    main()
