"""Files written whole or not at all, and file digests: the one place for both.

Every result file jaxsusp writes (CSV, NPY/NPZ, JSON, TOML, checkpoints, figures) is written to
``NAME.tmp`` beside its target and then renamed over it (atomic on POSIX and Windows), so an
interrupted run leaves either the old file or the new one, never a torn one. A temporary file
left by a killed process ends in ``.tmp``; resuming tools remove them.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
from pathlib import Path

TMP = ".tmp"


@contextlib.contextmanager
def replacing(path, mode: str = "w", *, sync: bool = False):
    """Open ``path`` + ``.tmp`` for writing; on leaving the block without an error it replaces
    `path`, on an error (Ctrl-C included) it is removed and `path` is untouched. `sync`:
    flush to disk before the rename (files a resumed run trusts)."""
    path = Path(path)
    tmp = path.with_name(path.name + TMP)
    binary = "b" in mode
    try:
        with open(tmp, mode) if binary else open(tmp, mode, newline="", encoding="utf-8") as fh:
            yield fh
            if sync:
                fh.flush()
                os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def write_text(path, text: str):
    with replacing(path) as fh:
        fh.write(text)


def write_json(path, data):
    write_text(path, json.dumps(data, indent=2) + "\n")


def save_npy(path, array):
    import numpy as np

    with replacing(path, "wb") as fh:
        np.save(fh, np.asarray(array))


def save_npz(path, arrays: dict):
    import numpy as np

    with replacing(path, "wb") as fh:
        np.savez(fh, **arrays)


def save_figure(fig, path, **kw):
    """``fig.savefig`` to `path`, whole or not at all (the format from the suffix)."""
    path = Path(path)
    with replacing(path, "wb") as fh:
        fig.savefig(fh, format=path.suffix.lstrip(".") or "png", **kw)


def write_columns(path, columns: dict, note: str = ""):
    """Named columns (name -> (n,) array) as CSV, a ``step`` column (1..n) first, values with
    10 significant digits; a `note` goes first, as a line starting ``# `` (read such a file
    with ``pandas.read_csv(path, comment="#")``)."""
    import csv

    names = list(columns)
    n = len(next(iter(columns.values())))
    with replacing(path) as fh:
        if note:
            fh.write(f"# {note}\n")
        w = csv.writer(fh)
        w.writerow(["step"] + names)
        for i in range(n):
            w.writerow([i + 1] + [f"{float(columns[c][i]):.10g}" for c in names])


def sha256(path) -> str:
    """Hex SHA-256 of a file's bytes (what a resumed run compares its input by)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()
