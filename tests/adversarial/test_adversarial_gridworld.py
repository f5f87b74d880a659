"""Adversarial ``robolearn gridworld``: resources, convergence, overflow, symbols, pipes."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from robolearn import gridworld as gw

from ._harness import REPO, assert_ok, assert_refused, run_cli


@pytest.mark.parametrize(
    ("argv", "needles"),
    [
        (["solve", "--horizon", "1000000000"], ["--horizon", "TiB", "memory budget"]),
        (["solve", "--horizon", "10000000"], ["--horizon", "GiB", "memory budget"]),
        (["solve", "--horizon", "10000000", "--stochastic", "--json"], ["--horizon", "GiB"]),
        (["sweep", "--state", "8", "3", "--max-horizon", "1000000000"], ["--max-horizon", "GiB"]),
        (["sweep", "--state", "8", "3", "--max-horizon", "1e9"], ["--max-horizon", "invalid int"]),
    ],
)
def test_memory_is_checked_before_allocating(tmp_path, argv, needles):
    assert_refused(run_cli(["gridworld", *argv], tmp_path), *needles)


def test_memory_budget_can_be_raised_and_its_value_is_named(tmp_path):
    o = run_cli(["gridworld", "solve", "--horizon", "100000"], tmp_path, env={
        "ROBOLEARN_MEMORY_BUDGET": "100M"})
    assert_refused(o, "--horizon", "532 MiB", "100 MiB")  # 100001 stages x 90 states x 62 B
    o = run_cli(["gridworld", "solve", "--horizon", "2000", "--json"], tmp_path,
                env={"ROBOLEARN_MEMORY_BUDGET": "100M"})
    assert_ok(o)
    assert json.loads(o.out)["values"][4][6] == pytest.approx(2000 * 1000.0)  # toy: T * 1000


def test_value_iteration_at_its_cap_says_not_converged(tmp_path):
    o = run_cli(["gridworld", "solve", "--discount", "0.999999", "--json"], tmp_path)
    assert o.code == 3, o.describe()
    lines = o.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: value iteration not converged after "
                                                   "100000 iterations"), o.describe()
    out = json.loads(o.out)
    assert out["converged"] is False and out["iterations"] == 100000
    assert out["error_bound"] > 1e8  # the bound says how far V may be from V*
    text = run_cli(["gridworld", "solve", "--discount", "0.999999", "--max-iter", "1000"], tmp_path)
    assert text.code == 3 and "NOT CONVERGED" in text.out and text.err.count("\n") == 1
    # Policy iteration solves it exactly: V*(toy) = 1000 / (1 - gamma) = 1e9.
    pi = run_cli(["gridworld", "solve", "--discount", "0.999999", "--method", "pi", "--json"],
                 tmp_path)
    assert_ok(pi)
    out = json.loads(pi.out)
    assert out["converged"] is True
    assert out["values"][4][6] == pytest.approx(1e9, rel=1e-9)
    # A cap that is enough: converged, exit 0.
    ok = run_cli(["gridworld", "solve", "--discount", "0.8", "--max-iter", "101", "--json"],
                 tmp_path)
    assert_ok(ok)
    assert json.loads(ok.out)["converged"] is True
    capped = run_cli(["gridworld", "solve", "--discount", "0.8", "--max-iter", "100"], tmp_path)
    assert capped.code == 3 and "not converged after 100 iterations" in capped.err


@pytest.mark.parametrize(
    "argv",
    [
        ["solve", "--reward", "O=-1e308", "--reward", "T=1e308"],
        ["solve", "--reward", "O=-1e308", "--reward", "T=1e308", "--discount", "0.9"],
        ["solve", "--reward", "T=1e299", "--discount", "0.9", "--method", "pi"],
        ["solve", "--reward", "T=1e299", "--discount", "0.9", "--method", "vi"],
        ["solve", "--reward", "T=1e290", "--horizon", "100000000000"],
        ["sweep", "--state", "0", "0", "--reward", "T=1e300", "--max-horizon", "20"],
    ],
)
def test_reward_overflow_is_refused(tmp_path, argv):
    assert_refused(run_cli(["gridworld", *argv], tmp_path), "--reward", "scale the rewards down")


@pytest.mark.parametrize(
    ("grid", "reward", "needle"),
    [
        (None, "Q=3", "symbol(s) Q do not occur in the grid"),
        (None, "t=3", "symbol(s) t do not occur"),
        ("0 T\n0 0\n", "C=-5", "symbol(s) C do not occur"),
    ],
)
def test_reward_symbols_must_occur_in_the_grid(tmp_path, grid, reward, needle):
    argv = ["gridworld", "solve", "--reward", reward]
    if grid is not None:
        (tmp_path / "g.txt").write_text(grid)
        argv += ["--grid", str(tmp_path / "g.txt")]
    assert_refused(run_cli(argv, tmp_path), "--reward", needle)


@pytest.mark.parametrize("reward", ["X", "=1", "O=", "O=nan", "O=inf", "O=-inf", "O=abc", "O=1e400"])
def test_malformed_reward_is_refused(tmp_path, reward):
    assert_refused(run_cli(["gridworld", "solve", f"--reward={reward}"], tmp_path), "--reward")


def test_unreadable_grid_files_are_refused(tmp_path):
    assert_refused(run_cli(["gridworld", "solve", "--grid", "/dev/zero"], tmp_path),
                   "/dev/zero", "not a regular file")
    huge = tmp_path / "huge.txt"
    with open(huge, "wb") as fh:  # sparse: costs no disk
        fh.truncate(300 * 2**20)
    o = run_cli(["gridworld", "solve", "--grid", str(huge)], tmp_path)
    huge.unlink()
    o.created = []
    assert_refused(o, "huge.txt", "far beyond a grid file")


def test_plot_into_the_working_folder_is_allowed(tmp_path):
    o = run_cli(["gridworld", "solve", "--horizon", "3", "--plot", "."], tmp_path)
    assert_ok(o)
    assert "gridworld_finite_T3_deterministic.png" in o.created


def test_closed_stdout_is_quiet_exit_141(tmp_path):
    """``robolearn gridworld solve ... | head``: no BrokenPipeError traceback."""
    grid = tmp_path / "g.txt"
    grid.write_text(gw.course_world().tile(300, 300).to_text())
    env = {"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin"}
    for extra in ([], ["--json"]):
        proc = subprocess.Popen(
            [sys.executable, "-m", "robolearn", "gridworld", "solve", "--grid", str(grid),
             "--discount", "0.8", *extra],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, cwd=tmp_path)
        with proc:
            proc.stdout.read(10)  # like head: read a little, then close the pipe
            proc.stdout.close()
            err = proc.stderr.read().decode()
            assert proc.wait(timeout=60) == 141, err
        assert err == "", err


_SYMBOLS = st.sampled_from(sorted(gw.COURSE_REWARDS))
_REWARDS = st.floats(allow_nan=False, allow_infinity=False, min_value=-1e308, max_value=1e308)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    rows=st.lists(st.lists(_SYMBOLS, min_size=3, max_size=3), min_size=1, max_size=4),
    reward_t=_REWARDS,
    reward_o=_REWARDS,
    discount=st.one_of(st.none(), st.floats(0.0, 0.99)),
    horizon=st.integers(1, 30),
    stochastic=st.booleans(),
)
def test_any_rewards_give_finite_correct_values_or_a_refusal(
    tmp_path, rows, reward_t, reward_o, discount, horizon, stochastic
):
    """Hypothesis: arbitrary grids and rewards (up to 1e308): exit 0 with finite values equal
    to the library's, or exit 2 with one line; never a non-finite value reported as converged."""
    rows[0][0] = "T"
    rows[-1][-1] = "O"
    text = "\n".join(" ".join(r) for r in rows) + "\n"
    grid = tmp_path / "g.txt"
    grid.write_text(text)
    argv = ["gridworld", "solve", "--grid", str(grid), "--json",
            "--reward", f"T={reward_t!r}", "--reward", f"O={reward_o!r}"]
    argv += ["--horizon", str(horizon)] if discount is None else ["--discount", repr(discount),
                                                                   "--method", "pi"]
    if stochastic:
        argv.append("--stochastic")
    o = run_cli(argv, tmp_path)
    if o.code == 2:
        assert_refused(o, "--reward")
        return
    assert_ok(o)
    out = json.loads(o.out)
    values = np.array(out["values"], dtype=float)
    assert np.all(np.isfinite(values)) and out["converged"] is True
    world = gw.GridWorld.from_text(text, gw.COURSE_REWARDS | {"T": reward_t, "O": reward_o})
    ref = gw.solve(world, horizon=None if discount is not None else horizon, discount=discount,
                   stochastic=stochastic, method="pi")
    np.testing.assert_array_equal(values, ref.values)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=st.text(alphabet=st.sampled_from(list("0ODWCTX #\n\t\r é")), max_size=60))
