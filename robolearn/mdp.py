"""Finite Markov decision processes: validation, backward induction, value and policy iteration.

Conventions
-----------
- ``S`` states ``0..S-1`` and ``A`` actions ``0..A-1``.
- Transitions are stored as one stacked CSR matrix of shape ``(A * S, S)``: row
  ``a * S + s`` is the distribution of the next state after taking action ``a`` in
  state ``s``.  ``P @ V`` therefore evaluates every action at once and reshapes to
  ``(A, S)``; no Python loop over states (or actions) is involved.
- Rewards are per state-action, ``R[s, a]``; a per-state reward ``R[s]`` is broadcast
  over the actions.  The reward is collected at the instant the action starts, so

  - finite horizon: ``V_0 = 0`` and ``V_k = max_a (R[:, a] + P_a V_{k-1})`` with ``k``
    the number of steps left (with per-state rewards ``V_1 = R``);
  - infinite horizon: ``V = max_a (R[:, a] + gamma P_a V)``.

- Action values are returned as ``Q[s, a]``.

Tie-breaking
------------
Actions whose value is within ``tie_tol`` of the best value of their state are
*tied*.  The reported policy always takes the **lowest action id** among the tied
actions, and the boolean ``ties`` array marks the states with more than one tied
action (``optimal_actions`` lists them).  The default tolerance is
``1e-9 * max(1, max |Q|)``, i.e. ties up to floating-point noise relative to the
scale of the problem.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from robolearn import validate
from robolearn.errors import ArgumentTypeError, ParameterError

if TYPE_CHECKING:
    import scipy.sparse as sp

__all__ = [
    "MAX_VALUE",
    "MDP",
    "ROW_SUM_TOL",
    "FiniteHorizonResult",
    "InfiniteHorizonResult",
    "backward_induction",
    "check_finite_values",
    "check_value_scale",
    "default_tie_tol",
    "discounted_scale",
    "evaluate_finite",
    "evaluate_policy",
    "finite_horizon",
    "finite_horizon_bytes",
    "greedy",
    "policy_iteration",
    "stopping_threshold",
    "value_iteration",
]

# scipy.sparse (~0.2 s to import) is imported in the functions that build or solve sparse
# systems, so that importing the grid world (whose structured solver needs none) stays fast.

ROW_SUM_TOL = 1e-12
#: Largest value magnitude the solvers accept: beyond it a Bellman backup (sums of a few
#: values) could overflow float64 (max 1.8e308) and return non-finite values.
MAX_VALUE = 1e300


@dataclass(frozen=True)
class MDP:
    """A validated finite MDP.

    Build it with :meth:`MDP.from_transitions`; the constructor does not validate.

    Attributes
    ----------
    P : scipy.sparse.csr_array
        Stacked transition matrix, shape ``(A * S, S)``; row ``a * S + s`` is
        ``P(. | s, a)``.
    reward : numpy.ndarray
        Rewards per state-action, shape ``(A, S)`` (stored action-major to match ``P``).
    """

    P: sp.csr_array
    reward: np.ndarray
    _row_cum: np.ndarray | None = field(default=None, repr=False, compare=False)

    @property
    def n_states(self) -> int:
        return int(self.P.shape[1])

    @property
    def n_actions(self) -> int:
        return int(self.P.shape[0] // self.P.shape[1])

    @classmethod
    def from_transitions(
        cls,
        transitions: sp.sparray | sp.spmatrix | np.ndarray | Sequence,
        reward: np.ndarray | Sequence[float],
        *,
        validate: bool = True,
    ) -> MDP:
        """Build an MDP from transitions and rewards.

        Parameters
        ----------
        transitions
            Either a sequence of ``A`` matrices of shape ``(S, S)`` (dense or sparse), a
            dense array of shape ``(A, S, S)``, or an already stacked sparse matrix of
            shape ``(A * S, S)``.
        reward
            Shape ``(S,)`` (per state) or ``(S, A)`` (per state-action).
        validate
            Check non-negativity, row sums (within ``1e-12``) and finite rewards.

        Raises
        ------
        ParameterError
            Naming ``transitions`` or ``reward`` when shapes or values are invalid.
        """
        import scipy.sparse as sp

        if sp.issparse(transitions):
            P = sp.csr_array(transitions, dtype=float)
            S = P.shape[1]
            if S == 0 or P.shape[0] % S != 0:
                raise ParameterError(
                    "transitions", f"stacked matrix must have shape (A*S, S), got {P.shape}"
                )
        else:
            if isinstance(transitions, np.ndarray):
                mats = list(transitions) if transitions.ndim == 3 else None
                if mats is None:
                    raise ParameterError(
                        "transitions", f"dense array must have shape (A, S, S), got "
                        f"{transitions.shape}"
                    )
            else:
                mats = list(transitions)
            if not mats:
                raise ParameterError("transitions", "needs at least one action")
            blocks: list[Any] = []
            for a, M in enumerate(mats):
                M = sp.csr_array(M, dtype=float)
                if M.ndim != 2 or M.shape[0] != M.shape[1]:
                    raise ParameterError(
                        "transitions", f"action {a}: matrix must be square, got {M.shape}"
                    )
                if blocks and M.shape != blocks[0].shape:
                    raise ParameterError(
                        "transitions",
                        f"action {a}: shape {M.shape} differs from action 0 {blocks[0].shape}",
                    )
                blocks.append(M)
            P = sp.csr_array(sp.vstack(blocks, format="csr"))
        P.sum_duplicates()
        P.sort_indices()
        S = P.shape[1]
        A = P.shape[0] // S
        R = np.asarray(reward, dtype=float)
        if R.shape == (S,):
            R_as = np.broadcast_to(R, (A, S)).copy()
        elif R.shape == (S, A):
            R_as = np.ascontiguousarray(R.T)
        else:
            raise ParameterError(
                "reward", f"must have shape ({S},) or ({S}, {A}), got {R.shape}"
            )
        mdp = cls(P=P, reward=R_as)
        if validate:
            mdp.validate()
        return mdp

    def validate(self) -> None:
        """Raise :class:`ParameterError` unless transitions are stochastic and rewards finite."""
        P = self.P
        if P.nnz and not np.all(np.isfinite(P.data)):
            raise ParameterError("transitions", "contain non-finite probabilities")
        if P.nnz and P.data.min() < 0:
            k = int(np.argmin(P.data))
            row = int(np.searchsorted(P.indptr, k, side="right") - 1)
            a, s = divmod(row, self.n_states)
            raise ParameterError(
                "transitions", f"negative probability {P.data[k]:g} (action {a}, state {s})"
            )
        sums = np.asarray(P.sum(axis=1)).ravel()
        bad = np.flatnonzero(np.abs(sums - 1.0) > ROW_SUM_TOL)
        if bad.size:
            a, s = divmod(int(bad[0]), self.n_states)
            raise ParameterError(
                "transitions",
                f"{bad.size} rows do not sum to 1 within {ROW_SUM_TOL:g} "
                f"(first: action {a}, state {s}, sum {sums[bad[0]]:.17g})",
            )
        if not np.all(np.isfinite(self.reward)):
            raise ParameterError("reward", "contains non-finite values")

    def transition_matrix(self, action: int) -> sp.csr_array:
        """The ``(S, S)`` matrix of one action."""
        import scipy.sparse as sp

        action = validate.integer("action", action, minimum=0, maximum=self.n_actions - 1)
        S = self.n_states
        return sp.csr_array(self.P[action * S : (action + 1) * S])

    def policy_matrix(self, policy: np.ndarray) -> sp.csr_array:
        """``P_pi`` with ``P_pi[s] = P(. | s, policy[s])`` (rows picked from the stack)."""
        policy = self.check_policy(policy)
        import scipy.sparse as sp

        rows = policy * self.n_states + np.arange(self.n_states)
        return sp.csr_array(self.P[rows])

    def policy_reward(self, policy: np.ndarray) -> np.ndarray:
        """``R_pi[s] = R[s, policy[s]]``."""
        policy = self.check_policy(policy)
        return self.reward[policy, np.arange(self.n_states)]

    def q_values(self, V: np.ndarray, discount: float = 1.0) -> np.ndarray:
        """``Q[s, a] = R[s, a] + discount * sum_s' P(s'|s,a) V[s']``, shape ``(S, A)``."""
        V = validate.array("V", V, shape=(self.n_states,), finite=False)
        discount = validate.finite("discount", discount)
        Q = (self.P @ V).reshape(self.n_actions, self.n_states)
        Q *= discount
        Q += self.reward
        return Q.T

    def check_policy(self, policy: np.ndarray) -> np.ndarray:
        """``policy`` as an ``intp`` array of shape ``(S,)``; :class:`ParameterError` otherwise."""
        policy = np.asarray(policy)
        if policy.shape != (self.n_states,) or not np.issubdtype(policy.dtype, np.integer):
            raise ParameterError(
                "policy", f"must be an integer array of shape ({self.n_states},)"
            )
        if policy.size and (policy.min() < 0 or policy.max() >= self.n_actions):
            raise ParameterError("policy", f"action ids must lie in [0, {self.n_actions})")
        return policy.astype(np.intp, copy=False)

    def sample_next(
        self, states: np.ndarray, actions: np.ndarray, rng: np.random.Generator
    ) -> np.ndarray:
        """Sample one successor for each ``(states[i], actions[i])`` pair, vectorised.

        Uses a single ``searchsorted`` over the per-row cumulative probabilities,
        shifted by the row number so all rows live in one sorted array.
        """
        states = _ids("states", states, self.n_states)
        actions = _ids("actions", actions, self.n_actions)
        try:
            np.broadcast_shapes(states.shape, actions.shape)
        except ValueError:
            raise ParameterError("actions", f"shape {actions.shape} does not match the states' "
                                 f"{states.shape}") from None
        validate.instance("rng", rng, np.random.Generator, "numpy Generator")
        if self._row_cum is None:
            P = self.P
            row_of = np.repeat(np.arange(P.shape[0]), np.diff(P.indptr))
            cum = np.cumsum(P.data)
            start = np.concatenate([[0.0], cum])[P.indptr[:-1]]
            within = cum - start[row_of]
            # Close each row exactly at 1 so rounding cannot leak into the next row.
            last = P.indptr[1:] - 1
            within[last[np.diff(P.indptr) > 0]] = 1.0
            object.__setattr__(self, "_row_cum", row_of + within)
        rows = actions * self.n_states + states
        u = rng.random(rows.shape)
        # Strictly inside (0, 1) so the key never equals a row boundary.
        u = np.clip(u, 1e-300, 1.0 - 1e-16)
        assert self._row_cum is not None  # set just above
        k = np.searchsorted(self._row_cum, rows + u, side="left")
        return self.P.indices[k]


def check_value_scale(max_abs_reward: float, factor: float, what: str) -> None:
    """Refuse rewards whose values (up to ``max_abs_reward * factor``) would overflow.

    ``factor`` is the horizon ``T`` (finite horizon) or ``1 / (1 - gamma)`` (discounted):
    ``|V| <= factor * max |R|``.
    """
    bound = float(max_abs_reward) * float(factor)
    if not np.isfinite(max_abs_reward):
        raise ParameterError("reward", "contains non-finite values")
    if bound > MAX_VALUE:
        raise ParameterError(
            "reward", f"|R| up to {max_abs_reward:.3g} with {what} gives values up to "
            f"{bound:.3g} (|V| <= {factor:.3g} max |R|), beyond the {MAX_VALUE:g} the solvers "
            "accept without float64 overflow; scale the rewards down"
        )


def check_finite_values(values: np.ndarray) -> None:
    """Last line of defence: a solver never returns non-finite values as a result."""
    if not np.all(np.isfinite(values)):
        raise ParameterError("reward", "the values overflowed float64; scale the rewards down")


def finite_horizon_bytes(n_states: int, n_actions: int, horizon: int) -> int:
    """Bytes of the tables of :class:`FiniteHorizonResult` (values, q, policy, optimal, ties)."""
    per_stage = n_states * (8 + 8 * n_actions + np.dtype(np.intp).itemsize + n_actions + 1)
    return (int(horizon) + 1) * per_stage


def greedy(Q: np.ndarray, tie_tol: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Greedy policy of ``Q`` (shape ``(S, A)``) with the documented tie rule.

    Returns
    -------
    policy : (S,) int array
        Lowest action id among the actions within ``tie_tol`` of the best.
    optimal : (S, A) bool array
        Which actions are (tied-)optimal in each state.
    ties : (S,) bool array
        States with more than one optimal action.
    """
    Q = np.asarray(Q, dtype=float)
    best = Q.max(axis=1)
    if tie_tol is None:
        tie_tol = default_tie_tol(Q)
    optimal = Q >= (best - tie_tol)[:, None]
    policy = np.argmax(optimal, axis=1)
    ties = optimal.sum(axis=1) > 1
    return policy, optimal, ties


def default_tie_tol(Q: np.ndarray) -> float:
    """``1e-9 * max(1, max |Q|)``: equality up to rounding at the problem's scale."""
    scale = float(np.max(np.abs(Q))) if np.size(Q) else 0.0
    return 1e-9 * max(1.0, scale)


@dataclass(frozen=True)
class FiniteHorizonResult:
    """Backward-induction output, indexed by the number of steps left.

    Index convention: entry ``k`` of every array is for ``k`` steps left, ``k = 0..T``.
    ``values[0] = 0`` (nothing left to collect); ``q[0]`` is all zeros and
    ``policy[0] = -1`` (no decision is taken with no steps left).  The course code
    stored the same tables with index ``0 = T`` steps left; :meth:`course_index`
    converts (course index ``t = T - k``).

    Attributes
    ----------
    values : (T+1, S) array
    q : (T+1, S, A) array
    policy : (T+1, S) int array
    optimal : (T+1, S, A) bool array
    ties : (T+1, S) bool array
    """

    values: np.ndarray
    q: np.ndarray
    policy: np.ndarray
    optimal: np.ndarray
    ties: np.ndarray

    @property
    def horizon(self) -> int:
        return self.values.shape[0] - 1

    def course_index(self, steps_left: int) -> int:
        """Index in the course's tables (0 = T steps left) of ``steps_left``."""
        steps_left = validate.integer("steps_left", steps_left)
        if not 0 <= steps_left <= self.horizon:
            raise ParameterError("steps_left", f"must lie in [0, {self.horizon}]")
        return self.horizon - steps_left


def _ids(name: str, value, n: int) -> np.ndarray:
    """``value`` as an integer array of ids in ``[0, n)``; :class:`ParameterError` otherwise."""
    if value is None or isinstance(value, str | bytes):
        raise ArgumentTypeError(name, f"must be integer ids, got {type(value).__name__}")
    arr = np.asarray(value)
    if not np.issubdtype(arr.dtype, np.integer):
        raise ParameterError(name, f"must be integer ids in [0, {n}), got dtype {arr.dtype}")
    if arr.size and (arr.min() < 0 or arr.max() >= n):
        raise ParameterError(name, f"ids must lie in [0, {n}), got {arr.min()} .. {arr.max()}")
    return arr


def backward_induction(mdp: MDP, horizon: int) -> Iterator[tuple[int, np.ndarray, np.ndarray]]:
    """Stream the stages of backward induction: yield ``(k, V_k, Q_k)`` for ``k = 1..T``.

    ``V_k = max_a (R_a + P_a V_{k-1})`` with ``V_0 = 0``; ``Q_k`` has shape ``(S, A)``.
    Only two stages are held at a time (``O(S A)`` memory, whatever ``T``), so callers that
    need one cell or the last stage need not store the ``(T+1, S, A)`` tables.  Rewards
    whose values could overflow over ``T`` stages are refused before the first stage.
    """
    T = validate.positive_int("horizon", horizon)
    check_value_scale(_max_abs(mdp.reward), T, f"a horizon of {T}")
    V = np.zeros(mdp.n_states)
    stages: Iterator[int] | range = range(1, T + 1)
    if T * mdp.n_states >= 10_000_000:  # seconds of work: show a bar (stderr, TTY only)
        from robolearn.progress import progress

        stages = progress(stages, desc="backward induction", total=T)
    for k in stages:
        Q = mdp.q_values(V, 1.0)
        V = Q.max(axis=1)
        yield k, V, Q


def finite_horizon(
    mdp: MDP, horizon: int, *, tie_tol: float | None = None
) -> FiniteHorizonResult:
    """Backward induction ``V_k = max_a (R_a + P_a V_{k-1})``, ``V_0 = 0``, for ``k = 1..T``.

    The tie tolerance (when not given) is :func:`default_tie_tol` of each stage's ``Q``.

    Raises
    ------
    ParameterError
        Naming ``horizon`` when the tables (:func:`finite_horizon_bytes`) exceed the memory
        budget of :func:`robolearn.validate.memory_budget`, or ``reward`` when the values
        would overflow; both before anything is allocated.
    """
    T = validate.positive_int("horizon", horizon)
    S, A = mdp.n_states, mdp.n_actions
    check_value_scale(_max_abs(mdp.reward), T, f"a horizon of {T}")
    validate.check_memory(
        "horizon", finite_horizon_bytes(S, A, T),
        f"the tables of horizon {T} ({T + 1} stages x {S} states x {A} actions)",
    )
    values = np.zeros((T + 1, S))
    q = np.zeros((T + 1, S, A))
    policy = np.full((T + 1, S), -1, dtype=np.intp)
    optimal = np.zeros((T + 1, S, A), dtype=bool)
    ties = np.zeros((T + 1, S), dtype=bool)
    for k, Vk, Qk in backward_induction(mdp, T):
        q[k] = Qk
        values[k] = Vk
        policy[k], optimal[k], ties[k] = greedy(Qk, tie_tol)
    check_finite_values(values[T])
    return FiniteHorizonResult(values=values, q=q, policy=policy, optimal=optimal, ties=ties)


def evaluate_finite(mdp: MDP, policy: np.ndarray) -> np.ndarray:
    """Exact expected return of a time-indexed policy.

    ``policy`` has shape ``(T+1, S)`` in the steps-left convention of
    :class:`FiniteHorizonResult` (row 0 is ignored).  Returns ``W`` of shape
    ``(T+1, S)`` with ``W[k, s]`` the expected sum of the next ``k`` rewards from ``s``.
    """
    policy = np.asarray(policy)
    if policy.ndim != 2 or policy.shape[1] != mdp.n_states or policy.shape[0] < 1:
        raise ParameterError("policy", f"must have shape (T+1, {mdp.n_states})")
    W = np.zeros(policy.shape, dtype=float)
    for k in range(1, policy.shape[0]):
        W[k] = mdp.policy_reward(policy[k]) + mdp.policy_matrix(policy[k]) @ W[k - 1]
    return W


@dataclass(frozen=True)
class InfiniteHorizonResult:
    """Discounted solution.

    Attributes
    ----------
    values : (S,) array
        For value iteration: the last iterate, with ``||values - V*||_inf <= error_bound``.
    q : (S, A) array
        ``R + discount * P values``.
    policy, optimal, ties
        Greedy policy of ``q`` with the module's tie rule.
    iterations : int
        Bellman sweeps (value iteration) or policy-improvement steps (policy iteration).
    residual : float
        Last sup-norm change ``||V_n - V_{n-1}||_inf`` (0 for policy iteration).
    error_bound : float
        Guaranteed bound on ``||values - V*||_inf`` (rounding aside).
    converged : bool
    method : str
    """

    values: np.ndarray
    q: np.ndarray
    policy: np.ndarray
    optimal: np.ndarray
    ties: np.ndarray
    iterations: int
    residual: float
    error_bound: float
    converged: bool
    method: str


def _max_abs(a: np.ndarray) -> float:
    return float(np.max(np.abs(a))) if np.size(a) else 0.0


def discounted_scale(discount: float) -> float:
    """``1 / (1 - gamma)``: ``|V| <= max |R| / (1 - gamma)`` for a discounted MDP."""
    return 1.0 / (1.0 - discount)


def stopping_threshold(discount: float, eps: float) -> float:
    """Sup-norm change below which value iteration stops: ``eps * (1 - gamma) / gamma``.

    For a ``gamma``-contraction ``T`` with iterates ``V_{n+1} = T V_n``,
    ``||V_{n+1} - V*|| <= gamma / (1 - gamma) * ||V_{n+1} - V_n||``, so stopping once
    ``||V_{n+1} - V_n||_inf < eps (1 - gamma) / gamma`` guarantees
    ``||V_{n+1} - V*||_inf < eps``.  (The greedy policy of that ``V_{n+1}`` is then
    ``2 gamma eps / (1 - gamma)``-optimal.)  For ``gamma = 0`` one sweep is exact.
    """
    if discount == 0.0:
        return np.inf
    return eps * (1.0 - discount) / discount


def value_iteration(
    mdp: MDP,
    discount: float,
    *,
    eps: float = 1e-6,
    max_iter: int = 100_000,
    v0: np.ndarray | None = None,
    tie_tol: float | None = None,
) -> InfiniteHorizonResult:
    """Value iteration with the sup-norm stopping rule of :func:`stopping_threshold`.

    Starts from ``v0`` (default zeros) and stops as soon as
    ``||V_{n+1} - V_n||_inf < eps (1 - gamma) / gamma``; the returned ``V_{n+1}``
    then satisfies ``||V_{n+1} - V*||_inf < eps``.
    """
    gamma = validate.discount("discount", discount)
    eps = validate.positive("eps", eps)
    max_iter = validate.positive_int("max_iter", max_iter)
    S, A = mdp.n_states, mdp.n_actions
    check_value_scale(_max_abs(mdp.reward), discounted_scale(gamma), f"discount {gamma:g}")
    V = np.zeros(S) if v0 is None else np.array(v0, dtype=float)
    if V.shape != (S,):
        raise ParameterError("v0", f"must have shape ({S},)")
    if not np.all(np.isfinite(V)) or _max_abs(V) > MAX_VALUE:
        raise ParameterError("v0", f"must be finite with |v0| <= {MAX_VALUE:g}")
    thr = stopping_threshold(gamma, eps)
    residual = np.inf
    it = 0
    converged = False
    while it < max_iter:
        Qas = (mdp.P @ V).reshape(A, S)
        Qas *= gamma
        Qas += mdp.reward
        V_new = Qas.max(axis=0)
        residual = float(np.max(np.abs(V_new - V))) if S else 0.0
        V = V_new
        it += 1
        if residual < thr:
            converged = True
            break
    check_finite_values(V)
    Q = mdp.q_values(V, gamma)
    policy, optimal, ties = greedy(Q, tie_tol)
    bound = 0.0 if gamma == 0 else gamma / (1 - gamma) * residual
    return InfiniteHorizonResult(
        values=V, q=Q, policy=policy, optimal=optimal, ties=ties, iterations=it,
        residual=residual, error_bound=bound, converged=converged, method="value_iteration",
    )


def evaluate_policy(mdp: MDP, policy: np.ndarray, discount: float) -> np.ndarray:
    """Exact ``V_pi`` from the sparse linear system ``(I - gamma P_pi) V = R_pi``."""
    gamma = validate.discount("discount", discount)
    P_pi = mdp.policy_matrix(policy)
    R_pi = mdp.policy_reward(policy)
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    M = sp.identity(mdp.n_states, format="csc") - gamma * P_pi.tocsc()
    return np.asarray(spla.spsolve(M, R_pi), dtype=float).ravel()


def policy_iteration(
    mdp: MDP,
    discount: float,
    *,
    max_iter: int = 1000,
    policy0: np.ndarray | None = None,
    tie_tol: float | None = None,
) -> InfiniteHorizonResult:
    """Howard's policy iteration with exact (sparse direct) policy evaluation.

    The improvement step keeps the current action whenever it is tied with the best
    (so the loop cannot cycle between equally good policies) and stops when the
    policy no longer changes.  The returned ``policy`` is then re-derived from the
    final ``Q`` with the module's lowest-id tie rule, so it is comparable with
    :func:`value_iteration`.
    """
    gamma = validate.discount("discount", discount)
    max_iter = validate.positive_int("max_iter", max_iter)
    check_value_scale(_max_abs(mdp.reward), discounted_scale(gamma), f"discount {gamma:g}")
    S = mdp.n_states
    if policy0 is None:
        policy = np.argmax(mdp.reward, axis=0).astype(np.intp)
    else:
        policy = mdp.check_policy(policy0).copy()
    it = 0
    converged = False
    V = np.zeros(S)
    while it < max_iter:
        V = evaluate_policy(mdp, policy, gamma)
        Q = mdp.q_values(V, gamma)
        tol = default_tie_tol(Q) if tie_tol is None else tie_tol
        best = Q.max(axis=1)
        current = Q[np.arange(S), policy]
        change = current < best - tol
        it += 1
        if not change.any():
            converged = True
            break
        policy = np.where(change, np.argmax(Q, axis=1), policy)
    check_finite_values(V)
    Q = mdp.q_values(V, gamma)
    pol, optimal, ties = greedy(Q, tie_tol)
    return InfiniteHorizonResult(
        values=V, q=Q, policy=pol, optimal=optimal, ties=ties, iterations=it,
        residual=0.0, error_bound=0.0, converged=converged, method="policy_iteration",
    )
