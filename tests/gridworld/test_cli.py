"""``robolearn gridworld`` command line: JSON keys, plots, one-line errors with exit 2."""

from __future__ import annotations

import json

import numpy as np
import pytest

from robolearn import gridworld as gw
from robolearn.cli import main


def run_json(capsys, argv):
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1
    return json.loads(out)


def test_solve_finite_json_matches_library(capsys):
    out = run_json(capsys, ["gridworld", "solve", "--horizon", "15", "--json"])
    sol = gw.solve(gw.course_world(), horizon=15)
    assert np.array(out["values"]).shape == (9, 10)
    np.testing.assert_array_equal(out["values"], sol.values)
    np.testing.assert_array_equal(out["policy"], sol.policy)
    assert out["ties"] == sol.ties() and len(out["ties"]) == 10
    assert "iterations" not in out and out["horizon"] == 15


def test_solve_discounted_stochastic_json(capsys):
    out = run_json(capsys, ["gridworld", "solve", "--discount", "0.8", "--stochastic", "--json"])
    assert out["iterations"] == 101 and out["stochastic"] is True
    assert out["error_bound"] < 1e-6
    ref = gw.solve(gw.course_world(), discount=0.8, stochastic=True, method="pi")
    assert np.max(np.abs(np.array(out["values"]) - ref.values)) < 1e-6
    np.testing.assert_array_equal(out["policy"], ref.policy)


def _plain_json(world, sol) -> str:
    """The --json line as ``json.dumps`` writes the object (the encoder the CLI replaced)."""
    values, policy, _ = sol.at()
    out = {"shape": list(world.shape), "horizon": sol.horizon, "discount": sol.discount,
           "stochastic": bool(sol.stochastic), "converged": True, "values": values.tolist(),
           "policy": policy.tolist(), "ties": sol.ties(), "actions": list(gw.ACTION_NAMES)}
    if sol.horizon is None:
        out.update(iterations=int(sol.iterations), error_bound=float(sol.result.error_bound),
                   method=sol.result.method)
    return json.dumps(out) + "\n"


@pytest.mark.parametrize("argv", [["--horizon", "15"], ["--discount", "0.8", "--stochastic"],
                                  ["--grid", "TILED", "--discount", "0.8", "--stochastic"]])
def test_solve_json_bytes_are_json_dumps(argv, tmp_path, capsys):
    """The vectorised encoding of values, policy and ties writes json.dumps' bytes."""
    world = gw.course_world()
    if "TILED" in argv:  # repeated values: the shared-encoding path
        world = world.tile(30, 30)
        (tmp_path / "g.txt").write_text(world.to_text())
        argv = [str(tmp_path / "g.txt") if a == "TILED" else a for a in argv]
    assert main(["gridworld", "solve", *argv, "--json"]) == 0
    horizon = 15 if "--horizon" in argv else None
    sol = gw.solve(world, horizon=horizon, discount=None if horizon else 0.8,
                   stochastic="--stochastic" in argv)
    assert capsys.readouterr().out == _plain_json(world, sol)


@pytest.mark.parametrize("a", [
    np.array([[0.0, -0.0, 1e16, 1e-5], [0.1 + 0.2, -0.0, 0.0, 1e16]]),  # -0.0 is not 0.0
    np.array([[1, 1, 2], [2, 1, 1]], dtype=np.int64),
    np.random.default_rng(0).normal(size=(7, 5)),  # all distinct: plain json
    np.full((1, 6), 5e-324), np.zeros((4, 1)), np.array([[3.0, 3.0, float("nan")]] * 2),
])
def test_json_matrix_is_json_dumps(a):
    from robolearn.cli.gridworld import _json_matrix

    assert _json_matrix(a) == json.dumps(a.tolist())


def test_solve_plot_writes_png_and_pdf(tmp_path, capsys):
    out = run_json(capsys, ["gridworld", "solve", "--horizon", "5", "--plot", str(tmp_path),
                            "--json"])
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == sorted([
        "gridworld_finite_T5_deterministic.png", "gridworld_finite_T5_deterministic.pdf",
        "gridworld_finite_T5_deterministic_mesh.png",
        "gridworld_finite_T5_deterministic_mesh.pdf",
    ])
    assert len(out["files"]) == 4
    assert (tmp_path / "gridworld_finite_T5_deterministic.png").read_bytes()[:4] == b"\x89PNG"


