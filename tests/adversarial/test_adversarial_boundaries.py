"""The library checks at its boundary as the CLI does (issue 31 item 8), and ``--cv 0``.

Each case of the third campaign: a score against non-finite targets, a string where a
boolean or a number belongs, a vector env beyond memory, an action of the right size but
the wrong shape or a complex dtype: one robolearn error naming the argument.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import robolearn.throw  # noqa: F401 - registers the envs
from robolearn.errors import ArgumentTypeError, ParameterError, RobolearnError
from robolearn.identification.least_squares import OLS
from robolearn.spinbot import course_dataset
from tests.adversarial._harness import assert_refused, run_cli


@pytest.fixture(scope="module")
def spin():
    return course_dataset()


def test_score_refuses_non_finite_targets(spin):
    est = OLS("spinbot").fit(spin.X, spin.u)
    assert est.score(spin.X, spin.u) > 0.9
    for bad in (np.nan, np.inf):
        u = spin.u.copy()
        u[3, 0] = bad
        with pytest.raises(ParameterError, match="^U: must be finite"):
            est.score(spin.X, u)
    with pytest.raises(ParameterError, match="^U"):
        est.score(spin.X, np.full_like(spin.u, np.nan))


def test_identify_flags_are_booleans_and_numbers_numbers(spin):
    from robolearn.identification.pipeline import identify

    for name in ("truth", "armature", "viscous", "coulomb"):
        with pytest.raises(ParameterError, match=f"^{name}: must be true or false"):
            identify("spinbot", spin, **{name: "no"})
    with pytest.raises(ArgumentTypeError, match="^holdout: must be a number"):
        identify("spinbot", spin, holdout="0.3")
    with pytest.raises(RobolearnError, match="^holdout"):
        identify("spinbot", spin, holdout=[0.3])


def test_vector_envs_are_checked_against_memory_first():
    for env_id in ("robolearn/ThrowEpisodic-v0", "robolearn/ThrowStep-v0"):
        with pytest.raises(ParameterError, match="^num_envs: needs .* memory budget"):
            gym.make_vec(env_id, num_envs=10**12, vectorization_mode="vector_entry_point")


def test_episodic_envs_refuse_reshaped_and_complex_actions():
    from robolearn.throw.gym_env import ThrowEpisodicEnv, ThrowEpisodicVectorEnv

    env = ThrowEpisodicEnv("course")
    env.reset(seed=0)
    good = np.zeros(10)
    assert env.step(good)[2] is True and env.step(good[None])[2] is True
    for bad in (np.zeros((10, 1)), np.zeros((2, 5)), np.zeros((1, 1, 10))):
        with pytest.raises(ParameterError, match=r"^action: must have shape \(10,\)"):
            env.step(bad)
    with pytest.raises(ArgumentTypeError, match="^action: must be real numbers"):
        env.step(np.zeros(10, dtype=complex))
    with pytest.raises(ArgumentTypeError, match="complex"):
        env.step([0j] * 10)
    with pytest.raises(ParameterError, match="^normalize_actions"):
        ThrowEpisodicEnv("course", normalize_actions="no")
    venv = ThrowEpisodicVectorEnv(2)
    venv.reset(seed=0)
    with pytest.raises(ParameterError, match=r"^actions: must have shape \(2, 10\)"):
        venv.step(np.zeros((10, 2)))
    with pytest.raises(ParameterError, match=r"^actions"):
        venv.step(np.zeros(20))


@pytest.mark.parametrize("k", ["0", "1", "-3"])
def test_cv_below_two_folds_is_refused_alike(tmp_path, course_data_path, k):
    o = run_cli(["identify", "--model", "spinbot", "--data", str(course_data_path), "--cv", k], tmp_path)
    assert_refused(o, "--cv", "at least 2 folds")
