"""The Newton solver's pieces: transposed solves, the implicit adjoint's linear solves, chords.

- The plain-JAX transposed LU solve equals numpy's solve with ``A^T``.
- :func:`local_solve` with ``transpose`` is the transpose of the local solve.
- The gradient of a root through ``optx.ImplicitAdjoint`` with the solver's own Jacobian
  (:class:`SolverJacobianSolve`) equals the one with lineax's LU, which forms the Jacobian
  by forward mode over every unknown; and the LU is not used. (The axle's gradients are
  checked against central differences in ``test_optimize.py`` and the notebooks.)
- Solves take chord steps, and reach the same solution.
- The dense solve of larger systems (``_linalg.solve``: LAPACK's LU mapped per matrix,
  substitution in plain JAX) equals numpy's, its first and second derivatives equal those
  of ``jnp.linalg.solve``, and a batch of them runs split over two CPU devices.
- ``tied`` keeps every value and makes a tree batched under ``vmap``.
- A ``vmap`` of a sweep, of the compliance matrix and of the characteristic values lowers to
  no batched LAPACK call (one of those hung a ``vmap`` over 1024 designs).
"""

import re

import equinox as eqx
import jax
import jax.numpy as jnp
import lineax as lx
import numpy as np
import optimistix as optx
import pytest

import jaxsusp
from conftest import CONFIGS
from jaxsusp._linalg import (
    factor,
    factor_solve,
    lu_factor,
    lu_solve_transposed,
    small_solve,
    solve,
)
from jaxsusp._rotation import left_jacobian_inverse
from jaxsusp._solver import (
    DampedNewton,
    Factors,
    SolverJacobianSolve,
    blank_factors,
    local_solve,
    tied,
)


def test_plain_transposed_solve_matches_numpy():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(9, 9))
    b = rng.normal(size=(9, 4))
    lu, perm = lu_factor(jnp.asarray(A))
    x = lu_solve_transposed(lu, perm, jnp.asarray(b))
    np.testing.assert_allclose(np.asarray(x), np.linalg.solve(A.T, b), rtol=1e-12, atol=1e-12)


def test_small_solve_pivots_and_matches_numpy():
    """The unrolled elimination of the small systems (n <= 8: the K&C formulas' 2 x 2 and
    3 x 3, C's driver block) against numpy, with a leading entry that needs a row swap."""
    rng = np.random.default_rng(6)
    for n in range(1, 9):
        A = rng.normal(size=(n, n))
        A[0, 0] = 1e-14  # without pivoting the first step would divide by it
        for b in (rng.normal(size=n), rng.normal(size=(n, 3))):
            x = small_solve(jnp.asarray(A), jnp.asarray(b))
            want = np.linalg.solve(A, b)
            np.testing.assert_allclose(np.asarray(x), want, rtol=1e-10, atol=1e-12)


def test_batched_refuses_a_bad_chunk_or_batch():
    for chunk in (0, True):
        with pytest.raises(ValueError, match="chunk"):
            jaxsusp.batched(lambda x: x, chunk=chunk)
    # A float: the library's ValueError, or under the suite's shape checks (jaxtyping's
    # pytest hook) the annotation's TypeError first; both name the parameter.
    with pytest.raises((ValueError, TypeError), match="chunk"):
        jaxsusp.batched(lambda x: x, chunk=2.5)
    run = jaxsusp.batched(lambda x: x, chunk=2, devices=jax.devices()[:1])
    with pytest.raises(ValueError, match="leading"):
        run({"a": jnp.zeros((3, 2)), "b": jnp.zeros((4, 2))})
    np.testing.assert_array_equal(np.asarray(run(jnp.arange(5.0))), np.arange(5.0))


