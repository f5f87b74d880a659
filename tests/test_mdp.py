"""General finite MDP: validation, backward induction, value and policy iteration."""

from __future__ import annotations

import os

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from robolearn.errors import ParameterError
from robolearn.mdp import (
    MDP,
    evaluate_finite,
    evaluate_policy,
    finite_horizon,
    greedy,
    policy_iteration,
    stopping_threshold,
    value_iteration,
)


def random_mdp(seed: int, S: int = 12, A: int = 3, density: float = 0.4) -> MDP:
    rng = np.random.default_rng(seed)
    mats = []
    for _ in range(A):
        M = rng.random((S, S)) * (rng.random((S, S)) < density)
        M[np.arange(S), rng.integers(0, S, S)] += 0.5  # no empty row
        mats.append(M / M.sum(axis=1, keepdims=True))
    R = rng.normal(0.0, 10.0, size=(S, A))
    return MDP.from_transitions(mats, R)


def switch_mdp() -> MDP:
    """State 0 (reward 0) and state 1 (reward 1); action 0 stays, action 1 switches."""
    stay = np.eye(2)
    switch = np.array([[0.0, 1.0], [1.0, 0.0]])
    return MDP.from_transitions([stay, switch], [0.0, 1.0])


def test_stacked_layout_and_shapes():
    mdp = switch_mdp()
    assert (mdp.n_states, mdp.n_actions) == (2, 2)
    assert mdp.P.shape == (4, 2)
    np.testing.assert_array_equal(mdp.transition_matrix(1).toarray(), [[0, 1], [1, 0]])
    np.testing.assert_array_equal(mdp.reward, [[0, 1], [0, 1]])


def test_dense_3d_and_stacked_sparse_inputs_agree():
    mdp = random_mdp(0)
    dense = np.stack([mdp.transition_matrix(a).toarray() for a in range(mdp.n_actions)])
    R = mdp.reward.T
    a = MDP.from_transitions(dense, R)
    b = MDP.from_transitions(sp.csr_array(mdp.P), R)
    for other in (a, b):
        np.testing.assert_allclose(other.P.toarray(), mdp.P.toarray())
        np.testing.assert_array_equal(other.reward, mdp.reward)


@pytest.mark.parametrize(
    ("transitions", "reward", "match"),
    [
        ([np.array([[1.0, 0.0], [0.5, 0.4]])], [0, 0], r"transitions: 1 rows do not sum to 1"),
        ([np.array([[1.2, -0.2], [0.0, 1.0]])], [0, 0], r"transitions: negative probability"),
        ([np.eye(2)], [0, 0, 0], r"reward: must have shape \(2,\) or \(2, 1\)"),
        ([np.eye(2)], [0, np.inf], r"reward: contains non-finite"),
        ([np.eye(2), np.eye(3)], [0, 0], r"transitions: action 1: shape"),
        ([np.ones((2, 3)) / 3], [0, 0], r"transitions: action 0: matrix must be square"),
        ([], [0], r"transitions: needs at least one action"),
        (np.ones((2, 2)), [0, 0], r"transitions: dense array must have shape \(A, S, S\)"),
    ],
)
def test_validation_errors_name_the_argument(transitions, reward, match):
    with pytest.raises(ParameterError, match=match):
        MDP.from_transitions(transitions, reward)


def test_row_sum_tolerance_is_1e_12():
    ok = np.array([[1.0 - 5e-13, 5e-13 * 0.5], [0.0, 1.0]])
    MDP.from_transitions([ok], [0, 0])  # off by 2.5e-13: accepted
    bad = np.array([[1.0 - 1e-11, 0.0], [0.0, 1.0]])
    with pytest.raises(ParameterError, match="do not sum to 1"):
        MDP.from_transitions([bad], [0, 0])


