"""How jaxsusp's compiled functions ask XLA to compile them.

On the CPU, XLA's legacy elemental emitters compile jaxsusp's sweeps in about two thirds of
the time its newer MLIR fusion emitters take, and the code they make runs as fast or faster
(2-core EPYC, 2026-12-21, side by side: XLA's compile of a 41-step sweep 0.61-0.73x on the
three templates, of its ``vmap`` over 64 designs 0.63-0.73x, of the five-link's gradient
0.62-0.78x; the results equal to rounding; docs/benchmarks.md, step 10). So every function
jaxsusp compiles itself (:func:`jaxsusp.solve`, :func:`jaxsusp.sweep`, :func:`jaxsusp.run`,
the optimiser, the DOE, ...) passes :func:`compiler_options` to XLA. A program that
compiles its own function around jaxsusp's, ``jax.jit(jax.vmap(...))``, compiles with XLA's
defaults unless it passes ``compiler_options=jaxsusp.compiler_options()`` to ``jax.jit`` as
well (JAX takes compiler options only from the outermost ``jax.jit``; the inner ones are
then compiled with it).

The options are decided once per process, on the first compilation: none off the CPU, none
where this jaxlib does not know the option (asked by compiling a one-line function), none
where ``XLA_FLAGS`` already names it (the user's setting is kept) and none with
``JAXSUSP_XLA_DEFAULTS=1``.
"""

from __future__ import annotations

import functools
import os

import equinox as eqx
import jax

# The option and its value: XLA:CPU's elemental emitters instead of its fusion emitters.
OPTIONS = {"xla_cpu_use_fusion_emitters": False}


def compiler_options() -> dict:
    """The options jaxsusp compiles with, for ``jax.jit(..., compiler_options=...)``: ``{}``
    where XLA's defaults apply (off the CPU, an XLA without the option, the option in
    ``XLA_FLAGS``, ``JAXSUSP_XLA_DEFAULTS=1``). Decided on the first call, which starts JAX's
    backend."""
    return dict(_options())


@functools.cache
def _options() -> dict:
    if os.environ.get("JAXSUSP_XLA_DEFAULTS"):
        return {}
    flags = os.environ.get("XLA_FLAGS", "")
    if any(name in flags for name in OPTIONS):
        return {}
    try:
        if jax.default_backend() != "cpu":
            return {}
        jax.jit(lambda x: x + 1, compiler_options=OPTIONS).lower(1.0).compile()
    except Exception:  # noqa: BLE001 - an XLA that does not know the option, or no backend
        return {}
    return dict(OPTIONS)


# The traces under which JAX runs a compiled function as it is (compiler options allowed):
# none, vmap's and forward mode's. Under jax.jit, reverse mode (linearize) and the like, it
# stages the call into a larger program, which takes no compiler options of its own.
_EAGER = frozenset({"EvalTrace", "BatchTrace", "JVPTrace"})
_NESTED = "`compiler_options` can only be passed to top-level"


def _top_level() -> bool | None:
    """Whether a compiled function called now runs as it is (not staged into a larger
    program); ``None`` where this JAX cannot say (then found out by trying)."""
    try:
        from jax._src import core

        stack = core.unsafe_get_trace_stack(core.trace_ctx.trace)
    except Exception:  # noqa: BLE001 - a JAX without these internals
        return None
    return all(type(t).__name__ in _EAGER for t in stack)


class _Jit:
    """``eqx.filter_jit(fun)``, compiled with :func:`compiler_options` where it is called at
    the top level (also under ``jax.vmap`` and forward mode), and as a plain
    ``eqx.filter_jit`` where it is part of a larger program (inside ``jax.jit``, reverse
    mode): JAX takes compiler options only from the outermost compiled function."""

    def __init__(self, fun, jitkwargs):
        self._fun = fun
        self._jitkwargs = jitkwargs
        self._plain = eqx.filter_jit(fun, **jitkwargs)
        self._tuned = None
        functools.update_wrapper(self, fun)

    def __call__(self, *args, **kwargs):
        if _top_level() is False:
            return self._plain(*args, **kwargs)
        if self._tuned is None:
            opts = _options()
            # equinox passes keyword arguments it does not know on to jax.jit (its typed
            # overloads do not list them).
            kw = {**self._jitkwargs, "compiler_options": opts}
            self._tuned = eqx.filter_jit(self._fun, **kw) if opts else self._plain
        if self._tuned is self._plain:
            return self._plain(*args, **kwargs)
        try:
            return self._tuned(*args, **kwargs)
        except ValueError as e:  # staged after all: a trace this module does not know
            if _NESTED not in str(e):
                raise
            return self._plain(*args, **kwargs)


def jit(fun=None, **jitkwargs):
    """``eqx.filter_jit`` (same arguments) that compiles with :func:`compiler_options`."""
    if fun is None:
        return functools.partial(jit, **jitkwargs)
    return _Jit(fun, jitkwargs)


def plain_jit(fun, **jitkwargs):
    """``jax.jit`` with :func:`compiler_options`, for a function jaxsusp builds and calls at
    the top level itself (a batch of the DOE, a chunk of :func:`jaxsusp.batched`)."""
    return jax.jit(fun, compiler_options=_options() or None, **jitkwargs)
