"""The HPP reference graph (1 gripper, 1 handle, 1 object on 1 surface), exactly; JSON, hash, CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "specs" / "hpp_panda_box.yaml"

G, H = "panda/gripper", "box/handle"
GRASP = f"{G} grasps {H}"
PRE, INTER, PLACE = (f"{G} > {H} | f_pregrasp", f"{G} > {H} | f_intersec", f"{G} > {H} | f_preplace")


@pytest.fixture(scope="module")
def world():
    from taskc.world import build_world

    return build_world(SPEC)


@pytest.fixture(scope="module")
def graph(world):
    from taskc.graph import build_graph

    return build_graph(world)


def test_reference_geometry(world):
    """The scene file's checks: TCP of the ready pose, 146 collision pairs, q layout.

    HPP's 146 pairs are those its SRDF leaves; taskc then drops the 4 whose static body
    lies beyond the robot body's reach in every configuration (``beyond_reach``).
    """
    q = world.initial_configuration()
    tcp = world.frame_pose(q, G)
    assert np.allclose(tcp.translation, [0.3069, 0.0, 0.4869], atol=1e-4)
    assert np.allclose(tcp.rotation[:, 2], [0, 0, -1], atol=1e-9)
    joint7 = world.frame_pose(q, "panda/panda_joint7")
    offset = joint7.actInv(tcp)
    assert np.allclose(offset.translation, [0, 0, 0.2104], atol=1e-9)
    assert np.isclose(np.arctan2(offset.rotation[1, 0], offset.rotation[0, 0]), -np.pi / 4)
    assert (world.nq, world.nv) == (16, 15)
    report = world.pair_report
    assert report["candidates"] - report["srdf"] == 146
    assert report["beyond_reach"] == 4 and report["rigid"] == 0
    assert len(world.collision_model.collisionPairs) == report["kept"] == 142
    assert world.is_collision_free(q)


#: HPP's table (../shared/scenes/panda-box-hpp.md): name -> (source, target, containing, leaf, short).
HPP_EDGES = {
    "Loop | f": ("free", "free", "free", ["place_box/complement"], False),
    "Loop | 0-0": (GRASP, GRASP, GRASP, [], False),
    f"{G} > {H} | f_01": ("free", PRE, "free", ["place_box/complement"], False),
    f"{G} > {H} | f_12": (PRE, INTER, "free", ["place_box/complement"], True),
    f"{G} > {H} | f_23": (INTER, PLACE, GRASP, ["place_box/complement"], True),
    f"{G} > {H} | f_34": (PLACE, GRASP, GRASP, [], True),
    f"{G} < {H} | 0-0_43": (GRASP, PLACE, GRASP, [], False),
    f"{G} < {H} | 0-0_32": (PLACE, INTER, GRASP, ["place_box/complement"], True),
    f"{G} < {H} | 0-0_21": (INTER, PRE, "free", ["place_box/complement"], True),
    f"{G} < {H} | 0-0_10": (PRE, "free", "free", ["place_box/complement"], True),
}
#: HPP's two whole waypoint edges, which taskc exposes as chains of elementary transitions (12 = 10 + 2).
HPP_CHAINS = {
    f"{G} > {H} | f": [f"{G} > {H} | f_01", f"{G} > {H} | f_12", f"{G} > {H} | f_23", f"{G} > {H} | f_34"],
    f"{G} < {H} | 0-0": [f"{G} < {H} | 0-0_43", f"{G} < {H} | 0-0_32", f"{G} < {H} | 0-0_21",
                         f"{G} < {H} | 0-0_10"],
}
KINDS = {"Loop | f": "loop", "Loop | 0-0": "loop", f"{G} > {H} | f_01": "other", f"{G} > {H} | f_12": "grasp",
         f"{G} > {H} | f_23": "lift", f"{G} > {H} | f_34": "other", f"{G} < {H} | 0-0_43": "other",
         f"{G} < {H} | 0-0_32": "put", f"{G} < {H} | 0-0_21": "release", f"{G} < {H} | 0-0_10": "other"}


def test_states_exactly(graph):
    states = {name: (s.kind, sorted(c.name for c in s.constraints)) for name, s in graph.states.items()}
    assert states == {
        "free": ("grasp-state", ["place_box"]),
        PRE: ("pregrasp", sorted([f"{G} pregrasps {H}", "place_box"])),
        INTER: ("intersec", sorted([GRASP, "place_box"])),
        PLACE: ("preplace", sorted([GRASP, "preplace_box"])),
        GRASP: ("grasp-state", [GRASP]),
    }
    assert graph.states[PRE].grasps == ()
    assert graph.states[INTER].grasps == ((G, H),) == graph.states[GRASP].grasps
    assert graph.initial_state == "free" and graph.goal_states == ["free"]
    assert graph.pruned == [] and set(graph.tries) == set(graph.states)


def test_transitions_exactly(graph):
    assert set(graph.transitions) == set(HPP_EDGES)
    for name, (source, target, containing, leaf, short) in HPP_EDGES.items():
        t = graph.transitions[name]
        assert (t.source, t.target, t.containing_state, t.short) == (source, target, containing, short), name
        assert [c.name for c in t.leaf_constraints] == leaf, name
        assert t.kind == KINDS[name], name
        assert t.weight == (0.0 if t.kind == "loop" else 1.0), name
        assert [c.name for c in t.path_constraints] == [c.name for c in graph.states[containing].constraints]
    assert graph.chains == HPP_CHAINS
    assert len(graph.transitions) + len(graph.chains) == 12  # HPP's edge count


def test_constraint_sizes(graph):
    sizes = {name: c.dim for name, c in graph.constraints.items()}
    assert sizes == {"place_box": 4, "preplace_box": 4, "place_box/complement": 3, GRASP: 6,
                     f"{G} pregrasps {H}": 6}


def test_reference_poses_in_states(world, graph):
    """HPP's values: the box rests at z = 0.0251, preplace 0.05 higher, pregrasp 0.075 above the centre."""
    from taskc.graph import Projector, goal_configuration

    q = world.initial_configuration()
    assert graph.states["free"].satisfied(q)
    assert graph.state_of(q).name == "free"
    assert graph.state_of(goal_configuration(world)).name == "free"
    projector = Projector(world)
    rng = np.random.default_rng(3)
    lift = graph.transitions[f"{G} > {H} | f_23"]
    rhs = lift.leaf_of(q)
    result = projector.project(q, graph.states[PLACE].constraints + lift.split_leaf(rhs), rng=rng, restarts=20)
    assert result.success
    box = world.object_pose(result.q, "box")
    assert np.allclose(box.translation, [0.45, -0.15, 0.0751], atol=1e-4)  # straight above A
    tcp = world.frame_pose(result.q, G)
    assert np.allclose(tcp.translation, box.translation, atol=1e-4)
    assert graph.state_of(result.q).name == PLACE  # the waypoint, not the grasp state
    pre = projector.project(q, graph.states[PRE].constraints + lift.split_leaf(rhs), rng=rng, restarts=20)
    assert pre.success
    tcp = world.frame_pose(pre.q, G)
    assert np.allclose(tcp.translation, [0.45, -0.15, 0.0251 + 0.075], atol=1e-4)
    assert np.allclose(tcp.rotation[:, 2], [0, 0, -1], atol=1e-4)