def test_dense_solve_values_derivatives_and_devices():
    rng = np.random.default_rng(8)
    n = 14
    A = jnp.asarray(rng.normal(size=(n, n)) + 3 * np.eye(n))
    B = jnp.asarray(rng.normal(size=(n, 3)))
    dA = jnp.asarray(rng.normal(size=(n, n)))
    np.testing.assert_allclose(
        np.asarray(solve(A, B)), np.linalg.solve(A, B), rtol=1e-11, atol=1e-12
    )
    np.testing.assert_allclose(
        np.asarray(solve(A, B[:, 0])), np.linalg.solve(A, B[:, 0]), rtol=1e-11, atol=1e-12
    )

    def f(solver):  # a scalar of the solution along A + t dA, B + t B
        return lambda t: jnp.sum(jnp.sin(solver(A + t * dA, B + t * B)))

    for order in (jax.grad, lambda g: jax.grad(jax.grad(g))):
        got, want = order(f(solve))(0.1), order(f(jnp.linalg.solve))(0.1)
        np.testing.assert_allclose(float(got), float(want), rtol=1e-9)
    gA = jax.grad(lambda a: jnp.sum(solve(a, B) ** 2))(A)
    wA = jax.grad(lambda a: jnp.sum(jnp.linalg.solve(a, B) ** 2))(A)
    np.testing.assert_allclose(np.asarray(gA), np.asarray(wA), rtol=1e-9, atol=1e-12)
    # A batch split over two CPU devices (the batched LAPACK solve this replaces could hang
    # there): equal to numpy's, and no batched triangular solve is traced (jnp.linalg.solve
    # has eight).
    As = jnp.asarray(rng.normal(size=(8, n, n)) + 3 * np.eye(n))
    Bs = jnp.asarray(rng.normal(size=(8, n, 2)))
    assert "triangular_solve" not in str(jax.make_jaxpr(jax.vmap(solve))(As, Bs))
    split = jaxsusp.batched(lambda ab: solve(*ab), chunk=2, devices=jax.devices()[:2])
    np.testing.assert_allclose(
        np.asarray(split((As, Bs))), np.linalg.solve(As, Bs), rtol=1e-11, atol=1e-12
    )


