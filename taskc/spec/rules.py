"""Grasp rules: which gripper may grasp which handle, decided from the spec alone.

Grippers are named ``<robot>/<gripper>`` and handles ``<object>/<handle>``. A rule
matches a (gripper, handle) pair when one of its ``grippers`` patterns and one of its
``handles`` patterns match the whole names (``re.fullmatch``); rules apply in order
and the last that matches decides (``allow``). A pair no rule matches is allowed.
The constraint graph builds its grasp states from :func:`allowed_grasps`, and
``taskc validate`` refuses a handle it leaves with no gripper.
"""

from __future__ import annotations

import re

from taskc.spec.models import Spec


def gripper_names(spec: Spec) -> list[str]:
    """Scoped names of every gripper, in spec order."""
    return [f"{robot.name}/{gripper.name}" for robot in spec.robots for gripper in robot.grippers]


def handle_names(spec: Spec) -> list[str]:
    """Scoped names of every handle, in spec order."""
    return [f"{obj.name}/{handle.name}" for obj in spec.objects for handle in obj.handles]


def grasp_decisions(spec: Spec) -> dict[tuple[str, str], tuple[bool, int | None]]:
    """(allowed, index of the deciding rule or None) of every (gripper, handle) pair.

    Raises :class:`re.error` if a pattern is not a regex (the cross-checks report it).
    """
    rules = [([re.compile(p) for p in rule.grippers], [re.compile(p) for p in rule.handles], rule.allow)
             for rule in spec.grasp_rules]
    decisions = {}
    for gripper in gripper_names(spec):
        for handle in handle_names(spec):
            decision: tuple[bool, int | None] = (True, None)
            for index, (grippers, handles, allow) in enumerate(rules):
                if (any(p.fullmatch(gripper) for p in grippers)
                        and any(p.fullmatch(handle) for p in handles)):
                    decision = (allow, index)
            decisions[(gripper, handle)] = decision
    return decisions


def allowed_grasps(spec: Spec) -> dict[tuple[str, str], int | None]:
    """Every allowed (gripper, handle) pair -> index of the rule that allowed it (None: no rule matched)."""
    return {pair: index for pair, (allowed, index) in grasp_decisions(spec).items() if allowed}