def test_json_schema_and_hash(graph, tmp_path):
    import jsonschema

    from taskc.graph import build_graph

    schema = json.loads((ROOT / "schemas" / "taskc-graph.schema.json").read_text())
    data = graph.to_json()
    jsonschema.Draft202012Validator.check_schema(schema)
    jsonschema.validate(json.loads(json.dumps(data)), schema)
    assert data["hash"] == graph.hash
    again = build_graph(graph.world)
    assert again.hash == graph.hash  # deterministic pruning, canonical JSON


def test_cli_json(tmp_path):
    from typer.testing import CliRunner

    from taskc.cli import app

    result = CliRunner().invoke(app, ["graph", str(SPEC), "-o", str(tmp_path), "--json"])
    assert result.exit_code == 0, result.output
    out = json.loads(result.stdout)
    assert {"states", "transitions", "pruned"} <= set(out)
    assert {tuple(sorted(s)) for s in out["states"]} == {("grasps", "kind", "name", "tries")}
    for t in out["transitions"]:
        assert set(t) == {"name", "kind", "source", "target", "weight"}
        assert t["kind"] in {"grasp", "release", "lift", "put", "loop", "other"}
    assert len(out["states"]) == 5 and len(out["transitions"]) == 10
    for name in ("graph.json", "graph.dot", "graph.svg"):
        assert (tmp_path / name).stat().st_size > 100
    assert "digraph" in (tmp_path / "graph.dot").read_text()
