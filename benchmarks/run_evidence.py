"""The runtime's evidence (issue 9): nominal runs of every example, model error with and without
visual servoing, slip, vision dropout, control tick and real-time factor. Prints its figures.

    python benchmarks/run_evidence.py                  # everything (about 20-40 min on 2 cores)
    python benchmarks/run_evidence.py --quick          # seeds 0-2 only
    python benchmarks/run_evidence.py --only nominal   # one part: nominal|pose|slip|dropout|speed
    python benchmarks/run_evidence.py --json out.json  # also write the figures as JSON

Plans are made once per (spec, seed) and compiled; every run uses the oracle vision
(true tag poses + the same noise/latency/dropout model, no rendering) except the
`speed` part, which also measures one rendered camera. Runs are seeded by the plan's
seed. Medians are over seeds.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SPECS = ROOT / "specs"
EXAMPLES = ["panda_pick_place", "hpp_panda_box", "dual_panda_box_flip"]
POSE_ERROR = ("version: 1\nfaults:\n  - {type: object_pose_error, object: cube, offset_m: [0.015, 0.0, 0.0], "
              "rotation_deg: [0.0, 0.0, 10.0]}\n")


def bundle_for(spec: str | Path, seed: int, directory: Path) -> Path:
    """Plan (``seed``) and compile an example (by name) or a spec file into ``directory``."""
    from taskc.control import compile_bundle, write_bundle
    from taskc.graph import build_graph
    from taskc.plan.artifact import write_plan
    from taskc.plan.planner import plan_world
    from taskc.world import build_world

    path = spec if isinstance(spec, Path) else SPECS / f"{spec}.yaml"
    world = build_world(path)
    graph = build_graph(world)
    plan_path = directory / f"{path.stem}-{seed}.plan.json"
    outcome = plan_world(world, graph, path, plan_path, seed)
    if not outcome.success:
        raise RuntimeError(f"{path.stem} seed {seed}: no plan")
    write_plan(plan_path, outcome.plan)
    return write_bundle(compile_bundle(outcome.plan, graph, world=world), directory / f"{path.stem}-{seed}.bundle")


def run(bundle: Path, seed: int, faults: str | None = None, **options):
    from taskc.run.runner import RunOptions, run_bundle

    faults_file = None
    if faults is not None:
        faults_file = bundle.parent / f"faults-{abs(hash(faults))}.yaml"
        faults_file.write_text(faults)
    return run_bundle(bundle, RunOptions(seed=seed, faults_file=faults_file, vision=options.pop("vision", "oracle"),
                                         **options)).report


def final_error(report, name: str) -> tuple[float, float]:
    entry = next(o for o in report.objects if o.name == name)
    return entry.position_error_m, entry.angle_error_rad


def nominal(seeds, directory, out):
    for spec in EXAMPLES:
        successes, errors = 0, []
        for seed in seeds:
            report = run(bundle_for(spec, seed, directory), seed)
            successes += report.success
            errors += [o.position_error_m for o in report.objects if o.position_error_m is not None]
            errors_text = ", ".join(f"{o.name} {o.position_error_m * 1e3:.2f} mm / "
                                    f"{np.degrees(o.angle_error_rad):.2f} deg" for o in report.objects)
            print(f"  {spec} seed {seed}: {'ok' if report.success else report.failure.cause.value} {errors_text}",
                  flush=True)
        out[f"nominal/{spec}"] = {"success": successes, "runs": len(seeds),
                                  "position_error_median_m": statistics.median(errors)}
        print(f"nominal {spec}: {successes}/{len(seeds)} succeed, median final error "
              f"{statistics.median(errors) * 1e3:.2f} mm", flush=True)


def model_error(seeds, directory, out):
    rows = []
    for seed in seeds:
        bundle = bundle_for("panda_pick_place", seed, directory)
        vs = run(bundle, seed, POSE_ERROR)
        no_vs = run(bundle, seed, POSE_ERROR, no_vs=True)
        (p_vs, a_vs), (p_no, a_no) = final_error(vs, "cube"), final_error(no_vs, "cube")
        rows.append((vs.success, p_vs, a_vs, no_vs.success, p_no, a_no))
        print(f"  seed {seed}: VS {'ok' if vs.success else vs.failure.cause.value} {p_vs * 1e3:.2f} mm / "
              f"{np.degrees(a_vs):.2f} deg; no-VS {'ok' if no_vs.success else no_vs.failure.cause.value} "
              f"{p_no * 1e3:.2f} mm / {np.degrees(a_no):.2f} deg", flush=True)
    rows = np.array(rows, dtype=float)
    combined_vs = rows[:, 1] + 0.05 * rows[:, 2]  # m, with 1 rad counted as 5 cm (the cube's size)
    combined_no = rows[:, 4] + 0.05 * rows[:, 5]
    out["pose_error"] = {
        "vs_success": int(rows[:, 0].sum()), "no_vs_success": int(rows[:, 3].sum()), "runs": len(seeds),
        "vs_position_median_m": float(np.median(rows[:, 1])), "vs_angle_median_rad": float(np.median(rows[:, 2])),
        "no_vs_position_median_m": float(np.median(rows[:, 4])),
        "no_vs_angle_median_rad": float(np.median(rows[:, 5])),
        "ratio_no_vs_over_vs_median": float(np.median(combined_no / combined_vs)),
    }
    print(f"pose error (cube 1.5 cm / 10 deg off): VS {int(rows[:, 0].sum())}/{len(seeds)} succeed, median "
          f"{np.median(rows[:, 1]) * 1e3:.2f} mm / {np.degrees(np.median(rows[:, 2])):.2f} deg; no-VS "
          f"{int(rows[:, 3].sum())}/{len(seeds)}, median {np.median(rows[:, 4]) * 1e3:.2f} mm / "
          f"{np.degrees(np.median(rows[:, 5])):.2f} deg; final-error ratio no-VS / VS (median, position + "
          f"5 cm/rad) {out['pose_error']['ratio_no_vs_over_vs_median']:.1f}", flush=True)


def slip(seeds, directory, out):
    """Paper Fig. 1: the box slips 1 cm / 8 deg in the first gripper once grasped (dual-arm example,
    whose table carries tags). The slip is along the pads (gripper x) and about their normal (gripper y),
    the way a box slides between flat fingers; the servoed grasps and puts that follow must still bring
    it within 5 mm / 3 deg of its goal."""
    faults = ("version: 1\nfaults:\n  - {type: slip, object: box, after: first_grasp, offset_m: [0.01, 0.0, 0.0], "
              "rotation_deg: [0.0, 8.0, 0.0]}\n")
    rows = []
    for seed in seeds:
        bundle = bundle_for("dual_panda_box_flip", seed, directory)
        vs, no_vs = run(bundle, seed, faults), run(bundle, seed, faults, no_vs=True)
        rows.append((*final_error(vs, "box"), *final_error(no_vs, "box"), vs.success))
        print(f"  seed {seed}: VS {rows[-1][0] * 1e3:.2f} mm / {np.degrees(rows[-1][1]):.2f} deg "
              f"({'ok' if vs.success else vs.failure.cause.value}); no-VS {rows[-1][2] * 1e3:.2f} mm / "
              f"{np.degrees(rows[-1][3]):.2f} deg", flush=True)
    rows = np.array(rows)
    out["slip"] = {"vs_position_median_m": float(np.median(rows[:, 0])),
                   "vs_angle_median_rad": float(np.median(rows[:, 1])),
                   "no_vs_position_median_m": float(np.median(rows[:, 2])),
                   "no_vs_angle_median_rad": float(np.median(rows[:, 3])), "vs_success": int(rows[:, 4].sum())}
    print(f"slip 1 cm / 8 deg after the first grasp (box flip): VS {int(rows[:, 4].sum())}/{len(seeds)} "
          f"succeed, median {np.median(rows[:, 0]) * 1e3:.2f} mm / {np.degrees(np.median(rows[:, 1])):.2f} deg; "
          f"no-VS {np.median(rows[:, 2]) * 1e3:.2f} mm / {np.degrees(np.median(rows[:, 3])):.2f} deg", flush=True)


def dropout(seeds, directory, out):
    faults = POSE_ERROR + "  - {type: vision_dropout, probability: 0.5, segment: 1}\n"
    outcomes = []
    for seed in seeds:
        report = run(bundle_for("panda_pick_place", seed, directory), seed, faults)
        outcomes.append("ok" if report.success else report.failure.cause.value)
        print(f"  seed {seed}: {outcomes[-1]}", flush=True)
    out["dropout"] = {k: outcomes.count(k) for k in set(outcomes)}
    print(f"vision dropout 50 % during the grasp: {out['dropout']}", flush=True)


def ten_hz_spec(directory: Path) -> Path:
    """The pick-and-place spec with its wrist camera at 10 Hz (the issue's rendered-speed setting)."""
    from ruamel.yaml import YAML

    yaml = YAML()
    document = yaml.load((SPECS / "panda_pick_place.yaml").read_text())
    document["robots"][0]["camera"]["rate_hz"] = 10.0
    path = directory / "panda_pick_place_10hz.yaml"
    with open(path, "w") as stream:
        yaml.dump(document, stream)
    return path


def speed(directory, out):
    bundle = bundle_for("panda_pick_place", 0, directory)
    runs = [("oracle", bundle), ("render", bundle), ("render", bundle_for(ten_hz_spec(directory), 0, directory))]
    for vision, bundle in runs:
        report = run(bundle, 0, vision=vision)
        out[f"speed/{vision}/{bundle.name}"] = {"tick_p50_s": report.timing.tick_p50_s,
                                                "tick_p95_s": report.timing.tick_p95_s,
                                                "real_time_factor": report.timing.real_time_factor}
        print(f"speed ({vision} vision, camera {report.settings.camera_rates_hz}): tick p50 "
              f"{report.timing.tick_p50_s * 1e3:.3f} ms, p95 {report.timing.tick_p95_s * 1e3:.3f} ms, "
              f"{report.timing.real_time_factor:.2f}x real time", flush=True)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--only", choices=["nominal", "pose", "slip", "dropout", "speed"])
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    seeds = list(range(3 if args.quick else 10))
    out: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        directory = Path(tmp)
        parts = {"nominal": lambda: nominal(seeds, directory, out), "pose": lambda: model_error(seeds, directory, out),
                 "slip": lambda: slip(seeds, directory, out), "dropout": lambda: dropout(seeds, directory, out),
                 "speed": lambda: speed(directory, out)}
        for name, part in parts.items():
            if args.only in (None, name):
                part()
    if args.json:
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
