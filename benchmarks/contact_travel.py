"""Joint travel of the contact segments of example plans: approaches, retreats, lifts and puts that
swing an arm far more than their few centimetres of gripper motion need (issue 10).

    python benchmarks/contact_travel.py SPEC_NAME [--seeds 40 | --seed-list N ...] [--swing 1.5] [--json OUT]

Plans each seed as ``taskc plan specs/SPEC_NAME.yaml --seed N`` does (default timeout) and measures,
per segment, over its stored samples: per arm the joint travel ``sum_k sum_i |q_i(k+1) - q_i(k)|``
over the arm's active joints (radians), the largest single joint's travel, and per gripper the
Cartesian path of its frame (metres, world frame). A contact segment (grasp, release, lift, put)
*swings* when one arm's travel exceeds ``--swing``. Printed: per swinging segment its seed, index,
kind, duration, travel and gripper path; then the medians, 90th percentile and maxima over every
contact segment, the seeds whose plans swing, the plans' durations and the junctions the
post-processing re-chose (:mod:`taskc.plan.junctions`).
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
from pathlib import Path

import numpy as np
import pinocchio as pin

from taskc.graph import build_graph
from taskc.plan.planner import plan_world
from taskc.world import build_world

ROOT = Path(__file__).resolve().parent.parent
CONTACT_KINDS = ("grasp", "release", "lift", "put")


def segment_travel(world, segment) -> dict:
    """Per arm: joint travel and largest single-joint travel (rad); per gripper: path (m)."""
    model, data = world.model, world.model.createData()
    q = np.asarray(segment.q)
    locked = {int(i) for i in world.locked_q}
    out = {"kind": segment.kind, "duration_s": segment.duration_s, "arms": {}, "grippers": {}}
    for robot, indices in world.robot_q.items():
        steps = np.abs(np.diff(q[:, [i for i in indices if int(i) not in locked]], axis=0))
        out["arms"][robot] = {"travel_rad": float(steps.sum()),
                              "max_joint_rad": float(steps.sum(axis=0).max(initial=0.0))}
    points = {name: [] for name in world.grippers}
    for row in q:
        pin.framesForwardKinematics(model, data, row)
        for name, gripper in world.grippers.items():
            points[name].append(data.oMf[gripper.frame_id].translation.copy())
    for name, path in points.items():
        out["grippers"][name] = float(sum(np.linalg.norm(b - a) for a, b in zip(path[:-1], path[1:], strict=False)))
    return out


def measure(name: str, seeds) -> list[dict]:
    spec = ROOT / "specs" / f"{name}.yaml"
    world = build_world(spec)
    graph = build_graph(world)
    out = Path(tempfile.gettempdir()) / "contact_travel.json"
    rows = []
    for seed in seeds:
        outcome = plan_world(world, graph, spec, out, seed=seed)
        if not outcome.success:
            rows.append({"seed": seed, "success": False})
            continue
        rows.append({"seed": seed, "success": True, "duration_s": outcome.plan.duration_s,
                     "junctions_rechosen": outcome.metrics.get("junctions_rechosen"),
                     "segments": [segment_travel(world, s) for s in outcome.plan.segments]})
    return rows


def summary(rows: list[dict], swing: float) -> None:
    contact = [(r["seed"], k, s) for r in rows if r["success"] for k, s in enumerate(r["segments"])
               if s["kind"] in CONTACT_KINDS]
    travel = [max(a["travel_rad"] for a in s["arms"].values()) for _, _, s in contact]
    joint = [max(a["max_joint_rad"] for a in s["arms"].values()) for _, _, s in contact]
    duration = [s["duration_s"] for _, _, s in contact]
    swinging = [(seed, k, s) for (seed, k, s), t in zip(contact, travel, strict=True) if t > swing]
    for seed, k, s in swinging:
        arms = " / ".join(f"{a['travel_rad']:.2f}" for a in s["arms"].values())
        grippers = " / ".join(f"{m:.3f}" for m in s["grippers"].values())
        print(f"seed {seed:3d} segment {k} {s['kind']:8s} {s['duration_s']:.2f} s  joint travel per arm {arms} rad"
              f"  gripper paths {grippers} m")
    ok = [r for r in rows if r["success"]]
    print(f"{len(ok)}/{len(rows)} planned; {len(contact)} contact segments: per-arm joint travel median "
          f"{statistics.median(travel):.3f}, p90 {np.percentile(travel, 90):.3f}, max {max(travel):.2f} rad; "
          f"largest single joint median {statistics.median(joint):.3f}, max {max(joint):.2f} rad; duration median "
          f"{statistics.median(duration):.3f}, max {max(duration):.2f} s")
    print(f"swinging (> {swing} rad on one arm): {len(swinging)} segments on seeds "
          f"{sorted({seed for seed, _, _ in swinging})}; plan duration median "
          f"{statistics.median(r['duration_s'] for r in ok):.3f} s; junctions re-chosen on seeds "
          f"{[r['seed'] for r in ok if r['junctions_rechosen']]}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("spec")
    parser.add_argument("--seeds", type=int, default=40, help="seeds 0 to N-1")
    parser.add_argument("--seed-list", type=int, nargs="+", help="these seeds instead of --seeds")
    parser.add_argument("--swing", type=float, default=1.5, help="rad of joint travel on one arm")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    rows = measure(args.spec, args.seed_list or range(args.seeds))
    summary(rows, args.swing)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
