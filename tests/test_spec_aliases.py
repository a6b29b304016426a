"""YAML aliases: ordinary ones load as written, cycles and alias bombs are refused at the alias."""

from __future__ import annotations

import pytest

from taskc.spec.yamlsource import ALIAS_NODE_BUDGET, parse_yaml


def _aliases_of_a_list(items: int, aliases: int) -> str:
    """``base`` anchors a list of ``items`` numbers (``items + 1`` nodes); ``copies`` holds ``aliases`` of it."""
    numbers = ", ".join(["0"] * items)
    return f"base: &base [{numbers}]\ncopies:\n" + "".join("  - *base\n" for _ in range(aliases))


def test_aliases_may_repeat_exactly_the_budget():
    aliases = ALIAS_NODE_BUDGET // 100  # each alias repeats 100 nodes: the list and its 99 numbers
    parsed = parse_yaml(_aliases_of_a_list(99, aliases), "spec.yaml")
    assert parsed.issues == []
    assert len(parsed.data["copies"]) == aliases and parsed.data["copies"][-1] == [0] * 99


def test_the_alias_past_the_budget_is_refused_where_it_is_written():
    aliases = ALIAS_NODE_BUDGET // 100 + 1
    parsed = parse_yaml(_aliases_of_a_list(99, aliases), "spec.yaml")
    (issue,) = parsed.issues
    assert (issue.file, issue.line, issue.column) == ("spec.yaml", 2 + aliases, 5)
    assert f"alias `*base` makes aliases repeat more than {ALIAS_NODE_BUDGET} nodes" in issue.message
    assert parsed.data is None


@pytest.mark.timeout(30)  # a guard: before the budget, this expanded 9^8 lists and never ended
def test_a_billion_laughs_is_refused_without_expanding():
    lines = ["a: &a [lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
    for previous, name in zip("abcdefgh", "bcdefghi", strict=False):
        lines.append(f"{name}: &{name} [" + ", ".join([f"*{previous}"] * 9) + "]")
    (issue,) = parse_yaml("\n".join(lines) + "\n", "bomb.yaml").issues
    # the aliases of b, c and d add 9*10 + 9*91 + 9*820 = 8289 nodes; e's first `*d`, 7381 more
    assert (issue.line, issue.column) == (5, 8)
    assert "alias `*d`" in issue.message and issue.hint


def test_ordinary_aliases_share_their_anchor_value_and_position():
    text = "pose: &up {position: [0, 0, 1]}\nother: *up\nmerged: {<<: *up, name: x}\n"
    parsed = parse_yaml(text, "spec.yaml")
    assert parsed.issues == []
    assert parsed.data["other"] == {"position": [0, 0, 1]}
    assert parsed.data["merged"] == {"position": [0, 0, 1], "name": "x"}
    # an aliased value is written at its anchor
    position = parsed.source_map.value(("other", "position"))
    assert (position.line, position.column) == (1, 22)


def test_an_alias_inside_its_own_anchor_is_refused():
    (issue,) = parse_yaml("a: &loop\n  b: [*loop]\n", "spec.yaml").issues
    assert (issue.line, issue.column) == (2, 7)
    assert "refers to a node that contains it" in issue.message