def test_finite_horizon_closed_form_and_index_convention():
    res = finite_horizon(switch_mdp(), 6)
    k = np.arange(7)
    # From state 1 stay forever: k; from state 0 switch once then stay: k - 1 (k >= 1).
    np.testing.assert_array_equal(res.values[:, 1], k)
    np.testing.assert_array_equal(res.values[:, 0], np.maximum(k - 1, 0))
    assert res.horizon == 6 and res.course_index(6) == 0 and res.course_index(1) == 5
    assert (res.policy[0] == -1).all()
    # With one step left every action is worth R: all tied, lowest id (0) reported.
    assert res.ties[1].all() and (res.policy[1] == 0).all()
    # With more steps: switch from 0, stay in 1, no ties.
    np.testing.assert_array_equal(res.policy[2:], np.tile([1, 0], (5, 1)))
    assert not res.ties[2:].any()
    np.testing.assert_array_equal(res.q[3], [[1, 2], [3, 2]])


def test_evaluate_finite_of_optimal_policy_reproduces_values():
    mdp = random_mdp(3)
    res = finite_horizon(mdp, 8)
    np.testing.assert_allclose(evaluate_finite(mdp, res.policy), res.values, rtol=1e-12, atol=1e-9)
    # Any other policy is no better.
    rng = np.random.default_rng(0)
    other = rng.integers(0, mdp.n_actions, res.policy.shape)
    assert (evaluate_finite(mdp, other) <= res.values + 1e-9).all()


def test_discounted_single_state_closed_form():
    mdp = MDP.from_transitions([np.eye(1)], [2.0])
    res = value_iteration(mdp, 0.9, eps=1e-8)
    assert abs(res.values[0] - 20.0) < 1e-8
    assert res.error_bound < 1e-8 and res.converged
    pi = policy_iteration(mdp, 0.9)
    assert pi.values[0] == pytest.approx(20.0, rel=1e-14)


def test_discount_zero_is_one_exact_sweep():
    mdp = random_mdp(1)
    res = value_iteration(mdp, 0.0)
    assert res.iterations == 1
    np.testing.assert_array_equal(res.values, mdp.reward.max(axis=0))


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    gamma=st.floats(0.05, 0.97),
    eps=st.sampled_from([1e-2, 1e-4, 1e-7]),
)
def test_value_iteration_meets_eps_and_agrees_with_policy_iteration(seed, gamma, eps):
    mdp = random_mdp(seed)
    vi = value_iteration(mdp, gamma, eps=eps)
    pi = policy_iteration(mdp, gamma)
    assert vi.converged and pi.converged
    err = np.max(np.abs(vi.values - pi.values))
    assert err <= eps
    assert err <= vi.error_bound + 1e-9
    assert vi.residual < stopping_threshold(gamma, eps)
    # The greedy policy of the VI values is 2 gamma eps / (1 - gamma)-optimal.
    v_greedy = evaluate_policy(mdp, vi.policy, gamma)
    assert np.all(v_greedy >= pi.values - 2 * gamma * eps / (1 - gamma) - 1e-8)
    # Bellman optimality of the policy-iteration values.
    np.testing.assert_allclose(
        mdp.q_values(pi.values, gamma).max(axis=1), pi.values, rtol=1e-10, atol=1e-8
    )


def test_stopping_threshold_formula():
    assert stopping_threshold(0.8, 1e-6) == pytest.approx(2.5e-7)
    assert stopping_threshold(0.0, 1e-6) == np.inf


def test_policy_iteration_matches_vi_policy_on_random_mdps():
    for seed in range(5):
        mdp = random_mdp(seed, S=30, A=4)
        vi = value_iteration(mdp, 0.9, eps=1e-10)
        pi = policy_iteration(mdp, 0.9)
        np.testing.assert_array_equal(vi.policy, pi.policy)


@pytest.mark.parametrize("gamma", [1.0, -0.1, 1.5, float("nan")])
def test_bad_discount(gamma):
    with pytest.raises(ParameterError, match=r"^discount: must lie in \[0, 1\)"):
        value_iteration(switch_mdp(), gamma)
    with pytest.raises(ParameterError, match="discount"):
        policy_iteration(switch_mdp(), gamma)


