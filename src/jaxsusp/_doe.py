"""Design of experiments over the ``[optimize]`` design variables: sampled, batched, sharded.

A study draws ``samples`` points of the unit cube (scrambled Sobol', Latin hypercube or plain
uniform, seeded) and reads each as the optimiser's ``z``: hardpoints uniform between their
bounds, rates and curve scales log-uniform. Every sample is swept over the problem's load cases
(the targets' cases, as in the optimiser) and reduced to one row: the design variables, each
target's worst value and margin, each constraint's violation and the solver status.

Batches of samples run as one compiled function: ``jax.vmap`` over the samples of a device,
``jax.shard_map`` over a one-axis mesh of every JAX device (all processes' devices once
``jax.distributed`` is initialised). Samples are independent, so each device runs its own
batched Newton iterations; no collective is needed until the rows are gathered. A sample whose
equilibrium fails at some step keeps its row, with the failing load case, step and residual as
its status; the other samples of its batch are unaffected (``vmap`` masks finished lanes).

Rows go to disk one batch at a time (a chunk file, written to a temporary name and renamed, so
a chunk is either whole or absent). The samples done are read back from the chunks, so an
interrupted study resumes at the first sample not written, with any batch size or device
count, and no sample is lost or repeated.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import re
import warnings
from pathlib import Path
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._config import ConfigError, Section
from ._equilibrium import RESOLVABLE_RATE
from ._files import replacing, save_npz, sha256, write_json
from ._xla import plain_jit

METHODS = ("sobol", "lhs", "random")
FORMATS = ("csv", "parquet")
DOE_KEYS = ("samples", "method", "seed", "batch", "format", "curves")
# Methods whose first n points do not depend on how many are drawn: a study can be extended.
PREFIX_STABLE = ("sobol", "random")
STUDY_VERSION = 1


@dataclasses.dataclass(frozen=True)
class DoeSettings:
    samples: int = 256
    method: str = "sobol"
    seed: int = 0
    batch: int = 8  # samples per device per batch
    format: str = "csv"
    curves: bool = False


def _int(sec: Section, key: str, default: int, lo: int) -> int:
    v = sec.data.get(key, default)
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        raise sec.error(key, f"expected an integer >= {lo}, got {v!r}")
    return v


def parse_doe(cfg: Section) -> DoeSettings:
    """The optional ``[doe]`` table (defaults where absent)."""
    d = DoeSettings()
    sec = cfg.table("doe")
    if sec is None:
        return d
    sec.check_keys(DOE_KEYS)
    return DoeSettings(
        samples=_int(sec, "samples", d.samples, 1),
        method=sec.string("method", default=d.method, choices=METHODS),
        seed=_int(sec, "seed", d.seed, 0),
        batch=_int(sec, "batch", d.batch, 1),
        format=sec.string("format", default=d.format, choices=FORMATS),
        curves=sec.boolean("curves", d.curves),
    )


def unit_samples(method: str, dims: int, n: int, seed: int) -> np.ndarray:
    """(n, dims) points in [0, 1): the first n of the seeded sequence.

    ``sobol``: scrambled Sobol' (scipy.stats.qmc), best balanced at powers of two;
    ``lhs``: Latin hypercube (one point per 1/n stratum of every variable: depends on n);
    ``random``: independent uniform.
    """
    if method == "random":
        return np.random.default_rng(seed).random((n, dims))
    from scipy.stats import qmc

    if method == "sobol":
        eng = qmc.Sobol(dims, scramble=True, rng=np.random.default_rng(seed))
        with warnings.catch_warnings():
            # Balance is best at 2^m points; any n is still a valid prefix of the sequence.
            warnings.filterwarnings("ignore", message=".*balance properties.*")
            return eng.random(n)
    if method == "lhs":
        return qmc.LatinHypercube(dims, rng=np.random.default_rng(seed)).random(n)
    raise ValueError(f"unknown sampling method {method!r}")


# --------------------------------------------------------------------------- labels


def target_labels(problem) -> list:
    """A unique, readable label per target: value, side, load case and range."""
    out = []
    for t in problem.targets:
        lab = t.label
        if t.range is not None:
            lab += f" in [{t.range[0]:g}, {t.range[1]:g}]"
        out.append(lab)
    for n, lab in enumerate(list(out)):
        if out.count(lab) > 1:
            out[n] = f"{lab} #{n + 1}"
    return out


def columns(problem, design) -> list:
    """The row columns, in order."""
    cols = ["sample", "status", "objective", "targets_met", "all_met"]
    cols += [f"x:{v.name} [{v.unit}]" for v in design.variables]
    for lab in target_labels(problem):
        cols += [f"worst:{lab}", f"margin:{lab}", f"met:{lab}"]
    cols += [f"violation:{c}" for c in problem.constraint_names]
    return cols


# --------------------------------------------------------------------------- evaluation


def _sample(problem, curves: bool, plain: bool, z, params):
    f, aux = problem.objective(z, params, curves=curves, plain_linalg=plain)
    out = {
        "x": problem.design.from_z(z),
        "f": f,
        "values": aux["values"],
        "violation": aux["violation"],
        "converged": aux["converged"],
        "residual": aux["residual"],
        "newton_steps": aux["newton_steps"],
    }
    if curves:
        out["curves"] = aux["curves"]
    return out


_COMPILED: dict = {}


def _host(tree):
    """Device arrays -> numpy on this process (gathered from every process if needed)."""

    def one(x):
        if isinstance(x, jax.Array) and not x.is_fully_addressable:
            from jax.experimental import multihost_utils

            return np.asarray(multihost_utils.process_allgather(x, tiled=True))
        return np.asarray(x)

    return jax.tree_util.tree_map(one, tree)


class Evaluator:
    """``problem`` evaluated on batches of ``z``, sharded over `devices` (default: all).

    A batch holds ``per_device * len(devices)`` samples; a shorter one is padded with copies of
    its first sample, and the padding is dropped. Each device evaluates its share `chunk`
    samples at a time (``lax.map`` over ``vmap``, so that a chunk's arrays stay in cache, as
    :func:`jaxsusp.batched` does); `per_device` is rounded up to a multiple of `chunk`. One
    compilation per (problem, devices, batch size, chunk, curves, plain) in a process. The
    solves are LAPACK's LU (one call per matrix) with plain-JAX substitution on any number of
    devices (:mod:`jaxsusp._linalg`); `plain` traces the factorisation as plain JAX too
    (slower; the two agree to rounding, about 1e-12 relative in the values).
    """

    def __init__(
        self,
        problem,
        per_device: int = 8,
        devices=None,
        curves: bool = False,
        plain: bool = False,
        chunk: int = 16,
    ):
        from jax.sharding import Mesh, NamedSharding, PartitionSpec

        if int(per_device) < 1 or int(chunk) < 1:
            raise ValueError(f"per_device and chunk must be >= 1, got {per_device}, {chunk}")
        self.problem = problem
        self.devices = tuple(jax.devices() if devices is None else devices)
        self.chunk = min(int(chunk), int(per_device))
        self.per_device = -(-int(per_device) // self.chunk) * self.chunk
        self.size = self.per_device * len(self.devices)
        self.curves = bool(curves)
        self.mesh = Mesh(np.array(self.devices), ("samples",))
        self.sharding = NamedSharding(self.mesh, PartitionSpec("samples"))
        self.replicated = NamedSharding(self.mesh, PartitionSpec())
        self.plain = bool(plain)
        plain, chunk = self.plain, self.chunk
        # The problem's arrays (its model, load cases, masks) are an input of the compiled
        # function, replicated on every device, not constants baked into it.
        self.data, static = eqx.partition(problem, eqx.is_array)
        self._data = None
        key = (problem.key, self.devices, self.size, chunk, self.curves, self.plain)
        if key not in _COMPILED:

            def local(data, z, params):
                problem = eqx.combine(data, static)
                one = jax.vmap(lambda zi: _sample(problem, curves, plain, zi, params))
                if z.shape[0] == chunk:
                    return one(z)
                out = jax.lax.map(one, z.reshape((-1, chunk) + z.shape[1:]))
                return jax.tree_util.tree_map(lambda a: a.reshape((-1,) + a.shape[2:]), out)

            fn = jax.shard_map(
                local,
                mesh=self.mesh,
                in_specs=(PartitionSpec(), PartitionSpec("samples"), PartitionSpec()),
                out_specs=PartitionSpec("samples"),
                check_vma=False,
            )
            _COMPILED[key] = plain_jit(fn)
        self._fn = _COMPILED[key]

    def __call__(self, z) -> dict:
        """Outputs (numpy, leading axis the rows of `z`), a batch of :attr:`size` at a time."""
        z = np.asarray(z, float)
        if z.ndim != 2 or z.shape[0] == 0 or z.shape[1] != self.problem.n:
            raise ValueError(f"expected samples of shape (n, {self.problem.n}), got {z.shape}")
        parts = [self._batch(z[i : i + self.size]) for i in range(0, len(z), self.size)]
        return jax.tree_util.tree_map(lambda *a: np.concatenate(a), *parts)

    def _batch(self, z) -> dict:
        n = z.shape[0]
        full = np.concatenate([z, np.broadcast_to(z[:1], (self.size - n, z.shape[1]))])
        zg = jax.make_array_from_callback(full.shape, self.sharding, lambda idx: full[idx])

        params = jax.tree_util.tree_map(self._replicated, self.problem.params)
        if self._data is None:  # the problem's arrays on every device, once
            self._data = jax.tree_util.tree_map(self._replicated, self.data)
        out = _host(self._fn(self._data, zg, params))
        return jax.tree_util.tree_map(lambda a: a[:n], out)

    def _replicated(self, a):
        """`a` as a global array, replicated on every device of the mesh."""
        a = np.asarray(a)
        return jax.make_array_from_callback(a.shape, self.replicated, lambda idx: a[idx])


def unsharded(problem, z, curves: bool = False, plain: bool = False) -> dict:
    """The same outputs from plain ``jax.jit(jax.vmap(...))`` on the default device: no mesh,
    no ``shard_map``; LAPACK's LU unless `plain` (as :class:`Evaluator`)."""
    plain = bool(plain)
    data, static = eqx.partition(problem, eqx.is_array)
    key = (problem.key, "unsharded", curves, plain)
    if key not in _COMPILED:

        def batch(data, z, p):
            one = eqx.combine(data, static)
            return jax.vmap(lambda zi: _sample(one, curves, plain, zi, p))(z)

        _COMPILED[key] = plain_jit(batch)
    return _host(_COMPILED[key](data, jnp.asarray(z, float), problem.params))


