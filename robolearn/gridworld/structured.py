"""Value iteration that exploits the grid's structure (no transition matrix at all).

On a walled grid every action looks at one of five cells: the cell itself and its
four neighbours (a blocked move reads the cell itself).  With the move model
``success / slip / slip / fail`` the best move value is::

    max(s * max(V_down, V_up) + p * (V_left + V_right),
        s * max(V_left, V_right) + p * (V_up + V_down)) + f * V

(the two vertical moves share their slip targets, as do the two horizontal ones), and
the best action compares that with "stay" (``V``).  One Bellman sweep is therefore a
dozen element-wise operations on shifted views of a padded array.  They are done in
row blocks of about 16k cells so that every temporary stays in the L2 cache; one sweep
then costs about as much as streaming the value array once or twice, instead of a
sparse mat-vec over ``17 S`` non-zeros.

The stopping rule is the one of :func:`robolearn.mdp.value_iteration`:
stop once ``||V_{n+1} - V_n||_inf < eps (1 - gamma) / gamma``, which guarantees
``||V_{n+1} - V*||_inf < eps``.
"""

from __future__ import annotations

import numpy as np

from robolearn import validate
from robolearn.errors import ParameterError
from robolearn.gridworld.world import GridWorld, StochasticModel, resolve_model
from robolearn.mdp import (
    InfiniteHorizonResult,
    check_finite_values,
    check_value_scale,
    discounted_scale,
    greedy,
    stopping_threshold,
)

__all__ = ["STRUCTURED_BYTES_PER_STATE", "grid_q_values", "solve_discounted"]

_BLOCK_CELLS = 16384
#: Peak bytes per cell of :func:`solve_discounted`: two padded value grids, the (S, 5) action
#: values and the greedy policy's arrays.
STRUCTURED_BYTES_PER_STATE = 150  # measured: ~120 (tracemalloc, 300 x 300)


def _refresh_ghosts(Vp: np.ndarray) -> None:
    """Copy the border into the ghost layer: a move off the grid reads the cell itself."""
    Vp[0, 1:-1] = Vp[1, 1:-1]
    Vp[-1, 1:-1] = Vp[-2, 1:-1]
    Vp[:, 0] = Vp[:, 1]
    Vp[:, -1] = Vp[:, -2]


def grid_q_values(
    world: GridWorld, V: np.ndarray, discount: float, model: StochasticModel
) -> np.ndarray:
    """All action values ``Q[s, a]`` (shape ``(S, 5)``) of a value grid, by shifting."""
    validate.instance("world", world, GridWorld)
    validate.instance("model", model, StochasticModel)
    discount = validate.probability("discount", discount)
    n, m = world.shape
    V = validate.array("V", V, finite=False)
    if V.size != n * m:
        raise ParameterError("V", f"needs one value per state ({n * m}), got {V.size}")
    V = V.reshape(n, m)
    Vp = np.pad(V, 1, mode="edge")
    down, up = Vp[2:, 1:-1], Vp[:-2, 1:-1]
    right, left = Vp[1:-1, 2:], Vp[1:-1, :-2]
    s, p, f = model.success, model.slip, model.fail
    q = np.empty((5, n, m))
    q[0] = s * down + p * (left + right) + f * V
    q[1] = s * right + p * (up + down) + f * V
    q[2] = s * up + p * (left + right) + f * V
    q[3] = s * left + p * (up + down) + f * V
    q[4] = V
    q *= discount
    q += world.rewards
    return q.reshape(5, n * m).T


def solve_discounted(
    world: GridWorld,
    discount: float,
    *,
    stochastic: bool | StochasticModel = False,
    eps: float = 1e-6,
    max_iter: int = 100_000,
    tie_tol: float | None = None,
) -> InfiniteHorizonResult:
    """Discounted value iteration on the grid's structure, from ``V_0 = 0``.

    Produces the same iterates as :func:`robolearn.mdp.value_iteration` on
    :func:`~robolearn.gridworld.world.transition_model` (up to rounding), in a
    fraction of the time and memory: a 1000 x 1000 stochastic world at
    ``gamma = 0.8``, ``eps = 1e-6`` takes about a second on one core.
    """
    gamma = validate.discount("discount", discount)
    eps = validate.positive("eps", eps)
    max_iter = validate.positive_int("max_iter", max_iter)
    R = world.rewards
    check_value_scale(float(np.max(np.abs(R))), discounted_scale(gamma), f"discount {gamma:g}")
    model = resolve_model(stochastic)
    n, m = world.shape
    validate.check_memory("world", world.n_states * STRUCTURED_BYTES_PER_STATE,
                          f"value iteration on {n} x {m} cells")
    thr = stopping_threshold(gamma, eps)
    s, p, f = model.success, model.slip, model.fail
    Vp = np.zeros((n + 2, m + 2))
    Wp = np.zeros_like(Vp)
    B = max(1, _BLOCK_CELLS // m)
    bufs = [np.empty((B, m)) for _ in range(4)]
    blocks = [(i, min(i + B, n)) for i in range(0, n, B)]
    it = 0
    residual = np.inf
    converged = False
    while it < max_iter:
        residual = 0.0
        for r0, r1 in blocks:
            h = r1 - r0
            t1, t2, t3, t4 = (b[:h] for b in bufs)
            C = Vp[r0 + 1 : r1 + 1, 1:-1]
            U = Vp[r0:r1, 1:-1]
            D = Vp[r0 + 2 : r1 + 2, 1:-1]
            L = Vp[r0 + 1 : r1 + 1, :-2]
            Rt = Vp[r0 + 1 : r1 + 1, 2:]
            # vertical moves: s*max(D, U) + p*(L + R)
            np.maximum(U, D, out=t1)
            t1 *= s
            np.add(L, Rt, out=t2)
            t2 *= p
            t1 += t2
            # horizontal moves: s*max(L, R) + p*(U + D)
            np.maximum(L, Rt, out=t3)
            t3 *= s
            np.add(U, D, out=t4)
            t4 *= p
            t3 += t4
            np.maximum(t1, t3, out=t1)
            if f:
                np.multiply(C, f, out=t2)
                t1 += t2
            np.maximum(t1, C, out=t1)  # stay
            t1 *= gamma
            t1 += R[r0:r1]
            Wp[r0 + 1 : r1 + 1, 1:-1] = t1
            np.subtract(t1, C, out=t2)
            np.abs(t2, out=t2)
            residual = max(residual, float(t2.max()))
        _refresh_ghosts(Wp)
        Vp, Wp = Wp, Vp
        it += 1
        if residual < thr:
            converged = True
            break
    V = Vp[1:-1, 1:-1].ravel().copy()
    check_finite_values(V)
    Q = grid_q_values(world, V, gamma, model)
    policy, optimal, ties = greedy(Q, tie_tol)
    bound = 0.0 if gamma == 0 else gamma / (1 - gamma) * residual
    return InfiniteHorizonResult(
        values=V, q=Q, policy=policy, optimal=optimal, ties=ties, iterations=it,
        residual=residual, error_bound=bound, converged=converged,
        method="structured_value_iteration",
    )
