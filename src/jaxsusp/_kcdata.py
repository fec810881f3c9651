"""Measured K&C rig data: the mapping table (TOML) and its CSV files, read and checked.

A mapping file lists the rig's tests, one ``[[test]]`` each: the CSV file, the jaxsusp load
case it is (any ``[[loadcase]]`` key but ``name``, ``range``, ``steps`` and ``values``; the
steps are the file's input column), the input column with its unit, and the channels, one
``[[test.channel]]`` each: the file's column and unit, the jaxsusp output it measures, the
wheel, the rig's repeatability (one standard deviation, in the column's unit) and whether the
channel's zero is the rig's own (``offset = true``: a constant offset is removed, i.e.
fitted). See the docs, ``docs/guides/fitting.md``.

Config layer only: nothing here imports the solver.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
from pathlib import Path

import numpy as np

from ._config import ConfigError, Section, _close_match, read_text, read_toml
from ._loadcase_config import parse_case
from ._loadcases import INPUTS, LoadCase
from ._outputs import BY_KEY

# Units a column may be given in, per quantity, with the factor to jaxsusp's unit (the first).
UNITS = {
    "length": {"mm": 1.0, "m": 1e3, "cm": 10.0, "in": 25.4},
    "angle": {"deg": 1.0, "rad": 180.0 / math.pi, "mrad": 0.18 / math.pi, "arcmin": 1.0 / 60.0},
    "force": {"N": 1.0, "kN": 1e3, "daN": 10.0, "lbf": 4.4482216152605},
    "moment": {
        "N*m": 1.0,
        "N·m": 1.0,
        "Nm": 1.0,
        "N*mm": 1e-3,
        "kN*m": 1e3,
        "lbf*ft": 1.3558179483314004,
    },
    "stiffness": {"N/mm": 1.0, "N/m": 1e-3, "kN/m": 1.0, "kN/mm": 1e3, "lbf/in": 0.17512685},
}
# jaxsusp's unit of an output or input -> its quantity.
QUANTITY = {"mm": "length", "deg": "angle", "N": "force", "N·m": "moment", "N/mm": "stiffness"}
# The swept input's quantity per load-case type (its unit: the first of UNITS[quantity]).
INPUT_QUANTITY = {
    "parallel_travel": "length",
    "opposite_travel": "length",
    "single_travel": "length",
    "braking": "force",
    "traction": "force",
    "lateral": "force",
    "aligning_torque": "moment",
    "vertical_force": "force",
}
NOT_FITTED = {
    "roll_vertical_force": "its wheel heights come from an outer iteration the batched fit "
    "does not run; measure roll as an opposite_travel test",
    "steering": "a steering sweep is not a fit test yet; fit the toe and camber of the other tests",
}
TEST_KEYS = (
    "name",
    "file",
    "type",
    "input",
    "channel",
    "simulate",
    "side",
    "wheel_travel",
    "rack_travel",
    "steering_wheel_angle",
    "wheels",
    "loads",
)
CHANNEL_KEYS = ("column", "unit", "output", "side", "sigma", "offset")


@dataclasses.dataclass(frozen=True)
class Channel:
    """One measured channel: its column, the output it measures and its weight."""

    column: str
    unit: str
    factor: float  # column unit -> jaxsusp unit
    output: str
    group: str  # "side", "axle" or "rack"
    side: str | None  # "left" / "right" for side outputs
    sigma: float | None  # 1-sigma repeatability in jaxsusp units; None: weighted by range
    offset: bool

    @property
    def label(self) -> str:
        o = BY_KEY[self.output]
        who = f" {self.side}" if self.side else ""
        return f"{o.short or o.key}{who} [{o.unit}]"


@dataclasses.dataclass(frozen=True)
class Test:
    """One rig test: the load case at the file's input values and its channels."""

    name: str
    file: str  # as given (relative to the mapping file)
    path: str  # resolved
    case: LoadCase
    input_column: str
    input_unit: str
    channels: tuple
    simulate: tuple | None  # (start, stop, steps) for --simulate
    data: dict | None  # column -> (n,) values in jaxsusp units (None: no file read)


@dataclasses.dataclass(frozen=True)
class KCData:
    """A mapping file and its tests."""

    file: str
    tests: tuple

    @property
    def n_points(self) -> int:
        return sum(t.case.n * len(t.channels) for t in self.tests)