def test_custom_grid_file(tmp_path, capsys):
    grid = tmp_path / "g.txt"
    grid.write_text("0 T\n0 O\n")
    out = run_json(capsys, ["gridworld", "solve", "--grid", str(grid), "--discount", "0.5",
                            "--json"])
    assert out["shape"] == [2, 2]
    assert out["values"][0][1] == pytest.approx(2000.0, abs=1e-6)  # 1000 / (1 - 0.5)
    assert out["policy"][0][0] == gw.RIGHT
    # On the toy in the corner, right and up hit walls, so they tie with stay: lowest id.
    assert {"cell": [0, 1], "actions": [gw.RIGHT, gw.UP, gw.STAY]} in out["ties"]
    assert out["policy"][0][1] == gw.RIGHT


def test_sweep_json_course_answer(capsys):
    out = run_json(capsys, ["gridworld", "sweep", "--state", "8", "3", "--max-horizon", "20",
                            "--json"])
    assert out["state"] == [8, 3] and len(out["actions"]) == 20
    assert out["change_points"] == [11]
    assert out["optimal_sets"][0] == [0, 1, 2, 3, 4]  # T = 1: every action is worth R
    assert out["optimal_sets"][1] == [gw.DOWN, gw.STAY]  # the wall: down == stay
    assert out["actions"][10] == gw.RIGHT


def test_human_output(capsys):
    assert main(["gridworld", "sweep", "--state", "8", "3", "--max-horizon", "3"]) == 0
    assert "action changes at T = never" in capsys.readouterr().out
    assert main(["gridworld", "solve", "--horizon", "2"]) == 0
    assert "policy (v down" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["solve", "--discount", "1"], "error: --discount: must lie in [0, 1)"),
        (["solve", "--discount", "-0.1"], "error: --discount: must lie in [0, 1)"),
        (["solve", "--horizon", "0"], "error: --horizon: must be an integer >= 1"),
        (["solve", "--eps", "0", "--discount", "0.5"], "error: --eps: must be a finite number > 0"),
        (["sweep", "--state", "9", "3"], "error: --state: cell (9, 3) is off the 9 x 10 grid"),
        (["sweep", "--state", "0", "-1"], "error: --state: cell (0, -1) is off"),
        (["sweep", "--state", "0", "0", "--max-horizon", "0"], "error: --max-horizon"),
    ],
)
def test_bad_input_is_one_line_exit_2(capsys, argv, match):
    assert main(["gridworld", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith(match) and err.count("\n") == 1


@pytest.mark.parametrize(
    ("text", "match"),
    [("0 0\n0 Q\n", "line 2, column 2: unknown symbol 'Q'"), ("0 0\n0\n", "ragged row"),
     ("", "empty grid")],
)
def test_malformed_grid_is_one_line_exit_2(tmp_path, capsys, text, match):
    grid = tmp_path / "bad.txt"
    grid.write_text(text)
    assert main(["gridworld", "solve", "--grid", str(grid)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {grid}") and match in err and err.count("\n") == 1


def test_missing_grid_and_argparse_errors(capsys):
    assert main(["gridworld", "solve", "--grid", "/no/such/grid.txt"]) == 2
    assert capsys.readouterr().err.count("\n") == 1
    with pytest.raises(SystemExit) as exc:
        main(["gridworld", "solve", "--horizon", "3", "--discount", "0.5"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1


def test_reward_per_symbol_from_the_command_line(tmp_path, capsys):
    import json

    grid = tmp_path / "g.txt"
    grid.write_text("0 X\nT 0\n")
    assert main(["gridworld", "solve", "--grid", str(grid), "--horizon", "1",
                 "--reward", "X=5", "--reward", "T=7", "--json"]) == 0
    values = json.loads(capsys.readouterr().out)["values"]
    assert values == [[0.0, 5.0], [7.0, 0.0]]  # one step left: V = R
    # A cat that costs nothing makes the robot in (9,4) leave its dirt earlier (T = 8, not 11).
    assert main(["gridworld", "sweep", "--state", "8", "3", "--max-horizon", "12",
                 "--reward", "C=0", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["change_points"] == [8]
    with pytest.raises(SystemExit) as exc:
        main(["gridworld", "solve", "--reward", "C"])
    assert exc.value.code == 2