def test_any_grid_text_is_solved_or_refused_in_one_line(tmp_path, text):
    grid = tmp_path / "g.txt"
    grid.write_text(text, encoding="utf-8")
    o = run_cli(["gridworld", "solve", "--grid", str(grid), "--horizon", "3", "--json"], tmp_path)
    if o.code == 0:
        assert_ok(o)
        assert np.all(np.isfinite(np.array(json.loads(o.out)["values"], dtype=float)))
    else:
        assert_refused(o, str(grid))


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["solve", "--discount", "0.8"], "for value iteration on 300 x 300 cells"),
        (["solve", "--discount", "0.8", "--method", "vi"], "sparse transition model of 90000"),
        (["solve", "--horizon", "2"], "sparse transition model of 90000 states"),
        (["sweep", "--state", "0", "0"], "sparse transition model of 90000 states"),
    ],
)
def test_large_worlds_are_checked_against_the_budget(tmp_path, argv, needle):
    grid = tmp_path / "big.txt"
    grid.write_text(gw.course_world().tile(300, 300).to_text())
    o = run_cli(["gridworld", *argv, "--grid", str(grid)], tmp_path,
                env={"ROBOLEARN_MEMORY_BUDGET": "5M"})
    o.created = [c for c in o.created if c != "big.txt"]
    assert_refused(o, "--grid", needle, "5 MiB")


