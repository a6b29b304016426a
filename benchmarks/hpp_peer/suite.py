"""HPP's benchmark suite from the taskc side: which scenes exist, and HPP's runs of them.

Any Python 3.8+ can import this. Each scene has a taskc spec under
``specs/hpp_benchmark/`` and a builder of the same name in ``hpp_suite.py``, which runs
in the HPP virtualenv, one process per seed (see its docstring for why)::

    from benchmarks.hpp_peer.suite import SCENES, run_hpp_suite
    rows = run_hpp_suite("ur3_spheres", range(20))   # one dict per seed
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

from benchmarks.hpp_peer.run_hpp import ensure_venv, hpp_env

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
SUITE_SOLVER = HERE / "hpp_suite.py"

#: scene name -> taskc spec; HPP's figures of 2024-04-24 (20 rounds, their machine) in the docstring of each.
SCENES = {
    # ur3-spheres: HPP 2024-04-24 95 %, 7.1 s mean
    "ur3_spheres": ROOT / "specs" / "hpp_benchmark" / "ur3_spheres.yaml",
    # baxter-manipulation-boxes: HPP 2024-04-24 100 %, 6.4 s mean
    "baxter_boxes": ROOT / "specs" / "hpp_benchmark" / "baxter_boxes.yaml",
    # pyrene-on-the-ground: HPP 2024-04-24 100 %, 5.1 s mean (a path-planning problem: its own solver)
    "pyrene_on_the_ground": ROOT / "specs" / "hpp_benchmark" / "pyrene_on_the_ground.yaml",
    # construction-set-mrrt: HPP 2024-04-24 100 %, 37.8 s mean (solve timeout 120 s on both sides here)
    "construction_set": ROOT / "specs" / "hpp_benchmark" / "construction_set.yaml",
    # pr2-manipulation-two-hand: HPP 2024-04-24 100 %, 9.7 s mean
    "pr2_two_hand": ROOT / "specs" / "hpp_benchmark" / "pr2_two_hand.yaml",
}

#: Scenes solved by another script than hpp_suite.py (same arguments, same JSON row).
SOLVERS = {"pyrene_on_the_ground": HERE / "hpp_pyrene.py", "pr2_two_hand": HERE / "hpp_pr2.py"}

#: Wall-clock bound of one HPP seed: its planning timeout (60 s, 120 s for the construction set),
#: the shortcut and the scene build (up to 100 s for the construction set on a loaded machine).
SEED_TIMEOUT_S = 420.0


def run_hpp_suite(scene: str, seeds, verbose: bool = False) -> list[dict]:
    """HPP on ``scene`` for each seed, a fresh process per seed; a crashed seed is a failure row."""
    python = ensure_venv()
    rows = []
    for seed in seeds:
        cmd = [str(python), str(SOLVERS.get(scene, SUITE_SOLVER)), scene, str(int(seed))]
        try:
            proc = subprocess.run(cmd, env=hpp_env(), stdout=subprocess.PIPE,
                                  stderr=None if verbose else subprocess.PIPE, text=True,
                                  timeout=SEED_TIMEOUT_S, check=False)
        except subprocess.TimeoutExpired:
            rows.append({"seed": seed, "success": False, "error": f"no answer within {SEED_TIMEOUT_S:g} s"})
            continue
        lines = [line for line in proc.stdout.splitlines() if line.startswith("{")]
        if proc.returncode != 0 or not lines:
            tail = (proc.stderr or "").strip().splitlines()[-1:] or [""]
            rows.append({"seed": seed, "success": False, "error": f"exit {proc.returncode}: {tail[0][:200]}"})
            continue
        rows.append(json.loads(lines[-1]))
    return rows
