#!/usr/bin/env python3
"""Runs the closed-loop cases of docs/results.md with the CLI and prints their tables.

Usage (from the repository root, after `cargo build --release -p tray-transport`):
    python3 tools/closed_loop_results.py [--only NAME_SUBSTRING] [--out out/results]

Every case is one `tray-transport simulate` (or `plan`) run; its summary.json is read back.
The runs are sequential, so that the solve times are not disturbed by each other. Python's
standard library only.
"""

import argparse
import json
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = os.path.join(ROOT, "target", "release", "tray-transport")
ZIGZAG = "tray-transport/assets/paths/zigzag.csv"

SPEEDS = [
    (f"{t} x{s}", ["--trajectory", p, "--speed", s])
    for t, p in [("rectangle", "rectangle"), ("lemniscate", "lemniscate"), ("zigzag", ZIGZAG)]
    for s in ["1.0", "1.5", "2.0", "3.0"]
]
PERTURBED = [
    (f"{t} x2, {what}", ["--trajectory", t, "--speed", "2.0"] + flags)
    for t in ["rectangle", "lemniscate"]
    for what, flags in [
        ("object mass +30 %", ["--plant-mass-factor", "1.3"]),
        ("true mu -10 %, friction factor 0.9", ["--plant-mu-factor", "0.9", "--friction-factor", "0.9"]),
        ("0.1 N wrench noise", ["--wrench-noise", "0.1"]),
        ("F/T dropouts (3 steps every 0.25 s)", ["--ft-dropout-steps", "3", "--ft-dropout-period", "0.25"]),
    ]
]
CONTACT_FORCES = [
    (f"{t} x{s}, {what}", ["--trajectory", t, "--speed", s] + flags)
    for t in ["rectangle", "lemniscate"]
    for s in ["2.0", "3.0"]
    for what, flags in [
        ("minimum-norm Lambda (reduced OCP)", ["--formulation", "reduced"]),
        ("null-space contact forces", ["--contact-forces", "null-space"]),
    ]
]
TALL = [
    (f"{t} x3.0, tall object (40 x 40 x 250 mm), {what}", ["--trajectory", t, "--speed", "3.0", "--object-size", "40,40,250"] + flags)
    for t in ["rectangle", "lemniscate"]
    for what, flags in [
        ("minimum-norm Lambda", []),
        ("null-space contact forces", ["--contact-forces", "null-space"]),
    ]
]
TILT = [
    (f"{t} x{s}{what}, null-space + tilt", ["--trajectory", t, "--speed", s, "--contact-forces", "null-space", "--tilt", "30"] + flags)
    for what, flags in [("", []), (", tall object", ["--object-size", "40,40,250"])]
    for t in ["rectangle", "lemniscate"]
    for s in (["2.0", "3.0"] if not flags else ["3.0"])
]
EIGHT_EDGES = [
    (f"{t} x3.0{what}, eight-edge pyramids, {mode}", ["--trajectory", t, "--speed", "3.0", "--cone-edges", "8"] + flags + more)
    for what, flags in [("", []), (", tall object", ["--object-size", "40,40,250"])]
    for t in ["rectangle", "lemniscate"]
    for mode, more in [("null-space", ["--contact-forces", "null-space"]), ("null-space + tilt", ["--tilt", "30"])]
]
CIRCLE = "tray-transport/assets/paths/circle.csv"
LINE = "tray-transport/assets/paths/line.csv"
OTHER_PATHS = [
    (f"{t} x{s}, {what}", ["--trajectory", p, "--speed", s] + flags)
    for t, p in [("circle", CIRCLE), ("line", LINE), ("zigzag", ZIGZAG)]
    for s in ["2.0", "4.0"]
    for what, flags in [("null-space", ["--contact-forces", "null-space"]), ("null-space + tilt", ["--tilt", "30"])]
]
FIXED_TIME = [
    ("rectangle x1.0, fixed time", ["--trajectory", "rectangle", "--fixed-time"]),
    ("rectangle x1.0, fixed time, `--qp riccati`", ["--trajectory", "rectangle", "--fixed-time", "--qp", "riccati"]),
    ("rectangle x1.0, fixed time, `--mode position`", ["--trajectory", "rectangle", "--fixed-time", "--mode", "position"]),
    ("rectangle x1.0, fixed time, `--formulation reduced`", ["--trajectory", "rectangle", "--fixed-time", "--formulation", "reduced"]),
    ("lemniscate x1.0, fixed time", ["--trajectory", "lemniscate", "--fixed-time"]),
    ("rectangle x1.1, fixed time, baseline `--no-nonsliding`", ["--trajectory", "rectangle", "--fixed-time", "--speed", "1.1", "--no-nonsliding", "--no-safety-net"]),
    ("lemniscate x1.2, fixed time, no safety net", ["--trajectory", "lemniscate", "--fixed-time", "--speed", "1.2", "--no-safety-net"]),
    ("lemniscate x1.2, fixed time, safety net", ["--trajectory", "lemniscate", "--fixed-time", "--speed", "1.2"]),
    ("rectangle x2.0, fixed time, safety net", ["--trajectory", "rectangle", "--fixed-time", "--speed", "2.0"]),
]
VARIANTS = [
    ("rectangle x2, `--formulation reduced`", ["--trajectory", "rectangle", "--speed", "2.0", "--formulation", "reduced"]),
    ("rectangle x2, `--qp riccati`", ["--trajectory", "rectangle", "--speed", "2.0", "--qp", "riccati"]),
    ("rectangle x2, `--mode position`", ["--trajectory", "rectangle", "--speed", "2.0", "--mode", "position"]),
    ("rectangle x2, `--stage-varying`", ["--trajectory", "rectangle", "--speed", "2.0", "--stage-varying"]),
    ("rectangle x2, `--horizon 20`", ["--trajectory", "rectangle", "--speed", "2.0", "--horizon", "20"]),
]


