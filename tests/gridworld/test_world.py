"""Grid world: loading, transition models, solvers and the course's numbers."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robolearn import gridworld as gw
from robolearn.errors import DataFormatError, ParameterError
from robolearn.mdp import finite_horizon, policy_iteration, value_iteration

COURSE_ROWS = [
    "0 O O 0 0 O O 0 0 0",
    "0 0 0 0 D O 0 0 D 0",
    "0 D 0 0 0 O 0 0 O 0",
    "O O O O 0 O 0 O O O",
    "D 0 0 D 0 O T D 0 0",
    "0 O D D 0 O W 0 0 0",
    "W O 0 O 0 O D O O 0",
    "W 0 0 O D 0 0 O D 0",
    "0 0 0 D C O 0 0 D 0",
]


@pytest.fixture(scope="module")
def world() -> gw.GridWorld:
    return gw.course_world()


def test_course_grid_layout_and_rewards(world):
    assert world.shape == (9, 10)
    assert world.to_text().splitlines() == COURSE_ROWS
    assert world.symbols[4, 6] == "T" and world.rewards[4, 6] == 1000
    assert world.symbols[8, 4] == "C" and world.rewards[8, 4] == -3000
    assert world.rewards[0, 1] == -1e5 and world.rewards[1, 4] == 35
    assert world.rewards[6, 0] == -100 and world.rewards[0, 0] == 0
    assert world.symbols[8, 3] == "D"  # the course's state (9,4)
    counts = {s: int((world.symbols == s).sum()) for s in "0ODWCT"}
    assert counts == {"0": 46, "O": 26, "D": 13, "W": 3, "C": 1, "T": 1}
    assert gw.course_grid_path().is_file()


def test_text_round_trip_and_compact_rows():
    compact = gw.GridWorld.from_text("# comment\n\n0OD\nWCT\n")
    spaced = gw.GridWorld.from_text(compact.to_text())
    np.testing.assert_array_equal(compact.symbols, spaced.symbols)
    np.testing.assert_array_equal(compact.rewards, [[0, -1e5, 35], [-100, -3000, 1000]])


def test_custom_reward_table():
    w = gw.GridWorld.from_text("a b\nb a\n", {"a": 1.0, "b": -2.0})
    np.testing.assert_array_equal(w.rewards, [[1, -2], [-2, 1]])


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("0 0\n0 X\n", r"grid.txt, line 2, column 2: unknown symbol 'X'"),
        ("0 0 0\n0 0\n", r"grid.txt, line 2: ragged row: 2 cells, expected 3"),
        ("", r"grid.txt: empty grid"),
        ("# only a comment\n\n", r"grid.txt: empty grid"),
    ],
)
def test_malformed_grids_are_clear_errors(tmp_path, text, match):
    path = tmp_path / "grid.txt"
    path.write_text(text)
    with pytest.raises(DataFormatError, match=match):
        gw.GridWorld.load(path)


def test_binary_file_is_a_format_error(tmp_path):
    path = tmp_path / "grid.txt"
    path.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(DataFormatError, match="not a UTF-8 text file"):
        gw.GridWorld.load(path)


def test_cell_indexing(world):
    assert world.state(8, 3) == 83 and world.cell(83) == (8, 3)
    with pytest.raises(ParameterError, match=r"^row/col: cell \(9, 0\) is off the 9 x 10 grid"):
        world.state(9, 0)
    with pytest.raises(ParameterError, match="off the"):
        world.state(0, -1)


def test_deterministic_transitions_and_walls(world):
    mdp = gw.transition_model(world)
    S = world.n_states
    for a in range(5):
        P = mdp.transition_matrix(a)
        assert (P.sum(axis=1) == 1).all() and P.nnz == S
    P_up = mdp.transition_matrix(gw.UP).toarray()
    assert P_up[world.state(0, 4), world.state(0, 4)] == 1  # wall: stays
    assert P_up[world.state(5, 4), world.state(4, 4)] == 1
    P_right = mdp.transition_matrix(gw.RIGHT).toarray()
    assert P_right[world.state(3, 9), world.state(3, 9)] == 1
    assert P_right[world.state(3, 2), world.state(3, 3)] == 1


def test_stochastic_rows_sum_to_one_and_follow_the_course_model(world):
    mdp = gw.transition_model(world, stochastic=True)
    sums = np.asarray(mdp.P.sum(axis=1)).ravel()
    assert np.all(np.abs(sums - 1) <= 1e-12)
    assert mdp.P.data.min() >= 0
    s = world.state(4, 4)
    down = mdp.transition_matrix(gw.DOWN).toarray()[s]
    expect = {world.state(5, 4): 0.7, world.state(4, 3): 0.1, world.state(4, 5): 0.1, s: 0.1}
    assert {int(k): round(v, 12) for k, v in enumerate(down) if v} == expect
    right = mdp.transition_matrix(gw.RIGHT).toarray()[s]
    expect = {world.state(4, 5): 0.7, world.state(3, 4): 0.1, world.state(5, 4): 0.1, s: 0.1}
    assert {int(k): round(v, 12) for k, v in enumerate(right) if v} == expect
    # Corner (0, 0) moving up: the blocked move (0.7), the left slip and the fail all stay.
    up = mdp.transition_matrix(gw.UP).toarray()[0]
    assert up[0] == pytest.approx(0.9) and up[1] == pytest.approx(0.1)
    assert mdp.transition_matrix(gw.STAY).toarray()[s, s] == 1


def test_stochastic_model_validation():
    with pytest.raises(ParameterError, match="must be 1"):
        gw.StochasticModel(0.7, 0.1, 0.2)
    with pytest.raises(ParameterError, match=r"^success"):
        gw.StochasticModel(-0.1, 0.5, 0.1)


def test_finite_horizon_small_horizons(world):
    res = finite_horizon(gw.transition_model(world), 2)
    R = world.rewards
    np.testing.assert_array_equal(res.values[1].reshape(9, 10), R)
    Rp = np.pad(R, 1, mode="edge")
    best_next = np.max(
        [Rp[2:, 1:-1], Rp[:-2, 1:-1], Rp[1:-1, 2:], Rp[1:-1, :-2], R], axis=0
    )
    np.testing.assert_array_equal(res.values[2].reshape(9, 10), R + best_next)


def test_course_numbers_finite_deterministic(world):
    sol = gw.solve(world, horizon=15)
    v = sol.values
    assert v[4, 6] == 15000  # stay on the toy
    assert v[8, 3] == 5005  # the course's (9,4): dirt, then walk to the toy
    assert v[0, 1] == -99545
    assert sol.policy[4, 6] == gw.STAY
    assert len(sol.ties()) == 10
    assert {"cell": [8, 5], "actions": [gw.RIGHT, gw.UP]} in sol.ties()


def test_course_numbers_discounted(world):
    sol = gw.solve(world, discount=0.8)
    assert sol.values[4, 6] == pytest.approx(5000.0, abs=1e-6)  # 1000 / (1 - 0.8)
    assert sol.values[4, 7] == pytest.approx(35 + 0.8 * 5000, abs=1e-6)
    assert sol.iterations == 101
    assert sol.result.error_bound < 1e-6


@pytest.mark.parametrize("stochastic", [False, True])
def test_structured_vi_equals_sparse_vi_and_pi_on_the_course(world, stochastic):
    mdp = gw.transition_model(world, stochastic)
    fast = gw.solve_discounted(world, 0.8, stochastic=stochastic, eps=1e-6)
    sparse = value_iteration(mdp, 0.8, eps=1e-6)
    exact = policy_iteration(mdp, 0.8)
    assert fast.iterations == sparse.iterations
    np.testing.assert_allclose(fast.values, sparse.values, rtol=0, atol=1e-8)
    assert np.max(np.abs(fast.values - exact.values)) <= 1e-6
    np.testing.assert_array_equal(fast.policy, exact.policy)
    np.testing.assert_array_equal(fast.ties, exact.ties)
    np.testing.assert_allclose(fast.q, mdp.q_values(fast.values, 0.8), rtol=1e-12, atol=1e-7)


@settings(max_examples=20, deadline=None)
@given(
    rows=st.integers(1, 12),
    cols=st.integers(1, 12),
    seed=st.integers(0, 1000),
    gamma=st.floats(0.0, 0.95),
    success=st.floats(0.2, 1.0),
)
def test_structured_vi_matches_sparse_vi_on_random_worlds(rows, cols, seed, gamma, success):
    rng = np.random.default_rng(seed)
    symbols = rng.choice(list("0ODWCT"), size=(rows, cols))
    world = gw.GridWorld.from_symbols(symbols)
    slip = (1 - success) / 3
    model = gw.StochasticModel(success, slip, 1 - success - 2 * slip)
    fast = gw.solve_discounted(world, gamma, stochastic=model, eps=1e-5)
    ref = value_iteration(gw.transition_model(world, model), gamma, eps=1e-5)
    assert fast.iterations == ref.iterations
    np.testing.assert_allclose(fast.values, ref.values, rtol=1e-12, atol=1e-7)


def test_solve_argument_errors(world):
    with pytest.raises(ParameterError, match="exactly one"):
        gw.solve(world)
    with pytest.raises(ParameterError, match="exactly one"):
        gw.solve(world, horizon=3, discount=0.5)
    with pytest.raises(ParameterError, match=r"^discount"):
        gw.solve(world, discount=1.0)
    with pytest.raises(ParameterError, match=r"^method"):
        gw.solve(world, discount=0.5, method="magic")
    with pytest.raises(ParameterError, match=r"^steps_left"):
        gw.solve(world, horizon=3).at(4)


def test_importing_the_grid_world_loads_neither_matplotlib_nor_scipy():
    """Issue 11: the package face is light; plots and sparse solvers load on use."""
    import subprocess
    import sys

    code = ("import sys, robolearn.gridworld as gw; gw.solve(gw.course_world(), discount=0.8); "
            "print(sorted(m for m in ('matplotlib', 'scipy') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stderr


def test_no_grid_world_module_selects_a_matplotlib_backend():
    from pathlib import Path

    package = Path(gw.__file__).parent
    offenders = [p.name for p in package.glob("*.py") if "matplotlib.use(" in p.read_text()
                 and p.name != "course_figures.py"]  # moved to report.py by its owner
    assert offenders == []


def test_load_refuses_non_regular_and_huge_files(tmp_path):
    with pytest.raises(DataFormatError, match="not a regular file"):
        gw.GridWorld.load("/dev/zero")
    with pytest.raises(DataFormatError, match="is a directory"):
        gw.GridWorld.load(tmp_path)
    huge = tmp_path / "huge.txt"
    with open(huge, "wb") as fh:
        fh.truncate(gw.world.MAX_GRID_BYTES + 1)
    with pytest.raises(DataFormatError, match="far beyond a grid file"):
        gw.GridWorld.load(huge)


def test_compact_and_spaced_rows_parse_alike_and_unknown_symbols_are_located():
    a = gw.GridWorld.from_text("0T\nOD\n")
    b = gw.GridWorld.from_text("0 T\nO D\n")
    np.testing.assert_array_equal(a.symbols, b.symbols)
    with pytest.raises(DataFormatError, match=r"line 2, column 3: unknown symbol 'Q'"):
        gw.GridWorld.from_text("0 0 0\n0 0 Q\n")


def test_solve_max_iter_flags_an_unconverged_solve(world):
    for method in ("structured", "vi"):
        sol = gw.solve(world, discount=0.8, method=method, max_iter=10)
        assert sol.result.iterations == 10 and not sol.result.converged
    assert gw.solve(world, discount=0.8, max_iter=101).result.converged
    with pytest.raises(ParameterError, match="^reward"):
        gw.solve(gw.GridWorld.from_text("T 0\n", {"T": 1e300, "0": 0.0}), discount=0.5)
