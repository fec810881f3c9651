"""The 18 x 18 compliance matrix of the axle at an operating point (paper eq. 1-4).

DOF order (0-based here, 1-based in the paper): 0-5 left wheel centre x, y, z, rx, ry, rz;
6-11 right wheel centre; 12-17 rack x, y, z, rx, ry, rz. Translations in m, rotations in rad
about the global axes, forces in N, moments in N*m: ``C[i, j]`` is the displacement of DOF
``i`` per unit load at DOF ``j``.

``C`` is the tangent of the equilibrium: the Jacobian ``A`` of the residual with the drivers
released (jack and tyre forces held as dead loads, the steering wheel held at its angle) at
the converged state (assembled from the elements' closed-form blocks,
:mod:`jaxsusp._assembly`), and ``C = -E^T A^{-1} E / F0`` where ``E`` picks the
generalized-force rows of the wheel carriers and the rack.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from . import _reduced as reduced
from ._equilibrium import F0, State, local_jacobian
from ._linalg import solve
from ._model import Model
from ._reduced import tree_of
from ._solver import Factors, local_solve


def _dof_rows(model: Model):
    """The DOFs' rows in the full layout (6 per body)."""
    rows: list[int] = []
    for body in (model.wheels[0].carrier, model.wheels[1].carrier, model.rack):
        rows.extend(range(6 * body, 6 * body + 6))
    return jnp.array(rows)


def dof_loads(model: Model, n: int) -> Float[Array, "{n} 18"]:
    """``E`` (n, 18): the DOFs' generalized forces among the solver's ``n`` unknowns (rows),
    so that ``E^T x`` reads the DOFs' displacements from the unknowns ``x``. The carriers
    are free roots of the tree (:mod:`jaxsusp._reduced`): their six coordinates are
    unknowns of their own. A rack that slides in its housing has one unknown, its travel
    ``s`` along the housing's axis ``a``: its translation is ``a s`` and it does not turn,
    so its rows of ``E`` are ``a`` (x, y, z) and zero (rotations): the DOFs the housing fixes
    read zero, as in the full layout."""
    tree = tree_of(model)
    rows, cols = [], []
    for k, body in enumerate((model.wheels[0].carrier, model.wheels[1].carrier, model.rack)):
        if tree.mode[body] == "slider":
            rows += [tree.trans_cols[body][0]] * 3
            cols += [6 * k, 6 * k + 1, 6 * k + 2]
        else:
            rows += tree.trans_cols[body] + tree.rot_cols[body]
            cols += list(range(6 * k, 6 * k + 6))
    w = jnp.ones(len(rows))
    if tree.mode[model.rack] == "slider":  # the rack's three entries come last
        w = w.at[-3:].set(reduced.axes(model, tree)[tree.axis_index(model.rack)])
    return jnp.zeros((n, 18)).at[np.asarray(rows), np.asarray(cols)].set(w)


def tangent(model: Model, state: State) -> Float[Array, "n n"]:
    """Jacobian of the released residual at the state (scaled units): the leading block of
    the solver's Jacobian in the local coordinates there (rows and columns of the bodies and
    joints; the driver unknowns are what the released residual holds fixed)."""
    J = local_jacobian(model, state)
    m = J.shape[0] - 3
    return J[:m, :m]


@eqx.filter_jit
def compliance_matrix(model: Model, state: State) -> Float[Array, "18 18"]:
    """The compliance matrix (SI) at ``state``, in the paper's DOF order."""
    A = tangent(model, state)
    E = dof_loads(model, A.shape[0])
    X = solve(A, E, model.plain)
    return -(E.T @ X) / F0


@eqx.filter_custom_jvp
def _inverse_apply(model, state, factors, rhs):
    """``J^-1 rhs`` with ``J`` the solver's Jacobian at ``state`` in its local coordinates,
    from the solver's factors of it. Differentiable in `model` and `state`: the tangent is
    ``-J^-1 dJ J^-1 rhs`` with ``dJ`` the forward-mode derivative of the Jacobian, formed
    only when derivatives are taken."""
    del model, state
    return local_solve(factors, rhs)


@_inverse_apply.def_jvp
def _inverse_apply_jvp(primals, tangents):
    model, state, factors, rhs = primals
    t_model, t_state, _, _ = tangents
    X = local_solve(factors, rhs)
    _, dJ = eqx.filter_jvp(local_jacobian, (model, state), (t_model, t_state))
    if dJ is None:
        return X, None
    return X, -local_solve(factors, dJ @ X)


def compliance_from_factors(model: Model, state: State, factors: Factors):
    """:func:`compliance_matrix` from the solver's factors at a converged `state`: no
    Jacobian or factorisation of its own.

    The solver's Jacobian ``J = [[A, B], [Cr, D]]`` borders the released tangent ``A`` with
    the driver unknowns (columns ``B``) and rows (``Cr``, ``D``). With ``J [X1; X2] = [E; 0]``
    and ``J [V1; V2] = [0; I]``: ``A^-1 E = X1 - V1 V2^-1 X2`` (``V2`` is the inverse of the
    Schur complement, so it is invertible whenever ``J`` is).
    """
    n = factors.lu.shape[0]
    m = n - 3
    E = dof_loads(model, n)
    rhs = jnp.concatenate([E, jnp.zeros((n, 3)).at[m + jnp.arange(3), jnp.arange(3)].set(1.0)], 1)
    X = _inverse_apply(model, state, jax.lax.stop_gradient(factors), rhs)
    EX = E.T @ X
    X1, X2 = EX[:, :18], X[m:, :18]
    V1, V2 = EX[:, 18:], X[m:, 18:]
    Z = X1 - V1 @ solve(V2, X2, model.plain)
    return -Z / F0


# Mirror image (y -> -y) of a 6-vector [translation; rotation]: y flips, and the rotation,
# an axial vector, flips its x and z components.
MIRROR6 = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])


def mirrored(C: Float[Array, "18 18"]) -> Float[Array, "18 18"]:
    """``C`` of the mirror-image axle with left and right exchanged.

    The right corner, mirrored, becomes the left corner, so the left-wheel formulas applied
    to the result give the right wheel's characteristic values.
    """
    m = jnp.concatenate([MIRROR6, MIRROR6, MIRROR6])
    Cm = C * m[:, None] * m[None, :]
    perm = jnp.concatenate([jnp.arange(6, 12), jnp.arange(0, 6), jnp.arange(12, 18)])
    return Cm[perm][:, perm]
