"""Recovery's evidence (issue 14): the Panda pick-and-place with the cube dropped halfway through
the segment after the lift, with and without ``--recover``, on seeds 0-9. Prints its figures.

    python benchmarks/recovery_evidence.py                 # seeds 0-9 (oracle vision), a few minutes
    python benchmarks/recovery_evidence.py --seeds 3       # seeds 0-2
    python benchmarks/recovery_evidence.py --vision render # rendered cameras + AprilTag detection

Each seed plans (seed) and compiles the example, then runs it twice under the same drop:
without recovery (expected: ``object_dropped``) and with it (success: the cube within
5 mm / 3 deg of its goal). Replanning times are wall-clock, per attempt.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from run_evidence import bundle_for, run  # noqa: E402

DROP = "version: 1\nfaults:\n  - {type: drop, object: cube, segment: 3, at_fraction: 0.5}\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--vision", choices=("oracle", "render"), default="oracle")
    args = parser.parse_args()
    successes, planning = 0, []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(args.seeds):
            bundle = bundle_for("panda_pick_place", seed, Path(tmp))
            plain = run(bundle, seed, DROP, vision=args.vision)
            recovered = run(bundle, seed, DROP, vision=args.vision, recover=True)
            cube = next(o for o in recovered.objects if o.name == "cube")
            attempts = recovered.attempts or []
            times = [a.planning_time_s for a in attempts if a.planning_time_s is not None]
            planning += times
            successes += recovered.success
            error = "—" if cube.position_error_m is None else \
                f"{cube.position_error_m * 1e3:.2f} mm / {cube.angle_error_rad * 57.29578:.2f} deg"
            why = "" if recovered.failure is None else f" ({recovered.failure.cause.value}: " \
                f"{recovered.failure.message})"
            print(f"seed {seed}: without recovery {plain.failure.cause.value if plain.failure else 'success'}; "
                  f"with: {'success' if recovered.success else 'FAILED'}{why}, cube {error}, "
                  f"{len(attempts)} attempt(s) [{', '.join(a.outcome for a in attempts)}], states "
                  f"{[a.estimated_state for a in attempts]}, replanning "
                  f"{', '.join(f'{t:.2f} s' for t in times) or '—'}", flush=True)
    print(f"recovered {successes}/{args.seeds}; replanning median "
          f"{statistics.median(planning) if planning else float('nan'):.2f} s, max "
          f"{max(planning, default=float('nan')):.2f} s over {len(planning)} replans")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
