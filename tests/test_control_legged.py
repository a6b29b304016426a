"""Legged (floating-base) robots: expressible in specs and templates, refused clearly where not supported.

A spec may say ``base: floating`` with ``feet``; the world model gives such a robot a free-flyer
root (tests/test_balance.py has TALOS, its balance constraints and its refusals). Templates may
list the legged system tasks
``feet_contact`` and ``com_in_support`` (level 1, hard): on fixed-base robots the compiler omits
them with the reason (tests/test_control_humanoid.py compiles them for TALOS).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from ruamel.yaml import YAML
from typer.testing import CliRunner

from taskc.cli import app
from taskc.errors import SpecError
from taskc.spec.loader import load_spec

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))


def _spec(tmp_path, **robot_keys) -> Path:
    yaml = YAML()
    data = yaml.load((ROOT / "specs" / "panda_pick_place.yaml").read_text())
    data["robots"][0].update(robot_keys)
    path = tmp_path / "legged.yaml"
    with open(path, "w") as stream:
        yaml.dump(data, stream)
    return path


def _line_of(path: Path, text: str) -> int:
    return next(i for i, line in enumerate(path.read_text().splitlines(), 1) if text in line)


def test_floating_base_validates_and_the_world_gives_it_a_free_flyer_root(tmp_path):
    path = _spec(tmp_path, base="floating", feet=["panda_link0"])
    result = CliRunner().invoke(app, ["validate", str(path)])
    assert result.exit_code == 0, result.output
    from taskc.world import build_world

    world = build_world(path)
    assert world.model.names[world.bases["panda"].joint_id] == "panda/root_joint"
    assert world.nq == build_world(ROOT / "specs" / "panda_pick_place.yaml").nq + 7
    assert list(world.feet) == ["panda/panda_link0"]
    inspect = CliRunner().invoke(app, ["inspect", str(path)])
    assert inspect.exit_code == 0, inspect.output


@pytest.mark.parametrize(("keys", "message"), [
    ({"feet": ["panda_link0"]}, "`feet` describe a legged robot: they need `base: floating`"),
    ({"base": "floating"}, "a floating-base robot needs its `feet`"),
    ({"base": "floating", "feet": ["panda_lnk0"]}, "link `panda_lnk0` is not in the URDF"),
    ({"base": "wheeled"}, "robots[0].base"),
])
def test_bad_legged_specs(tmp_path, keys, message):
    with pytest.raises(SpecError) as error:
        load_spec(_spec(tmp_path, **keys))
    assert message in str(error.value)


LEGGED_TEMPLATE = """\
version: 1
kind: other
tasks:
  - {type: fixed_base, level: 1, priority: hard}
  - {type: feet_contact, level: 1, priority: hard}
  - {type: com_in_support, level: 1, priority: hard}
  - {type: joint_limits, level: 1, priority: hard}
  - {type: posture, level: 3, priority: soft, weight: 1.0e-3, gain: 50.0}
"""


def test_template_language_expresses_legged_system_tasks(tmp_path):
    from taskc.control.templates import load_template_text

    template = load_template_text(LEGGED_TEMPLATE, "other.yaml")
    assert [t.type for t in template.tasks][1:3] == ["feet_contact", "com_in_support"]
    with pytest.raises(SpecError) as error:
        load_template_text(LEGGED_TEMPLATE.replace("{type: com_in_support, level: 1",
                                                   "{type: com_in_support, level: 2"), "other.yaml")
    assert "other.yaml:6:" in str(error.value) and "system task" in str(error.value)


def test_compiler_omits_legged_tasks_on_fixed_bases(tmp_path, pick_place_world):
    from control_synth import synthetic_plan

    from taskc.control import compile_bundle

    (tmp_path / "other.yaml").write_text(LEGGED_TEMPLATE)
    plan = synthetic_plan(pick_place_world)
    bundle = compile_bundle(plan, templates=tmp_path, world=pick_place_world)
    others = [s for s in bundle.segments if s.kind == "other"]
    assert others
    for segment in others:
        assert [t.type for t in segment.tasks] == ["fixed_base", "joint_limits", "posture"]
        assert {o.name for o in segment.omitted_tasks} == {"feet_contact", "com_in_support"}
        assert all("fixed base" in o.reason for o in segment.omitted_tasks)
        assert "no transition-specific task" in segment.visual_servoing.reason
