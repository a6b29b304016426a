"""Grasp rules and state rules: which grasps and which whole grasp states exist, from the spec alone.

Grippers are named ``<robot>/<gripper>`` (then the objects' grippers, ``<object>/<gripper>``)
and handles ``<object>/<handle>``.

*Grasp rules* decide (gripper, handle) pairs: a rule matches a pair when one of its
``grippers`` patterns and one of its ``handles`` patterns match the whole names
(``re.fullmatch``); rules apply in order and the last that matches decides (``allow``). A
pair no rule matches is allowed, except a gripper of an object on a handle of the same
object, which never is.

*State rules* (HPP's ``Rule``) decide whole grasp states, a state being the handle each
gripper holds (``""``: none). A rule pairs gripper patterns with handle patterns; each
gripper takes the handle pattern of the first gripper pattern that matches it, and the rule
applies when every gripper it matches holds a handle its pattern fully matches. The first
rule that applies decides; with state rules, a state none applies to is refused (HPP's
``defaultAcceptation``). Without state rules every state made of allowed pairs exists.

The constraint graph builds its grasp states from :func:`allowed_grasps` and
:class:`StateRules`, and ``taskc validate`` refuses a handle they leave with no gripper.
"""

from __future__ import annotations

import re
from collections.abc import Iterable

from taskc.spec.models import Spec


def gripper_names(spec: Spec) -> list[str]:
    """Scoped names of every gripper: the robots', then the objects', in spec order."""
    return ([f"{robot.name}/{gripper.name}" for robot in spec.robots for gripper in robot.grippers]
            + [f"{obj.name}/{gripper.name}" for obj in spec.objects for gripper in obj.grippers])


def handle_names(spec: Spec) -> list[str]:
    """Scoped names of every handle, in spec order."""
    return [f"{obj.name}/{handle.name}" for obj in spec.objects for handle in obj.handles]


def gripper_objects(spec: Spec) -> dict[str, str]:
    """``{gripper: object}`` for the grippers that sit on an object."""
    return {f"{obj.name}/{gripper.name}": obj.name for obj in spec.objects for gripper in obj.grippers}


def grasp_decisions(spec: Spec) -> dict[tuple[str, str], tuple[bool, int | None]]:
    """(allowed, index of the deciding rule or None) of every (gripper, handle) pair.

    An object's gripper on the same object's handle is refused with no rule (None).
    Raises :class:`re.error` if a pattern is not a regex (the cross-checks report it).
    """
    rules = [([re.compile(p) for p in rule.grippers], [re.compile(p) for p in rule.handles], rule.allow)
             for rule in spec.grasp_rules]
    on_object = gripper_objects(spec)
    decisions = {}
    for gripper in gripper_names(spec):
        for handle in handle_names(spec):
            if on_object.get(gripper) == handle.split("/", 1)[0]:
                decisions[(gripper, handle)] = (False, None)
                continue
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


class StateRules:
    """The spec's state rules over its grippers (module docstring); callable on a state's grasps.

    Raises :class:`re.error` if a pattern is not a regex (the cross-checks report it).
    """

    def __init__(self, spec: Spec):
        self.grippers = gripper_names(spec)
        #: per rule: {gripper: compiled handle pattern} over the grippers it matches, and its decision
        self.rules: list[tuple[dict[str, re.Pattern], bool]] = []
        for rule in spec.state_rules:
            patterns = [(re.compile(g), re.compile(h)) for g, h in zip(rule.grippers, rule.handles, strict=True)]
            matched = {}
            for gripper in self.grippers:
                for gripper_pattern, handle_pattern in patterns:
                    if gripper_pattern.fullmatch(gripper):
                        matched[gripper] = handle_pattern
                        break
            self.rules.append((matched, rule.allow))

    @property
    def active(self) -> bool:
        """True when the spec has state rules (otherwise every state is allowed)."""
        return bool(self.rules)

    def decision(self, grasps: Iterable[tuple[str, str]]) -> tuple[bool, int | None]:
        """(allowed, index of the deciding rule or None: no rule applies) of a whole grasp state."""
        if not self.rules:
            return True, None
        held = dict(grasps)
        for index, (matched, allow) in enumerate(self.rules):
            if all(pattern.fullmatch(held.get(gripper, "")) for gripper, pattern in matched.items()):
                return allow, index
        return False, None

    def __call__(self, grasps: Iterable[tuple[str, str]]) -> bool:
        return self.decision(grasps)[0]

    def unmatched_patterns(self, spec: Spec) -> list[tuple[int, int]]:
        """(rule index, pattern index) of every gripper pattern that matches no gripper (for validate)."""
        out = []
        for i, rule in enumerate(spec.state_rules):
            for k, pattern in enumerate(rule.grippers):
                if not any(re.fullmatch(pattern, g) for g in self.grippers):
                    out.append((i, k))
        return out
