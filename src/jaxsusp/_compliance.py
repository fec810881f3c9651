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

The extended matrix (``compliance_matrix(..., spring_locks=True)``, 24 x 24) appends six
DOFs in (left, right) pairs. 18-19: the length of each corner's coil spring (m), loaded by a
pair of equal and opposite forces along the spring (N, + pulling its ends apart; a model built
without one spring per corner has its wheel centre's height there instead). Locking those two
DOFs locks the suspension travel, which is how Adams/Car's "instant axis" method finds the
steer axis (:func:`jaxsusp._characteristics.steer_axis_values`). 20-21: the length of each
corner's damper (stop) line; 22-23: the travel of each anti-roll-bar drop link's arm end
along the link, toward the bar (m; zero rows and columns where a corner has none). Their
rows give the damper's and the bar link's motion ratios.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from . import _indexing as ix
from . import _reduced as reduced
from ._equilibrium import F0, State, local_jacobian
from ._linalg import solve
from ._model import CHASSIS, CoilSpring, Distance, Model, world_point
from ._reduced import tree_of
from ._solver import Factors, local_solve
from ._xla import jit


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
    read zero, as in the full layout. An unsteered axle's placeholder rack reads zero
    throughout."""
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
    if not model.steered:  # a placeholder rack (Model.steered): its rows and columns zero
        w = w.at[12:].set(0.0)
    elif tree.mode[model.rack] == "slider":  # the rack's three entries come last
        w = w.at[-3:].set(reduced.axes(model, tree)[tree.axis_index(model.rack)])
    return ix.set_at(jnp.zeros((n, 18)), (rows, cols), w)


N_LOCKS = 2  # the spring-length DOFs of the extended matrix: 18 left, 19 right
N_EXTRA = 6  # extended DOFs: 18-19 spring lengths, 20-21 damper lines, 22-23 ARB links
DAMPER, ARB_LINK = slice(20, 22), slice(22, 24)


def corner_springs(model: Model) -> tuple:
    """The coil spring of each corner (left, right) whose length locks its travel: the
    template's ``<side>.spring`` (the side the prefix of the wheel centre's key), else the
    corner's only coil spring, else ``None`` (a model built by hand without one spring per
    corner: the lock is then the wheel centre's height, see :func:`lock_loads`)."""
    out = []
    for w in model.wheels:
        side = w.center_key.split(".")[0]
        springs = [e for e in model.elements if isinstance(e, CoilSpring)]
        named = [e for e in springs if e.name == f"{side}.spring"]
        mine = [e for e in springs if e.name.startswith(side + ".")]
        out.append(named[0] if named else mine[0] if len(mine) == 1 else None)
    return tuple(out)


def damper_lines(model: Model) -> tuple:
    """Each corner's damper (stop) line ``(body_i, key_i, body_j, key_j)``: the template's
    ``damper_lower`` / ``damper_upper`` points on the spring's bodies where given (the stops
    act along it), else the spring's own line; ``None`` without a corner spring."""
    out: list[tuple | None] = []
    for spring in corner_springs(model):
        if spring is None:
            out.append(None)
            continue
        side = spring.name.split(".")[0]
        lo, up = f"{side}.damper_lower", f"{side}.damper_upper"
        both = lo in model.points and up in model.points
        out.append((spring.i, lo if both else spring.key_i, spring.j, up if both else spring.key_j))
    return tuple(out)


def arb_links(model: Model) -> tuple:
    """Each corner's anti-roll-bar drop link (the template's ``<side>.arb_drop_link``
    distance joint: ``(arm body, arm point, bar body, bar point)``), ``None`` without one."""
    out = []
    for w in model.wheels:
        side = w.center_key.split(".")[0]
        link = [
            j for j in model.joints if isinstance(j, Distance) and j.name == f"{side}.arb_drop_link"
        ]
        out.append((link[0].i, link[0].key_i, link[0].j, link[0].key_j) if link else None)
    return tuple(out)


def _line_column(model: Model, state: State, n: int, ends, u, values):
    """The column among the solver's ``n`` unknowns of the displacement along ``u`` of the
    points ``ends`` (``((body, key, sign), ...)``, a fixed body's skipped): the generalized
    force of unit forces ``sign * u`` there (module :func:`lock_loads`)."""
    tree = tree_of(model)
    n_full = n - tree.nz + 6 * tree.nb  # the full layout's size, whose padding maps to n
    full, blocks = [], []
    for b, key, sign in ends:
        if b == CHASSIS:
            continue
        xb = world_point(model, state.poses, b, key)
        full.append(np.arange(6 * b, 6 * b + 6))
        blocks.append(sign * jnp.concatenate([u, jnp.cross(xb - state.poses.p[b], u)]))
    item = np.concatenate(full)[None, :]
    rcols, idx = reduced.reduced_columns(model, n_full, item)
    g = jnp.concatenate(blocks) @ ix.rows(values, idx[0])
    col = ix.add_at((n + 1,), (rcols[0],), g)  # the last: reduced padding
    return col[:n]


def _length_column(model, state, n, line, values):
    b_i, k_i, b_j, k_j = line
    x_i = world_point(model, state.poses, b_i, k_i)
    x_j = world_point(model, state.poses, b_j, k_j)
    u = (x_i - x_j) / jnp.linalg.norm(x_i - x_j)
    return _line_column(model, state, n, ((b_i, k_i, 1.0), (b_j, k_j, -1.0)), u, values)


