"""What every command shares: start-up (float64, the compilation cache), the one-line error
with its exit code, and the progress bar."""

from __future__ import annotations

import sys
import time

# Exit codes of every command.
OK = 0
NOT_MET = 1  # the optimiser ended with a target not met
BAD_INPUT = 2  # a one-line message says which file, which key, what was expected
INTERRUPTED = 130  # Ctrl-C: finished results kept, the message says how to resume


def start():
    """Before a command touches JAX: float64 on (jaxsusp's precision) and the persistent
    compilation cache (:mod:`jaxsusp._cache`)."""
    from jaxsusp._cache import enable
    from jaxsusp._precision import enable_float64

    enable_float64()
    enable()


def error(message: str) -> int:
    """Print ``error: message`` on stderr; return the bad-input exit code."""
    print(f"error: {message}", file=sys.stderr)
    return BAD_INPUT


class Bar:
    """A one-line bar ``[####....] k/n  <text>``: redrawn in place on stderr when that is a
    terminal; otherwise (a log file, a pipe) printed as a line on stdout, every call or only
    when done (`lines="each"` / `"done"`)."""

    def __init__(self, label: str = "", width: int = 24, lines: str = "each"):
        self.label = label
        self.width = width
        self.lines = lines
        self.tty = sys.stderr.isatty()
        self.t0 = time.perf_counter()
        self.last: int | None = None

    @property
    def elapsed(self) -> float:
        return time.perf_counter() - self.t0

    def draw(self, k: int, n: int, text: str = ""):
        fill = int(self.width * min(k, n) / max(n, 1))
        head = f"  {self.label:<24} " if self.label else "  "
        line = f"{head}[{'#' * fill}{'.' * (self.width - fill)}] {k}/{n}" + (
            f"  {text}" if text else ""
        )
        if self.tty:
            sys.stderr.write("\r" + line)
            sys.stderr.flush()
        elif self.lines == "each" or (k == n and k != self.last):
            print(line, flush=True)
        self.last = k

    def close(self, text: str = ""):
        if self.tty:
            sys.stderr.write((f"  {text}" if text else "") + "\n")
            sys.stderr.flush()


def table_md(rows: list) -> str:
    """Rows (dicts with the same keys) as a Markdown table."""
    keys = list(rows[0])
    out = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    out += ["| " + " | ".join(str(r[k]) for k in keys) + " |" for r in rows]
    return "\n".join(out)
