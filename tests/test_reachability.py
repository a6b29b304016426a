"""Reachability up front (issue 11): an object no gripper can grasp at its goal is refused before
any search, by `graph` and `plan`, naming the object, its pose and the spec line."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from taskc.cli import app
from taskc.errors import GraphError
from taskc.graph import build_graph, goal_configuration
from taskc.graph.reachability import check_reachability, reachable
from taskc.world import build_world

SPECS = Path(__file__).resolve().parents[1] / "specs"


@pytest.fixture(scope="module")
def out_of_reach(tmp_path_factory) -> Path:
    """specs/generality/unreachable.yaml with the far table at 1.0-1.6 m and the goal at 1.2 m:
    inside `validate`'s upper bound of the Panda's reach (1.42 m), beyond its real reach."""
    text = (SPECS / "generality" / "unreachable.yaml").read_text()
    text = text.replace("[[1.8, -0.3, 0], [2.4, -0.3, 0], [2.4, 0.3, 0], [1.8, 0.3, 0]]",
                        "[[1.0, -0.3, 0], [1.6, -0.3, 0], [1.6, 0.3, 0], [1.0, 0.3, 0]]")
    text = text.replace("position: [2.1, 0, -0.025]", "position: [1.3, 0, -0.025]")
    text = text.replace("cube: {pose: {position: [2.0, 0, 0.025]}}", "cube: {pose: {position: [1.2, 0, 0.025]}}")
    path = tmp_path_factory.mktemp("reach") / "out_of_reach.yaml"
    path.write_text(text)
    return path


def test_a_goal_no_gripper_reaches_is_refused_naming_object_pose_and_line(out_of_reach):
    graph = build_graph(build_world(out_of_reach))  # the graph itself is fine
    with pytest.raises(GraphError) as error:
        check_reachability(graph)
    message = str(error.value)
    line = next(i for i, text in enumerate(out_of_reach.read_text().splitlines(), 1)
                if "cube: {pose: {position: [1.2" in text)
    assert f"out_of_reach.yaml:{line}:" in message
    assert "object `cube` cannot be grasped at its goal placement" in message
    assert "position [1.2, 0.0, 0.025]" in message


@pytest.mark.parametrize("command", ["plan", "graph"])
def test_plan_and_graph_say_so_without_searching(out_of_reach, tmp_path, command):
    result = CliRunner().invoke(app, [command, str(out_of_reach), "-o", str(tmp_path / "out"), "--json"])
    assert result.exit_code == 1
    assert "cannot be grasped at its goal placement" in result.output
    assert "iterations" not in result.output  # refused before the search


@pytest.mark.parametrize("example", ["panda_pick_place", "dual_panda_box_flip", "generality/flip"])
def test_every_example_goal_and_start_is_reachable(example):
    world = build_world(SPECS / f"{example}.yaml")
    graph = build_graph(world)
    for obj in world.spec.task.goal.objects:
        assert reachable(graph, goal_configuration(world), obj)[0]
        assert reachable(graph, world.initial_configuration(), obj)[0]
