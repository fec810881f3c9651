"""What every command shares: start-up (float64, the compilation cache), the one-line error
with its exit code, and the progress bar."""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time
import warnings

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
    warnings.formatwarning = _one_line_warning


def _one_line_warning(message, category, filename, lineno, line=None) -> str:
    """A warning as one line ``warning: ...`` (the plausibility checks name the file, the
    load case and the element themselves; Python's default adds a source line)."""
    clear = "\r\x1b[K" if sys.stderr.isatty() else ""  # over a progress bar being drawn
    return f"{clear}warning: {message}\n"


# XLA's C++ log lines that are not for a user of jaxsusp: the "Very slow compile?" banner its
# compiler prints after two minutes of compiling (three lines, with its log prefix), which
# invites the user to file a bug with XLA although a long compile on a slow machine is
# expected here (the progress line shows the time instead).
_BANNER = ("slow_operation_alarm", "Very slow compile?", "*" * 32)


# The filter process: reads the command's native stderr on stdin, writes all but the banner's
# lines to its stdout (the terminal's stderr). A partial line is forwarded at once unless it
# may be the start of a banner line.
_FILTER = r"""
import os, sys
marks = [m.encode() for m in sys.argv[1:]]
buf = b""
while chunk := os.read(0, 65536):
    buf += chunk
    *lines, buf = buf.split(b"\n")
    out = b"".join(ln + b"\n" for ln in lines if not any(m in ln for m in marks))
    if buf and not any(m[:8] in buf for m in marks):
        out, buf = out + buf, b""
    if out:
        os.write(1, out)
if buf:
    os.write(1, buf)
"""


def filter_native_stderr():
    """Pass what native code (XLA, LLVM) writes to file descriptor 2 through a filter that
    drops the lines of :data:`_BANNER` and forwards everything else unchanged, as it comes.
    The filter is a separate process (in its own session, so Ctrl-C does not reach it): it
    drains the pipe after this process ends, so a crash's last messages are not lost with
    it. Python's own ``sys.stderr`` keeps writing to the terminal directly. Called by the
    command entry points, not by :func:`main` (a test process calling ``main`` keeps its
    stderr)."""
    if os.environ.get("JAXSUSP_NATIVE_STDERR") == "1":  # see everything
        return
    import subprocess

    sys.stderr.flush()
    try:
        saved = os.dup(2)
        r, w = os.pipe()
        subprocess.Popen(
            [sys.executable, "-c", _FILTER, *_BANNER],
            stdin=r,
            stdout=saved,
            start_new_session=True,
        )
        os.close(r)
        os.dup2(w, 2)
        os.close(w)
    except OSError:
        return
    sys.stderr = open(saved, "w", buffering=1, encoding=sys.stderr.encoding, closefd=False)


def run_command(main) -> None:
    """What ``python -m jaxsusp.<command>`` and the console scripts run: the native-stderr
    filter, then ``main``; exits with its code. After Ctrl-C the process ends at once
    (``os._exit``) once the output is flushed: the results are written, and tearing down the
    interpreter while XLA's threads are still compiling has crashed it."""
    filter_native_stderr()
    signal.signal(signal.SIGINT, _on_sigint)
    try:
        code = main()
    except KeyboardInterrupt:  # outside the command's own handler (e.g. while importing)
        print("\ninterrupted (every file written so far is whole)", file=sys.stderr)
        code = INTERRUPTED
    if code == INTERRUPTED:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)


# Set by the SIGINT handler of run_command. Python raises KeyboardInterrupt wherever the main
# thread happens to be, and in a garbage-collection callback (JAX has one) or a __del__ it is
# printed and ignored. The handler does not raise there; the command's waiting loops and
# progress calls look at this flag, so such an interrupt still stops the command at its next
# step.
INTERRUPT = threading.Event()
_caught = threading.Event()  # a KeyboardInterrupt has been raised for INTERRUPT


def _swallowed_here(frame) -> bool:
    """Whether an exception raised in `frame` would be ignored: inside a garbage-collection
    callback or a ``__del__``."""
    import gc

    ignored = {getattr(cb, "__code__", None) for cb in gc.callbacks}
    while frame is not None:
        if frame.f_code in ignored or frame.f_code.co_name == "__del__":
            return True
        frame = frame.f_back
    return False


def _on_sigint(signum, frame):
    if INTERRUPT.is_set():  # the second Ctrl-C: at once
        sys.stderr.write("\ninterrupted again: stopping now\n")
        sys.stderr.flush()
        os._exit(INTERRUPTED)
    INTERRUPT.set()
    if _swallowed_here(frame):
        return  # check_interrupt raises it at the command's next step
    _caught.set()
    raise KeyboardInterrupt


def check_interrupt():
    """Raise KeyboardInterrupt if Ctrl-C was pressed and its KeyboardInterrupt got lost."""
    if INTERRUPT.is_set() and not _caught.is_set():
        _caught.set()
        raise KeyboardInterrupt


def in_worker(fn):
    """``fn()`` in a worker thread while this (the main) thread waits, so that Ctrl-C is seen
    at once, not when a compilation returns. Returns what `fn` returns or raises what it
    raised; a KeyboardInterrupt in this thread propagates and leaves the worker to end with
    the process (:func:`run_command` ends it at once)."""
    box: dict = {}

    def target():
        try:
            box["value"] = fn()
        except BaseException as exc:  # handed to the main thread
            box["error"] = exc

    worker = threading.Thread(target=target, daemon=True)
    worker.start()
    while worker.is_alive():
        worker.join(0.2)
        if INTERRUPT.is_set():
            _caught.set()
            raise KeyboardInterrupt
    if "error" in box:
        raise box["error"]
    return box.get("value")


