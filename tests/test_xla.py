"""jaxsusp's compiler options (``jaxsusp._xla``): decided as documented, passed where JAX
takes them (a function compiled at the top level, under ``vmap`` and forward mode), left out
where it does not (inside ``jax.jit``, reverse mode), and every transformation computes what
the same function compiled without them does.

The suite itself compiles with the options in ``XLA_FLAGS`` (tests/conftest.py), where
jaxsusp leaves them to the flags; the decision is checked in fresh processes (a few seconds
each, nothing of the package compiled)."""

import json
import os
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from conftest import ROOT
from jaxsusp import _xla

OPTION = "xla_cpu_use_fusion_emitters"


def _decided(**env) -> dict:
    """`compiler_options()` in a fresh process with `env` on top of this one's, without the
    suite's XLA_FLAGS unless given."""
    e = {k: v for k, v in os.environ.items() if k not in ("XLA_FLAGS", "JAXSUSP_XLA_DEFAULTS")}
    e.update(env)
    r = subprocess.run(
        [
            sys.executable,
            "-c",
            "import json, jaxsusp; print(json.dumps(jaxsusp.compiler_options()))",
        ],
        capture_output=True,
        text=True,
        env=e,
        cwd=ROOT,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_options_on_the_cpu_and_the_users_flags_kept():
    assert _decided() == {OPTION: False}
    assert _decided(JAXSUSP_XLA_DEFAULTS="1") == {}
    # The option named in XLA_FLAGS (either value): the user's setting, not jaxsusp's.
    assert _decided(XLA_FLAGS=f"--{OPTION}=true") == {}


def test_a_copy_each_call():
    a = _xla.compiler_options()
    a["x"] = 1
    assert "x" not in _xla.compiler_options()


def test_where_jax_takes_compiler_options():
    seen = {}

    def probe(x):
        seen[len(seen)] = _xla._top_level()
        return x

    probe(1.0)
    jax.vmap(probe)(jnp.ones(2))
    jax.jvp(probe, (1.0,), (1.0,))
    jax.jit(probe)(1.0)
    jax.grad(probe)(1.0)
    # This JAX's internals as _top_level reads them (None would mean it cannot tell, and
    # every compiled call would find out by trying).
    assert seen == {0: True, 1: True, 2: True, 3: False, 4: False}


@pytest.fixture(scope="module")
def functions(monkeypatch_module):
    f = _xla.jit(lambda x, k: jnp.sin(x) * k + x**2)
    ref = jax.jit(lambda x, k: jnp.sin(x) * k + x**2)
    return f, ref


@pytest.fixture(scope="module")
def monkeypatch_module():
    # compiler_options() would be {} in the suite (its XLA_FLAGS name the option): give the
    # compiled functions jaxsusp's options as a user's process has them.
    mp = pytest.MonkeyPatch()
    mp.setattr(_xla, "_options", lambda: dict(_xla.OPTIONS))
    yield mp
    mp.undo()


TRANSFORMS = {
    "call": lambda f, x: f(x, 2.0),
    "vmap": lambda f, x: jax.vmap(f, (0, None))(jnp.stack([x, 2 * x]), 2.0),
    "jvp": lambda f, x: jax.jvp(lambda y: f(y, 2.0), (x,), (jnp.ones_like(x),)),
    "jacfwd": lambda f, x: jax.jacfwd(f)(x, 2.0),
    "grad": lambda f, x: jax.grad(lambda y: f(y, 2.0).sum())(x),
    "vjp": lambda f, x: jax.vjp(lambda y: f(y, 2.0), x)[1](x),
    "linearize": lambda f, x: jax.linearize(lambda y: f(y, 2.0), x)[1](x),
    "jacrev": lambda f, x: jax.jacrev(f)(x, 2.0),
    "hessian": lambda f, x: jax.hessian(lambda y: f(y, 2.0).sum())(x),
    "jit": lambda f, x: jax.jit(lambda y: f(y, 2.0) + 1)(x),
    "jit of constants": lambda f, x: jax.jit(lambda: f(x, 2.0))(),
    "checkpoint": lambda f, x: jax.grad(jax.checkpoint(lambda y: f(y, 2.0).sum()))(x),
    "scan": lambda f, x: jax.lax.scan(lambda c, _: (f(c, 2.0), None), x, None, length=2)[0],
    "vmap of grad": lambda f, x: jax.vmap(jax.grad(lambda y: f(y, 2.0).sum()))(
        jnp.stack([x, 2 * x])
    ),
}


@pytest.mark.parametrize("name", list(TRANSFORMS))
def test_every_transformation_computes_the_same(functions, name):
    f, ref = functions
    x = jnp.linspace(0.1, 0.9, 3)
    got, want = TRANSFORMS[name](f, x), TRANSFORMS[name](ref, x)
    for g, w in zip(jax.tree_util.tree_leaves(got), jax.tree_util.tree_leaves(want)):
        np.testing.assert_allclose(np.asarray(g), np.asarray(w), rtol=1e-14, atol=1e-15)


def test_top_level_calls_compile_with_the_options(functions):
    f, _ = functions
    f(jnp.ones(3), 2.0)
    assert f._tuned is not f._plain  # the top-level call compiled with the options
    calls = []
    tuned = f._tuned
    f._tuned = lambda *a, **k: calls.append(1) or tuned(*a, **k)
    try:
        f(jnp.ones(3), 2.0)
        jax.vmap(f, (0, None))(jnp.ones((2, 3)), 2.0)
        assert len(calls) == 2
        jax.jit(lambda y: f(y, 2.0))(jnp.ones(3))
        jax.grad(lambda y: f(y, 2.0).sum())(jnp.ones(3))
        assert len(calls) == 2  # staged: the plain function
    finally:
        f._tuned = tuned