@pytest.mark.parametrize("horizon", [0, -3, 2.5, True])
def test_bad_horizon(horizon):
    with pytest.raises(ParameterError, match=r"^horizon: must be an integer >= 1"):
        finite_horizon(switch_mdp(), horizon)


def test_bad_eps_and_policy():
    with pytest.raises(ParameterError, match=r"^eps"):
        value_iteration(switch_mdp(), 0.5, eps=0.0)
    with pytest.raises(ParameterError, match=r"^policy"):
        evaluate_policy(switch_mdp(), np.array([0, 2]), 0.5)
    with pytest.raises(ParameterError, match=r"^policy"):
        evaluate_policy(switch_mdp(), np.array([0.0, 1.0]), 0.5)


def test_greedy_tie_rule_lowest_id_and_tolerance():
    Q = np.array([[1.0, 3.0, 3.0], [5.0, 5.0 - 1e-12, 0.0], [0.0, 1.0, 2.0]])
    policy, optimal, ties = greedy(Q)
    np.testing.assert_array_equal(policy, [1, 0, 2])
    np.testing.assert_array_equal(ties, [True, True, False])
    np.testing.assert_array_equal(optimal[0], [False, True, True])
    policy, _, ties = greedy(Q, tie_tol=0.0)
    np.testing.assert_array_equal(ties, [True, False, False])


def test_sample_next_frequencies_match_probabilities():
    mdp = random_mdp(7, S=5, A=2, density=0.8)
    rng = np.random.default_rng(42)
    n = 200_000
    s = np.full(n, 3)
    a = np.full(n, 1)
    nxt = mdp.sample_next(s, a, rng)
    freq = np.bincount(nxt, minlength=5) / n
    p = mdp.transition_matrix(1).toarray()[3]
    np.testing.assert_allclose(freq, p, atol=4 * np.sqrt(0.25 / n))
    assert set(np.unique(nxt)) <= set(np.flatnonzero(p))
    # Deterministic given the seed.
    again = mdp.sample_next(s[:100], a[:100], np.random.default_rng(5))
    np.testing.assert_array_equal(again, mdp.sample_next(s[:100], a[:100], np.random.default_rng(5)))


# --- resources, overflow and convergence are checked, not discovered --------------------


def test_finite_horizon_refuses_tables_beyond_the_memory_budget(monkeypatch):
    from robolearn.mdp import finite_horizon_bytes

    mdp = random_mdp(3, S=12, A=3)
    assert finite_horizon_bytes(12, 3, 99) == 100 * 12 * (8 + 24 + 8 + 3 + 1)
    monkeypatch.setenv("ROBOLEARN_MEMORY_BUDGET", "60K")
    finite_horizon(mdp, 99)  # 100 stages x 528 B = 51.6 KiB: fits
    with pytest.raises(ParameterError, match=r"^horizon: needs 5.0\d MiB for the tables of "
                       r"horizon 9999 \(10000 stages x 12 states x 3 actions\), more than the "
                       r"memory budget of 60 KiB"):
        finite_horizon(mdp, 9999)
    monkeypatch.delenv("ROBOLEARN_MEMORY_BUDGET")
    with pytest.raises(ParameterError, match=r"^horizon: needs .* TiB"):
        finite_horizon(mdp, 10**12)  # refused at once: nothing is allocated


def test_backward_induction_streams_the_stages_of_finite_horizon():
    from robolearn.mdp import backward_induction

    mdp = random_mdp(11, S=9, A=4)
    full = finite_horizon(mdp, 25)
    for k, V, Q in backward_induction(mdp, 25):
        np.testing.assert_array_equal(V, full.values[k])
        np.testing.assert_array_equal(Q, full.q[k])
    assert k == 25


