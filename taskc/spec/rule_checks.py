"""Positioned checks of the objects' grippers and of the state rules (:mod:`taskc.spec.rules`).

* an object's grippers have unique names, none shared with a handle or contact surface of
  the same object (all are frames ``<object>/<name>`` of the world);
* every state-rule pattern is a regex; a gripper pattern must match some gripper, a handle
  pattern some handle or ``""`` (a gripper that holds nothing).
"""

from __future__ import annotations

import re

from taskc.spec.models import Spec
from taskc.spec.report import Report
from taskc.spec.rules import gripper_names, handle_names


def check_object_grippers(spec: Spec, report: Report) -> None:
    """Unique gripper names per object, distinct from its handles' and contact surfaces' names."""
    for i, obj in enumerate(spec.objects):
        others = {h.name: "handle" for h in obj.handles}
        others.update({s.name: "contact surface" for s in obj.contact_surfaces})
        seen: set[str] = set()
        for k, gripper in enumerate(obj.grippers):
            path = ("objects", i, "grippers", k, "name")
            if gripper.name in seen:
                report.error(path, f"duplicate gripper name `{gripper.name}`", "names must be unique on an object")
            elif gripper.name in others:
                report.error(path, f"gripper `{gripper.name}` has the name of a {others[gripper.name]} of "
                             f"`{obj.name}`: both would be the frame `{obj.name}/{gripper.name}`",
                             "rename one of them")
            seen.add(gripper.name)


def compile_pattern(pattern: str, path: tuple, report: Report,
                    matched_against: str = "whole scoped names") -> re.Pattern | None:
    """``pattern`` compiled, or None after an error at ``path`` saying why it does not compile."""
    try:
        return re.compile(pattern)
    except re.error as error:
        report.error(path, f"invalid regular expression {pattern!r}: {error}",
                     f"patterns are Python regexes matched against {matched_against}")
        return None


def check_state_rules(spec: Spec, report: Report) -> bool:
    """Each state rule's patterns compile and match something; True if all compile."""
    grippers, handles = gripper_names(spec), handle_names(spec)
    compiled = True
    for i, rule in enumerate(spec.state_rules):
        for key, names in (("grippers", grippers), ("handles", handles + [""])):
            for j, pattern in enumerate(getattr(rule, key)):
                path = ("state_rules", i, key, j)
                regex = compile_pattern(pattern, path, report)
                if regex is None:
                    compiled = False
                    continue
                if any(regex.fullmatch(name) for name in names):
                    continue
                if key == "grippers":
                    report.error(path, f"pattern {pattern!r} matches no gripper",
                                 "it must match a whole `<robot>/<gripper>` or `<object>/<gripper>` name; "
                                 f"grippers: {', '.join(grippers) or 'none'}")
                else:
                    report.error(path, f"pattern {pattern!r} matches no handle (nor \"\", holding nothing)",
                                 f"it must match a whole `<object>/<handle>` name; handles: "
                                 f"{', '.join(handles) or 'none'}")
    return compiled
