"""Every public name of the library against hostile arguments (issue 20: the API raises the
project's exceptions, never a foreign one from deep inside).

The public names are read from each strand's lazy export map (``lazy.exports`` in
``robolearn/<strand>/__init__.py``), so a name is covered the day it is exported.  Each
callable, and each class- and static method of a public class, is called with every
required argument set to one hostile value (a number where a path or model belongs,
``None``, a missing path, NaN, an empty or a 3-D array, a bare object); so is each public
instance method (defined in robolearn, taking arguments) of one valid instance of each
public class (:func:`_instances`; the Gymnasium envs and the dm_control task too).  Then hypothesis
corrupts one argument at a time of a valid call.  The outcome must be a normal return or
a :class:`robolearn.errors.RobolearnError`; a :class:`ParameterError` must name one of the
callable's arguments.  Anything else (``TypeError``, ``AttributeError``, ``IndexError``,
numpy's ``ValueError``s) fails.
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import os
import re
import warnings
from pathlib import Path
from unittest import mock

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as npst

from robolearn.errors import (
    ArgumentTypeError,
    MissingFileError,
    NotFittedError,
    ParameterError,
    RobolearnError,
)
from robolearn.validate import MEMORY_BUDGET_ENV

ROOT = Path(__file__).resolve().parents[2] / "robolearn"


def _strands() -> list[str]:
    """Every package of robolearn whose ``__init__`` exports names through ``lazy.exports``."""
    return sorted(
        "robolearn." + ".".join(init.parent.relative_to(ROOT).parts)
        for init in ROOT.rglob("__init__.py")
        if "lazy.exports(" in init.read_text(encoding="utf-8")
    )


def _public() -> dict[str, object]:
    """Qualified name -> callable for every public function, class and class/static method."""
    out: dict[str, object] = {}
    for pkg in _strands():
        module = importlib.import_module(pkg)
        for name in module.__all__:
            obj = getattr(module, name)
            if (not callable(obj)
                    or (inspect.isclass(obj) and issubclass(obj, BaseException | Warning))):
                continue
            out[f"{pkg}.{name}"] = obj
            if inspect.isclass(obj):
                for attr, raw in vars(obj).items():
                    if not attr.startswith("_") and isinstance(raw, classmethod | staticmethod):
                        out[f"{pkg}.{name}.{attr}"] = getattr(obj, attr)
    return out


PUBLIC = _public()

#: One hostile value per kind, put into every required argument at once.
HOSTILE = {
    "int": 12345,
    "none": None,
    "missing-path": "/nonexistent/robolearn/x.txt",
    "nan": np.full(3, np.nan),
    "inf": np.array([1.0, np.inf]),
    "empty": np.zeros((0,)),
    "3d": np.ones((2, 2, 2)),
    "object": object(),
}


def _required(fn) -> tuple[list[inspect.Parameter], list[inspect.Parameter]]:
    params = inspect.signature(fn).parameters.values()
    positional = [p for p in params if p.default is p.empty
                  and p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    keyword = [p for p in params if p.default is p.empty and p.kind == p.KEYWORD_ONLY]
    return positional, keyword


def _foreign(fn, args, kwargs) -> str | None:
    """``None`` when ``fn(*args, **kwargs)`` returns or raises one of our errors naming one of
    its arguments; else what went wrong."""
    params = inspect.signature(fn).parameters
    names = set(params) | (set(kwargs) if any(p.kind == p.VAR_KEYWORD for p in params.values())
                           else set())
    if "name" in params:  # a checker told the name to report (simulate.per_joint)
        bound = inspect.signature(fn).bind_partial(*args, **kwargs)
        bound.apply_defaults()
        given = bound.arguments.get("name")
        names |= {given} if isinstance(given, str) else set()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            fn(*args, **kwargs)
    except ParameterError as exc:
        # "horizon/discount": either; "noise u": argument u of a nested config
        if not {part.split()[-1] for part in exc.name.split("/")} <= names:
            return f"ParameterError names {exc.name!r}, not one of {sorted(names)}: {exc}"
    except RobolearnError:
        pass
    except Exception as exc:
        return f"{type(exc).__name__}: {str(exc).splitlines()[0][:160] if str(exc) else ''}"
    return None


WITH_ARGUMENTS = sorted(n for n, fn in PUBLIC.items() if any(_required(fn)))


def test_the_public_surface_is_found():
    strands = _strands()
    for pkg in ("gridworld", "simulate", "identification", "spinbot", "exploration",
                "policy_search", "throw"):
        assert f"robolearn.{pkg}" in strands
    assert len(PUBLIC) >= 100 and len(WITH_ARGUMENTS) >= 70


@pytest.mark.parametrize("name", WITH_ARGUMENTS)
def test_hostile_arguments_raise_our_errors(name):
    fn = PUBLIC[name]
    positional, keyword = _required(fn)
    failures = []
    for kind, value in HOSTILE.items():
        why = _foreign(fn, [value] * len(positional), {p.name: value for p in keyword})
        if why:
            failures.append(f"{kind}: {why}")
    assert not failures, f"{name}:\n  " + "\n  ".join(failures)


# ---------------------------------------------------------------- one argument at a time
def _valid_calls() -> dict[str, tuple[tuple, dict]]:
    """A valid call of each cheap public function (hypothesis corrupts one argument)."""
    import mujoco

    from robolearn.gridworld import COURSE_SLIP, course_world
    from robolearn.mjcf import compile_spec
    from robolearn.simulate import Noise, tracking_spec
    from robolearn.throw import get_profile

    model = compile_spec(tracking_spec("spinbot"))
    n = model.njnt
    q = np.full((4, n), 0.1)
    q3 = np.tile([0.1, 0.2, 0.5], (5, 1))
    course = get_profile("course")
    world = course_world()
    seg = [(np.zeros((2, 3, 6)), np.zeros((2, 3, 2)))]
    u = np.arange(10.0).reshape(5, 2) ** 2
    calls = {
        "throw.forward_kinematics": ((np.zeros((3, 2)),), {}),
        "throw.jacobian": ((np.zeros((3, 2)),), {}),
        "throw.ee_velocity": ((np.zeros((3, 2)), np.ones((3, 2))), {}),
        "throw.score": ((course, np.ones(2), np.zeros((2, 2))), {"diverged_flags": [False, True]}),
        "throw.diverged": ((seg, 0.0), {}),
        "throw.get_profile": (("physical",), {"torque_limit": 50.0}),
        "spinbot.closed_form_torques": ((q3, q3, q3), {"m1": 0.5, "m2": 1.5, "g": 9.81}),
        "spinbot.feature_matrix": ((q3, q3, q3), {}),
        "identification.nmse": ((u, u + 1.0), {}),
        "identification.relative_error": ((np.ones(3), np.full(3, 2.0)), {}),
        "gridworld.neighbours": (((3, 4),), {}),
        "gridworld.policy_text": ((np.zeros((2, 3), int),), {}),
        "gridworld.transition_model": ((world,), {"stochastic": True}),
        "gridworld.grid_q_values": ((world, np.zeros(world.n_states), 0.9, COURSE_SLIP), {}),
        "simulate.min_jerk": ((np.linspace(0, 1, 5),), {}),
        "simulate.per_joint": (("viscous", 1.0, 3), {"minimum": 0.0}),
        "simulate.physics_step": ((0.002, 100.0), {}),
        "simulate.steps_per_sample": ((model, 1.0 / model.opt.timestep), {}),
        "simulate.default_workspace": ((model,), {}),
        "simulate.check_workspace": ((model, np.tile([-0.1, 0.1], (n, 1))), {}),
        "simulate.rig_controls": ((model, q, q), {}),
        "simulate.set_gains": ((model, np.ones(n), np.ones(n)), {}),
        "simulate.inverse_dynamics": ((model, q, q, q), {}),
        "simulate.point_to_point_reference": (
            (50, 100.0, np.tile([-0.1, 0.1], (n, 1)), np.random.default_rng(0)), {}),
        "exploration.reward_to_go": ((np.ones((3, 4)),), {}),
        "exploration.reinforce_gradient": ((np.ones((3, 4, 2)), np.ones((3, 4))), {}),
        "exploration.gpomdp_gradient": ((np.ones((3, 4, 2)), np.ones((3, 4))), {}),
        "exploration.step_gradient": (("gpomdp", np.ones((3, 4, 2)), np.ones((3, 4))), {}),
        "exploration.episode_gradient": ((np.ones((3, 2)), np.zeros(2), 1.0, np.arange(3.0)), {}),
        "exploration.curve_summary": ((np.arange(12.0).reshape(3, 4),), {}),
        "policy_search.likelihood_ratio_gradient": ((np.ones((3, 2)), np.arange(3.0)), {}),
        "policy_search.DiagonalGaussian": ((np.zeros(2), 1.0), {"seed": 1}),
        "policy_search.Quadratic": ((np.zeros(2),), {"scale": 2.0}),
        "policy_search.make_method": (("pg",), {"dim": 2, "samples": 4, "mu0": 0.0}),
        "policy_search.PolicyGradient": ((np.zeros(2), 1.0, 4), {"alpha": 0.1}),
        "policy_search.RewardWeightedML": ((np.zeros(2), 1.0, 4), {}),
        "policy_search.NaturalGradient": ((np.zeros(2), 1.0, 4), {}),
        "policy_search.REPS": ((np.zeros(2), 1.0, 4), {"epsilon": 0.5}),
        "policy_search.MORE": ((np.zeros(2), 1.0, 4), {"epsilon": 1.0}),
        "policy_search.PoWER": ((np.zeros(2), 1.0, 4), {"elite": 3}),
        "policy_search.PGPE": ((np.zeros(2), 1.0, 4), {"alpha": 0.2}),
        "policy_search.CoursePG": ((np.zeros(2), 1.0, 4), {"alpha": 0.4}),
        "policy_search.FullGaussian": ((np.zeros(2), 1.0), {"seed": 1}),
        "policy_search.RunConfig": ((), {"method": "pg", "alpha": 0.1, "baseline": "mean",
                                         "trials": 2, "iterations": 3, "samples": 4, "mu0": 0.0,
                                         "sigma0": 1.0, "profile": "course", "seed": 1,
                                         "divergence_factor": 10.0}),
        "exploration.LearnConfig": (("episode", 0.1, 1.0), {"trials": 2, "iterations": 3,
                                                            "episodes": 4, "seed": 1,
                                                            "profile": "course"}),
        "simulate.SimulationConfig": ((20,), {
            "rate": 100.0, "seed": 1, "workspace": None, "kp": 10.0, "kd": None,
            "noise": Noise(q=0.01), "viscous": 0.0, "coulomb": 0.0, "gravity": 9.81,
            "estimate_derivatives": False, "savgol_window": 7, "savgol_order": 3,
            "segment_duration": (0.4, 1.2), "integrator": "model", "contact": False,
            "constraints": "drop", "friction": "auto"}),
        "simulate.Noise": ((0.1, 0.0, 0.0, 0.2), {}),
    }
    assert isinstance(model, mujoco.MjModel)
    return {f"robolearn.{k}": v for k, v in calls.items()}


VALID = _valid_calls()

HOSTILE_VALUES = st.one_of(
    st.none(), st.booleans(), st.integers(min_value=-(2**70), max_value=2**70),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=6), st.binary(max_size=3),
    st.just(object()), st.just([]), st.just({}), st.lists(st.floats(), max_size=3),
    npst.arrays(np.float64, npst.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=4),
                elements=st.floats(allow_nan=True, allow_infinity=True)),
    npst.arrays(np.int64, npst.array_shapes(min_dims=1, max_dims=2, max_side=3),
                elements=st.integers(-(2**62), 2**62)),
)



def _instances() -> dict[str, object]:
    """A factory of one valid instance of each public class whose methods take arguments
    (the methods get the hostile values; a factory taking an argument gets a fresh
    folder); kept next to :func:`_valid_calls`."""
    from robolearn.exploration.compare import EpisodeLearner, StepLearner
    from robolearn.gridworld import course_world, solve, transition_model
    from robolearn.identification import (
        OLS,
        PhysicalLS,
        TorqueRegressor,
        base_parameters,
        load_robot,
    )
    from robolearn.identification.excitation import FourierTrajectory
    from robolearn.identification.study import StudyResult
    from robolearn.policy_search import (
        CMAES,
        MORE,
        PGPE,
        REPS,
        CoursePG,
        DiagonalGaussian,
        FullGaussian,
        NaturalGradient,
        PolicyGradient,
        PoWER,
        Quadratic,
        RewardWeightedML,
    )
    from robolearn.policy_search.executor import Executor
    from robolearn.policy_search.objectives import CallableObjective, ThrowObjective
    from robolearn.policy_search.rundir import RunDir
    from robolearn.settings import Settings
    from robolearn.simulate import Noise
    from robolearn.spinbot import SheetLS, course_data_path, load_dataset
    from robolearn.throw import RolloutEngine, ThrowEnv, get_profile

    def data():
        return load_dataset(course_data_path()).subset(np.arange(60))

    def fitted(cls):
        ds = data()
        return lambda: cls().fit(ds.X, ds.u)

    def reset(env):
        env.reset(seed=0)
        return env

    def gym(name, **kwargs):
        from robolearn.throw import gym_env

        return lambda: reset(getattr(gym_env, name)(**kwargs))

    def dmc_task():
        from robolearn.throw import dmc

        env = dmc.load("throw_offset")
        env.reset()
        return env.task

    def physics():
        from robolearn.throw import dmc

        env = dmc.load("throw_offset")
        env.reset()
        return env.physics

    def exploration():
        from robolearn.exploration import StepBasedThrow

        return StepBasedThrow("course", nthread=0)

    factories = {
        "gridworld.GridWorld": course_world,
        "gridworld.GridSolution": lambda: solve(course_world(), horizon=3),
        "identification.BaseParameters": lambda: base_parameters(TorqueRegressor("spinbot")),
        "identification.RigidBodyModel": lambda: load_robot("spinbot"),
        "identification.TorqueRegressor": lambda: TorqueRegressor("spinbot"),
        "identification.OLS": fitted(OLS),
        "identification.WLS": fitted(PUBLIC["robolearn.identification.WLS"]),
        "identification.PhysicalLS": fitted(PhysicalLS),
        "identification.HybridGP": lambda: PUBLIC["robolearn.identification.HybridGP"](),
        "spinbot.SheetLS": fitted(SheetLS),
        "spinbot.TorqueDataset": data,
        "simulate.Noise": lambda: Noise(0.1, 0.1, 0.1, 0.1),
        "policy_search.CMAES": lambda: CMAES(np.zeros(2), 1.0, 4),
        "policy_search.DiagonalGaussian": lambda: DiagonalGaussian(np.zeros(2), 1.0),
        "policy_search.NaturalGradient": lambda: NaturalGradient(np.zeros(2), 1.0, 4),
        "policy_search.PolicyGradient": lambda: PolicyGradient(np.zeros(2), 1.0, 4),
        "policy_search.RewardWeightedML": lambda: RewardWeightedML(np.zeros(2), 1.0, 4),
        "policy_search.REPS": lambda: REPS(np.zeros(2), 1.0, 4),
        "policy_search.MORE": lambda: MORE(np.zeros(2), 1.0, 4),
        "policy_search.PoWER": lambda: PoWER(np.zeros(2), 1.0, 4),
        "policy_search.PGPE": lambda: PGPE(np.zeros(2), 1.0, 4),
        "policy_search.CoursePG": lambda: CoursePG(np.zeros(2), 1.0, 4),
        "policy_search.FullGaussian": lambda: FullGaussian(np.zeros(2), 1.0),
        "policy_search.Quadratic": lambda: Quadratic(np.zeros(2)),
        "throw.ThrowEnv": lambda: ThrowEnv("course", nthread=0),
        "throw.RolloutEngine": lambda: RolloutEngine(get_profile("course"), 0),
        "exploration.StepBasedThrow": exploration,
        # public through gymnasium.make and robolearn.throw.dmc.load, not a lazy export
        "throw.gym_env.ThrowEpisodicEnv": gym("ThrowEpisodicEnv"),
        "throw.gym_env.ThrowEpisodicVectorEnv": gym("ThrowEpisodicVectorEnv", num_envs=2,
                                                    nthread=0),
        "throw.gym_env.ThrowStepEnv": gym("ThrowStepEnv"),
        "throw.gym_env.ThrowStepVectorEnv": gym("ThrowStepVectorEnv", num_envs=2),
        "throw.dmc.ThrowTask": dmc_task,
        "throw.dmc.Physics": physics,
        "throw.stepping.ThrowStepper": lambda: gym("ThrowStepEnv")().stepper,
        # the classes of public modules that the maps do not name
        "mdp.MDP": lambda: transition_model(course_world()),
        "mdp.FiniteHorizonResult": lambda: solve(course_world(), horizon=3).result,
        "identification.excitation.FourierTrajectory": lambda: FourierTrajectory(
            np.zeros(2), np.ones((2, 3)), np.ones((2, 3)), 0.5),
        "policy_search.objectives.ThrowObjective": lambda: ThrowObjective("course"),
        "policy_search.objectives.CallableObjective": lambda: CallableObjective(
            lambda th: -np.sum(th**2, axis=1), 2),
        "policy_search.rundir.RunDir": lambda tmp: RunDir(tmp / "run"),
        "settings.Settings": lambda: Settings(quick={"n": 1}, full={"n": 2}),
        "exploration.compare.EpisodeLearner": lambda: EpisodeLearner(np.zeros(10), 1.0, 4,
                                                                     alpha=0.1),
        "exploration.compare.StepLearner": lambda: StepLearner("gpomdp", np.zeros(10), 1.0, 4,
                                                               99, alpha=0.1),
        "policy_search.executor.Executor": lambda: Executor(1),
        "throw.stepping.StepEngine": lambda: gym("ThrowStepEnv")().stepper.engine,
        "identification.study.StudyResult": lambda: StudyResult(
            "spinbot", [10], *({"random": np.ones((2, 1))} for _ in range(3)), None, Noise(),
            "ols", 100.0),
    }
    if importlib.util.find_spec("dm_control") is None:  # the extra robolearn[dmc] (no 3.13 wheel)
        del factories["throw.dmc.ThrowTask"], factories["throw.dmc.Physics"]
    return {f"robolearn.{k}": v for k, v in factories.items()}


INSTANCES = _instances()
#: Public classes with methods that take arguments but no instance to call them on.
NO_INSTANCE = {
    "robolearn.policy_search.Objective": "a Protocol (its implementations are tested)",
}


def _methods(cls: type) -> dict[str, object]:
    """Name -> function of each public instance method ``cls`` gets from a robolearn class
    (class- and static methods are in :data:`PUBLIC`; methods taking nothing are left out)."""
    out: dict[str, object] = {}
    for klass in reversed(cls.__mro__):
        if not klass.__module__.startswith("robolearn."):
            continue
        for attr, raw in vars(klass).items():
            if attr.startswith("_") or not inspect.isfunction(raw):
                continue
            params = list(inspect.signature(raw).parameters.values())[1:]
            if any(p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
                   for p in params):
                out[attr] = getattr(cls, attr)
            else:
                out.pop(attr, None)  # an override without arguments
    return out


def _method_names() -> list[str]:
    classes = {n: o for n, o in PUBLIC.items() if inspect.isclass(o)}
    for name in INSTANCES:
        if name not in classes:
            module, _, cls = name.rpartition(".")
            classes[name] = getattr(importlib.import_module(module), cls)
    return sorted(f"{n}.{m}" for n, cls in classes.items() for m in _methods(cls))


METHODS = _method_names()


def test_every_public_class_with_methods_has_an_instance():
    classes = {name.rpartition(".")[0] for name in METHODS}
    assert classes - set(INSTANCES) == set(NO_INSTANCE)
    assert len(METHODS) >= 60


@pytest.fixture(scope="module")
def instances(tmp_path_factory):
    made: dict[str, object] = {}

    def get(name):
        if name not in made:
            factory = INSTANCES[name]
            made[name] = (factory(tmp_path_factory.mktemp("instance"))
                          if inspect.signature(factory).parameters else factory())
        return made[name]

    yield get
    for obj in made.values():
        close = getattr(obj, "close", None)
        if callable(close) and not inspect.isclass(obj):
            close()


@pytest.mark.parametrize("name", [m for m in METHODS if m.rpartition(".")[0] in INSTANCES])
def test_hostile_arguments_to_methods_raise_our_errors(name, instances):
    cls, _, attr = name.rpartition(".")
    method = getattr(instances(cls), attr)
    positional, keyword = _required(method)
    optional = [p.name for p in inspect.signature(method).parameters.values()
                if p.default is not p.empty]
    failures = []
    for kind, value in HOSTILE.items():
        if positional or keyword:
            args, kwargs = [value] * len(positional), {p.name: value for p in keyword}
        else:  # only optional arguments: all of them hostile
            args, kwargs = [], dict.fromkeys(optional, value)
        with mock.patch.dict(os.environ, {MEMORY_BUDGET_ENV: "64M"}):
            why = _foreign(method, args, kwargs)
        if why:
            failures.append(f"{kind}: {why}")
    assert not failures, f"{name}:\n  " + "\n  ".join(failures)


def _valid_method_calls() -> dict[str, object]:
    """A valid call of public methods (``(args, kwargs)``, or a function of the instance
    giving them); hypothesis corrupts one argument, the optional ones included."""
    from robolearn.spinbot import course_data_path, load_dataset

    ds = load_dataset(course_data_path()).subset(np.arange(20))
    rng = np.random.default_rng(0)
    z = np.zeros

    def states(o):
        return (z((2, o.n_joints)),) * 3, {}

    calls = {
        "gridworld.GridWorld.state": ((8, 3), {}),
        "gridworld.GridWorld.cell": ((83,), {}),
        "gridworld.GridWorld.check_cell": ((1, 2), {"name": "start"}),
        "gridworld.GridWorld.tile": ((3, 4), {}),
        "gridworld.GridSolution.at": ((), {"steps_left": 2}),
        "gridworld.GridSolution.ties": ((), {"steps_left": 2}),
        "identification.BaseParameters.project": lambda o: ((np.ones(o.n_standard),), {}),
        "identification.BaseParameters.columns": lambda o: ((np.ones((3, o.n_standard)),), {}),
        "identification.RigidBodyModel.mj_inverse": states,
        "identification.RigidBodyModel.joint_limits": ((), {"unlimited": 2.0}),
        "identification.TorqueRegressor.inertial": states,
        "identification.TorqueRegressor.stacked": states,
        "identification.OLS.score": ((ds.X, ds.u), {"sample_weight": None}),
        "spinbot.SheetLS.score": ((ds.X, ds.u), {}),
        "spinbot.SheetLS.confidence_intervals": ((), {"z": 1.96}),
        "spinbot.TorqueDataset.subset": ((np.arange(5),), {}),
        "spinbot.TorqueDataset.split": ((), {"fraction": 0.5}),
        "simulate.Noise.apply": ((z((3, 2)), z((3, 2)), z((3, 2)), z((3, 2)), rng), {}),
        "policy_search.DiagonalGaussian.sample": ((3,), {}),
        "policy_search.DiagonalGaussian.log_likelihood": ((z((3, 2)),), {}),
        "policy_search.DiagonalGaussian.grad_log_spread": ((z((3, 2)),), {"param": "std"}),
        "policy_search.DiagonalGaussian.fisher": ((), {"param": "variance"}),
        "policy_search.PolicyGradient.tell": ((z((4, 2)), np.arange(4.0)), {}),
        "policy_search.RewardWeightedML.weights": ((np.arange(4.0),), {}),
        "policy_search.REPS.weights": ((np.arange(4.0),), {}),
        "policy_search.REPS.tell": ((z((4, 2)), np.arange(4.0)), {}),
        "policy_search.MORE.tell": ((z((4, 2)), np.arange(4.0)), {}),
        "policy_search.PoWER.tell": ((z((4, 2)), np.arange(4.0)), {}),
        "policy_search.PGPE.tell": ((z((4, 2)), np.arange(4.0)), {}),
        "policy_search.CoursePG.tell": ((z((4, 2)), np.arange(4.0)), {}),
        "policy_search.FullGaussian.sample": ((3,), {}),
        "policy_search.CMAES.optimize": ((lambda th: -np.sum(th**2, axis=1),),
                                         {"iterations": 1}),
        "policy_search.Quadratic.evaluate": ((z((3, 2)),), {}),
        "policy_search.Quadratic.expected_return": ((z(2), np.ones(2)), {}),
        "policy_search.Quadratic.true_gradient": ((z(2), np.ones(2)), {}),
        "throw.ThrowEnv.reward": ((z(10),), {}),
        "throw.ThrowEnv.rewards": ((z((2, 10)),), {}),
        "throw.RolloutEngine.copies": ((10,), {}),
        "throw.RolloutEngine.pack": ((2,), {"ball": True, "part": "held"}),
        "throw.RolloutEngine.chunk_size": ((10,), {}),
        "exploration.StepBasedThrow.sample": ((z(10), 1.0, 0), {"n": 2, "record": False}),
        "exploration.StepBasedThrow.scores": (lambda o: ((z((1, o.n_steps, 2)), 1.0), {})),
        "throw.gym_env.ThrowEpisodicEnv.step": ((z(10),), {}),
        "throw.gym_env.ThrowEpisodicEnv.reset": ((), {"seed": 1, "options": None}),
        "throw.gym_env.ThrowStepVectorEnv.reset": ((), {"seed": 1, "options": {}}),
        "throw.stepping.ThrowStepper.observation": lambda o: ((o.states, o.step_index), {}),
        "throw.stepping.ThrowStepper.controls": ((z(1, int), z((1, 2))), {}),
        "mdp.MDP.q_values": lambda o: ((z(o.n_states), 0.9), {}),
        "mdp.MDP.sample_next": ((np.array([0, 1]), np.array([0, 1]), rng), {}),
        "mdp.MDP.transition_matrix": ((1,), {}),
        "identification.excitation.FourierTrajectory.sample": ((5, 10.0), {"t0": 0.0}),
        "settings.Settings.pick": ((), {"quick": True}),
        "throw.stepping.StepEngine.advance": lambda o: ((o.initial[None], z((1, o.model.nu))),
                                                        {"nstep": 2}),
        "identification.study.StudyResult.summary": (("random",), {"what": "nmse"}),
    }
    return {f"robolearn.{k}": v for k, v in calls.items()}


VALID_METHODS = _valid_method_calls()

def test_the_valid_calls_are_valid():
    for name, (args, kwargs) in VALID.items():
        assert name in PUBLIC, name
        PUBLIC[name](*args, **kwargs)  # raises nothing


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_one_corrupted_argument_raises_our_errors(data):
    name = data.draw(st.sampled_from(sorted(VALID)), label="function")
    args, kwargs = VALID[name]
    slots = [("arg", i) for i in range(len(args))] + [("kw", k) for k in kwargs]
    where, key = data.draw(st.sampled_from(slots), label="argument")
    bad = data.draw(HOSTILE_VALUES, label="value")
    args, kwargs = list(args), dict(kwargs)
    if where == "arg":
        args[key] = bad
    else:
        kwargs[key] = bad
    # a small budget: a huge but valid size is refused at once instead of computed
    with mock.patch.dict(os.environ, {MEMORY_BUDGET_ENV: "64M"}):
        why = _foreign(PUBLIC[name], args, kwargs)
    assert why is None, f"{name} with {where} {key} = {bad!r}: {why}"


@pytest.mark.parametrize("name,position,param", [
    ("robolearn.spinbot.feature_matrix", 0, "q"),
    ("robolearn.spinbot.closed_form_torques", 2, "ddq"),
    ("robolearn.simulate.inverse_dynamics", 1, "q"),
    ("robolearn.simulate.point_to_point_reference", 2, "workspace"),
    ("robolearn.policy_search.DiagonalGaussian", 0, "mu"),
    ("robolearn.policy_search.Quadratic", 0, "center"),
    ("robolearn.identification.relative_error", 1, "truth"),
])
@pytest.mark.parametrize("poison", [np.nan, np.inf, -np.inf])
def test_non_finite_data_is_refused_naming_the_argument(name, position, param, poison):
    args, kwargs = VALID[name]
    args = list(args)
    arr = np.array(args[position], dtype=float)
    arr.flat[-1] = poison
    args[position] = arr
    with pytest.raises(ParameterError, match=rf"^{param}: .*finite") as info:
        PUBLIC[name](*args, **kwargs)
    assert info.value.name == param


@pytest.mark.parametrize("name", [
    "robolearn.spinbot.load_dataset", "robolearn.gridworld.GridWorld.load",
    "robolearn.identification.load_robot", "robolearn.policy_search.load_run",
])
def test_a_missing_file_is_a_file_not_found_naming_it(tmp_path, name):
    missing = tmp_path / "gone" / "x.txt"
    with pytest.raises(FileNotFoundError) as info:
        PUBLIC[name](missing)
    assert isinstance(info.value, RobolearnError) and str(missing) in str(info.value)
    assert info.value.filename == str(missing)
    with pytest.raises(ArgumentTypeError):
        PUBLIC[name](12345)


@pytest.mark.parametrize("name", ["robolearn.identification.OLS", "robolearn.identification.WLS",
                                  "robolearn.identification.PhysicalLS",
                                  "robolearn.identification.HybridGP", "robolearn.spinbot.SheetLS"])
def test_estimators_refuse_bad_data_and_predict_before_fit(name, course_data_path):
    import sklearn.exceptions

    from robolearn.spinbot import load_dataset

    est = PUBLIC[name]()
    ds = load_dataset(course_data_path)
    X, U = ds.X[:60], ds.u[:60]
    with pytest.raises(sklearn.exceptions.NotFittedError) as info:
        est.predict(X)
    assert isinstance(info.value, NotFittedError)
    for bad_x, bad_u in ((None, U), ("x.txt", U), (X[:, :2], U), (X, U[:10]), (object(), U),
                         (np.where(np.arange(X.size).reshape(X.shape) == 7, np.nan, X), U)):
        why = _foreign(est.fit, (bad_x, bad_u), {})
        assert why is None, f"{name}.fit: {why}"
    if name.endswith("HybridGP"):
        return  # fitting the GP is slow; its input checks are the rigid-body estimator's
    est.fit(X, U)
    for bad in (None, "x", X[:, :4], np.full_like(X, np.nan), object()):
        why = _foreign(est.predict, (bad,), {})
        assert why is None, f"{name}.predict: {why}"


def test_messages_name_the_argument_and_the_type():
    from robolearn.throw import build_model, forward_kinematics

    with pytest.raises(ArgumentTypeError, match=r"^profile: must be a ThrowProfile, got int$"):
        build_model(3)
    with pytest.raises(ParameterError, match=re.escape("q: must have shape (..., 2), got (4, 3)")):
        forward_kinematics(np.zeros((4, 3)))
    from robolearn.policy_search import PolicyGradient

    with pytest.raises(ParameterError, match=r"^sigma0: "):
        PolicyGradient(np.zeros(2), np.ones((2, 2, 2)))
    with pytest.raises(MissingFileError):
        PUBLIC["robolearn.spinbot.load_dataset"]("/nonexistent/robolearn/d.txt")



def _method_call(instances, name):
    cls, _, attr = name.rpartition(".")
    obj = instances(cls)
    call = VALID_METHODS[name]
    args, kwargs = call(obj) if callable(call) else call
    return getattr(obj, attr), list(args), dict(kwargs)


def test_the_valid_method_calls_are_valid(instances):
    for name in VALID_METHODS:
        assert name in METHODS, name
        method, args, kwargs = _method_call(instances, name)
        method(*args, **kwargs)  # raises nothing


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_one_corrupted_method_argument_raises_our_errors(instances, data):
    name = data.draw(st.sampled_from(sorted(VALID_METHODS)), label="method")
    method, args, kwargs = _method_call(instances, name)
    slots = [("arg", i) for i in range(len(args))] + [("kw", k) for k in kwargs]
    where, key = data.draw(st.sampled_from(slots), label="argument")
    bad = data.draw(HOSTILE_VALUES, label="value")
    if where == "arg":
        args[key] = bad
    else:
        kwargs[key] = bad
    with mock.patch.dict(os.environ, {MEMORY_BUDGET_ENV: "64M"}):
        why = _foreign(method, args, kwargs)
    assert why is None, f"{name} with {where} {key} = {bad!r}: {why}"
