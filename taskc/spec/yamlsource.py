"""Read a YAML spec into plain Python data plus a map from document paths to positions.

The text is composed into a ruamel.yaml node tree first: nodes carry their start
marks, so every key and value of the document gets a ``(line, column)``, and
duplicate keys can all be found (ruamel's constructor stops at the first one).
The node tree is then constructed with the safe constructor into plain dicts,
lists and scalars, which is what the pydantic models validate.

An alias (``*name``) is composed as the very node its anchor names, so every walk
of the tree (indexing, validation) visits the anchored subtree once per alias: nine
anchors of nine aliases each (a "billion laughs") make 9^8 copies of the first list.
The composer therefore counts, as it meets each alias, how many nodes it adds to
the document (the expanded size of its target), and refuses the alias that takes
that sum past :data:`ALIAS_NODE_BUDGET`, before anything is expanded; an alias to
a node that encloses it (a cycle) is refused too.

Positions are 1-based, as editors show them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ruamel.yaml import YAML
from ruamel.yaml.composer import Composer
from ruamel.yaml.error import MarkedYAMLError, StreamMark, YAMLError
from ruamel.yaml.events import AliasEvent
from ruamel.yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode
from ruamel.yaml.reader import ReaderError

from taskc.errors import SpecIssue

#: A location inside the document: keys (mapping) and indices (sequence) from the root.
DocPath = tuple

#: Nodes that aliases may add to a document, in all (a spec has a few hundred nodes).
ALIAS_NODE_BUDGET = 10_000


@dataclass(frozen=True)
class Position:
    """A 1-based line and column in the spec file."""

    line: int
    column: int


@dataclass
class SourceMap:
    """Where each key and each value of a document is written.

    ``values[path]`` is the position of the value at ``path`` (for a sequence
    item, the item itself); ``keys[path]`` is the position of the key that
    introduces it (mapping entries only).
    """

    values: dict[DocPath, Position] = field(default_factory=dict)
    keys: dict[DocPath, Position] = field(default_factory=dict)

    def value(self, path: DocPath) -> Position | None:
        """Position of the value at ``path``, or of its closest written ancestor."""
        return self._closest(self.values, path)

    def key(self, path: DocPath) -> Position | None:
        """Position of the key at ``path`` (else of the value, else of an ancestor)."""
        return self.keys.get(tuple(path)) or self.value(path)

    def has(self, path: DocPath) -> bool:
        """Whether the document writes a value at ``path``."""
        return tuple(path) in self.values

    @staticmethod
    def _closest(table: dict[DocPath, Position], path: DocPath) -> Position | None:
        path = tuple(path)
        while True:
            if path in table:
                return table[path]
            if not path:
                return None
            path = path[:-1]


@dataclass
class ParsedYaml:
    """The outcome of reading a YAML file: data and positions, or the issues that stop it."""

    data: object = None
    source_map: SourceMap = field(default_factory=SourceMap)
    issues: list[SpecIssue] = field(default_factory=list)


class AliasRefused(Exception):
    """An alias the composer will not expand: the message, the hint and the alias' mark."""

    def __init__(self, mark: StreamMark, message: str, hint: str):
        super().__init__(message)
        self.mark, self.message, self.hint = mark, message, hint


class BudgetedComposer(Composer):
    """ruamel's composer, counting the nodes aliases add and refusing cycles and alias bombs.

    ``expanded`` is the sum, over the aliases met so far, of the expanded size of
    each alias' target: ``size(node) = 1 + sum(size(child))`` over a mapping's keys
    and values or a sequence's items, memoized per node, so it costs one visit of
    each distinct node however often it is aliased. The text's own nodes plus
    ``expanded`` is exactly the number of nodes a walk of the composed tree visits.
    """

    def __init__(self, loader=None):
        super().__init__(loader)
        self.expanded = 0
        self._sizes: dict[int, int] = {}

    def compose_node(self, parent, index):
        if self.parser.check_event(AliasEvent):
            event = self.parser.peek_event()
            target = self.anchors.get(event.anchor)
            if target is not None:  # an undefined alias is ruamel's own error, raised below
                self._count(target, event)
        return super().compose_node(parent, index)

    def _count(self, target: Node, event: AliasEvent) -> None:
        if not isinstance(target, ScalarNode) and target.end_mark is None:  # still being composed
            raise AliasRefused(
                event.start_mark, f"alias `*{event.anchor}` refers to a node that contains it",
                "a spec is a tree: an alias cannot repeat the list or mapping it is written in")
        self.expanded += self._size(target)
        if self.expanded > ALIAS_NODE_BUDGET:
            raise AliasRefused(
                event.start_mark,
                f"alias `*{event.anchor}` makes aliases repeat more than {ALIAS_NODE_BUDGET} nodes "
                "(nested aliases multiply: a YAML \"billion laughs\")",
                "write the repeated entries out, or alias fewer and smaller parts")

    def _size(self, node: Node) -> int:
        known = self._sizes.get(id(node))
        if known is not None:
            return known
        if isinstance(node, SequenceNode):
            size = 1 + sum(self._size(item) for item in node.value)
        elif isinstance(node, MappingNode):
            size = 1 + sum(self._size(key) + self._size(value) for key, value in node.value)
        else:
            size = 1
        self._sizes[id(node)] = size
        return size


