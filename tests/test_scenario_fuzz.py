"""Property-based: random and mutated scenario files never make the loader or ``build()`` raise
anything but the documented errors (cosserat_fem.errors.CosseratError and its subclasses)."""

import copy
import os
import tempfile
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cosserat_fem import CosseratError
from cosserat_fem.scenarios import Scenario, builtin_names, builtin_text, load_scenario

BUILTINS = {name: tomllib.loads(builtin_text(name)) for name in builtin_names()}
KEYS = sorted(
    {"size", "nodes", "origin", "eta", "xi", "phi", "model", "young", "poisson", "thickness", "mass", "damping"}
    | {"type", "where", "components", "g", "k", "velocity", "force", "magnitude", "traction", "ramp", "until"}
    | {"all", "disk", "box", "edge", "points", "center", "radius", "a1", "a2", "t_end", "dt", "every", "static"}
)
#: examples per property: 100 in the default run (the suite's time), more with COSSERAT_FUZZ=N
EXAMPLES = int(os.environ.get("COSSERAT_FUZZ", "100"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, database=None, suppress_health_check=list(HealthCheck))

numbers = st.one_of(
    st.integers(-(10**6), 10**6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, 1, 2, -1, 0.0, 1e-300, 1e300, 0.5, 3]),
)
scalars = st.one_of(numbers, st.booleans(), st.text(max_size=8), st.sampled_from(["a1_min", "pin", "z", "paper"]))
values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.sampled_from(KEYS) | st.text(max_size=5), inner, max_size=3)
    ),
    max_leaves=8,
)


def _paths(node, prefix=()):
    """Every (container, key) pair in a nested dict/list."""
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for key, child in items:
        yield prefix + (key,)
        yield from _paths(child, prefix + (key,))


def _parent(data, path):
    node = data
    for key in path[:-1]:
        node = node[key]
    return node


@st.composite
def mutated(draw):
    """A built-in scenario with 1 to 4 random edits: a number changed (often), a value replaced, a
    key deleted or added, a list entry duplicated."""
    data = copy.deepcopy(BUILTINS[draw(st.sampled_from(sorted(BUILTINS)))])
    for _ in range(draw(st.integers(1, 4))):
        paths = list(_paths(data))
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = _parent(data, path)
        action = draw(st.sampled_from(["number"] * 4 + ["replace", "replace", "delete", "add", "duplicate"]))
        if action == "number":  # keeps the type, so that more files get as far as build()
            if isinstance(parent[path[-1]], (int, float)) and not isinstance(parent[path[-1]], bool):
                parent[path[-1]] = draw(numbers)
        elif action == "replace":
            parent[path[-1]] = draw(values)
        elif action == "delete":
            parent.pop(path[-1])
        elif action == "add" and isinstance(parent, dict):
            parent[draw(st.sampled_from(KEYS) | st.text(max_size=6))] = draw(values)
        elif action == "duplicate" and isinstance(parent, list):
            parent.append(copy.deepcopy(parent[path[-1]]))
    return data


def _load_and_build(data):
    try:
        scenario = Scenario.from_dict(data, origin="fuzz.toml")
        scenario.build(nodes=(3, 3))
    except CosseratError:
        pass


@FUZZ
@given(mutated())
def test_mutated_scenarios_raise_only_documented_errors(data):
    with np.errstate(all="ignore"):
        _load_and_build(data)


@FUZZ
@given(st.dictionaries(st.sampled_from(sorted(BUILTINS["tablecloth"])) | st.text(max_size=6), values, max_size=6))
def test_random_tables_raise_only_documented_errors(data):
    _load_and_build(data)


@settings(FUZZ, max_examples=max(1, 3 * EXAMPLES // 10))  # each damaged file that still parses builds a shell: slower
@given(st.sampled_from(builtin_names()), st.data())
def test_mutated_toml_text_raises_only_documented_errors(name, data):
    """Character-level damage to a file: cut, insert, or replace a span."""
    text = builtin_text(name)
    for _ in range(data.draw(st.integers(1, 3))):
        i = data.draw(st.integers(0, len(text)))
        j = data.draw(st.integers(i, min(len(text), i + 40)))
        text = text[:i] + data.draw(st.text(st.sampled_from('[]{}=",.0123456789-e \nabcxyz'), max_size=12)) + text[j:]
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "damaged.toml"
        path.write_text(text)
        try:
            load_scenario(path).build(nodes=(3, 3))
        except CosseratError:
            pass


@pytest.mark.parametrize(
    "annulus, size, says",
    [
        ({"inner": 0.09, "outer": 0.15}, 6.864452411907917e-221, "use a larger size"),  # divided by 0 once
        ({"inner": 0.09, "outer": 1.3407807929942597e154}, 0.015, "use a larger size"),  # overflowed once
        ({"inner": 6.864452411907917e-221, "outer": 0.15}, 0.015, "Triangle could not mesh it"),  # Triangle's RuntimeError
    ],
)
def test_the_shapes_hypothesis_found_raise_a_scenario_error(annulus, size, says):
    """Examples found by the fuzz test above (CI, 2026-12-18): a mesh size of 1e-221, an annulus
    of radius 1e154 and one with a hole of radius 1e-221 were a ZeroDivisionError, an OverflowError
    and Triangle's RuntimeError; each is now a ScenarioError that names the fix."""
    data = tomllib.loads(builtin_text("cusick"))
    data["mesh"] = {"shape": {"annulus": annulus, "size": size}}
    with pytest.raises(CosseratError, match=says):
        Scenario.from_dict(data, origin="fuzz.toml").build()