@pytest.mark.parametrize("plain", [False, True])
def test_factor_solve_matches_numpy_alone_and_batched(plain):
    """Either mode's factors (LAPACK's pivots turned into a permutation, or plain JAX's)
    solve by substitution, plain and transposed, one matrix or a batch of them."""
    rng = np.random.default_rng(5)
    A = rng.normal(size=(3, 12, 12))
    b = rng.normal(size=(3, 12, 2))
    fac = jax.vmap(lambda a: factor(a, plain))(jnp.asarray(A))
    x = jax.vmap(factor_solve)(fac, jnp.asarray(b))
    xt = jax.vmap(lambda f, r: factor_solve(f, r, transpose=True))(fac, jnp.asarray(b))
    x0 = factor_solve(factor(jnp.asarray(A[0]), plain), jnp.asarray(b[0]))
    np.testing.assert_allclose(np.asarray(x), np.linalg.solve(A, b), rtol=1e-11, atol=1e-12)
    At = np.swapaxes(A, 1, 2)
    np.testing.assert_allclose(np.asarray(xt), np.linalg.solve(At, b), rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(np.asarray(x0), np.asarray(x[0]), rtol=1e-13, atol=1e-14)


@pytest.mark.parametrize("plain", [False, True])
def test_local_solve_transpose_is_the_transpose(plain):
    rng = np.random.default_rng(4)
    nb, extra = 2, 3
    n = 6 * nb + extra
    J = jnp.asarray(rng.normal(size=(n, n)) + 4 * np.eye(n))
    theta = jnp.asarray(rng.normal(size=(nb, 3)) * 0.3)
    T = jax.vmap(left_jacobian_inverse)(theta)
    lu, piv = factor(J, plain)
    f = Factors(lu, piv, T, plain)
    # The matrices of both solves, column by column.
    eye = jnp.eye(n)
    M = local_solve(f, eye)
    Mt = local_solve(f, eye, transpose=True)
    np.testing.assert_allclose(np.asarray(Mt), np.asarray(M).T, rtol=1e-11, atol=1e-12)


def _toy_residual(y, args):
    A, b = args
    return A @ y + 0.1 * y**3 - b, None


def _toy_jacobian(y, args):
    return jax.jacfwd(lambda z: _toy_residual(z, args)[0])(y)


def _toy_gradient(linear_solver):
    """Gradient of a function of the root of ``A y + 0.1 y^3 = b`` (nine unknowns, the
    first six those of one "body") with respect to ``A`` and ``b``."""
    rng = np.random.default_rng(5)
    A = jnp.asarray(rng.normal(size=(9, 9)) + 6 * np.eye(9))
    b = jnp.asarray(rng.normal(size=9))

    def out(args):
        sol = optx.root_find(
            _toy_residual,
            DampedNewton(n_bodies=1, atol=1e-13, jacobian=_toy_jacobian),
            jnp.zeros(9),
            args=args,
            has_aux=True,
            adjoint=optx.ImplicitAdjoint(linear_solver=linear_solver),
            max_steps=50,
        )
        return jnp.sum(jnp.sin(sol.value) * jnp.arange(1.0, 10.0))

    return jax.grad(out)((A, b))


@pytest.mark.slow
def test_adjoint_solves_with_the_solvers_jacobian(monkeypatch):
    """The implicit adjoint's solves use the Newton solver's own Jacobian (its factors, also
    transposed for reverse mode) and give lineax LU's gradient; the LU is not called."""
    theirs = _toy_gradient(lx.LU())

    def refuse(*a, **k):
        raise AssertionError("lineax.LU used for the adjoint")

    with monkeypatch.context() as m:
        m.setattr(lx.LU, "init", refuse)
        ours = _toy_gradient(SolverJacobianSolve())
    for o, t in zip(ours, theirs, strict=True):
        np.testing.assert_allclose(np.asarray(o), np.asarray(t), rtol=1e-11, atol=1e-14)
    assert float(jnp.max(jnp.abs(ours[1]))) > 1e-2


@pytest.mark.slow
def test_solves_take_chord_steps():
    """From a nearby solution, Newton steps are followed by chord steps (each one residual
    with the factors at hand), and the solution is the same as from design."""
    model = jaxsusp.load(CONFIGS / "double_wishbone.toml")
    a = jaxsusp.solve(model, (10.0, 10.0))
    b = jaxsusp.solve(model, (12.5, 12.5), init=a)
    ref = jaxsusp.solve(model, (12.5, 12.5))
    assert bool(b.converged) and int(b.chords) >= 1 and int(b.steps) <= 2
    assert float(b.residual) < 1e-12
    np.testing.assert_allclose(np.asarray(b.poses.p), np.asarray(ref.poses.p), atol=1e-11)


def test_blank_factors_match_factor_in_either_mode():
    """A sweep's carry starts with placeholder factors: they must have the types of
    `factor`'s in the linear-algebra mode being traced, whatever mode was traced before
    (plain JAX's permutation is the default int, LAPACK's pivots int32), and solve as the
    identity."""
    A = 2.0 * jnp.eye(4)
    x = jnp.arange(4.0)
    for plain in (True, False, True, False):
        _, piv = factor(A, plain)
        b = blank_factors(4, 1, A.dtype, True, plain)
        assert b.piv.dtype == piv.dtype and b.plain == plain
        np.testing.assert_array_equal(factor_solve((b.lu, b.piv), x, plain=plain), x)


def test_tied_keeps_values_and_follows_the_batch():
    """`tied` leaves every leaf bitwise as it is (a zero's sign, inf and NaN included, also
    where the scalar it ties to is negative, infinite or NaN), keeps dtypes, and makes every
    leaf batched under `vmap` when that scalar is: what lets JAX batch a loop's body once."""
    tree = (
        jnp.array([-0.0, 0.0, 1.5, -jnp.inf, jnp.nan]),
        jnp.array(3),
        jnp.array([True, False]),
        jnp.arange(3, dtype=jnp.int32),
    )
    for like in (-2.0, 0.0, -0.0, jnp.inf, jnp.nan, 7.0):
        out = tied(tree, like)
        for a, b in zip(jax.tree_util.tree_leaves(tree), jax.tree_util.tree_leaves(out)):
            assert a.dtype == b.dtype and a.shape == b.shape
            np.testing.assert_array_equal(np.signbit(np.asarray(a)), np.signbit(np.asarray(b)))
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b))  # (NaN == NaN here)
    likes = jnp.array([1.0, -3.0, jnp.inf])
    # `out_axes=None` refuses an output that is batched: every tied leaf must be, while
    # the same leaves untied are not (vmap would broadcast them to any `out_axes=0`).
    for k in range(len(tree)):
        jax.vmap(lambda v, k=k: tree[k], out_axes=None)(likes)
        with pytest.raises(ValueError):
            jax.vmap(lambda v, k=k: tied(tree, v)[k], out_axes=None)(likes)


# jaxlib's LAPACK custom calls with a batched operand (more than the matrix's two
# dimensions): jaxlib splits such a batch over XLA's thread pool and can hang the process
# (jaxsusp._linalg). Read from the lowered program, which holds every solve, those that
# lineax and optimistix build only when lowering included.
_LAPACK_CALL = re.compile(r"stablehlo\.custom_call @(lapack_\w+)\(.*?:\s*\((tensor<[^>]*>)")


