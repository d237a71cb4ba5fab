"""Validation of scenario files: every field is checked, errors name the field and what is
allowed (with a "did you mean" for misspelled keys)."""

from __future__ import annotations

import difflib
import math
import numbers

from ..errors import ScenarioError

__all__ = ["Fields"]


class Fields:
    """A view of one TOML table that hands out checked values and refuses unknown keys.

    path: dotted name of the table for messages ("loads[2]"); data: the dict; allowed: the keys
    this table may hold.
    """

    def __init__(self, path, data, allowed):
        self.path = path
        if not isinstance(data, dict):
            raise ScenarioError(f"{path} must be a table (key = value pairs), got {type(data).__name__}")
        self.data = data
        unknown = [k for k in data if k not in allowed]
        if unknown:
            key = unknown[0]
            close = difflib.get_close_matches(key, list(allowed), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else "."
            raise ScenarioError(f"{self._name(key)}: unknown key{hint} Allowed keys: {', '.join(sorted(allowed))}")

    def _name(self, key):
        return f"{self.path}.{key}" if self.path else key

    def has(self, key):
        return key in self.data

    def _get(self, key, default, required):
        if key not in self.data:
            if required:
                raise ScenarioError(f"{self._name(key)} is missing (required)")
            return default, False
        return self.data[key], True

    def number(self, key, default=None, *, required=False, low=None, high=None, low_open=False, integer=False):
        value, given = self._get(key, default, required)
        if not given:
            return value
        kind = "an integer" if integer else "a number"
        if (
            isinstance(value, bool)
            or not isinstance(value, numbers.Real)
            or (integer and not float(value).is_integer())
        ):
            raise ScenarioError(f"{self._name(key)} must be {kind}, got {value!r}")
        value = int(value) if integer else float(value)
        if not math.isfinite(value):
            raise ScenarioError(f"{self._name(key)} must be finite, got {value!r}")
        if low is not None and (value < low or (low_open and value == low)):
            raise ScenarioError(f"{self._name(key)} must be {'>' if low_open else '>='} {low}, got {value!r}")
        if high is not None and value > high:
            raise ScenarioError(f"{self._name(key)} must be <= {high}, got {value!r}")
        return value

    def vector(self, key, length, default=None, *, required=False, positive=False, integer=False):
        value, given = self._get(key, default, required)
        if not given:
            return value
        if not isinstance(value, list) or len(value) != length:
            raise ScenarioError(f"{self._name(key)} must be a list of {length} numbers, got {value!r}")
        out = []
        for i, v in enumerate(value):
            if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v):
                raise ScenarioError(f"{self._name(key)}[{i}] must be a finite number, got {v!r}")
            if integer and not float(v).is_integer():
                raise ScenarioError(f"{self._name(key)}[{i}] must be an integer, got {v!r}")
            if positive and v <= 0:
                raise ScenarioError(f"{self._name(key)}[{i}] must be > 0, got {v!r}")
            out.append(int(v) if integer else float(v))
        return out

    def scalar_or_triple(self, key, default=None, *, required=False):
        value, given = self._get(key, default, required)
        if not given:
            return value
        if isinstance(value, list):
            return self.vector(key, 3)
        return self.number(key)

    def choice(self, key, options, default=None, *, required=False):
        value, given = self._get(key, default, required)
        if not given:
            return value
        # the same type too: 1 == True, and a bool has no len() for difflib
        if not any(type(value) is type(o) and value == o for o in options):
            hint = did_you_mean(value, options)
            raise ScenarioError(
                f"{self._name(key)} = {value!r} is not allowed{hint}; choose one of {', '.join(map(_toml, options))}"
            )
        return value

    def text(self, key, default=None, *, required=False):
        value, given = self._get(key, default, required)
        if given and not isinstance(value, str):
            raise ScenarioError(f"{self._name(key)} must be a string, got {value!r}")
        return value

    def table(self, key, allowed, *, required=False):
        value, given = self._get(key, {}, required)
        return Fields(self._name(key), value, allowed)

    def tables(self, key, *, required=False):
        value, given = self._get(key, [], required)
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise ScenarioError(f"{self._name(key)} must be an array of tables ([[{key}]] blocks), got {value!r}")
        return value


def _toml(value):
    """A value as a scenario file writes it (true, not True)."""
    return str(value).lower() if isinstance(value, bool) else repr(value) if isinstance(value, str) else str(value)


def did_you_mean(value, options):
    """' (did you mean 'x'?)' for the option closest to a mistyped value, or ''."""
    close = difflib.get_close_matches(str(value), [str(o) for o in options], n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""