# --------------------------------------------------------------------------- rows


def _status(problem, out, i) -> str:
    conv = out["converged"][i]
    for k, c in enumerate(problem.cases):
        bad = np.flatnonzero(~conv[k, : c.n])
        if bad.size:
            s = bad[0]
            steps = int(out["newton_steps"][i][k, s])
            res = float(out["residual"][i][k, s])
            # A refused solve never evaluates its residual (reported as inf).
            why = (
                f": a rate above {RESOLVABLE_RATE:.0e} N/m, more than float64 resolves"
                if steps == 0 and math.isinf(res)
                else ""
            )
            return (
                f"failed: load case '{c.name}' step {s + 1} of {c.n} did not converge "
                f"(residual {res:.3g} after {steps} Newton steps{why})"
            )
    if not math.isfinite(float(out["f"][i])):
        return "failed: the objective is not finite"
    return "ok"


def rows(problem, design, samples, out) -> list:
    """One dict per sample (see :func:`columns`) from evaluator outputs `out`."""
    labels = target_labels(problem)
    res = []
    for i, s in enumerate(samples):
        status = _status(problem, out, i)
        conv = out["converged"][i]
        r = {"sample": int(s), "status": status, "objective": float(out["f"][i])}
        n_met, all_met = 0, status == "ok"
        tcols = {}
        for n, (t, lab) in enumerate(zip(problem.targets, labels)):
            k = problem.case_index[n]
            case_ok = bool(np.all(conv[k, : problem.cases[k].n]))
            v = out["values"][n][i][np.asarray(problem.masks[n])]
            if case_ok and np.all(np.isfinite(v)):
                worst, margin, met = t.assess(v)
            else:
                worst, margin, met = math.nan, math.nan, False
            n_met += met is True
            all_met = all_met and met is not False
            tcols[f"worst:{lab}"] = worst
            tcols[f"margin:{lab}"] = margin
            tcols[f"met:{lab}"] = "" if met is None else str(bool(met)).lower()
        viol = out["violation"][i]
        all_met = all_met and bool(np.all(viol == 0.0))
        r["targets_met"] = n_met
        r["all_met"] = str(all_met).lower()
        for v, val in zip(design.variables, out["x"][i]):
            r[f"x:{v.name} [{v.unit}]"] = float(val)
        r.update(tcols)
        for name, val in zip(problem.constraint_names, viol):
            r[f"violation:{name}"] = float(val)
        res.append(r)
    return res