def _unit(sec: Section, key: str, quantity: str) -> tuple:
    """(unit, factor) of ``sec[key]``, which must be a unit of `quantity`."""
    units = UNITS[quantity]
    unit = sec.string(key, default=next(iter(units)))
    if unit not in units:
        hint = _close_match(unit, list(units))
        raise sec.error(
            key,
            f"unknown {quantity} unit {unit!r}"
            + (f" (did you mean {hint!r}?)" if hint else "")
            + f"; expected one of {', '.join(units)}",
        )
    return unit, units[unit]


def _channel(sec: Section, steered: bool | None) -> Channel:
    sec.check_keys(CHANNEL_KEYS, required=("column", "output"))
    column = sec.string("column")
    key = sec.string("output")
    out = BY_KEY.get(key)
    if out is None:
        hint = _close_match(key, list(BY_KEY))
        raise sec.error(
            "output",
            f"unknown output {key!r}" + (f" (did you mean {hint!r}?)" if hint else ""),
        )
    if steered is False:
        from ._outputs import STEERED_ONLY

        if key in STEERED_ONLY:
            raise sec.error("output", f"{key!r} is not defined for an unsteered axle")
    if out.sweep_only:
        raise sec.error("output", f"{key!r} is a slope along a sweep, not a value at each step")
    quantity = QUANTITY.get(out.unit)
    if quantity is None:
        unit = sec.string("unit", default=out.unit)
        if unit != out.unit:
            raise sec.error("unit", f"{key} is given in {out.unit} only, got {unit!r}")
        factor = 1.0
    else:
        unit, factor = _unit(sec, "unit", quantity)
    side = None
    if out.group == "side":
        if not sec.has("side"):
            raise sec.error("side", f"missing: which wheel {key} is measured at, left or right")
        side = sec.string("side", choices=("left", "right"))
    elif sec.has("side"):
        raise sec.error("side", f"{key} is a value of the {out.group}, not of one wheel")
    sigma = None
    if sec.has("sigma"):
        sigma = sec.number("sigma", positive=True) * factor
    return Channel(column, unit, factor, key, out.group, side, sigma, sec.boolean("offset", False))


def read_mapping(path, steered: bool | None = None, *, read_files: bool = True) -> KCData:
    """A mapping file (or a folder holding ``knc.toml``) and, with `read_files`, its CSVs."""
    path = Path(path)
    if path.is_dir():
        path = path / "knc.toml"
    cfg = read_toml(path)
    cfg.check_keys(("test", "description"))
    raw = cfg.data.get("test")
    if not isinstance(raw, list) or not raw or not all(isinstance(t, dict) for t in raw):
        raise cfg.error("test", "expected one or more [[test]] tables")
    tests: list[Test] = []
    names: set = set()
    for i, data in enumerate(raw):
        sec = Section(data, f"[[test]] #{i + 1}", cfg.file)
        sec.check_keys(TEST_KEYS, required=("name", "file", "type", "input", "channel"))
        name = sec.string("name")
        sec.path = f"[[test]] '{name}'"
        if name in names:
            raise sec.error("name", f"duplicate test name {name!r}")
        names.add(name)
        typ = sec.string("type")
        if typ in NOT_FITTED:
            raise sec.error("type", f"a {typ} test cannot be fitted: {NOT_FITTED[typ]}")
        if typ not in INPUT_QUANTITY:
            hint = _close_match(typ, list(INPUT_QUANTITY))
            raise sec.error(
                "type",
                f"unknown test type {typ!r}"
                + (f" (did you mean {hint!r}?)" if hint else "")
                + f"; expected one of {', '.join(INPUT_QUANTITY)}",
            )
        isec = sec.table("input", required=True)
        isec.check_keys(("column", "unit"), required=("column",))
        in_col = isec.string("column")
        in_unit, in_factor = _unit(isec, "unit", INPUT_QUANTITY[typ])
        chans = data["channel"]
        if not isinstance(chans, list) or not chans or not all(isinstance(c, dict) for c in chans):
            raise sec.error("channel", "expected one or more [[test.channel]] tables")
        channels = []
        for k, c in enumerate(chans):
            ch = _channel(Section(c, f"[[test]] '{name}' channel #{k + 1}", cfg.file), steered)
            channels.append(ch)
        cols = [c.column for c in channels] + [in_col]
        for c in cols:
            if cols.count(c) > 1:
                raise sec.error("channel", f"column {c!r} is named twice")
        sim = None
        if sec.has("simulate"):
            ssec = sec.table("simulate", required=True)
            ssec.check_keys(("range", "steps"), required=("range", "steps"))
            a, b = ssec.vector("range", 2)
            steps = ssec.data["steps"]
            if isinstance(steps, bool) or not isinstance(steps, int) or steps < 2:
                raise ssec.error("steps", f"expected an integer >= 2, got {steps!r}")
            sim = (a * in_factor, b * in_factor, steps)
        file = sec.string("file")
        fpath = (Path(cfg.file).parent / file).resolve()
        if any(fpath == Path(t.path) for t in tests):
            raise sec.error("file", f"{file!r} is the file of another test (one file per test)")
        table = None
        if read_files:
            table = read_csv(fpath, cols, where=f"{cfg.file}: [[test]] '{name}'")
            x = table[in_col] * in_factor
            for c in channels:
                table[c.column] = table[c.column] * c.factor
            table[in_col] = x
            _check_sorted(str(fpath), in_col, x)
            values = tuple(x.tolist())
        elif sim is not None:
            values = tuple(np.linspace(sim[0], sim[1], sim[2]).tolist())
        else:
            raise sec.error("simulate", "missing: give simulate = {range, steps} to simulate")
        case_data = {
            k: v
            for k, v in data.items()
            if k not in ("name", "file", "input", "channel", "simulate")
        }
        case_data.update(name=name, values=list(values))
        case = parse_case(Section(case_data, f"[[test]] '{name}'", cfg.file))
        # (parse_case checked the load-case keys and named this test in its messages)
        tests.append(
            Test(name, file, str(fpath), case, in_col, in_unit, tuple(channels), sim, table)
        )
    return KCData(cfg.file, tuple(tests))


