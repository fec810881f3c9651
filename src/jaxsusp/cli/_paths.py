"""Output locations of the commands, checked before any compilation or solve."""

from __future__ import annotations

import errno
import os
import tempfile
from pathlib import Path

_WHY = {
    errno.EACCES: "permission denied",
    errno.EPERM: "not permitted",
    errno.EROFS: "a read-only file system",
    errno.ENOSPC: "no space left on the device",
    errno.EDQUOT: "disk quota exceeded",
    errno.ENAMETOOLONG: "a name in the path is too long",
    errno.ENOENT: "the file system there does not allow it",
}


def _why(exc: OSError) -> str:
    return _WHY.get(exc.errno or 0, exc.strerror or str(exc))


def check_out_dir(path: Path, what: str = "--out") -> str | None:
    """None when the folder `path` exists and is writable or can be created; otherwise a
    one-line message naming `what` (the option) and `path` and saying why: the path is a file,
    a component above it is a file, it cannot be created (permission, a read-only or special
    file system such as ``/proc``), or it exists and is not writable.

    It only checks and leaves nothing behind: a missing folder is created (with the missing
    folders above it) to see that it can be, a temporary file is written in it and removed,
    and the folders it created are removed again; the command creates the folder itself when
    it writes there. A folder that exists is not changed (its temporary file aside).
    """
    path = Path(path)
    name = f"{what} {path}"
    try:
        return _check(path, name)
    except OSError as exc:  # e.g. a name too long to look up
        return f"{name}: cannot be used ({_why(exc)})"


def _check(path: Path, name: str) -> str | None:
    if path.exists() and not path.is_dir():
        return f"{name}: is a file, not a folder; choose a folder for the results"
    # The nearest part of the path that exists (a file there: nothing can be made below it).
    missing = []
    top = path
    while not top.exists() and not top.is_symlink():
        missing.append(top)
        if top.parent == top:
            break
        top = top.parent
    if top.is_symlink() and not top.exists():
        return f"{name}: {top} is a broken symbolic link"
    if top.exists() and not top.is_dir():
        return f"{name}: {top} is a file, so no folder can be created under it"
    created = []
    try:
        for d in reversed(missing):
            try:
                os.mkdir(d)
            except OSError as exc:
                return f"{name}: cannot create the folder {d} ({_why(exc)})"
            created.append(d)
        try:
            fd, tmp = tempfile.mkstemp(dir=path, prefix=".jaxsusp-check-")
        except OSError as exc:
            where = "" if name.endswith(f" {path}") else f" {path}"
            return f"{name}: the folder{where} is not writable ({_why(exc)})"
        os.close(fd)
        os.unlink(tmp)
    finally:
        for d in reversed(created):
            try:
                os.rmdir(d)
            except OSError:
                pass
    return None


def check_out_file(path: Path, what: str = "--output") -> str | None:
    """None when the file `path` can be written (it may exist: whether it may be overwritten
    is the command's decision); otherwise a one-line message: `path` is a folder, or its
    folder cannot be created or written (see :func:`check_out_dir`)."""
    path = Path(path)
    if path.is_dir():
        return f"{what} {path}: is a folder; give the name of the file to write"
    for up in path.parents:
        if up.exists() or up.is_symlink():
            if not up.is_dir():
                return f"{what} {path}: {up} is a file, so no file can be written under it"
            break
    name = f"{what} {path}"
    try:
        return _check(path.parent, name)
    except OSError as exc:
        return f"{name}: cannot be used ({_why(exc)})"
