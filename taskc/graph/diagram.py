"""Diagrams of a constraint graph: DOT text, and SVG/PNG drawn with networkx + matplotlib (no system graphviz)."""

from __future__ import annotations

import io
from pathlib import Path

from taskc.artifacts import write_atomically
from taskc.graph.graph import ConstraintGraph

_COLOURS = {"grasp-state": "#9ecae1", "pregrasp": "#fdd0a2", "intersec": "#fdae6b", "preplace": "#e6550d"}
_EDGE_COLOURS = {"grasp": "#31a354", "release": "#de2d26", "lift": "#3182bd", "put": "#756bb1",
                 "loop": "#969696", "other": "#252525"}


def _quote(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def to_dot(graph: ConstraintGraph) -> str:
    """Graphviz DOT text: states as nodes (waypoints as ellipses), transitions labelled name [kind]."""
    lines = [f"digraph {_quote(graph.world.spec.name)} {{", "  rankdir=LR;", "  node [style=filled];"]
    for state in graph.states.values():
        shape = "box" if state.kind == "grasp-state" else "ellipse"
        extra = ", penwidth=3" if state.name == graph.initial_state else ""
        extra += ", peripheries=2" if state.name in graph.goal_states else ""
        lines.append(f"  {_quote(state.name)} [shape={shape}, fillcolor={_quote(_COLOURS[state.kind])}{extra}];")
    for t in graph.transitions.values():
        style = ", style=dashed" if t.weight == 0 else ""
        lines.append(f"  {_quote(t.source)} -> {_quote(t.target)} [label={_quote(f'{t.name} [{t.kind}]')}, "
                     f"color={_quote(_EDGE_COLOURS[t.kind])}{style}];")
    lines.append("}")
    return "\n".join(lines) + "\n"


#: Column offset of each waypoint kind between a state (column 4k, k grasps) and the next (4k + 4).
_WAYPOINT_COLUMN = {"pregrasp": 1, "intersec": 2, "preplace": 3}


def layer_of(graph: ConstraintGraph, name: str) -> int:
    """Column of a state in the layered drawing: 4 per grasp, waypoints in between (as the paper's Fig. 4)."""
    state = graph.states[name]
    if not state.is_waypoint:
        return 4 * len(state.grasps)
    before = graph.states[state.between[0]]
    offset = _WAYPOINT_COLUMN[state.kind] if state.kind != "pregrasp" or graph.states[state.between[1]] else 1
    return 4 * len(before.grasps) + offset


def _row_key(graph: ConstraintGraph, name: str) -> tuple:
    """Order within a column: by the grasps a state holds, a waypoint's after its own, so chains line up."""
    state = graph.states[name]
    grasps = sorted(graph.states[state.between[0]].grasps) + [state.approach] if state.is_waypoint else \
        sorted(state.grasps)
    return (tuple(grasps), name)


def _layered_positions(graph: ConstraintGraph, names: list[str]) -> dict[str, tuple[float, float]]:
    columns: dict[int, list[str]] = {}
    for name in names:
        columns.setdefault(layer_of(graph, name), []).append(name)
    position = {}
    for layer, members in columns.items():
        members.sort(key=lambda n: _row_key(graph, n))
        for row, name in enumerate(members):
            position[name] = (float(layer), (len(members) - 1) / 2.0 - row)
    return position


def draw(graph: ConstraintGraph, path: str | Path, max_labels: int = 40) -> Path:
    """Draw the graph to ``path`` (``.svg`` or ``.png``, by suffix), left to right by number of grasps.

    The layout is deterministic: columns by :func:`layer_of`, states in name order within a column.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import networkx as nx

    g = nx.MultiDiGraph()
    for name in sorted(graph.states, key=lambda n: (layer_of(graph, n), n)):
        g.add_node(name, layer=layer_of(graph, name))
    for t in graph.transitions.values():
        if t.source != t.target:
            g.add_edge(t.source, t.target, kind=t.kind, name=t.name)
    columns = len({d["layer"] for _, d in g.nodes(data=True)})
    rows = max([sum(1 for _, d in g.nodes(data=True) if d["layer"] == layer)
                for layer in {d["layer"] for _, d in g.nodes(data=True)}] or [1])
    figure, axes = plt.subplots(figsize=(min(3 + 2.6 * columns, 60), min(2 + 1.3 * rows, 60)))
    position = _layered_positions(graph, list(g.nodes))
    colours = [_COLOURS[graph.states[s].kind] for s in g.nodes]
    nx.draw_networkx_nodes(g, position, node_color=colours, node_size=900, ax=axes,
                           edgecolors=["black" if s == graph.initial_state else "none" for s in g.nodes])
    for kind, colour in _EDGE_COLOURS.items():
        edges = [(u, v) for u, v, d in g.edges(data=True) if d["kind"] == kind]
        nx.draw_networkx_edges(g, position, edgelist=edges, edge_color=colour, ax=axes, arrows=True,
                               connectionstyle="arc3,rad=0.12", node_size=900)
    if len(g) <= max_labels:
        below = {name: (x, y - 0.16) for name, (x, y) in position.items()}  # under the node, off the edges
        nx.draw_networkx_labels(g, below, labels={s: s.replace(" | ", "\n| ").replace(" : ", "\n: ")
                                                  for s in g.nodes}, font_size=7, ax=axes, verticalalignment="top")
    loops = sum(1 for t in graph.transitions.values() if t.kind == "loop")
    axes.set_title(f"{graph.world.spec.name}: {len(graph.states)} states, {len(graph.transitions)} transitions "
                   f"({loops} loops not drawn)")
    from matplotlib.lines import Line2D

    kinds = sorted({t.kind for t in graph.transitions.values()})
    axes.legend([Line2D([0], [0], color=_EDGE_COLOURS[k]) for k in kinds], kinds, loc="lower right", fontsize=7)
    axes.axis("off")
    axes.margins(0.12)
    path = Path(path)
    image = io.BytesIO()
    figure.savefig(image, format=path.suffix.lstrip("."), bbox_inches="tight",
                   metadata={"Date": None} if path.suffix == ".svg" else None)
    plt.close(figure)
    return write_atomically(path, image.getvalue())
