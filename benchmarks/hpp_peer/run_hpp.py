"""Run HPP on the Panda-box reference scene and summarise the results.

Works with any Python 3.8+: HPP itself runs in its own virtualenv
(benchmarks/hpp_peer/.venv-hpp, created by setup_hpp_venv.sh on first use)
through hpp_solve.py, in a subprocess. Usage::

    python benchmarks/hpp_peer/run_hpp.py --seeds 50 --json out.json

Importable by the taskc side of the race::

    from benchmarks.hpp_peer.run_hpp import run_hpp, summarize
    results = run_hpp(list(range(50)))      # one dict per seed, keys in README.md
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
VENV = Path(os.environ.get("HPP_VENV", HERE / ".venv-hpp"))
SOLVER = HERE / "hpp_solve.py"
SETUP = HERE / "setup_hpp_venv.sh"


def _venv_python() -> Path:
    return VENV / "bin" / "python"


def ensure_venv() -> Path:
    """Create the HPP virtualenv if it is missing; return its python."""
    if not _venv_python().exists():
        subprocess.run(["bash", str(SETUP)], check=True, env=dict(os.environ, HPP_VENV=str(VENV)))
    return _venv_python()


def hpp_env() -> dict[str, str]:
    """Environment for the HPP venv: cmeel libraries and ROS package path."""
    sites = sorted((VENV / "lib").glob("python3*/site-packages"))
    if not sites:
        raise RuntimeError(f"no site-packages under {VENV}")
    prefix = sites[0] / "cmeel.prefix"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env["LD_LIBRARY_PATH"] = os.pathsep.join(
        p for p in (str(prefix / "lib"), os.environ.get("LD_LIBRARY_PATH", "")) if p
    )
    env["ROS_PACKAGE_PATH"] = str(prefix / "share")
    return env


def run_hpp_with_graph(
    seeds: list[int],
    path_validation: str = "dichotomy",
    timeout_s: float | None = None,
    verbose: bool = False,
) -> tuple[dict, list[dict]]:
    """Solve every seed in one HPP process; return (graph summary, per-seed results)."""
    python = ensure_venv()
    cmd = [str(python), str(SOLVER), "--path-validation", path_validation]
    cmd += [",".join(str(int(s)) for s in seeds)]
    proc = subprocess.run(
        cmd,
        env=hpp_env(),
        stdout=subprocess.PIPE,
        stderr=None if verbose else subprocess.PIPE,
        text=True,
        timeout=timeout_s,
        check=False,  # the exit code is reported below with the stderr tail
    )
    if proc.returncode != 0:
        tail = (proc.stderr or "")[-2000:]
        raise RuntimeError(f"hpp_solve.py exited {proc.returncode}:\n{tail}")
    graph, results = {}, []
    for line in proc.stdout.splitlines():
        if not line.startswith("{"):
            continue
        obj = json.loads(line)
        if "graph" in obj:
            graph = obj["graph"]
        else:
            results.append(obj)
    return graph, results


def run_hpp(seeds: list[int], path_validation: str = "dichotomy") -> list[dict]:
    """One result dict per seed (keys documented in README.md)."""
    return run_hpp_with_graph(seeds, path_validation)[1]


def _quantile(values: list[float], q: float) -> float | None:
    """Linear-interpolation quantile (numpy's default); None when empty."""
    if not values:
        return None
    xs = sorted(values)
    pos = (len(xs) - 1) * q
    lo, hi = math.floor(pos), math.ceil(pos)
    return xs[lo] + (xs[hi] - xs[lo]) * (pos - lo)


def summarize(results: list[dict]) -> dict:
    """Success rate, time and length statistics over the successful runs."""
    ok = [r for r in results if r.get("success")]

    def col(key):
        return [r[key] for r in ok]

    return {
        "runs": len(results),
        "solved": len(ok),
        "success_rate": len(ok) / len(results) if results else 0.0,
        "plan_time_median_s": _quantile(col("plan_time_s"), 0.5),
        "plan_time_p90_s": _quantile(col("plan_time_s"), 0.9),
        "optimize_time_median_s": _quantile(col("optimize_time_s"), 0.5),
        "arm_path_length_median_rad": _quantile(col("arm_path_length_rad"), 0.5),
        "tcp_path_length_median_m": _quantile(col("tcp_path_length_m"), 0.5),
        "box_path_length_median_m": _quantile(col("box_path_length_m"), 0.5),
        "lift_cuts": sum(1 for r in ok if r["lift_cut"]),
        "useless_regrasps": sum(1 for r in ok if r["useless_regrasp"]),
    }


def format_summary(s: dict, graph: dict | None = None) -> str:
    def ms(x):
        return "n/a" if x is None else f"{1000 * x:.1f} ms"

    def num(x, unit):
        return "n/a" if x is None else f"{x:.2f} {unit}"

    lines = []
    if graph:
        lines.append(f"graph: {graph['n_states']} states, {graph['n_edges']} edges")
    lines += [
        f"solved: {s['solved']}/{s['runs']} ({100 * s['success_rate']:.0f} %)",
        f"plan time: median {ms(s['plan_time_median_s'])}, p90 {ms(s['plan_time_p90_s'])}",
        f"optimize time: median {ms(s['optimize_time_median_s'])}",
        f"arm path: median {num(s['arm_path_length_median_rad'], 'rad')}",
        f"TCP path: median {num(s['tcp_path_length_median_m'], 'm')}",
        f"box path: median {num(s['box_path_length_median_m'], 'm')}",
        f"lift cuts: {s['lift_cuts']}/{s['solved']}",
        f"useless regrasps (>1 grasp-release cycle): {s['useless_regrasps']}/{s['solved']}",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="HPP peer on the Panda-box reference scene")
    ap.add_argument("--seeds", type=int, default=50, help="run seeds 0..N-1 (default 50)")
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--json", type=Path, help="write {graph, summary, results} here")
    ap.add_argument("--path-validation", choices=["dichotomy", "discretized"], default="dichotomy")
    ap.add_argument("-v", "--verbose", action="store_true", help="show HPP's stderr")
    args = ap.parse_args(argv)
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    graph, results = run_hpp_with_graph(seeds, args.path_validation, verbose=args.verbose)
    summary = summarize(results)
    print(format_summary(summary, graph))
    if args.json:
        payload = {"graph": graph, "summary": summary, "results": results}
        args.json.write_text(json.dumps(payload, indent=1) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