def _check_sorted(file: str, column: str, x: np.ndarray):
    d = np.diff(x)
    if np.all(d > 0) or np.all(d < 0):
        return
    up = x[-1] > x[0]
    k = int(np.flatnonzero((d <= 0) if up else (d >= 0))[0])
    raise ConfigError(
        f"{file}: column {column!r} (the test's input) is not strictly "
        f"{'increasing' if up else 'decreasing'}: data row {k + 2} ({x[k + 1]:g}) after data "
        f"row {k + 1} ({x[k]:g}); give one sweep in one direction per file (split a loop into "
        "two tests)"
    )


def read_csv(path, columns, where: str = "") -> dict:
    """The named columns of a CSV file (header row first; lines starting with ``#`` are
    comments) as float arrays; a :class:`ConfigError` naming the file, the column and the row
    for a missing column, an empty or non-numeric cell, NaN or infinity."""
    path = Path(path)
    file = str(path)
    try:
        text = read_text(path, "CSV")
    except ConfigError as exc:
        raise ConfigError(f"{exc} (named by {where})" if where else str(exc)) from None
    lines = [(n + 1, ln) for n, ln in enumerate(text.splitlines()) if not ln.startswith("#")]
    lines = [(n, ln) for n, ln in lines if ln.strip()]
    if not lines:
        raise ConfigError(f"{file}: no header row")
    rows = list(csv.reader(io.StringIO("\n".join(ln for _, ln in lines))))
    header = [h.strip() for h in rows[0]]
    for h in header:
        if header.count(h) > 1 and h in columns:
            raise ConfigError(f"{file}: the header names column {h!r} {header.count(h)} times")
    out = {}
    for c in columns:
        if c not in header:
            hint = _close_match(c, header)
            raise ConfigError(
                f"{file}: no column {c!r}"
                + (f" (did you mean {hint!r}?)" if hint else "")
                + f"; the file has {', '.join(header)}"
            )
    body = rows[1:]
    if len(body) < 2:
        raise ConfigError(f"{file}: {len(body)} data row(s); a test needs at least 2")
    for c in columns:
        j = header.index(c)
        vals = []
        for (lineno, _), row in zip(lines[1:], body):
            cell = row[j].strip() if j < len(row) else ""
            try:
                v = float(cell)
            except ValueError:
                what = "an empty cell" if not cell else f"{cell!r} is not a number"
                raise ConfigError(f"{file}: line {lineno}, column {c!r}: {what}") from None
            if not math.isfinite(v):
                raise ConfigError(
                    f"{file}: line {lineno}, column {c!r}: {cell} (drop the row or fill it in)"
                )
            vals.append(v)
        out[c] = np.asarray(vals)
    return out


def input_label(test: Test) -> str:
    return f"{INPUTS[test.case.type][0]}"


__all__ = ["KCData", "Test", "Channel", "read_mapping", "read_kc_data", "read_csv", "UNITS"]

read_kc_data = read_mapping
