"""Policy-search defaults: one definition each (CLI help, configs and method objects
agree), frozen configurations, options that do not apply are refused, CMA-ES spread."""

from __future__ import annotations

import dataclasses
import inspect
import re

import numpy as np
import pytest

from robolearn.cli import build_parser
from robolearn.errors import ParameterError
from robolearn.policy_search import config as C
from robolearn.policy_search.objectives import Quadratic
from robolearn.policy_search.optimizers import (
    CMAES,
    NaturalGradient,
    PolicyGradient,
    RewardWeightedML,
    make_method,
)
from robolearn.policy_search.registry import methods
from robolearn.policy_search.runner import run_experiment

CLASSES = {"pg": PolicyGradient, "natural": NaturalGradient, "em": RewardWeightedML, "cma": CMAES}
CLASSES = methods() | CLASSES  # every registered method (REPS, MORE, ... too); the four by name


def _run_help() -> str:
    parser = build_parser()
    search = parser._subparsers._group_actions[0].choices["search"]
    run = search._subparsers._group_actions[0].choices["run"]
    return run.format_help(), run


def test_cli_help_config_and_method_defaults_agree():
    text, run = _run_help()
    helps = {a.dest: a.help for a in run._actions}
    for method, cls in C.METHOD_CONFIGS.items():
        sig = inspect.signature(CLASSES[method].__init__).parameters
        for f in dataclasses.fields(cls):
            # the method object's keyword default is the config's
            assert sig[f.name].default == f.default, (method, f.name)
            obj = make_method(method, dim=3, samples=4)
            assert getattr(obj, f.name) == f.default and obj.config == cls()
            # the CLI help states it
            shown = (("on" if f.default else "off") if isinstance(f.default, bool)
                     else f"{f.default:g}" if isinstance(f.default, float) else str(f.default))
            m = re.search(r"\(default: ([^)]*)\)", helps[f.name])
            assert m, f.name
            assert f"{method} {shown}" in m.group(1).split("; "), (f.name, m.group(1))
            assert run.get_default(f.name) is None
        # a RunConfig of this method resolves to the same values
        rc = C.RunConfig(method=method)
        assert rc.hyper == cls()
    for f in C.run_fields():
        assert run.get_default(f.name) is None  # None: the config's default (or the stored run's)
        shown = f"{f.default:g}" if isinstance(f.default, float) else str(f.default)
        assert helps[f.name].endswith(f"(default {shown})"), helps[f.name]
    assert "(default: pg mean; natural optimal)" in " ".join(text.split())


def test_documented_values():
    # the values the docs state: natural KL 2 over the mean with the optimal baseline;
    # CMA-ES without a floor; learned sigma floors 0.1
    assert C.NaturalConfig() == C.NaturalConfig(epsilon=2.0, baseline="optimal", learn_sigma=False)
    assert C.CMAConfig().sigma_min == 0.0
    assert C.PGConfig().sigma_min == C.EMConfig().sigma_min == 0.1
    assert set(C.hyper_names()) == set(C.method_fields())
    from robolearn.throw.profiles import PROFILES

    profile = next(f for f in C.run_fields() if f.name == "profile")
    assert profile.metadata["choices"] == tuple(PROFILES) == ("course", "physical")


def test_every_search_option_has_help():
    parser = build_parser()
    search = parser._subparsers._group_actions[0].choices["search"]
    for name, sub in search._subparsers._group_actions[0].choices.items():
        for action in sub._actions:
            assert action.help and action.help.strip(), (name, action.dest)


def test_run_config_is_frozen_and_not_mutated_by_the_runner():
    cfg = C.RunConfig(trials=2, iterations=2, samples=4, sigma0=1.0)
    before = cfg.to_dict()
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.alpha = 1.0
    s = run_experiment(cfg, None, objective=Quadratic(center=[1.0, 2.0]))
    assert cfg.to_dict() == before and cfg.objective is None
    assert s["config"]["objective"]["kind"] == "quadratic"
    spec = {"kind": "quadratic", "center": [1.0]}
    c2 = C.RunConfig(objective=spec)
    spec["center"] = [5.0]
    assert c2.objective["center"] == [1.0]
    assert C.RunConfig.from_dict(c2.to_dict()) == c2


@pytest.mark.parametrize(("method", "name", "value"), [
    ("pg", "epsilon", 1.0), ("pg", "temperature", 3.0), ("cma", "temperature", 7.0),
    ("cma", "alpha", 0.1), ("em", "baseline", "mean"), ("natural", "alpha_sigma", 0.2)])
def test_options_that_do_not_apply_are_refused(method, name, value):
    with pytest.raises(ParameterError, match=rf"{name}: does not apply to method {method}"):
        C.RunConfig(method=method, **{name: value})


@pytest.mark.parametrize(("args", "needle"), [
    (["--epsilon", "1"], "epsilon: does not apply to method pg"),
    (["--method", "cma", "--temperature", "7"], "temperature: does not apply to method cma"),
    (["--sigma-min", "0.2"], "sigma-min: applies only with --learn-sigma"),
    (["--seed", "-1"], "seed"),
    (["--scheduler", "foo"], "scheduler: 'foo' is not a Dask scheduler address"),
])
def test_cli_refuses_ignored_options_before_writing(tmp_path, capsys, args, needle):
    from robolearn.cli import main

    rc = main(["search", "run", "--out", str(tmp_path / "r"), "-q", *args])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and err.startswith("error: ") and needle in err, err
    assert not (tmp_path / "r").exists()


def test_cma_sigma_is_pycma_stds():
    m = CMAES(np.zeros(3), [1.0, 10.0, 100.0], samples=6, seed=0)
    np.testing.assert_allclose(m.sigma, [1.0, 10.0, 100.0], rtol=1e-3)
    np.testing.assert_array_equal(m.sigma, m.es.stds)
    floored = CMAES(np.zeros(3), [1.0, 10.0, 100.0], samples=6, seed=0, sigma_min=0.1)
    for _ in range(150):
        th = floored.ask()
        floored.tell(th, -np.sum(th**2, axis=1))
        np.testing.assert_array_equal(floored.sigma, floored.es.stds)
    assert np.all(floored.sigma >= 0.1 * (1 - 1e-12)) and np.min(floored.sigma) < 0.11


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_cma_reaches_1e_minus_8_on_the_10d_sphere(seed):
    m = CMAES(np.full(10, 3.0), 1.0, samples=10, seed=seed)
    m.optimize(lambda th: -np.sum(th**2, axis=1), iterations=1000)
    assert m.stop(), "pycma's termination criteria are exposed"
    assert -m.result["fbest"] < 1e-8
    assert np.sum(m.mean**2) < 1e-8
