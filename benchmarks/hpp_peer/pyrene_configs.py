"""HPP's ``pyrene-on-the-ground`` configurations (hpp_benchmark, future/pyrene-on-the-ground/script.py).

TALOS (example-robot-data's ``talos_full_v2``, free-flyer root) in HPP's configuration layout:
``[x, y, z, qx, qy, qz, qw]`` of the base, then the 44 joints in :data:`JOINTS` order (the URDF's
depth-first order, the same in Pinocchio for taskc and for HPP). ``Q0`` is the half-sitting
posture the sliding stability's right-hand sides come from; ``Q1`` and ``Q2`` are the start and
the goal, which the script projects on the constraints (``applyConstraints``) before solving.
Plain Python: imported by the HPP port (:mod:`benchmarks.hpp_peer.hpp_pyrene`, HPP's venv) and by
:func:`spec_values`, which wrote the projected start and goal into
``specs/hpp_benchmark/pyrene_on_the_ground.yaml``.
"""

from __future__ import annotations

LEG = ["1", "2", "3", "4", "5", "6"]
GRIPPER = ["inner_double", "fingertip_1", "fingertip_2", "inner_single", "fingertip_3", "", "motor_single"]


def _gripper(side: str) -> list[str]:
    return [f"gripper_{side}_{g}_joint" if g else f"gripper_{side}_joint" for g in GRIPPER]


#: The 44 joints of talos_full_v2 in configuration order.
JOINTS = ([f"leg_left_{i}_joint" for i in LEG] + [f"leg_right_{i}_joint" for i in LEG]
          + ["torso_1_joint", "torso_2_joint"]
          + [f"arm_left_{i}_joint" for i in range(1, 8)] + _gripper("left")
          + [f"arm_right_{i}_joint" for i in range(1, 8)] + _gripper("right")
          + ["head_1_joint", "head_2_joint"])

#: Joints the script locks at their Q0 value: every gripper joint, and the torso.
LOCKED = [j for j in JOINTS if j.startswith("gripper_")] + ["torso_1_joint", "torso_2_joint"]

#: The script's ``setJointBounds("root_joint", ...)`` is x, y in [-3, 3], z in [0, 1]; z goes to 1.1 on both
#: sides of the race: under z <= 1 neither HPP 9.0.2 (``applyConstraints(q1)`` fails, residual 4.7e-5 after
#: 20 iterations, 1.2e-4 after 200) nor taskc projects q1 (projected, its base stands at z = 1.016 in HPP,
#: 1.0005 in taskc: the two partial CoMs differ, see :mod:`benchmarks.hpp_peer.hpp_pyrene`).
BASE_BOUNDS = [[-3.0, 3.0], [-3.0, 3.0], [0.0, 1.1]]

Q0 = [0, 0, 1.0192720229567027, 0, 0, 0, 1, 0.0, 0.0, -0.411354, 0.859395, -0.448041, -0.001708, 0.0, 0.0,
      -0.411354, 0.859395, -0.448041, -0.001708, 0, 0.006761, 0.25847, 0.173046, -0.0002, -0.525366, 0, 0,
      0.1, 0, 0, 0, 0, 0, 0, 0, -0.25847, -0.173046, 0.0002, -0.525366, 0, 0, 0.1, 0, 0, 0, 0, 0, 0, 0, 0, 0]

Q1 = [0.46186525119743765, 0.7691484390667176, 1.0, 0.044318662659833724, -0.0108631325758057,
      -0.0005624014939687202, 0.9989582234484302, 0.007182038754728065, -0.07804157609345573,
      -0.45119414082769843, 0.9175221606997885, -0.44402665063685365, -0.012200787668632173,
      0.007200628661317587, -0.0788724231291963, -0.4956000845048934, 1.009916799073695, -0.49201388832345117,
      -0.011369733964913645, 0.0, 0.006761, 0.2408808670823526, 0.28558871367875255, 0.021347338765649856,
      -0.5979935578118766, -0.0014717027925961507, 0.006759032911476202, 0.08832103581416396, 0.0, 0.0, 0.0,
      0.0, 0.0, 0.0, 0.0, 1.0392843760345567, -0.10575191252250002, -0.05668798069441503, -1.7498341362736458,
      0.0022744473854138473, 0.0015716871843022243, 0.07078184761729372, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
      -0.00020052684970875304, 0.00019305414086825983]

Q2 = [-0.03792613133823603, 0.24583989035169654, 1.0, 0.008581421388221004, 0.044373915255123464,
      -0.0006050481369481731, 0.9989779520933587, 0.0011692308149178052, -0.011583002652064677,
      -0.5522315456639073, 0.9525259684676938, -0.4890594525896807, -0.007366718494771048,
      0.0011679806161439602, -0.01159704912053673, -0.5610095845869443, 0.9704046648090222,
      -0.49816012449736746, -0.007352616506901346, 0.0, 0.006761, 0.25575424894162485, 0.21391256924828497,
      0.006460912367916318, -0.5673886888192637, -0.0007964566272850148, 0.0027266557203091918,
      0.09323792816834059, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -0.5020992312243198, -0.770681876188843,
      2.42600766027, -1.8794064100743089, 0.0019251455338804122, 0.007445905986286772, 0.06939811636044525,
      0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -0.0013061717130372818, 4.856617592856522e-05]


def joint_values(q) -> dict[str, float]:
    """The joints of ``q`` (HPP layout) by name."""
    return dict(zip(JOINTS, (float(v) for v in q[7:]), strict=True))