# --------------------------------------------------------------------------- storage


CHUNK = re.compile(r"^part-(\d{6})\.(csv|parquet)$")


def _fmt(v):
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("nan" if math.isnan(v) else repr(v))
    return v


def write_table(path: Path, cols: list, table: list, fmt: str):
    """Rows to `path` (CSV or Parquet), through a temporary file and a rename."""
    if fmt == "parquet":
        pa, pq = _pyarrow()
        data = {c: [r[c] for r in table] for c in cols}
        with replacing(path, "wb", sync=True) as fh:
            pq.write_table(pa.table(data), fh)
    else:
        with replacing(path, sync=True) as fh:
            w = csv.writer(fh)
            w.writerow(cols)
            for r in table:
                w.writerow([_fmt(r[c]) for c in cols])


def read_table(path: Path, fmt: str) -> list:
    """Rows (dicts) of a table written by :func:`write_table`; numbers as float/int."""
    if fmt == "parquet":
        _, pq = _pyarrow()
        return pq.read_table(path).to_pylist()
    with open(path, newline="") as fh:
        rd = csv.DictReader(fh)
        out = []
        for r in rd:
            row: dict[str, Any] = {}
            for k, v in r.items():
                if k == "sample" or k == "targets_met":
                    row[k] = int(v)
                elif k == "status" or k == "all_met" or k.startswith("met:"):
                    row[k] = v
                else:
                    row[k] = float(v)
            out.append(row)
        return out