def lock_loads(model: Model, state: State, n: int) -> Float[Array, "{n} 2"]:
    """The two travel-lock DOFs' columns among the solver's ``n`` unknowns: the gradient of
    each corner spring's length with respect to the motion unknowns at ``state`` (the
    generalized force of a unit pair of forces along the spring; zero on the other rows).
    A corner without its spring (:func:`corner_springs`) locks its wheel centre's height
    instead (the column of C's vertical DOF).

    In closed form: with ``u`` the unit vector from the spring's end ``x_j`` to ``x_i``, the
    length moves by ``u . (dp_i + theta_i x (x_i - p_i)) - u . (dp_j + ...)`` for the body
    increments ``(dp, theta)``, mapped to the reduced unknowns by ``T = d dq / d z``
    (:func:`jaxsusp._reduced.reduced_columns`)."""
    E = dof_loads(model, n)
    values = reduced.tangent_values(model, state.poses)
    cols = []
    for i, spring in enumerate(corner_springs(model)):
        if spring is None:
            cols.append(E[:, 6 * i + 2])
            continue
        line = (spring.i, spring.key_i, spring.j, spring.key_j)
        cols.append(_length_column(model, state, n, line, values))
    return jnp.stack(cols, axis=1)


def probe_loads(model: Model, state: State, n: int) -> Float[Array, "{n} 4"]:
    """The columns of the extended matrix's probe DOFs (20-23): each corner's damper-line
    length (:func:`damper_lines`) and the travel of its anti-roll-bar link's arm end along
    the link, toward the bar (:func:`arb_links`); zero where the corner has none. They are
    loaded by nothing the solver applies: their rows read those motions per unit load."""
    values = reduced.tangent_values(model, state.poses)
    zero = jnp.zeros(n)
    cols = [
        zero if line is None else _length_column(model, state, n, line, values)
        for line in damper_lines(model)
    ]
    for link in arb_links(model):
        if link is None:
            cols.append(zero)
            continue
        b_arm, k_arm, b_bar, k_bar = link
        x_arm = world_point(model, state.poses, b_arm, k_arm)
        x_bar = world_point(model, state.poses, b_bar, k_bar)
        u = (x_bar - x_arm) / jnp.linalg.norm(x_bar - x_arm)
        cols.append(_line_column(model, state, n, ((b_arm, k_arm, 1.0),), u, values))
    return jnp.stack(cols, axis=1)


def _loads(model: Model, state: State, n: int, spring_locks: bool):
    E = dof_loads(model, n)
    if spring_locks:
        E = jnp.concatenate([E, lock_loads(model, state, n), probe_loads(model, state, n)], 1)
    return E


def tangent(model: Model, state: State) -> Float[Array, "n n"]:
    """Jacobian of the released residual at the state (scaled units): the leading block of
    the solver's Jacobian in the local coordinates there (rows and columns of the bodies and
    joints; the driver unknowns are what the released residual holds fixed)."""
    J = local_jacobian(model, state)
    m = J.shape[0] - 3
    return J[:m, :m]


@jit
def compliance_matrix(
    model: Model, state: State, spring_locks: bool = False
) -> Float[Array, "18 18"] | Float[Array, "24 24"]:
    """The compliance matrix (SI) at ``state``, in the paper's DOF order; with
    ``spring_locks``, the 24 x 24 extended matrix (module docstring), whose leading 18 x 18
    block is ``C``."""
    A = tangent(model, state)
    E = _loads(model, state, A.shape[0], spring_locks)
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


def compliance_from_factors(
    model: Model, state: State, factors: Factors, spring_locks: bool = False
):
    """:func:`compliance_matrix` from the solver's factors at a converged `state`: no
    Jacobian or factorisation of its own.

    The solver's Jacobian ``J = [[A, B], [Cr, D]]`` borders the released tangent ``A`` with
    the driver unknowns (columns ``B``) and rows (``Cr``, ``D``). With ``J [X1; X2] = [E; 0]``
    and ``J [V1; V2] = [0; I]``: ``A^-1 E = X1 - V1 V2^-1 X2`` (``V2`` is the inverse of the
    Schur complement, so it is invertible whenever ``J`` is).
    """
    n = factors.lu.shape[0]
    m = n - 3
    E = _loads(model, state, n, spring_locks)
    k = E.shape[1]
    rhs = jnp.concatenate([E, jnp.asarray(np.eye(n, 3, -m))], 1)
    X = _inverse_apply(model, state, jax.lax.stop_gradient(factors), rhs)
    EX = E.T @ X
    X1, X2 = EX[:, :k], X[m:, :k]
    V1, V2 = EX[:, k:], X[m:, k:]
    Z = X1 - V1 @ solve(V2, X2, model.plain)
    return -Z / F0


# Mirror image (y -> -y) of a 6-vector [translation; rotation]: y flips, and the rotation,
# an axial vector, flips its x and z components.
MIRROR6 = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])


def mirrored(C: Float[Array, "n n"]) -> Float[Array, "n n"]:
    """``C`` (18 x 18, or the 24 x 24 extended matrix) of the mirror-image axle with left and
    right exchanged.

    The right corner, mirrored, becomes the left corner, so the left-wheel formulas applied
    to the result give the right wheel's characteristic values. A spring (damper line, bar
    link) length is the same in the mirror image; the two sides' exchange places.
    """
    n = C.shape[0]
    m = np.concatenate([MIRROR6, MIRROR6, MIRROR6, np.ones(n - 18)])
    Cm = C * m[:, None] * m[None, :]
    perm = np.concatenate([np.arange(6, 12), np.arange(0, 6), np.arange(12, 18)])
    if n > 18:  # the extended DOFs come in (left, right) pairs
        perm = np.concatenate([perm, np.arange(18, n).reshape(-1, 2)[:, ::-1].ravel()])
    return ix.rows(ix.rows(Cm, perm), perm, axis=1)
