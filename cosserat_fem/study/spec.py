"""What a sweep varies: parameters (dotted scenario fields and their values), the points they
make (grid or zip), and each point's scenario, validated by the scenario loader itself.

A field is a path into the scenario file: ``material.xi``, ``mesh.nodes``, ``time.t_end``,
``loads[0].g``. Setting it and validating the result with
:meth:`~cosserat_fem.scenarios.Scenario.from_dict` reuses the schema's checks, so an unknown
key gets the schema's "did you mean" and a value of the wrong type the schema's message.
"""

from __future__ import annotations

import copy
import itertools
import json
import re
import tomllib

from ..errors import ScenarioError, StudyError
from ..scenarios import Scenario

__all__ = ["parse_set", "parse_values", "normalize", "points", "apply", "point_label", "MAX_POINTS"]

MAX_POINTS = 100_000  # a grid beyond this is a typing mistake, refused before anything starts
_PART = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?$")
_NODES = re.compile(r"^\s*(\d+)\s*[xX]\s*(\d+)\s*$")


def parse_values(text):
    """The values of one ``--set FIELD=V1,V2,...``: split at the commas outside brackets and
    quotes; each value is ``N1xN2`` (a node grid, [N1, N2]), a TOML value (0.5, true, [0, 0, -9.8],
    "name") or else taken as a string."""
    items, depth, quote, start = [], 0, None, 0
    for i, c in enumerate(text):
        if quote:
            quote = None if c == quote else quote
        elif c in "\"'":
            quote = c
        elif c in "[{":
            depth += 1
        elif c in "]}":
            depth -= 1
        elif c == "," and depth == 0:
            items.append(text[start:i])
            start = i + 1
    items.append(text[start:])
    values = []
    for item in (s.strip() for s in items):
        if not item:
            continue
        values.append(_value(item))
    return values


def _value(item):
    if isinstance(item, str):
        m = _NODES.match(item)
        if m:
            return [int(m.group(1)), int(m.group(2))]
        try:
            return tomllib.loads(f"v = {item}")["v"]
        except tomllib.TOMLDecodeError:
            return item
    return item


def parse_set(text):
    """``FIELD=V1,V2,...`` -> (field, [values])."""
    field, sep, values = text.partition("=")
    field = field.strip()
    if not sep or not field:
        raise StudyError(f"--set takes FIELD=V1,V2,... (e.g. material.xi=0.5,1,2), got {text!r}")
    return field, parse_values(values)


def normalize(parameters):
    """[(field, [values]), ...] from a dict {field: values} or a list of pairs; values may be a
    list or a single value; ``"21x21"`` strings become [21, 21]. Refuses an empty sweep."""
    if isinstance(parameters, dict):
        pairs = list(parameters.items())
    elif isinstance(parameters, (list, tuple)) and all(
        isinstance(p, (list, tuple)) and len(p) == 2 for p in parameters
    ):
        pairs = [tuple(p) for p in parameters]
    else:
        raise StudyError(
            "the sweep's parameters are a dict {field: [values]} (e.g. {'material.xi': [0.5, 1, 2]}), "
            f"got {type(parameters).__name__}"
        )
    if not pairs:
        raise StudyError("an empty sweep: give at least one parameter to vary (--set FIELD=V1,V2,...)")
    out, seen = [], set()
    for field, values in pairs:
        if not isinstance(field, str) or not field:
            raise StudyError(f"a sweep field is a dotted name such as 'material.xi', got {field!r}")
        if field in seen:
            raise StudyError(f"{field} is set twice; give all its values in one --set {field}=V1,V2,...")
        seen.add(field)
        if isinstance(values, (str, bytes)) or not hasattr(values, "__iter__"):
            values = [values]
        values = [_value(v) for v in values]
        if not values:
            raise StudyError(f"an empty sweep: {field} has no values; give them as --set {field}=V1,V2,...")
        out.append((field, _plain(values, field)))
    return out


def _plain(values, field):
    """The values as JSON data (numbers, strings, booleans, lists): what the sweep folder keeps."""
    try:
        return json.loads(json.dumps(values, default=_scalar))
    except (TypeError, ValueError) as exc:
        raise StudyError(f"{field}: the values must be numbers, strings, booleans or lists of them ({exc})") from None


