"""HPP's baxter-manipulation-boxes port (benchmarks/hpp_peer/hpp_suite.py) starts on its edges' leaves.

HPP builds a transition's path constraint with half the graph's error threshold; a box placed
with pyhpp's default contact margin (1e-4) at the script's height (0.746: 1 mm above the table)
satisfied the state ``free`` but not the transitions leaving it, and the planner never extended
from either end. Run in the HPP virtualenv (skipped where it is not installed).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HPP_PEER = ROOT / "benchmarks" / "hpp_peer"
HPP_PYTHON = HPP_PEER / ".venv-hpp" / "bin" / "python"

pytestmark = pytest.mark.skipif(not HPP_PYTHON.exists(),
                                reason="needs the HPP virtualenv (benchmarks/hpp_peer/setup_hpp_venv.sh)")

PROBE = """
import json, sys
sys.path.insert(0, sys.argv[1])
import hpp_suite
scene = hpp_suite.build_baxter_boxes()
graph = scene.graph
names = ["Loop | f", "baxter/r_gripper > box0/handle2 | f_01", "baxter/l_gripper > box1/handle2 | f_01"]
out = {name: [bool(graph.getConfigErrorForTransition(graph.getTransition(name), q)[1])
              for q in (scene.q_init, scene.q_goal)] for name in names}
print(json.dumps(out))
"""


def test_baxter_ends_satisfy_the_path_constraints_of_the_edges_leaving_free():
    sys.path.insert(0, str(ROOT))
    from benchmarks.hpp_peer.run_hpp import hpp_env

    proc = subprocess.run([str(HPP_PYTHON), "-c", PROBE, str(HPP_PEER)], env=hpp_env(), capture_output=True,
                          text=True, timeout=300, check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result == {name: [True, True] for name in result}, result
    assert len(result) == 3
