"""TOML configs: parsing and validation, outside jit.

Every problem is reported as a :class:`ConfigError` naming the file and the key. Values are
converted from user units (mm, N, N/mm, N*mm/deg, deg) to SI here, once.
"""

from __future__ import annotations

import contextlib
import contextvars
import math
import tomllib
from pathlib import Path
from typing import Literal, overload


class ConfigError(ValueError):
    """A config that cannot be used; the message names the file and the key."""


class InputError(ValueError, TypeError):
    """A bad argument of the Python API (:func:`jaxsusp.loadcase`, :class:`jaxsusp.Loads`,
    :func:`jaxsusp.sweep`, ...); the message names the function, the argument and what was
    expected. Caught by ``except ValueError`` and by ``except TypeError`` alike."""


# The reads of every Section while :func:`recording` is active (the docs' config reference
# is generated from them); None otherwise.
_READS: contextvars.ContextVar[list | None] = contextvars.ContextVar("_READS", default=None)


@contextlib.contextmanager
def recording():
    """Record every key a config parser checks or reads, with its kind, default and range:
    ``with recording() as reads: load(path)``; `reads` is a list of dicts (``path``,
    ``what``, ``key`` and what the call checked)."""
    reads: list = []
    token = _READS.set(reads)
    try:
        yield reads
    finally:
        _READS.reset(token)


def _record(sec, what, key=None, **details):
    reads = _READS.get()
    if reads is not None:
        reads.append({"file": sec.file, "path": sec.path, "what": what, "key": key, **details})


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
        where = self.path if key is None else f"{self.path} {key}".lstrip()
        return ConfigError(f"{self.file}: {where}: {msg}")

    def check_keys(self, allowed, required=()):
        _record(self, "keys", allowed=tuple(allowed), required=tuple(required))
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
        _record(self, "table", key, required=required)
        if key not in self.data:
            if required:
                raise self.error(None, f"missing table [{self._sub(key)[1:-1]}]")
            return None
        v = self.data[key]
        if not isinstance(v, dict):
            raise self.error(key, f"expected a table, got {type(v).__name__}")
        return Section(v, self._sub(key), self.file)

    def _sub(self, key):
        if self.path.startswith("[[") or self.path.count("[") > 1 or " " in self.path:
            return f"{self.path} [{key}]"  # in an array of tables: "[[loadcase]] 'a' [loads]"
        base = self.path[1:-1] if self.path.startswith("[") else ""
        return f"[{base + '.' if base else ''}{key}]"

    def string(self, key, default=None, choices=None):
        _record(self, "string", key, default=default, choices=choices and tuple(choices))
        if key not in self.data:
            if default is None:
                raise self.error(key, "missing (required)")
            return default
        v = self.data[key]
        if not isinstance(v, str):
            raise self.error(key, f"expected a string, got {v!r}")
        if choices is not None and v not in choices:
            hint = _close_match(v, choices)
            raise self.error(
                key,
                f"expected one of {', '.join(map(repr, choices))}, got {v!r}"
                + (f" (did you mean {hint!r}?)" if hint else ""),
            )
        return v

    def boolean(self, key, default=False):
        _record(self, "boolean", key, default=default)
        v = self.data.get(key, default)
        if not isinstance(v, bool):
            raise self.error(key, f"expected true or false, got {v!r}")
        return v

    def number(self, key, default=None, *, min=None, positive=False, required=None):
        _record(self, "number", key, default=default, min=min, positive=positive)
        if key not in self.data:
            if default is None or required:
                raise self.error(key, "missing (required)")
            return float(default)
        return _number(self, key, self.data[key], min=min, positive=positive)

    def vector(self, key, n=3, *, positive=False, nonneg=False):
        _record(self, "vector", key, n=n, positive=positive, nonneg=nonneg)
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
        _record(self, "curve", key, x=x_name, y=y_name)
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


