#!/usr/bin/env python3
"""Reference values from Pinocchio for the shipped iiwa 14 + tray URDF.

Writes tray-transport/tests/fixtures/pinocchio_iiwa14.json (the shipped model) and
pinocchio_rpr_arm.json (a continuous/prismatic/revolute test arm with tilted axes), which `cargo test`
compares against (tray-transport/tests/robot_pinocchio.rs, tolerance 1e-9). The tests never run Python.

Usage (from the repository root):  pip install pin  &&  python3 tools/pinocchio_reference.py

Pinocchio builds the model from the whole URDF; the file is a single serial chain
base -> link_0 -> ... -> link_7 -> flange -> ft_sensor -> tray -> tray_surface, so its model is the
same as our base/tip chain, with fixed joints merged into link_7 in both. Conventions used:
- "joint_placements": oMi of every joint (= the frame of its child link);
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
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
URDF = os.path.join(ROOT, "tray-transport", "assets", "iiwa14_tray.urdf")
OUT = os.path.join(ROOT, "tray-transport", "tests", "fixtures", "pinocchio_iiwa14.json")
RPR_URDF = os.path.join(ROOT, "tray-transport", "tests", "fixtures", "rpr_arm.urdf")
RPR_OUT = os.path.join(ROOT, "tray-transport", "tests", "fixtures", "pinocchio_rpr_arm.json")
RPR_OFFSET = [0.02, 0.03, -0.01]
SEED = 20240613
CASES = 10
# The paper's object: a 70 mm tall cuboid whose centre of mass sits 35 mm above the tray surface.
OBJECT_COM_OFFSET = [0.01, -0.02, 0.035]


def pose(m):
    return {"translation": m.translation.tolist(), "rotation": m.rotation.tolist()}


def rows(a):
    return np.asarray(a).tolist()


def frame_data(model, data, fids, lwa):
    frames = {}
    for name, fid in fids:
        frames[name] = {
            "placement": pose(data.oMf[fid]),
            "jacobian": rows(pin.getFrameJacobian(model, data, fid, lwa)),
            "acceleration_bias": pin.getFrameClassicalAcceleration(model, data, fid, lwa).vector.tolist(),
        }
    return frames


def reference(model, frames, samples, to_pinocchio):
    """Reference values at `samples` = [(q, qd, qdd)] in our coordinates (one q per joint).

    `to_pinocchio` maps our q to Pinocchio's configuration (continuous joints use cos/sin there).
    """
    data = model.createData()
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    cases = []
    for q_ours, qd, qdd in samples:
        q = to_pinocchio(q_ours)
        case = {"q": list(q_ours), "qd": qd.tolist(), "qdd": qdd.tolist()}
        pin.forwardKinematics(model, data, q, qd, np.zeros(model.nv))
        pin.updateFramePlacements(model, data)
        pin.computeJointJacobians(model, data, q)
        case["joint_placements"] = [pose(data.oMi[i]) for i in range(1, model.njoints)]
        case["frames"] = frame_data(model, data, frames, lwa)
        pin.computeJointJacobiansTimeVariation(model, data, q, qd)
        for name, fid in frames:
            case["frames"][name]["jacobian_time_derivative"] = rows(
                pin.getFrameJacobianTimeVariation(model, data, fid, lwa)
            )
        mass = np.array(pin.crba(model, data, q, pin.Convention.WORLD))
        case["mass_matrix"] = rows(np.triu(mass) + np.triu(mass, 1).T)
        gravity = pin.computeGeneralizedGravity(model, data, q).copy()
        case["gravity"] = gravity.tolist()
        case["coriolis_times_velocity"] = (pin.rnea(model, data, q, qd, np.zeros(model.nv)) - gravity).tolist()
        case["coriolis_matrix"] = rows(pin.computeCoriolisMatrix(model, data, q, qd))
        case["rnea"] = pin.rnea(model, data, q, qd, qdd).tolist()
        cases.append(case)
    return cases


def add_offset_frame(model, parent_name, name, offset_xyz):
    parent = model.getFrameId(parent_name)
    frame = model.frames[parent]
    offset = pin.SE3(np.eye(3), np.array(offset_xyz))
    return model.addFrame(
        pin.Frame(name, frame.parentJoint, parent, frame.placement * offset, pin.FrameType.OP_FRAME)
    )


def write(path, content):
    with open(path, "w") as f:
        json.dump(content, f, indent=1)
        f.write("\n")
    print(f"wrote {len(content['cases'])} cases to {os.path.relpath(path, ROOT)}")


def iiwa(rng):
    model = pin.buildModelFromUrdf(URDF)
    assert model.nq == 7 and model.nv == 7
    obj = add_offset_frame(model, "tray_surface", "object_com", OBJECT_COM_OFFSET)
    samples = [
        (
            rng.uniform(0.9 * model.lowerPositionLimit, 0.9 * model.upperPositionLimit),
            rng.uniform(-model.velocityLimit, model.velocityLimit),
            rng.uniform(-5.0, 5.0, model.nv),
        )
        for _ in range(CASES)
    ]
    frames = [("tray_surface", model.getFrameId("tray_surface")), ("object_com", obj)]
    return {
        "generator": "tools/pinocchio_reference.py",
        "pinocchio_version": pin.__version__,
        "urdf": "tray-transport/assets/iiwa14_tray.urdf",
        "base": "base",
        "tip": "tray_surface",
        "gravity": model.gravity.linear.tolist(),
        "seed": SEED,
        "offset_frames": {"object_com": {"parent": "tray_surface", "offset": OBJECT_COM_OFFSET}},
        "cases": reference(model, frames, samples, lambda q: q),
    }


def rpr_arm(rng):
    """The mixed-joint test arm without its finger branch (our loader ignores moving side branches,
    Pinocchio would model them)."""
    tree = ET.parse(RPR_URDF)
    root = tree.getroot()
    for element in list(root):
        if element.get("name") in ("finger", "finger_link"):
            root.remove(element)
    model = pin.buildModelFromXML(ET.tostring(root, encoding="unicode"))
    assert model.nq == 4 and model.nv == 3  # the continuous joint is (cos, sin) in Pinocchio
    tool = add_offset_frame(model, "tool", "tool_point", RPR_OFFSET)
    samples = [
        (
            [rng.uniform(-np.pi, np.pi), rng.uniform(-0.2, 0.3), rng.uniform(-2.0, 2.0)],
            rng.uniform(-2.0, 2.0, 3),
            rng.uniform(-5.0, 5.0, 3),
        )
        for _ in range(CASES)
    ]
    frames = [("tool", model.getFrameId("tool")), ("tool_point", tool)]
    to_pin = lambda q: np.array([np.cos(q[0]), np.sin(q[0]), q[1], q[2]])
    return {
        "generator": "tools/pinocchio_reference.py",
        "pinocchio_version": pin.__version__,
        "urdf": "tray-transport/tests/fixtures/rpr_arm.urdf (without the finger branch)",
        "base": "world",
        "tip": "tip",
        "gravity": model.gravity.linear.tolist(),
        "seed": SEED,
        "offset_frames": {"tool_point": {"parent": "tool", "offset": RPR_OFFSET}},
        "cases": reference(model, frames, samples, to_pin),
    }


def main():
    rng = np.random.default_rng(SEED)
    write(OUT, iiwa(rng))
    write(RPR_OUT, rpr_arm(rng))


if __name__ == "__main__":
    main()
