"""How far a gripper can reach at most, from its robot's URDF alone (no kinematics library).

A fixed-base robot's root link sits at ``base_pose``. Along the chain of joints
``k = 1..n`` from the root to the gripper's link, the gripper frame's position in
the root frame is ``p = sum_k R_(k-1) (o_k + d_k a_k) + R_n g``, where ``o_k`` is the
joint's origin translation, ``a_k`` its unit axis, ``d_k`` its prismatic travel (0 for
revolute, continuous and fixed joints), ``R_k`` the rotation accumulated after joint
``k`` and ``g`` the gripper's offset in its link. Rotations keep lengths, so

    |p| <= sum_k |o_k| + sum_k max(|lower_k|, |upper_k|) (prismatic only) + |g| =: reach,

an upper bound whatever the joint values. A ``floating`` or ``planar`` joint, or a
prismatic joint without limits, leaves the reach unbounded (``inf``).

A grasp puts a handle frame on the gripper frame; the object's origin lies
``|h|`` from the handle (``h``: the handle's position in the object frame), so no
grasp of handle ``h`` by that gripper holds the object with its origin farther
than ``reach + |h|`` from the robot's base.
"""

from __future__ import annotations

import math

from taskc.spec.urdf_info import UrdfInfo

#: Joint types whose motion is a bounded rotation, adding nothing to the reach.
_ROTATIONS = ("revolute", "continuous", "fixed")


def chain_reach(info: UrdfInfo, link: str) -> float:
    """Upper bound (m) on the distance from the URDF's root link origin to ``link``'s origin.

    ``inf`` when a joint on the chain is unbounded; ``link`` must be a link of ``info``.
    """
    joint_of_child = {joint.child: joint for joint in info.joints.values()}
    total, seen = 0.0, {link}
    while link in joint_of_child:
        joint = joint_of_child[link]
        total += math.dist(joint.origin, (0.0, 0.0, 0.0))
        if joint.type == "prismatic":
            total += max(abs(joint.lower), abs(joint.upper))
        elif joint.type not in _ROTATIONS:
            return math.inf
        link = joint.parent
        if link in seen:  # a malformed URDF with a cycle: no bound
            return math.inf
        seen.add(link)
    return total