def shown(value, limit: int = 80) -> str:
    """`value`'s repr on one line, shortened to `limit` characters, for a message."""
    text = " ".join(repr(value).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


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


# A config or Chrono file larger than this is not one (the shipped ones are a few kB).
MAX_FILE_BYTES = 16 * 2**20


def read_text(path, kind: str = "TOML") -> str:
    """The text of a user's input file (`kind`: what it should hold, for the messages), or a
    :class:`ConfigError` naming the file and what is wrong with it: missing, a folder, not a
    regular file, unreadable, empty, too large, binary, UTF-16/32 or otherwise not UTF-8.
    A UTF-8 byte-order mark is dropped."""
    path = Path(path)
    file = str(path)
    try:
        st = path.stat()
    except FileNotFoundError:
        raise ConfigError(f"{file}: no such file") from None
    except NotADirectoryError:
        raise ConfigError(f"{file}: no such file (a folder in the path is a file)") from None
    except PermissionError:
        raise ConfigError(f"{file}: cannot be read (permission denied)") from None
    except OSError as exc:
        raise ConfigError(f"{file}: cannot be read ({exc.strerror or exc})") from None
    if path.is_dir():
        raise ConfigError(f"{file}: is a folder, not a {kind} file")
    if not path.is_file():
        raise ConfigError(f"{file}: not a regular file (a {kind} file was expected)")
    if st.st_size > MAX_FILE_BYTES:
        raise ConfigError(
            f"{file}: {st.st_size / 2**20:.0f} MB is too large for a {kind} file "
            f"(at most {MAX_FILE_BYTES // 2**20} MB)"
        )
    try:
        raw = path.read_bytes()
    except PermissionError:
        raise ConfigError(f"{file}: cannot be read (permission denied)") from None
    except OSError as exc:
        raise ConfigError(f"{file}: cannot be read ({exc.strerror or exc})") from None
    return decode_text(raw, file, kind)


def _utf16_without_bom(raw: bytes) -> bool:
    """Whether `raw` reads as UTF-16 text without a byte-order mark: one byte of each pair
    mostly zero (Latin text), the other almost never, and the decoded text printable."""
    n = len(raw) // 2 * 2
    if n < 4:
        return False
    for enc, hi, lo in (
        ("utf-16-le", raw[1:n:2], raw[0:n:2]),
        ("utf-16-be", raw[0:n:2], raw[1:n:2]),
    ):
        if hi.count(0) < 0.5 * len(hi) or lo.count(0) > 0.05 * len(lo):
            continue
        try:
            text = raw[:n].decode(enc)
        except UnicodeDecodeError:
            continue
        if sum(ch.isprintable() or ch in "\t\r\n" for ch in text) >= 0.95 * len(text):
            return True
    return False


def decode_text(raw: bytes, file: str, kind: str = "TOML") -> str:
    """`raw` as UTF-8 text, or a :class:`ConfigError` saying what the bytes look like."""
    if raw.startswith((b"\xff\xfe\x00\x00", b"\x00\x00\xfe\xff")):
        raise ConfigError(f"{file}: not UTF-8 text (looks like UTF-32: save it as UTF-8)")
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")) or _utf16_without_bom(raw):
        raise ConfigError(f"{file}: not UTF-8 text (looks like UTF-16: save it as UTF-8)")
    if raw.startswith(b"\xef\xbb\xbf"):  # UTF-8 with a byte-order mark (Windows editors)
        raw = raw[3:]
    if not raw.strip():
        raise ConfigError(f"{file}: the file is empty (a {kind} file was expected)")
    controls = sum(raw.count(bytes([c])) for c in range(32) if c not in (9, 10, 12, 13))
    if b"\x00" in raw or controls > 0.05 * len(raw):
        raise ConfigError(f"{file}: a binary file, not {kind} text")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        col = exc.start - (raw.rfind(b"\n", 0, exc.start) + 1) + 1
        raise ConfigError(
            f"{file}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at line {line}, column "
            f"{col}; save it as UTF-8)"
        ) from None


def read_toml(path) -> Section:
    """A TOML config as a :class:`Section`; every problem with the file is a
    :class:`ConfigError` naming it (see :func:`read_text`)."""
    path = Path(path)
    file = str(path)
    text = read_text(path, "TOML")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{file}: not valid TOML: {exc}") from None
    except RecursionError:
        raise ConfigError(f"{file}: not valid TOML: nested too deeply") from None
    return Section(data, "", file)