def _pyarrow():
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise ConfigError(
            "format = 'parquet' needs pyarrow: pip install 'jaxsusp[parquet]' (or use csv)"
        ) from None
    return pa, pq


def _write_npz(path: Path, arrays: dict):
    save_npz(path, arrays)


def _flat_curves(curves: dict) -> dict:
    return {f"{g}/{k}": np.asarray(v) for g, d in curves.items() for k, v in d.items()}


class Study:
    """A study folder: ``study.json``, ``chunks/part-NNNNNN.<fmt>`` (+ ``.npz`` curves),
    and the merged ``results.<fmt>`` / ``curves.npz`` written by :meth:`merge`."""

    def __init__(self, out: Path, meta: dict):
        self.out = Path(out)
        self.meta = meta
        self.fmt = meta["format"]
        self.chunks = self.out / "chunks"

    # -- creation and resume

    @classmethod
    def open(cls, out: Path, meta: dict) -> tuple:
        """(study, resumed) for `meta` in `out`: created, or checked against what is there.

        Raises ConfigError when `out` holds something else (another config, other settings,
        files that are not a study); nothing in `out` is modified then.
        """
        out = Path(out)
        f = out / "study.json"
        if f.is_file():
            try:
                old = json.loads(f.read_text())
            except (OSError, ValueError) as exc:
                raise ConfigError(f"{f}: not a readable study file ({exc})") from None
            _check_same(f, old, meta)
            if meta["samples"] != old["samples"]:
                old = {**old, "samples": meta["samples"]}
                _write_json(f, old)
            return cls(out, old), True
        if out.is_dir() and any(out.iterdir()):
            raise ConfigError(
                f"{out}: the folder holds files but no study.json; choose another --out "
                "(nothing there is overwritten)"
            )
        out.mkdir(parents=True, exist_ok=True)
        (out / "chunks").mkdir(exist_ok=True)
        _write_json(f, meta)
        return cls(out, meta), False

    def chunk_files(self) -> list:
        if not self.chunks.is_dir():
            return []
        return sorted(p for p in self.chunks.iterdir() if CHUNK.match(p.name))

    def done(self) -> tuple:
        """(sorted sample indices written, next chunk number); checks for repeats."""
        seen: dict[int, Path] = {}
        last = 0
        for p in self.chunk_files():
            m = CHUNK.match(p.name)
            assert m is not None  # chunk_files() lists only matching names
            if m.group(2) != self.fmt:
                raise ConfigError(f"{p}: a {m.group(2)} chunk in a {self.fmt} study")
            last = max(last, int(m.group(1)))
            try:
                table = read_table(p, self.fmt)
            except Exception as exc:
                raise ConfigError(
                    f"{p}: unreadable chunk ({exc}); delete it to redo its samples"
                ) from None
            for r in table:
                s = int(r["sample"])
                if s in seen:
                    raise ConfigError(f"{p}: sample {s} is also in {seen[s].name}")
                seen[s] = p
        for p in self.chunks.glob("*.tmp*") if self.chunks.is_dir() else ():
            p.unlink()  # a chunk interrupted while being written: its samples are redone
        return np.array(sorted(seen), dtype=np.int64), last + 1

    def write_chunk(self, number: int, cols: list, table: list, curves: dict | None = None):
        base = self.chunks / f"part-{number:06d}"
        if curves is not None:
            _write_npz(base.with_suffix(".npz"), curves)
        write_table(base.with_suffix("." + self.fmt), cols, table, self.fmt)

    # -- merged outputs

    def read_all(self) -> list:
        table = []
        for p in self.chunk_files():
            table += read_table(p, self.fmt)
        table.sort(key=lambda r: r["sample"])
        return [r for r in table if r["sample"] < self.meta["samples"]]

    def merge(self, cols: list) -> list:
        """Write ``results.<fmt>`` (every row written so far, by sample) and, with curves,
        ``curves.npz``; return the rows."""
        table = self.read_all()
        write_table(self.out / f"results.{self.fmt}", cols, table, self.fmt)
        if self.meta.get("curves"):
            parts = []
            for p in self.chunk_files():
                npz = p.with_suffix(".npz")
                if npz.is_file():
                    with np.load(npz) as d:
                        parts.append({k: d[k] for k in d.files})
            if parts:
                keys = parts[0].keys()
                cat = {k: np.concatenate([q[k] for q in parts]) for k in keys}
                order = np.argsort(cat["sample"], kind="stable")
                keep = cat["sample"][order] < self.meta["samples"]
                cat = {k: v[order][keep] for k, v in cat.items()}
                cat.update({k: np.asarray(v) for k, v in self.meta["case_inputs"].items()})
                _write_npz(self.out / "curves.npz", cat)
        return table


