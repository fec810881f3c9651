"""TOML configs: parsing and validation, outside jit.

Every problem is reported as a :class:`ConfigError` naming the file and the key. Values are
converted from user units (mm, N, N/mm, N*mm/deg, deg) to SI here, once.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Literal, overload


class ConfigError(ValueError):
    """A config that cannot be used; the message names the file and the key."""


class Section:
    """A validated view of one TOML table; tracks which keys were read."""

    def __init__(self, data: dict, path: str, file: str):
        self.data = data
        self.path = path  # e.g. "[bushings.lca_front]"
        self.file = file

    # Compared and hashed by content (file, path and data), so that objects holding a config
    # as static data (a design) compile once per config text, not once per object.
    def _identity(self) -> tuple:
        import json

        return (self.file, self.path, json.dumps(self.data, sort_keys=True, default=str))

    def __eq__(self, other):
        return isinstance(other, Section) and self._identity() == other._identity()

    def __hash__(self):
        return hash(self._identity())

    def error(self, key: str | None, msg: str) -> ConfigError:
        where = self.path if key is None else f"{self.path} {key}"
        return ConfigError(f"{self.file}: {where}: {msg}")

    def check_keys(self, allowed, required=()):
        for k in self.data:
            if k not in allowed:
                hint = _close_match(k, allowed)
                raise self.error(k, "unknown key" + (f" (did you mean '{hint}'?)" if hint else ""))
        for k in required:
            if k not in self.data:
                raise self.error(k, "missing (required)")

    def has(self, key):
        return key in self.data

    @overload
    def table(self, key: str, required: Literal[True]) -> Section: ...
    @overload
    def table(self, key: str, required: bool = False) -> Section | None: ...

    def table(self, key, required=False):
        """The sub-table `key` (None when absent, unless `required`)."""
        if key not in self.data:
            if required:
                raise self.error(None, f"missing table [{self._sub(key)[1:-1]}]")
            return None
        v = self.data[key]
        if not isinstance(v, dict):
            raise self.error(key, f"expected a table, got {type(v).__name__}")
        return Section(v, self._sub(key), self.file)

    def _sub(self, key):
        base = self.path[1:-1] if self.path.startswith("[") else ""
        return f"[{base + '.' if base else ''}{key}]"

    def string(self, key, default=None, choices=None):
        if key not in self.data:
            if default is None:
                raise self.error(key, "missing (required)")
            return default
        v = self.data[key]
        if not isinstance(v, str):
            raise self.error(key, f"expected a string, got {v!r}")
        if choices is not None and v not in choices:
            raise self.error(key, f"expected one of {', '.join(map(repr, choices))}, got {v!r}")
        return v

    def boolean(self, key, default=False):
        v = self.data.get(key, default)
        if not isinstance(v, bool):
            raise self.error(key, f"expected true or false, got {v!r}")
        return v

    def number(self, key, default=None, *, min=None, positive=False, required=None):
        if key not in self.data:
            if default is None or required:
                raise self.error(key, "missing (required)")
            return float(default)
        return _number(self, key, self.data[key], min=min, positive=positive)

    def vector(self, key, n=3, *, positive=False, nonneg=False):
        if key not in self.data:
            raise self.error(key, "missing (required)")
        v = self.data[key]
        if not isinstance(v, list) or len(v) != n:
            raise self.error(key, f"expected a list of {n} numbers, got {v!r}")
        out = [_number(self, key, x) for x in v]
        if positive and any(x <= 0 for x in out):
            raise self.error(key, f"expected positive values, got {v!r}")
        if nonneg and any(x < 0 for x in out):
            raise self.error(key, f"expected values >= 0, got {v!r}")
        return out

    def curve(self, key, *, x_name="x", y_name="y"):
        """A table [[x, y], ...] with strictly increasing x, at least 2 rows."""
        v = self.data[key]
        if (
            not isinstance(v, list)
            or len(v) < 2
            or not all(isinstance(r, list) and len(r) == 2 for r in v)
        ):
            raise self.error(key, f"expected a table [[{x_name}, {y_name}], ...] of >= 2 rows")
        xs = [_number(self, key, r[0]) for r in v]
        ys = [_number(self, key, r[1]) for r in v]
        if any(b <= a for a, b in zip(xs, xs[1:])):
            raise self.error(key, f"{x_name} values must be strictly increasing")
        return xs, ys


def _number(sec: Section, key, v, *, min=None, positive=False):
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise sec.error(key, f"expected a number, got {v!r}")
    v = float(v)
    if not math.isfinite(v):
        raise sec.error(key, f"expected a finite number, got {v!r}")
    if positive and v <= 0:
        raise sec.error(key, f"expected a positive number, got {v:g}")
    if min is not None and v < min:
        raise sec.error(key, f"expected a number >= {min:g}, got {v:g}")
    return v


def _close_match(key, allowed):
    import difflib

    m = difflib.get_close_matches(key, list(allowed), n=1, cutoff=0.6)
    return m[0] if m else None


def read_toml(path) -> Section:
    path = Path(path)
    file = str(path)
    if not path.is_file():
        raise ConfigError(f"{file}: no such file")
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{file}: not valid TOML: {exc}") from None
    return Section(data, "", file)
