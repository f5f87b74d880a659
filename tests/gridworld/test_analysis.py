"""Horizon sweep, paths and returns, action counts, model-free learning, figures."""

from __future__ import annotations

import numpy as np
import pytest

from robolearn import gridworld as gw
from robolearn.errors import ParameterError
from robolearn.gridworld import analysis, model_free
from robolearn.mdp import evaluate_policy, policy_iteration


@pytest.fixture(scope="module")
def world() -> gw.GridWorld:
    return gw.course_world()


def test_horizon_sweep_course_state(world):
    det = analysis.horizon_sweep(world, (8, 3), 40)
    assert det.change_points == [11]
    assert det.set_change_points == [2, 11]
    assert list(det.actions[:10]) == [gw.DOWN] * 10 and set(det.actions[10:]) == {gw.RIGHT}
    np.testing.assert_array_equal(det.values[:10], 35 * np.arange(1, 11))  # stay on the dirt
    sto = analysis.horizon_sweep(world, (8, 3), 40, stochastic=True)
    assert sto.change_points == [2] and set(sto.actions[1:]) == {gw.STAY}
    assert sto.optimal_sets[1:] == [[gw.STAY]] * 39
    with pytest.raises(ParameterError, match="off the"):
        analysis.horizon_sweep(world, (0, 10), 5)


def test_greedy_path_return_equals_value(world):
    sol = gw.solve(world, horizon=15)
    for start in [(8, 3), (0, 0), (4, 6), (3, 0)]:
        path = analysis.greedy_path(sol, start)
        assert len(path.cells) == 15 and path.cells[0] == start
        assert path.total == pytest.approx(sol.values[start])
        assert path.total == sum(world.rewards[c] for c in path.cells)
    path = analysis.greedy_path(sol, (8, 3))
    assert (8, 4) in path.cells and path.cells[-1] == (4, 6)  # through the cat to the toy
    assert analysis.expected_return(sol, (8, 3)) == 5005


def test_stochastic_expected_return_exact_vs_monte_carlo(world):
    sol = gw.solve(world, horizon=15, stochastic=True)
    exact = analysis.expected_return(sol, (4, 7))
    assert exact == pytest.approx(sol.values[4, 7], rel=1e-12)
    mean, se = analysis.monte_carlo_return(sol, (4, 7), episodes=4000, seed=3)
    assert se > 0 and abs(mean - exact) < 4 * se
    again = analysis.monte_carlo_return(sol, (4, 7), episodes=4000, seed=3)
    assert again == (mean, se)


def test_most_common_action_counts_ties(world):
    sol = gw.solve(world, horizon=15, stochastic=True)
    counts = analysis.most_common_action(sol)
    assert counts["most_common_name"] == "stay"
    assert counts["reported"].sum() == 90
    assert counts["tied_cells"] == len(sol.ties()) == 2
    assert counts["optimal"].sum() == 90 + sum(len(t["actions"]) - 1 for t in sol.ties())
    assert list(counts["reported"]) == [20, 18, 11, 19, 22]
    # Explicit tie toy: cell 0 ties actions 0 and 4.
    opt = np.zeros((3, 5), bool)
    opt[0, [0, 4]] = True
    opt[1, 4] = True
    opt[2, 1] = True
    c = analysis.action_counts(opt, np.array([0, 4, 1]))
    assert list(c["reported"]) == [1, 1, 0, 0, 1] and list(c["optimal"]) == [1, 1, 0, 0, 2]
    assert c["most_common_optimal_name"] == "stay" and c["tied_cells"] == 1


def test_model_free_converges_to_value_iteration(world):
    mdp = gw.transition_model(world)
    ref = policy_iteration(mdp, 0.8)
    q = model_free.q_learning(mdp, 0.8, ref.values, episodes=3000, seed=0)
    td = model_free.td0_linear(mdp, ref.policy, 0.8, model_free.one_hot_features(90),
                               ref.values, episodes=3000, seed=0)
    for curve in (q, td):
        assert curve.errors[-1] < 0.02 and curve.errors[-1] < curve.errors[0] / 5
        assert curve.episodes[-1] == 3000
    again = model_free.q_learning(mdp, 0.8, ref.values, episodes=3000, seed=0)
    np.testing.assert_array_equal(again.errors, q.errors)


def test_td_fixed_point_one_hot_is_v_pi_and_coarse_shape(world):
    mdp = gw.transition_model(world, stochastic=True)
    ref = policy_iteration(mdp, 0.8)
    mu = model_free.visitation(mdp, ref.policy, 30)
    assert mu.sum() == pytest.approx(1.0) and (mu > 0).all()
    w = model_free.td_fixed_point(mdp, ref.policy, 0.8, model_free.one_hot_features(90), mu)
    np.testing.assert_allclose(w, evaluate_policy(mdp, ref.policy, 0.8), rtol=1e-8, atol=1e-6)
    F = model_free.coarse_features(world)
    assert F.shape == (90, 6 + 16)


def test_model_free_argument_errors(world):
    mdp = gw.transition_model(world)
    with pytest.raises(ParameterError, match=r"^omega"):
        model_free.q_learning(mdp, 0.8, np.zeros(90), omega=0.4)
    with pytest.raises(ParameterError, match=r"^episodes"):
        model_free.q_learning(mdp, 0.8, np.zeros(90), episodes=0)
    with pytest.raises(ParameterError, match=r"^features"):
        model_free.td0_linear(mdp, np.zeros(90, int), 0.8, np.ones((5, 2)), np.zeros(90))


def test_reproduce_writes_figures_and_answers(tmp_path):
    from robolearn.gridworld.report import course_results

    res = course_results(tmp_path, quick=True)
    assert res["first_change"] == {"deterministic": 11, "stochastic": 2}
    assert res["most_common_action"]["most_common_name"] == "stay"
    assert res["iterations"]["deterministic"] == 101
    assert res["values_T15"] == {"deterministic": 5005.0, "stochastic": 525.0}
    assert res["greedy_path"]["return"] == 5005.0
    e = res["expected_return"]
    assert abs(e["monte_carlo_mean"] - e["exact"]) < 4 * e["monte_carlo_stderr"]
    assert len(res["figures"]) == 7
    for fig in res["figures"]:
        assert fig["caption"]
        for key in ("path", "pdf"):
            path = tmp_path / fig[key].split("/")[-1]
            assert path.is_file() and path.stat().st_size > 1000


@pytest.mark.parametrize("stochastic", [False, True])
def test_streamed_horizon_sweep_equals_the_full_tables(world, stochastic):
    from robolearn.mdp import finite_horizon

    sw = analysis.horizon_sweep(world, (4, 7), 25, stochastic=stochastic)
    full = finite_horizon(gw.transition_model(world, stochastic), 25)
    s = world.state(4, 7)
    np.testing.assert_array_equal(sw.actions, full.policy[1:, s])
    np.testing.assert_array_equal(sw.values, full.values[1:, s])
    assert sw.optimal_sets == [list(np.flatnonzero(full.optimal[k, s])) for k in range(1, 26)]


def test_horizon_sweep_refuses_results_beyond_the_memory_budget(world, monkeypatch):
    monkeypatch.setenv("ROBOLEARN_MEMORY_BUDGET", "1M")
    with pytest.raises(ParameterError, match=r"^max_horizon: needs .* MiB for the results of "
                       r"100000 horizons"):
        analysis.horizon_sweep(world, (8, 3), 100_000)
