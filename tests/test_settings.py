"""The quick and full settings of a strand: one declaration, both settings side by side."""

from __future__ import annotations

import pytest

from robolearn.errors import ParameterError
from robolearn.settings import Settings


def test_pick_returns_a_fresh_copy_of_the_chosen_setting():
    s = Settings(quick={"samples": 1000, "alphas": (1.0,)}, full={"samples": 5000, "alphas": (1.0, 2.0)})
    assert s.pick(True) == {"samples": 1000, "alphas": (1.0,)}
    assert s.pick(False)["samples"] == 5000
    picked = s.pick(True)
    picked["samples"] = 3
    assert s.pick(True)["samples"] == 1000  # a caller's change does not reach the declaration
    with pytest.raises(TypeError):
        s.quick["samples"] = 3


def test_both_settings_name_the_same_keys():
    with pytest.raises(ParameterError, match=r"settings: .*differ in their keys: \['episodes'\]"):
        Settings(quick={"samples": 1}, full={"samples": 2, "episodes": 3})


def test_every_strand_declares_both_settings():
    from robolearn.exploration.compare import SETTINGS as exploration
    from robolearn.gridworld.report import SETTINGS as gridworld
    from robolearn.identification.report import SETTINGS as identification
    from robolearn.policy_search.experiments import SETTINGS as policy_search
    from robolearn.policy_search.experiments import settings
    from robolearn.spinbot.report import SETTINGS as spinbot

    for s in (exploration, gridworld, identification, spinbot, *policy_search.values()):
        assert isinstance(s, Settings)
    assert settings(True, "physical") == {"trials": 2, "iterations": 30, "samples": 25}
    assert settings(False, "course") == {"trials": 10, "iterations": 100, "samples": 25}
    with pytest.raises(ParameterError, match="unknown profile 'moon'"):
        settings(True, "moon")
