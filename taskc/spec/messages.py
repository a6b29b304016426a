"""Turn pydantic validation errors into positioned :class:`~taskc.errors.SpecIssue` s.

Each pydantic error has a ``loc`` (keys and indices into the input, plus union
tags such as ``"box"`` and ``"[key]"`` markers that are not in the document).
It is mapped back onto the document to find the dotted path and the position:
the key for an unknown key, the parent mapping for a missing one, the value
otherwise. Messages are rewritten in plain words with a hint where one helps.
"""

from __future__ import annotations

from pydantic import BaseModel, ValidationError

from taskc.errors import SpecIssue
from taskc.spec.suggest import annotation_at, did_you_mean, field_names, model_at, tag_values, union_members
from taskc.spec.yamlsource import DocPath, SourceMap, dotted

#: Hints for fields whose shape is easy to get wrong, by field name.
SHAPE_HINTS = {
    "position": "a 3-vector [x, y, z] in metres",
    "rpy": "[roll, pitch, yaw] in radians",
    "orientation": "a quaternion [x, y, z, w]",
    "approach_axis": "a 3-vector [x, y, z] in the handle frame",
    "size": "full edge lengths [x, y, z] in metres",
    "scale": "a 3-vector [sx, sy, sz]",
    "mask": "6 booleans [tx, ty, tz, rx, ry, rz]",
    "polygon": "at least 3 vertices [x, y, z], in order",
    "offset_m": "a 3-vector [x, y, z] in metres",
    "rotation_deg": "[roll, pitch, yaw] in degrees",
    "bias_position_m": "a 3-vector [x, y, z] in metres",
    "bias_rotation_deg": "[roll, pitch, yaw] in degrees",
}

NAME_HINT = "a name starts with a letter or `_` and holds only letters, digits, `_` and `-`"


def validation_issues(
    error: ValidationError, root: type[BaseModel], data: object, source_map: SourceMap, file: str
) -> list[SpecIssue]:
    """One issue per pydantic error, ordered by position in the file."""
    issues = [_issue(details, root, data, source_map, file) for details in error.errors()]
    return sorted(issues, key=lambda i: (i.line or 0, i.column or 0))


def _issue(details: dict, root: type[BaseModel], data: object, source_map: SourceMap, file: str) -> SpecIssue:
    loc = tuple(details["loc"])
    kind = details["type"]
    path = _document_path(data, loc)
    names_key = bool(loc) and loc[-1] == "[key]"
    if kind == "missing":
        where, shown = source_map.key(path), path + loc[-1:]
    elif kind == "union_tag_invalid" and source_map.has(path + ("type",)):
        where, shown = source_map.value(path + ("type",)), path + ("type",)
    elif kind == "extra_forbidden" or names_key:
        where, shown = source_map.key(path), path
    else:
        where, shown = source_map.value(path), path
    message, hint = _wording(kind, details, root, loc, path)
    return SpecIssue(
        file=file,
        line=where.line if where else None,
        column=where.column if where else None,
        path=dotted(shown),
        message=message,
        hint=hint,
    )


def _document_path(data: object, loc: tuple) -> DocPath:
    """The longest start of ``loc`` that exists in ``data`` (union tags and ``[key]`` dropped)."""
    path: list = []
    node = data
    for part in loc:
        in_mapping = isinstance(node, dict) and part in node
        in_sequence = isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node)
        if in_mapping or in_sequence:
            path.append(part)
            node = node[part]
        elif part == "[key]" or (isinstance(node, dict) and node.get("type") == part):
            continue
        else:
            break
    return tuple(path)


def _wording(kind: str, details: dict, root: type[BaseModel], loc: tuple, path: DocPath):
    """(message, hint) in plain words for one pydantic error."""
    ctx = details.get("ctx") or {}
    got = show(details.get("input"))
    field = next((p for p in reversed(path) if isinstance(p, str)), "")
    shape_hint = SHAPE_HINTS.get(field)
    if kind == "missing":
        return _missing(root, loc)
    if kind == "extra_forbidden":
        return _unknown_key(root, loc)
    if loc and loc[-1] == "[key]":
        return f"keys here must be names (text), got {show(loc[-2])}", "quote the key"
    if kind in ("union_tag_invalid", "union_tag_not_found"):
        return _union_tag(kind, ctx, root, loc)
    return (_type_wording(kind, details, got, shape_hint)
            or _constraint_wording(kind, details, ctx, got, shape_hint)
            or (f"{details['msg']} (got {got})", None))