@pytest.mark.parametrize("scale", [1e299, 1e308])
def test_reward_overflow_is_refused_by_every_solver(scale):
    mdp = MDP.from_transitions(switch_mdp().P, np.array([scale, -scale]))
    for solve in (lambda: finite_horizon(mdp, 20), lambda: value_iteration(mdp, 0.9),
                  lambda: policy_iteration(mdp, 0.9)):
        with pytest.raises(ParameterError, match=r"^reward: .*scale the rewards down"):
            solve()
    # The same rewards over a short horizon stay in range: exact values.
    small = MDP.from_transitions(switch_mdp().P, np.array([1e290, -1e290]))
    assert np.all(np.isfinite(finite_horizon(small, 100).values))


def test_value_iteration_at_max_iter_is_flagged_not_converged():
    mdp = switch_mdp()
    res = value_iteration(mdp, 0.999999, max_iter=50)
    assert not res.converged and res.iterations == 50
    exact = policy_iteration(mdp, 0.999999)
    assert exact.converged
    # The reported bound is honest: the last iterate is within it of V*.
    assert np.max(np.abs(res.values - exact.values)) <= res.error_bound * (1 + 1e-9)


# --- the shared validators (robolearn.validate) -----------------------------------------


def test_validators_name_the_argument_and_convert():
    from robolearn import validate

    assert validate.positive("x", "2.5") == 2.5
    assert validate.positive_int("n", np.int64(3)) == 3 and validate.positive_int("n", 4.0) == 4
    assert validate.discount("g", 0.0) == 0.0 and validate.probability("p", 1) == 1.0
    assert validate.non_negative("s", 0) == 0.0 and validate.finite("m", -1e300) == -1e300
    for fn, bad in [(validate.positive, 0), (validate.positive, float("nan")),
                    (validate.positive, "abc"), (validate.positive, True),
                    (validate.non_negative, -1e-300), (validate.probability, 1.5),
                    (validate.discount, 1.0), (validate.finite, float("inf")),
                    (validate.positive_int, 0), (validate.positive_int, 2.5),
                    (validate.positive_int, True), (validate.positive_int, float("inf"))]:
        with pytest.raises(ParameterError, match=r"^--arg: must (be|lie)"):
            fn("--arg", bad)


def test_memory_budget_environment_and_sizes(monkeypatch):
    from robolearn import validate

    assert validate.parse_bytes("4G") == 4 * 2**30 == validate.parse_bytes("4GiB")
    assert validate.parse_bytes("512m") == 512 * 2**20 and validate.parse_bytes("1e9") == 10**9
    for bad in ("", "abc", "-1G", "0"):
        with pytest.raises(ParameterError, match="ROBOLEARN_MEMORY_BUDGET"):
            validate.parse_bytes(bad)
    monkeypatch.setenv("ROBOLEARN_MEMORY_BUDGET", "1M")
    assert validate.memory_budget() == 2**20
    validate.check_memory("x", 2**20, "it")
    with pytest.raises(ParameterError, match=r"^x: needs 1.5 MiB for it, more than the memory "
                       r"budget of 1 MiB \(\$ROBOLEARN_MEMORY_BUDGET\)"):
        validate.check_memory("x", 1.5 * 2**20, "it")
    monkeypatch.delenv("ROBOLEARN_MEMORY_BUDGET")
    avail = validate.available_memory()
    assert avail is None or validate.memory_budget() == avail // 2


@pytest.mark.skipif(not os.path.exists("/proc/meminfo"), reason="Linux reports memory in /proc/meminfo")
def test_memory_probes_agree_with_the_kernel():
    """psutil's probes: the total exactly MemTotal, the available memory MemAvailable (which
    moves while the tests run: to 10%)."""
    from robolearn import validate

    with open("/proc/meminfo", encoding="ascii") as fh:
        kib = {line.split(":")[0]: int(line.split()[1]) for line in fh if line.split()[-1] == "kB"}
    assert validate.physical_memory() == kib["MemTotal"] * 1024
    avail = validate.available_memory()
    assert avail is not None and abs(avail - kib["MemAvailable"] * 1024) < 0.1 * kib["MemTotal"] * 1024