def _position(node: Node) -> Position:
    return Position(node.start_mark.line + 1, node.start_mark.column + 1)


def _new_yaml() -> YAML:
    yaml = YAML(typ="safe", pure=True)
    yaml.allow_duplicate_keys = True  # duplicates are found (all of them) on the node tree
    yaml.Composer = BudgetedComposer
    return yaml


def parse_yaml(text: str, file: str) -> ParsedYaml:
    """Parse ``text`` (the content of ``file``); never raises on bad input."""
    result = ParsedYaml()
    if "\x00" in text:
        line, column = line_column(text, text.index("\x00"))
        result.issues.append(SpecIssue(file, line, column, "", "this is a binary file, not YAML text",
                                       hint="it holds a NUL character"))
        return result
    yaml = _new_yaml()
    try:
        root = yaml.compose(text)
        if root is None:
            result.issues.append(SpecIssue(
                file, 1, 1, "", "the file is empty",
                hint="a spec is a mapping; `taskc init my_spec.yaml` writes one to start from"))
            return result
        _index(yaml, root, (), file, result)
        result.data = yaml.constructor.construct_document(root)
    except AliasRefused as error:
        result.issues.append(SpecIssue(
            file, error.mark.line + 1, error.mark.column + 1, "", error.message, error.hint))
    except MarkedYAMLError as error:
        result.issues.append(_yaml_issue(error, file))
    except ReaderError as error:
        line, column = line_column(text, error.position)
        result.issues.append(SpecIssue(
            file, line, column, "", f"character {error.character!r} is not allowed in YAML text"))
    except YAMLError as error:
        result.issues.append(SpecIssue(file, None, None, "", f"YAML error: {error}"))
    except RecursionError:
        result.issues.append(SpecIssue(file, None, None, "", "the YAML is nested too deeply"))
    return result


def _index(yaml: YAML, node: Node, path: DocPath, file: str, result: ParsedYaml) -> None:
    """Record positions of ``node`` and its children; report duplicate keys."""
    result.source_map.values[path] = _position(node)
    if isinstance(node, SequenceNode):
        for index, item in enumerate(node.value):
            _index(yaml, item, path + (index,), file, result)
    elif isinstance(node, MappingNode):
        first_seen: dict[object, Position] = {}
        for key_node, value_node in node.value:
            if not isinstance(key_node, ScalarNode) or key_node.tag == "tag:yaml.org,2002:merge":
                continue
            key = yaml.constructor.construct_object(key_node, deep=True)
            where = _position(key_node)
            if key in first_seen:
                first = first_seen[key]
                result.issues.append(SpecIssue(
                    file, where.line, where.column, dotted(path + (key,)),
                    f"duplicate key `{key}` (first given at line {first.line})",
                    hint="remove one of them; YAML keeps only one value"))
                continue
            first_seen[key] = where
            result.source_map.keys[path + (key,)] = where
            _index(yaml, value_node, path + (key,), file, result)


def _yaml_issue(error: MarkedYAMLError, file: str) -> SpecIssue:
    mark = error.problem_mark or error.context_mark
    problem = error.problem or error.context or "invalid YAML"
    if error.context and error.problem:
        # ruamel says e.g. "expected a single document in the stream" / "but found another document".
        problem = f"{error.context}, {problem}" if problem.startswith("but ") else f"{problem} {error.context}"
    hint = None
    if "\\t" in problem or "'\\t'" in problem:
        hint = "YAML indentation must use spaces, not tabs"
    elif "could not determine a constructor for the tag" in problem:
        hint = "taskc specs use no custom tags; remove the `!tag`"
    message = f"YAML syntax error: {problem}"
    if mark is None:
        return SpecIssue(file, None, None, "", message, hint)
    return SpecIssue(file, mark.line + 1, mark.column + 1, "", message, hint)


def line_column(text: str, offset: int) -> tuple[int, int]:
    """1-based line and column of character ``offset`` of ``text``."""
    before = text[:offset]
    return before.count("\n") + 1, offset - (before.rfind("\n") + 1) + 1


def dotted(path: DocPath) -> str:
    """``("objects", 0, "handles", 1, "clearance")`` -> ``objects[0].handles[1].clearance``."""
    text = ""
    for part in path:
        if isinstance(part, int) and not isinstance(part, bool):
            text += f"[{part}]"
        else:
            text += f".{part}" if text else str(part)
    return text