def _type_wording(kind: str, details: dict, got: str, shape_hint: str | None) -> tuple[str, str | None] | None:
    """A value of the wrong type (number, integer, boolean, text, list, mapping); None for other kinds."""
    if kind == "finite_number":
        return f"expected a finite number, got {got}", "NaN and infinity are not allowed"
    if kind in ("float_type", "float_parsing"):
        return f"expected a number, got {got}", shape_hint
    if kind in ("int_type", "int_parsing", "int_from_float", "int_parsing_size"):
        return f"expected an integer, got {got}", None
    if kind in ("bool_type", "bool_parsing"):
        return f"expected true or false, got {got}", None
    if kind in ("string_type", "string_unicode"):
        scalar = isinstance(details.get("input"), (int, float))
        return f"expected text, got {got}", "quote the value" if scalar else None
    if kind in ("list_type", "tuple_type", "iterable_type"):
        return f"expected a list, got {got}", shape_hint
    if kind in ("dict_type", "model_type", "model_attributes_type"):
        return f"expected a mapping (`key: value` entries), got {got}", None
    return None


def _constraint_wording(kind: str, details: dict, ctx: dict, got: str,
                        shape_hint: str | None) -> tuple[str, str | None] | None:
    """A value of the right type outside its constraint (length, bound, pattern, literal); None otherwise."""
    if kind == "too_short":
        return f"expected at least {ctx.get('min_length')} items, got {ctx.get('actual_length')}", shape_hint
    if kind == "too_long":
        return f"expected at most {ctx.get('max_length')} items, got {ctx.get('actual_length')}", shape_hint
    if kind in BOUNDS:
        symbol, key = BOUNDS[kind]
        return f"must be {symbol} {ctx.get(key):g}, got {got}", None
    if kind == "string_pattern_mismatch":
        return f"{got} is not a valid name", NAME_HINT
    if kind == "string_too_short":
        return "must not be empty", NAME_HINT
    if kind == "string_too_long":
        return f"is longer than {ctx.get('max_length')} characters", None
    if kind == "literal_error":
        return f"expected {ctx.get('expected')}, got {got}", None
    if kind in ("value_error", "assertion_error"):
        return str(ctx.get("error", details["msg"])), None
    return None


BOUNDS = {
    "greater_than": (">", "gt"),
    "greater_than_equal": (">=", "ge"),
    "less_than": ("<", "lt"),
    "less_than_equal": ("<=", "le"),
}


def _missing(root: type[BaseModel], loc: tuple):
    name = loc[-1]
    model = model_at(root, loc[:-1])
    description = None
    if model is not None and name in model.model_fields:
        description = model.model_fields[name].description
    hint = f"add `{name}:`" + (f" — {description[0].lower()}{description[1:].rstrip('.')}" if description else "")
    return f"missing required key `{name}`", hint


def _unknown_key(root: type[BaseModel], loc: tuple):
    key = loc[-1]
    model = model_at(root, loc[:-1])
    if model is None:
        return f"unknown key `{key}`", None
    allowed = field_names(model)
    hint = did_you_mean(key, allowed) or "allowed keys: " + ", ".join(allowed)
    return f"unknown key `{key}`", hint


def _union_tag(kind: str, ctx: dict, root: type[BaseModel], loc: tuple):
    tags = [str(t) for member in union_members(annotation_at(root, loc)) for t in tag_values(member)]
    listed = ", ".join(tags) if tags else str(ctx.get("expected_tags", ""))
    if kind == "union_tag_not_found":
        return "missing key `type`", f"one of: {listed}"
    tag = ctx.get("tag")
    hint = did_you_mean(tag, tags) if tags else None
    what = f"{loc[-1]} type" if loc and isinstance(loc[-1], str) else "type"  # a list item has no key
    return f"unknown {what} `{tag}`", (hint + " " if hint else "") + f"types: {listed}"


def show(value: object) -> str:
    """A short, YAML-like rendering of an input value for a message."""
    if value is None:
        return "nothing (null)"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return repr(value if len(value) <= 40 else value[:37] + "...")
    if isinstance(value, (int, float)):
        text = repr(value)
        return text if len(text) <= 40 else text[:37] + "..."
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    return f"a {type(value).__name__}"
