"""A small TOML writer for the configs jaxsusp reads (tables, arrays of tables, numbers,
strings, booleans and nested lists of numbers). ``tomllib.loads(dumps(d)) == d``."""

from __future__ import annotations

import json
import math
import re

_BARE = re.compile(r"^[A-Za-z0-9_-]+$")


def _key(k: str) -> str:
    return k if _BARE.match(k) else json.dumps(k)


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"cannot write a non-finite number ({v!r}) to a config")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):  # inline table (only inside lists)
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _is_aot(v) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def _table(lines: list, d: dict, prefix: tuple):
    for k, v in d.items():
        if not isinstance(v, dict) and not _is_aot(v):
            lines.append(f"{_key(k)} = {_value(v)}")
    for k, v in d.items():
        path = ".".join(_key(p) for p in prefix + (k,))
        if isinstance(v, dict):
            scalars = any(not isinstance(x, dict) and not _is_aot(x) for x in v.values())
            if scalars or not v:
                lines.extend(["", f"[{path}]"])
            _table(lines, v, prefix + (k,))
        elif _is_aot(v):
            for item in v:
                lines.extend(["", f"[[{path}]]"])
                _table(lines, item, prefix + (k,))


def dumps(data: dict, header: str = "") -> str:
    """TOML text for `data`; `header` lines are written first as comments."""
    lines = [("# " + h).rstrip() for h in header.splitlines()] if header else []
    if lines:
        lines.append("")
    _table(lines, data, ())
    return "\n".join(lines).lstrip("\n") + "\n"