def test_relative_paths_with_spaces_and_non_ascii_from_another_folder(tmp_path):
    here = tmp_path / "wörk dir"
    here.mkdir()
    (here / "my grid.txt").write_text("0 T\nO 0\n")
    o = run_cli(["gridworld", "solve", "--grid", "my grid.txt", "--discount", "0.5",
                 "--plot", "figs/ä b", "--json"], here)
    assert_ok(o)
    out = json.loads(o.out)
    assert out["values"][0][1] == pytest.approx(2000.0, abs=1e-5)
    assert all((here / p).is_file() for p in out["files"])
    assert sorted(o.created)[0] == "figs"


def test_refusal_through_the_real_interpreter(tmp_path):
    """Same contract as a subprocess (``python -m robolearn``): nothing in-process hides."""
    o = run_cli(["gridworld", "solve", "--horizon", "1000000000"], tmp_path, subprocess_=True)
    assert_refused(o, "--horizon", "TiB")
    o = run_cli(["gridworld", "solve", "--discount", "0.999999", "--max-iter", "10", "--json"],
                tmp_path, subprocess_=True)
    assert o.code == 3 and json.loads(o.out)["converged"] is False
    assert o.err.count("\n") == 1 and o.err.startswith("error: value iteration not converged")


def test_plot_of_a_huge_grid_is_refused_before_solving(tmp_path):
    grid = tmp_path / "big.txt"
    grid.write_text(gw.course_world().tile(201, 200).to_text())
    assert_refused(run_cli(["gridworld", "solve", "--grid", str(grid), "--plot", "figs"],
                           tmp_path), "--plot", "201 x 200 grid has more than 40000 cells")