def error(message: str) -> int:
    """Print ``error: message`` on stderr; return the bad-input exit code."""
    print(f"error: {message}", file=sys.stderr)
    return BAD_INPUT


def clock(seconds: float | int) -> str:
    """``42 s``, ``3 min 05 s``, ``1 h 02 min``."""
    s = int(round(seconds))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min"


class Bar:
    """A one-line bar ``[####....] k/n  <text>  <elapsed>, <remaining>`` that shows what a
    command is doing from the first second.

    On a terminal it is redrawn in place on stderr, and once a second between calls (the
    elapsed time moves while a piece compiles). Elsewhere (a log file, a pipe) it prints a
    line on stdout at every call or only when done (`lines="each"` / `"done"`), and while
    nothing is drawn for `every` seconds a line saying what it is still doing.

    :meth:`stage` names what is running before the first count arrives (tracing and
    compiling: the first piece of work includes it). The remaining time is estimated from the
    counts after the first one, whose time includes the compilation."""

    def __init__(self, label: str = "", width: int = 24, lines: str = "each", every: float = 30.0):
        self.label = label
        self.width = width
        self.lines = lines
        self.every = every
        self.tty = sys.stderr.isatty()
        self.t0 = time.perf_counter()
        self.last: int | None = None
        self.k, self.n, self.text = 0, 0, ""
        self._stage = ""
        self._first: tuple[float, int] | None = None  # time and count of the first draw
        self._printed = self.t0  # when a line was last printed (not on a terminal)
        self._lock = threading.Lock()
        self._stop: threading.Event | None = None

    @property
    def elapsed(self) -> float:
        return time.perf_counter() - self.t0

    def remaining(self) -> float | None:
        """Seconds left, from the rate since the first count (None before two counts)."""
        if self._first is None or self.n <= 0:
            return None
        t1, k1 = self._first
        if self.k <= k1:
            return None
        rate = (self.k - k1) / max(time.perf_counter() - t1, 1e-9)
        return (self.n - self.k) / rate

    def _line(self) -> str:
        fill = int(self.width * min(self.k, self.n) / max(self.n, 1))
        head = f"  {self.label:<24} " if self.label else "  "
        line = f"{head}[{'#' * fill}{'.' * (self.width - fill)}] {self.k}/{self.n}"
        text = self._stage or self.text
        if text:
            line += f"  {text}"
        left = self.remaining()
        line += f"  {clock(self.elapsed)}" + (
            f", about {clock(left)} left" if left is not None and self.k < self.n else ""
        )
        return line

    def _emit(self, line: str):
        if self.tty:
            sys.stderr.write("\r" + line + "\x1b[K")
            sys.stderr.flush()
        else:
            print(line, flush=True)
            self._printed = time.perf_counter()

    def stage(self, text: str, n: int | None = None):
        """Say what is running until the next :meth:`draw` (e.g. compiling), and keep the
        elapsed time moving (a background thread)."""
        with self._lock:
            self._stage = text
            if n is not None:
                self.n = n
            self._emit(self._line())
        if self._stop is None:
            self._stop = threading.Event()
            threading.Thread(target=self._tick, args=(self._stop,), daemon=True).start()

    def _tick(self, stop: threading.Event):
        while not stop.wait(1.0):
            with self._lock:
                if self.tty:
                    self._emit(self._line())
                elif time.perf_counter() - self._printed >= self.every:
                    self._emit(self._line() + "  (still running)")

    def draw(self, k: int, n: int, text: str = ""):
        if threading.current_thread() is threading.main_thread():
            check_interrupt()
        with self._lock:
            if self._first is None:
                self._first = (time.perf_counter(), k)
            self.k, self.n, self.text = k, n, text
            show = self.tty or self.lines == "each" or (k == n and k != self.last)
            self._stage, self.last = "", k
            if show:
                self._emit(self._line())

    def print(self, *lines: str):
        """Print lines on stdout without breaking the bar (redrawn after them)."""
        with self._lock:
            if self.tty:
                sys.stderr.write("\r\x1b[K")
                sys.stderr.flush()
            print(*lines, sep="\n", flush=True)
            if self.tty:
                self._emit(self._line())

    def close(self, text: str = ""):
        if self._stop is not None:
            self._stop.set()
        with self._lock:
            if self.tty:
                sys.stderr.write((f"  {text}" if text else "") + "\n")
                sys.stderr.flush()
            elif text:
                print(f"  {text}", flush=True)


@contextlib.contextmanager
def ticking(text: str, every: float = 30.0):
    """A stage without counts (e.g. compiling the optimiser's objective and gradient): a
    line now, the elapsed time kept moving (on a terminal every second, elsewhere a line
    every `every` seconds), and a closing line with the time taken."""
    bar = _Ticker(text, every)
    bar.stage(text)
    try:
        yield bar
    except BaseException:
        bar.close("stopped")
        raise
    bar.close()


class _Ticker(Bar):
    def __init__(self, text: str, every: float):
        super().__init__(every=every)
        self.what = text

    def _line(self) -> str:
        return f"  {self.what} ... {clock(self.elapsed)}"

    def close(self, text: str = ""):
        text = text or f"done in {clock(self.elapsed)}"
        super().close(text if self.tty else f"{self.what}: {text}")


def table_md(rows: list) -> str:
    """Rows (dicts with the same keys) as a Markdown table."""
    keys = list(rows[0])
    out = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    out += ["| " + " | ".join(str(r[k]) for k in keys) + " |" for r in rows]
    return "\n".join(out)