def slug(name):
    keep = "".join(c if c.isalnum() else "_" for c in name)
    return "_".join(p for p in keep.split("_") if p)


def simulate(name, args, out):
    d = os.path.join(out, slug(name))
    cmd = [BIN, "simulate", *args, "--out", d]
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"{name}: {' '.join(cmd)} failed:\n{r.stderr}")
    with open(os.path.join(d, "summary.json")) as f:
        return json.load(f)


def fmt(v, spec=".2f"):
    return "-" if v is None else format(v, spec)


def table(title, cases, out, only):
    rows = []
    for name, args in cases:
        if only and only not in name:
            continue
        s = simulate(name, args, out)
        o = s["outcome"]
        held = "lost" if o["object_fell_off"] else ("slid" if s["slip_events"] else "held")
        if s["slip_events"]:
            held += f" ({s['slip_events']} slips, {s['object_displacement_max_mm']:.2f} mm)"
        end = "yes" if o["completed"] else f"no ({100 * o['progress']:.0f} %, {o['safety_final']})"
        rows.append(
            f"| {name} | {end} | {fmt(o['completion_time_s'], '.3f')} | {fmt(o['planner_t_min_s'], '.3f')} "
            f"| {fmt(o['planner_ratio'], '.3f')} | {held} | {s['path_deviation_max_mm']:.1f} / {s['path_deviation_rms_mm']:.1f} "
            f"| {s['e_p_max_mm']:.1f} | {s['tilt_max_deg']:.2f} | {s['slip_margin_min']:.3f} "
            f"| {o['safety_triggers'] or '-'} | {s['qp_iterations_mean']:.1f} / {s['qp_iterations_max']} "
            f"| {s['solve_time_us']['mean']:.0f} / {s['solve_time_us']['p99']:.0f} |"
        )
        print(f"  {name}", file=sys.stderr)
    if rows:
        print(f"\n### {title}\n")
        print(
            "| run | arrived | completion [s] | planner T_min [s] | ratio | object | path deviation max / RMS [mm] "
            "| e_p max [mm] | tilt max [deg] | true-cone margin min [N] | safety net fired | QP iterations mean / max | step mean / p99 [us] |"
        )
        print("|" + "---|" * 13)
        print("\n".join(rows))


def planner(out, only):
    print("\n### Time-optimal planner (`tray-transport plan`)\n")
    print("| path | nominal [s] | arm limits only | minimum-norm Lambda >= 0 | some Lambda >= 0 exists | tilting up to 30 deg (bound) | the controller's constraints |")
    print("|---|---|---|---|---|---|---|")
    for name, path in [("rectangle", "rectangle"), ("lemniscate", "lemniscate"), ("zigzag", ZIGZAG)]:
        if only and only not in name:
            continue
        d = os.path.join(out, f"plan_{name}")
        r = subprocess.run([BIN, "plan", "--trajectory", path, "--out", d], cwd=ROOT, capture_output=True, text=True)
        if r.returncode != 0:
            sys.exit(f"plan {name} failed:\n{r.stderr}")
        with open(os.path.join(d, "plan.json")) as f:
            j = json.load(f)
        t = {k: v["t_min_s"] for k, v in j["t_min"].items()}
        print(
            f"| {name} | {j['nominal_duration_s']:.2f} | {t['arm_limits']:.3f} | {t['minimum_norm']:.3f} "
            f"| {t['cone']:.3f} | {t['tilt_bound']:.3f} | {t['controller']:.3f} |"
        )


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--only", default="")
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "results"))
    a = ap.parse_args()
    if not os.path.exists(BIN):
        sys.exit("build first: cargo build --release -p tray-transport")
    planner(a.out, a.only)
    table("Path following at the commanded speed", SPEEDS, a.out, a.only)
    table("Perturbations at twice the speed", PERTURBED, a.out, a.only)
    table("Contact forces: the paper's minimum-norm distribution or any the pyramids allow", CONTACT_FORCES, a.out, a.only)
    table("A tall object: tipping, not sliding, binds", TALL, a.out, a.only)
    table("Null-space contact forces and a tray tilting up to 30 deg (ratio to the tilting bound)", TILT, a.out, a.only)
    table("Eight-edge pyramids (108 contact rows), level and tilting", EIGHT_EDGES, a.out, a.only)
    table("Other paths: level and tilting", OTHER_PATHS, a.out, a.only)
    table("The paper's fixed-time tracking (and the safety net)", FIXED_TIME, a.out, a.only)
    table("Variants (formulation, QP solver, actuation, parameters, horizon)", VARIANTS, a.out, a.only)


if __name__ == "__main__":
    main()