def _write_json(path: Path, data: dict):
    write_json(path, data)


def _check_same(f: Path, old: dict, new: dict):
    if old.get("version") != STUDY_VERSION:
        raise ConfigError(f"{f}: written by another version of the study format")
    for key, what in (
        ("config_sha256", "config file"),
        ("method", "sampling method"),
        ("seed", "seed"),
        ("format", "output format"),
        ("curves", "curves setting"),
        ("variables", "design variables"),
        ("columns", "columns"),
    ):
        if old.get(key) != new.get(key):
            raise ConfigError(
                f"{f}: this study was run with another {what} "
                f"({old.get(key)!r} there, {new.get(key)!r} now); resume with the same "
                "settings, or choose another --out (nothing there is overwritten)"
            )
    if new["samples"] != old["samples"] and old["method"] not in PREFIX_STABLE:
        raise ConfigError(
            f"{f}: a Latin hypercube of {old['samples']} samples cannot be resized to "
            f"{new['samples']} (every point depends on the count); use --samples "
            f"{old['samples']} or another --out"
        )


def study_meta(config_path, problem, design, settings: DoeSettings) -> dict:
    digest = sha256(config_path)
    return {
        "version": STUDY_VERSION,
        "config": str(config_path),
        "config_sha256": digest,
        "method": settings.method,
        "seed": settings.seed,
        "samples": settings.samples,
        "format": settings.format,
        "curves": settings.curves,
        "variables": [
            {"name": v.name, "unit": v.unit, "lo": v.lo, "hi": v.hi, "log": v.log}
            for v in design.variables
        ],
        "columns": columns(problem, design),
        "case_inputs": {
            f"input/{c.name}": [float(x) for x in np.asarray(c.values)] for c in problem.cases
        },
    }


__all__ = [
    "DoeSettings",
    "Evaluator",
    "Study",
    "columns",
    "parse_doe",
    "rows",
    "study_meta",
    "target_labels",
    "unit_samples",
    "unsharded",
]
