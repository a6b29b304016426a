"""Diagrams of a constraint graph: DOT text, and SVG/PNG drawn with networkx + matplotlib (no system graphviz)."""

from __future__ import annotations

from pathlib import Path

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


def draw(graph: ConstraintGraph, path: str | Path, max_labels: int = 40) -> Path:
    """Draw the graph to ``path`` (``.svg`` or ``.png``, by suffix) with a deterministic layout."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import networkx as nx

    g = nx.MultiDiGraph()
    for state in graph.states.values():
        g.add_node(state.name)
    for t in graph.transitions.values():
        if t.source != t.target:
            g.add_edge(t.source, t.target, kind=t.kind, name=t.name)
    n = max(len(g), 1)
    size = min(4 + 1.2 * n ** 0.5 * 2, 40)
    figure, axes = plt.subplots(figsize=(size, size * 0.75))
    position = nx.kamada_kawai_layout(g) if 1 < len(g) <= 200 else nx.spring_layout(g, seed=0)
    colours = [_COLOURS[graph.states[s].kind] for s in g.nodes]
    nx.draw_networkx_nodes(g, position, node_color=colours, node_size=900, ax=axes,
                           edgecolors=["black" if s == graph.initial_state else "none" for s in g.nodes])
    for kind, colour in _EDGE_COLOURS.items():
        edges = [(u, v) for u, v, d in g.edges(data=True) if d["kind"] == kind]
        nx.draw_networkx_edges(g, position, edgelist=edges, edge_color=colour, ax=axes, arrows=True,
                               connectionstyle="arc3,rad=0.12", node_size=900)
    if len(g) <= max_labels:
        nx.draw_networkx_labels(g, position, labels={s: s.replace(" | ", "\n| ").replace(" : ", "\n: ")
                                                     for s in g.nodes}, font_size=7, ax=axes)
    loops = sum(1 for t in graph.transitions.values() if t.kind == "loop")
    axes.set_title(f"{graph.world.spec.name}: {len(graph.states)} states, {len(graph.transitions)} transitions "
                   f"({loops} loops not drawn)")
    from matplotlib.lines import Line2D

    kinds = sorted({t.kind for t in graph.transitions.values()})
    axes.legend([Line2D([0], [0], color=_EDGE_COLOURS[k]) for k in kinds], kinds, loc="lower right", fontsize=7)
    axes.axis("off")
    path = Path(path)
    figure.savefig(path, bbox_inches="tight", metadata={"Date": None} if path.suffix == ".svg" else None)
    plt.close(figure)
    return path
