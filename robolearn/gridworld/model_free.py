"""Model-free learning on the same MDP: tabular Q-learning and TD(0) with linear features.

Both run ``batch`` episodes in lock-step (vectorised over episodes) from uniformly
random start states ("exploring starts") and track ``||V - V*||_inf / ||V*||_inf``
against the number of episodes, where ``V*`` comes from value iteration.

Step sizes: every (state, action) pair (Q-learning) or feature (TD) has its own
``alpha = n ** -omega`` with ``n`` the number of batches that updated it, applied to
the *mean* correction over the batch (a synchronous mini-batch update, so duplicates
in a batch never overshoot).  For one-hot features TD(0) is exactly tabular TD(0).
The reward convention is the package's: ``r(s)`` is collected as the action starts,
``Q(s, a) = R(s, a) + gamma E[max_a' Q(s', a')]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robolearn import validate
from robolearn.errors import ParameterError
from robolearn.gridworld.world import GridWorld
from robolearn.mdp import MDP

__all__ = [
    "LearningCurve", "coarse_features", "one_hot_features", "q_learning", "td0_linear",
    "td_fixed_point", "visitation",
]


@dataclass(frozen=True)
class LearningCurve:
    """Error after each evaluation point.

    Attributes
    ----------
    episodes : (K,) int array
        Episodes completed at each evaluation.
    errors : (K,) array
        ``||V - V*||_inf / max(1, ||V*||_inf)``.
    values : (S,) array
        Final value estimate.
    params : array
        Final ``Q`` (S, A) for Q-learning, weights (d,) for TD.
    """

    episodes: np.ndarray
    errors: np.ndarray
    values: np.ndarray
    params: np.ndarray


def _check_run(episodes: int, episode_length: int, batch: int, omega: float) -> None:
    for name, v in (("episodes", episodes), ("episode_length", episode_length), ("batch", batch)):
        validate.positive_int(name, v)
    if not 0.5 < omega <= 1.0:
        raise ParameterError("omega", f"must lie in (0.5, 1] for convergence, got {omega}")


def _rel_err(V: np.ndarray, v_star: np.ndarray) -> float:
    return float(np.max(np.abs(V - v_star)) / max(1.0, float(np.max(np.abs(v_star)))))


def q_learning(
    mdp: MDP,
    discount: float,
    v_star: np.ndarray,
    *,
    episodes: int = 20_000,
    episode_length: int = 30,
    batch: int = 100,
    omega: float = 0.7,
    epsilon: float = 1.0,
    n_evals: int = 50,
    seed: int | np.random.Generator = 0,
) -> LearningCurve:
    """Tabular Q-learning with an epsilon-greedy behaviour policy (default: uniform random).

    Q-learning is off-policy, so the uniform behaviour (``epsilon = 1``) still learns
    ``Q*``; it visits every pair, which the exploring starts alone would not.
    """
    gamma = validate.discount("discount", discount)
    _check_run(episodes, episode_length, batch, omega)
    validate.probability("epsilon", epsilon)
    rng = np.random.default_rng(seed)
    S, A = mdp.n_states, mdp.n_actions
    v_star = np.asarray(v_star, dtype=float)
    Q = np.zeros((S, A))
    visits = np.zeros(S * A)
    n_batches = -(-int(episodes) // int(batch))
    eval_at = set(np.unique(np.linspace(1, n_batches, min(n_evals, n_batches)).astype(int)))
    ep_log, err_log = [], []
    R = mdp.reward  # (A, S)
    for b in range(1, n_batches + 1):
        s = rng.integers(0, S, batch)
        for _ in range(episode_length):
            greedy_a = np.argmax(Q[s], axis=1)
            explore = rng.random(batch) < epsilon
            a = np.where(explore, rng.integers(0, A, batch), greedy_a)
            s2 = mdp.sample_next(s, a, rng)
            target = R[a, s] + gamma * Q[s2].max(axis=1)
            idx = s * A + a
            delta = target - Q.flat[idx]
            cnt = np.bincount(idx, minlength=S * A)
            hit = np.flatnonzero(cnt)
            mean_delta = np.bincount(idx, weights=delta, minlength=S * A)[hit] / cnt[hit]
            visits[hit] += 1
            Q.flat[hit] += visits[hit] ** -omega * mean_delta
            s = s2
        if b in eval_at:
            ep_log.append(min(b * batch, episodes))
            err_log.append(_rel_err(Q.max(axis=1), v_star))
    return LearningCurve(np.array(ep_log), np.array(err_log), Q.max(axis=1), Q)


def td0_linear(
    mdp: MDP,
    policy: np.ndarray,
    discount: float,
    features: np.ndarray,
    v_star: np.ndarray,
    *,
    episodes: int = 20_000,
    episode_length: int = 30,
    batch: int = 100,
    omega: float = 0.7,
    n_evals: int = 50,
    seed: int | np.random.Generator = 0,
) -> LearningCurve:
    """On-policy TD(0) evaluation of ``policy`` with ``V(s) = features[s] @ w``.

    The update is diagonally preconditioned: feature ``f`` moves by
    ``alpha_f * sum_b delta_b phi_f(s_b) / sum_b phi_f(s_b)^2`` (a per-state average
    for one-hot features, where TD(0) is tabular and converges to ``V_pi``).  The
    preconditioning leaves the TD fixed point (:func:`td_fixed_point`) unchanged, but with
    strongly overlapping features and this world's 1e5-scale rewards the iterates stay
    noisy around it; the convergence figure therefore uses one-hot features.
    """
    gamma = validate.discount("discount", discount)
    _check_run(episodes, episode_length, batch, omega)
    Phi = np.asarray(features, dtype=float)
    S = mdp.n_states
    if Phi.ndim != 2 or Phi.shape[0] != S or not np.all(np.isfinite(Phi)):
        raise ParameterError("features", f"must be a finite array of shape ({S}, d)")
    policy = mdp.check_policy(policy)
    rng = np.random.default_rng(seed)
    v_star = np.asarray(v_star, dtype=float)
    w = np.zeros(Phi.shape[1])
    updates = np.zeros(Phi.shape[1])
    n_batches = -(-int(episodes) // int(batch))
    eval_at = set(np.unique(np.linspace(1, n_batches, min(n_evals, n_batches)).astype(int)))
    ep_log, err_log = [], []
    R_pi = mdp.policy_reward(policy)
    for b in range(1, n_batches + 1):
        s = rng.integers(0, S, batch)
        for _ in range(episode_length):
            s2 = mdp.sample_next(s, policy[s], rng)
            phi = Phi[s]
            delta = R_pi[s] + gamma * (Phi[s2] @ w) - phi @ w
            mass = (phi**2).sum(axis=0)
            hit = mass > 0
            updates[hit] += 1
            w[hit] += updates[hit] ** -omega * (delta @ phi[:, hit]) / mass[hit]
            s = s2
        if b in eval_at:
            ep_log.append(min(b * batch, episodes))
            err_log.append(_rel_err(Phi @ w, v_star))
    return LearningCurve(np.array(ep_log), np.array(err_log), Phi @ w, w)


def visitation(mdp: MDP, policy: np.ndarray, episode_length: int) -> np.ndarray:
    """State distribution of the TD samples: uniform starts, ``episode_length`` steps."""
    P_pi = mdp.policy_matrix(policy)
    d = np.full(mdp.n_states, 1.0 / mdp.n_states)
    mu = np.zeros(mdp.n_states)
    for _ in range(int(episode_length)):
        mu += d
        d = P_pi.T @ d
    return mu / mu.sum()


def td_fixed_point(
    mdp: MDP, policy: np.ndarray, discount: float, features: np.ndarray, weights: np.ndarray
) -> np.ndarray:
    """Weights ``w`` solving ``Phi^T M (Phi - gamma P_pi Phi) w = Phi^T M R_pi``, ``M = diag(mu)``."""
    gamma = validate.discount("discount", discount)
    Phi = np.asarray(features, dtype=float)
    M = np.asarray(weights, dtype=float)[:, None]
    P_pi = mdp.policy_matrix(policy)
    A = Phi.T @ (M * (Phi - gamma * (P_pi @ Phi)))
    b = Phi.T @ (M[:, 0] * mdp.policy_reward(policy))
    return np.linalg.lstsq(A, b, rcond=None)[0]


def one_hot_features(n_states: int) -> np.ndarray:
    """The tabular case of linear features: the identity."""
    return np.eye(n_states)


def coarse_features(world: GridWorld, *, centres: tuple[int, int] = (4, 4)) -> np.ndarray:
    """Symbol indicators plus Gaussian bumps on a coarse lattice: cannot represent ``V*`` exactly.

    Columns: one indicator per symbol present in the world, then
    ``centres[0] * centres[1]`` radial basis functions (width about one lattice spacing).
    """
    n, m = world.shape
    syms = sorted(set(world.symbols.ravel()))
    ind = np.stack([(world.symbols == s).ravel().astype(float) for s in syms], axis=1)
    r, c = np.divmod(np.arange(n * m), m)
    cr = np.linspace(0, n - 1, centres[0])
    cc = np.linspace(0, m - 1, centres[1])
    sr = max(1.0, (n - 1) / max(1, centres[0] - 1))
    sc = max(1.0, (m - 1) / max(1, centres[1] - 1))
    bumps = [
        np.exp(-0.5 * (((r - a) / sr) ** 2 + ((c - b) / sc) ** 2)) for a in cr for b in cc
    ]
    return np.column_stack([ind, *bumps])