def _scalar(obj):
    if hasattr(obj, "item"):  # numpy scalars
        return obj.item()
    if hasattr(obj, "tolist"):
        return obj.tolist()
    raise TypeError(f"{type(obj).__name__} is not a plain value")


def points(parameters, mode="grid"):
    """The sweep's points, a list of {field: value} in order: ``grid`` every combination (the
    first field varies slowest), ``zip`` the i-th value of every field together."""
    if mode not in ("grid", "zip"):
        raise StudyError(f"mode = {mode!r} is not known; choose 'grid' (every combination) or 'zip' (values in step)")
    fields = [f for f, _ in parameters]
    if mode == "zip":
        lengths = {f: len(v) for f, v in parameters}
        if len(set(lengths.values())) > 1:
            raise StudyError(
                "a zip sweep takes the same number of values for every field, got "
                + ", ".join(f"{f}: {n}" for f, n in lengths.items())
                + "; give as many values each, or use --grid"
            )
        combos = list(zip(*(v for _, v in parameters)))
    else:
        count = 1
        for _, v in parameters:
            count *= len(v)
        if count > MAX_POINTS:
            raise StudyError(f"the grid has {count} points; at most {MAX_POINTS} are allowed")
        combos = list(itertools.product(*(v for _, v in parameters)))
    return [dict(zip(fields, c)) for c in combos]


def apply(raw, field, value):
    """A deep copy of the scenario data ``raw`` with ``field`` set to ``value``."""
    data = copy.deepcopy(raw)
    parts = field.split(".")
    node = data
    where = []
    for depth, part in enumerate(parts):
        m = _PART.match(part)
        if not m:
            raise StudyError(f"{field}: {part!r} is not a field name (names are like material.xi or loads[0].g)")
        key, index = m.group(1), m.group(2)
        last = depth == len(parts) - 1
        where.append(key)
        if not isinstance(node, dict):
            raise StudyError(f"{field}: {'.'.join(where[:-1])} is a value, not a table; it has no field {key!r}")
        if index is None:
            if last:
                node[key] = value
            else:
                node = node.setdefault(key, {})
            continue
        items = node.get(key)
        if not isinstance(items, list):
            raise StudyError(f"{field}: the scenario has no [[{key}]] entries to index")
        i = int(index)
        if i >= len(items):
            raise StudyError(
                f"{field}: the scenario has {len(items)} [[{key}]] entries ({key}[0] to {key}[{len(items) - 1}])"
            )
        where[-1] = f"{key}[{i}]"
        if last:
            items[i] = value
        else:
            node = items[i]
    return data


def scenario_of(raw, point, origin):
    """The validated scenario of one point: the base data with the point's fields set."""
    data = raw
    for field, value in point.items():
        data = apply(data, field, value)
    return Scenario.from_dict(data, origin=origin), data


def check(base, parameters, pts):
    """Validate every point; returns the points' scenario data. A point that fails names the
    value at fault when that value fails on its own too (set alone into the base scenario),
    else the whole point (values that are valid only together, such as material.model and
    material.young, are checked together)."""
    raw = base.raw
    out = []
    for point in pts:
        try:
            out.append(scenario_of(raw, point, base.source)[1])
        except ScenarioError as exc:
            for field, value in point.items():
                try:
                    scenario_of(raw, {field: value}, base.source)
                except ScenarioError as alone:
                    raise StudyError(f"sweep parameter {field} = {_show(value)}: {alone}") from None
            raise StudyError(f"sweep point {point_label(point)}: {exc}") from None
    return out


def _show(value):
    if isinstance(value, list) and len(value) == 2 and all(isinstance(v, int) for v in value):
        return f"{value[0]}x{value[1]}"
    return json.dumps(value) if not isinstance(value, str) else repr(value)


def point_label(point):
    """``material.xi=0.5, mesh.nodes=21x21``."""
    return ", ".join(f"{f}={_show(v) if not isinstance(v, str) else v}" for f, v in point.items())


def column_value(value):
    """A parameter value as a table cell: numbers and strings as they are, [N1, N2] as
    ``N1xN2``, other lists as JSON text (a column has one type)."""
    if isinstance(value, list) and len(value) == 2 and all(isinstance(v, int) for v in value):
        return _show(value)
    return json.dumps(value) if isinstance(value, (list, dict)) else value
