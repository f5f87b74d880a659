"""The one divergence rule and score of every throw consumer (issue 14), and the CLI's checks."""

from __future__ import annotations

import json

import numpy as np
import pytest

from robolearn.cli import main
from robolearn.errors import ParameterError
from robolearn.exploration import StepBasedThrow
from robolearn.throw import (
    DIVERGENCE_PENALTY,
    ThrowEnv,
    ThrowLayout,
    build_model,
    get_profile,
    scoring,
)


@pytest.fixture(scope="module")
def course() -> ThrowEnv:
    return ThrowEnv("course", nthread=0)


def test_penalty_ranks_below_every_finite_throw(course):
    thetas = np.zeros((4, 10))
    thetas[1] = 1e8  # finite, enormous: -7e15 (once ranked below the old penalty)
    thetas[2] = 1e300  # diverges
    thetas[3, [0, 9]] = 1e8
    out = course.evaluate(thetas)
    assert out.diverged.tolist() == [False, False, True, False]
    assert out.rewards[2] == DIVERGENCE_PENALTY
    assert np.all(out.rewards[[0, 1, 3]] > DIVERGENCE_PENALTY)
    assert np.argmin(out.rewards) == 2
    # Its parts say so: no made-up costs or ball position.
    assert out.torque_cost[2] == np.inf and out.distance_cost[2] == np.inf
    assert np.isnan(out.ball_final[2]).all()
    rewards, diverged = out  # the objective protocol
    assert rewards is out.rewards and diverged is out.diverged


def test_penalty_below_the_worst_finite_score_of_every_profile():
    for name in ("course", "physical"):
        assert -scoring.worst_finite_cost(get_profile(name)) > DIVERGENCE_PENALTY
    with pytest.raises(ParameterError, match="distance_weight"):
        get_profile("course", distance_weight=1e20)
    with pytest.raises(ParameterError, match="torque_weight"):
        get_profile("course", torque_weight=-1.0)


def test_stepwise_rule_agrees_with_the_episode_rule(course):
    thetas = np.zeros((3, 10))
    thetas[1] = 1e300
    thetas[2, 3] = 1e9
    traj, _ = course.controls(thetas)
    with course._engine.lock:
        sim = course._engine.simulate(traj.q, traj.qd)
        states, sens = sim.concatenated()
    steps = scoring.diverged_steps(states, sens[:, :, course.layout.torque],
                                   course.model.opt.timestep)
    np.testing.assert_array_equal(steps.any(axis=1), sim.diverged)


@pytest.mark.parametrize("profile", ["course", "physical"])
def test_diverged_rollout_stops_where_it_blew_up(profile):
    env = ThrowEnv(profile, nthread=0)
    r = env.rollout(np.full(10, 1e300))
    assert r.diverged and r.reward == DIVERGENCE_PENALTY
    k = r.diverged_index
    assert 1 <= k < 100
    assert np.isfinite(r.q[:k]).all() and np.isnan(r.q[k:]).all()
    assert r.summary()["diverged"] is True and r.summary()["diverged_at_step"] == k
    assert env.rollout(np.zeros(10)).diverged_index is None


@pytest.mark.parametrize("profile", ["course", "physical"])
def test_step_based_consumers_share_the_rule(profile):
    sb = StepBasedThrow(profile, nthread=0)
    thetas = np.zeros((2, 10))
    thetas[1] = 1e300
    out = sb.simulate(thetas, np.zeros((2, sb.n_steps, 2)))
    assert out.diverged.tolist() == [False, True]
    assert out.rewards[1] == DIVERGENCE_PENALTY and out.step_rewards[1].sum() == DIVERGENCE_PENALTY
    assert out.torque_cost[1] == np.inf


def test_step_env_flags_divergence():
    from robolearn.throw.gym_env import ThrowStepEnv

    env = ThrowStepEnv("course", mode="torque", action_bound=1e12)
    env.reset(seed=0)
    _, r, done, _, info = env.step(np.array([1e9, 0.0]))  # |u| beyond the bound
    assert done and info["diverged"] and r == DIVERGENCE_PENALTY


def test_layout_names_every_address():
    for name in ("course", "physical"):
        m = build_model(get_profile(name))
        lay = ThrowLayout.of(m)
        assert lay.arm_q.tolist() == [m.joint("j1").qposadr[0], m.joint("j2").qposadr[0]]
        assert lay.state.arm_q.tolist() == (1 + lay.arm_q).tolist()
        assert lay.state.ball_v.tolist() == (1 + m.nq + lay.ball_v).tolist()
        assert (lay.ball_free is None) == (name == "course") == (lay.state.ball_pose is None)
        if name == "physical":
            free = m.joint("ball")
            assert lay.state.ball_pose == slice(1 + free.qposadr[0], 8 + free.qposadr[0])
            assert lay.state.ball_twist == slice(1 + m.nq + free.dofadr[0], 7 + m.nq + free.dofadr[0])


THETA0 = "0,0,0,0,0,0,0,0,0,0"


@pytest.mark.parametrize("extra", [
    ["--width", "0"], ["--width", "-1"], ["--width", "1"], ["--height", "5000"],
    ["--width", "2000", "--height", "20"], ["--animation", "x.avi"],
    ["--renderer", "schematic", "--animation", "x.gif"],
])
def test_cli_render_refuses_before_writing(tmp_path, capsys, extra):
    out = tmp_path / "strip.png"
    extra = [str(tmp_path / e) if e.endswith((".avi", ".gif")) else e for e in extra]
    assert main(["throw", "render", "--theta", THETA0, "--out", str(out), *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: --")
    assert list(tmp_path.iterdir()) == []


def test_cli_render_refuses_unwritable_outputs(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    for out in (blocker / "x.png", tmp_path, tmp_path / "d.png"):
        if out == tmp_path / "d.png":
            (tmp_path / "d.pdf").mkdir()
        assert main(["throw", "render", "--renderer", "schematic", "--out", str(out)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("error: --out") and ".tmp" not in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.pdf", "file"]


def test_cli_render_json_flags_a_diverged_throw(tmp_path, capsys):
    out = tmp_path / "d.png"
    assert main(["throw", "render", "--renderer", "schematic", "--theta=" + ",".join(["1e300"] * 10),
                 "--out", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["diverged"] is True and report["diverged_at_step"] >= 1
    assert out.is_file()


def test_every_throw_option_has_help():
    import argparse

    from robolearn.cli import build_parser

    parser = build_parser()
    throw = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    throw = throw.choices["throw"]
    sub = next(a for a in throw._actions if isinstance(a, argparse._SubParsersAction))
    for name, p in sub.choices.items():
        for action in p._actions:
            assert (action.help and action.help != argparse.SUPPRESS) or action.dest == "help", (
                name, action.dest)
