"""Row selection and updates at static indices (``jaxsusp._indexing``): the values of the
NumPy-style indexing they replace, bitwise; their derivatives equal to it, forward and
reverse, under ``vmap``; and none of them (nor the solver's sweep) traces a scatter over an
index array, which XLA:CPU compiles into a loop of its own."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxsusp
from conftest import CONFIGS
from jaxsusp import _indexing as ix
from jaxsusp._continuation import _kernel
from jaxsusp._inputs import Drivers, Loads

RNG = np.random.default_rng(7)
X = jnp.asarray(RNG.normal(size=(7, 3)))
V = jnp.asarray(RNG.normal(size=(5, 3)))
REPEATED = np.array([3, 0, 3, 6, 3])
DISTINCT = np.array([4, 1, 6, 0, 2])
PAIRS = (np.array([0, 2, 0, 1, 2]), np.array([1, 1, 1, 0, 2]))  # (0, 1) three times


def _both(x, v):
    """The helpers beside the indexing they replace, on the same inputs."""
    new = (
        ix.rows(x, REPEATED) * 2.0,
        ix.rows(x, np.array([[1, 2], [2, 6]])),
        ix.set_rows(x, DISTINCT, v),
        ix.add_rows(x, REPEATED, v),
        ix.add_at((3, 3, 3), PAIRS, v),
        ix.set_at(jnp.zeros((3, 3)), (PAIRS[0][1:], PAIRS[1][1:]), v[1:, 0]),
    )
    old = (
        x[REPEATED] * 2.0,
        x[np.array([[1, 2], [2, 6]])],
        x.at[DISTINCT].set(v),
        x.at[REPEATED].add(v),
        jnp.zeros((3, 3, 3)).at[PAIRS].add(v),
        jnp.zeros((3, 3)).at[PAIRS[0][1:], PAIRS[1][1:]].set(v[1:, 0]),
    )
    return new, old


def test_values_are_those_of_the_indexing_they_replace():
    new, old = _both(X, V)
    for a, b in zip(new, old):
        assert a.shape == b.shape
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def _scalar(which):
    return lambda x, v: sum(jnp.sum(jnp.sin(t) * (k + 1)) for k, t in enumerate(_both(x, v)[which]))


@jax.jit
def _derivatives(x, v):
    """Reverse (gradient) and forward (Jacobian of every output) derivatives, new and old."""
    grads = [jax.grad(_scalar(w), (0, 1))(x, v) for w in (0, 1)]
    jacs = [jax.jacfwd(lambda x, w=w: _both(x, v)[w])(x) for w in (0, 1)]
    return grads, jacs


def test_derivatives_forward_and_reverse():
    (g_new, g_old), (j_new, j_old) = _derivatives(X, V)
    for a, b in zip(
        jax.tree_util.tree_leaves((g_new, j_new)), jax.tree_util.tree_leaves((g_old, j_old))
    ):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-14, atol=1e-14)
    # Under vmap, and with a second derivative through the selection's own derivative.
    xs = jnp.stack([X, 2.0 * X, -X])
    np.testing.assert_array_equal(
        np.asarray(jax.vmap(lambda x: ix.add_rows(x, REPEATED, V))(xs)),
        np.asarray(jax.vmap(lambda x: x.at[REPEATED].add(V))(xs)),
    )
    h_new = jax.hessian(lambda x: jnp.sum(jnp.sin(ix.rows(x, REPEATED))))(X[:, 0])
    h_old = jax.hessian(lambda x: jnp.sum(jnp.sin(x[REPEATED])))(X[:, 0])
    np.testing.assert_allclose(np.asarray(h_new), np.asarray(h_old), rtol=1e-14, atol=1e-14)


def test_set_rows_refuses_repeated_indices():
    with pytest.raises(ValueError, match="distinct"):
        ix.set_rows(X, REPEATED, V)


def _index_scatters(jaxpr) -> list:
    """The scatters of `jaxpr` (nested included) over more than one index: an index array
    (one index, ``.at[3:6]`` or ``.at[0]``, XLA turns into an in-place slice update)."""
    found = []
    for eqn in jaxpr.eqns:
        if eqn.primitive.name.startswith("scatter"):
            indices = eqn.invars[1].aval
            if indices.ndim > 1 and indices.shape[0] > 1:
                tb = eqn.source_info.traceback
                frames = [] if tb is None else tb.frames
                where = [
                    f"{f.file_name.split('jaxsusp/')[-1]}:{f.line_num}"
                    for f in frames
                    if "jaxsusp/" in f.file_name
                ]
                found.append(where[0] if where else "?")
        for p in eqn.params.values():
            for sub in p if isinstance(p, (list, tuple)) else [p]:
                inner = getattr(sub, "jaxpr", sub)
                if hasattr(inner, "eqns"):
                    found += _index_scatters(inner)
    return found


def test_the_check_finds_an_index_scatter():
    jaxpr = jax.make_jaxpr(jax.grad(lambda x: jnp.sum(jnp.sin(x[REPEATED]))))(X)
    assert _index_scatters(jaxpr.jaxpr)
    jaxpr = jax.make_jaxpr(jax.grad(lambda x: jnp.sum(jnp.sin(ix.rows(x, REPEATED)))))(X)
    assert not _index_scatters(jaxpr.jaxpr)


@pytest.mark.parametrize("config", ["double_wishbone.toml", "multilink_front.toml"])
def test_a_sweep_traces_no_index_scatter(config):
    """The sweep kernel (continuation, Newton steps, C, every characteristic value) of a
    steered axle: a jaxpr, not compiled. Before, the five-link's held about 75 such
    scatters, each an XLA loop: 93 while loops in its compiled program, now 14 (the
    continuation, the Newton and line-search loops and the substitutions)."""
    model = jaxsusp.load(CONFIGS / config)
    n = 3
    travel = jnp.linspace(-20.0, 20.0, n)
    drivers = jax.vmap(lambda w: Drivers((w, w), 0.0))(travel)
    loads = jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (n,) + x.shape), Loads())
    jaxpr = jax.make_jaxpr(lambda m: _kernel(m, drivers, loads, Loads(), 64, True))(model)
    assert not _index_scatters(jaxpr.jaxpr)


def test_large_updates_have_the_scatters_derivatives():
    """Beyond the size where a 0/1 matrix would be a large constant, an update's derivative
    is the scatter it replaces (whose transpose is a gather): the same values."""
    n, m = 300, 500
    idx = np.random.default_rng(3).integers(0, n, m)
    distinct = np.random.default_rng(4).permutation(n)[:200]
    x = jnp.asarray(RNG.normal(size=n))
    v = jnp.asarray(RNG.normal(size=m))

    def both(x, v):
        new = (ix.add_rows(x, idx, v), ix.set_rows(x, distinct, v[:200]))
        old = (x.at[idx].add(v), x.at[distinct].set(v[:200]))
        return new, old

    new, old = both(x, v)
    for a, b in zip(new, old):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    f = lambda w: jax.jit(  # noqa: E731
        jax.grad(
            lambda x, v: sum(jnp.sum(jnp.sin(t) * (k + 1)) for k, t in enumerate(both(x, v)[w])),
            (0, 1),
        )
    )(x, v)
    for a, b in zip(f(0), f(1)):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-14, atol=1e-14)
    t = jnp.asarray(RNG.normal(size=n))
    j_new = jax.jvp(lambda x: both(x, v)[0], (x,), (t,))[1]
    j_old = jax.jvp(lambda x: both(x, v)[1], (x,), (t,))[1]
    for a, b in zip(j_new, j_old):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