def _batched_lapack(fn, *args, shapes=False):
    lowered = jax.jit(fn).lower(*args)
    found = []
    for name, operand in _LAPACK_CALL.findall(lowered.as_text()):
        if operand.count("x") > 2:  # tensor<16x41x2x2xf64>: four dimensions
            found.append((name, operand))
    return (found, lowered.out_info) if shapes else found


@pytest.mark.slow
def test_no_batched_lapack_call_in_batched_sweeps():
    """A `vmap` over designs of a sweep, and of the compliance matrix and characteristic
    values at a state, lowers to no batched LAPACK call: each is LAPACK one matrix at a time
    or plain JAX. (Reverse mode solves with the solver's factors by substitution in plain
    JAX, `test_adjoint_solves_with_the_solvers_jacobian`; lowering a batched gradient here
    would add about 15 s.) A batched one hung the benchmark's `vmap` over 1024 five-link
    designs: the locked spring lengths' 2 x 2 solve, every step of every design in one
    LAPACK LU that split over both pool threads (2026-12-24)."""
    model = jaxsusp.load(CONFIGS / "double_wishbone.toml")
    travel = jnp.linspace(-20.0, 20.0, 3)
    pts = {k: jnp.stack([v, v + 1e-4]) for k, v in model.points.items()}

    def moved(p):
        return eqx.tree_at(lambda m: m.points, model, p)

    def sweep(p):
        res = jaxsusp.sweep(moved(p), travel, throw=False)
        return res.values, res.C, res.states  # every value: lowering drops the unused

    found, (_, _, shapes) = _batched_lapack(jax.vmap(sweep), pts, shapes=True)
    found = {"vmap(sweep)": found}
    # Two designs' states at one step, as shapes (lowered, not compiled).
    states = jax.tree_util.tree_map(
        lambda x: jax.ShapeDtypeStruct(x.shape[:1] + x.shape[2:], x.dtype), shapes
    )
    for what, fn in {
        "vmap(compliance_matrix)": lambda s: jaxsusp.compliance_matrix(model, s),
        "vmap(characteristics)": lambda s: jaxsusp.characteristics(model, s),
    }.items():
        found[what] = _batched_lapack(jax.vmap(fn), states)
    assert not any(found.values()), found
    # The check can fail: a batched LU is found where there is one.
    As = jnp.stack([jnp.eye(3), 2 * jnp.eye(3)])
    assert _batched_lapack(jax.vmap(jnp.linalg.solve), As, As[:, 0])


@pytest.mark.slow
def test_a_sweep_gradient_traces_the_solver_loop_once(monkeypatch):
    """The root's derivative is a custom JVP of the identity on it (`_implicit`), with the
    iterations run on inputs held constant, so a sweep's gradient linearises the Newton loop
    as it was traced: tracing the gradient after the sweep itself traces no root find again
    (when the whole solve was the custom JVP, its rule traced the solve a second time).
    Traced, not compiled; fails on that code (one more). The gradient's values are checked
    against central differences in ``test_optimize.py``, ``test_rear_templates.py`` and the
    benchmark."""
    from jaxsusp._continuation import _kernel
    from jaxsusp._inputs import Drivers, Loads

    calls = []
    root_find = optx.root_find
    monkeypatch.setattr(optx, "root_find", lambda *a, **k: calls.append(1) or root_find(*a, **k))
    model = jaxsusp.load(CONFIGS / "double_wishbone.toml")
    n = 3
    drivers = jax.vmap(lambda w: Drivers((w, w), 0.0))(jnp.linspace(-20.0, 20.0, n))
    loads = jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (n,) + x.shape), Loads())

    def objective(dz):
        pts = dict(model.points)
        pts["L.lca_outer"] = pts["L.lca_outer"].at[2].add(dz)
        m = eqx.tree_at(lambda m: m.points, model, pts)
        res = _kernel._fun(m, drivers, loads, Loads(), 64, False)
        return jnp.sum(res.values["left"]["r_e_mm"])

    jax.jit(objective).trace(jnp.zeros(()))
    traced = len(calls)
    jax.jit(jax.grad(objective)).trace(jnp.zeros(()))
    assert len(calls) == traced
