"""System identification for any MuJoCo hinge/slide chain (see ``docs/identification.md``).

- :mod:`~robolearn.identification.robot` - the chain as a Pinocchio model;
- :mod:`~robolearn.identification.regressor` - stacked joint-torque regressor with
  armature / viscous / Coulomb columns (by default those the MJCF declares);
- :mod:`~robolearn.identification.base_parameters` - numerical base parameters;
- :mod:`~robolearn.identification.base` - data checks and the scikit-learn estimator base;
- :mod:`~robolearn.identification.least_squares` - OLS and WLS on the base regressor;
- :mod:`~robolearn.identification.physical` - physically consistent least squares (an SDP),
  with the cvxpy plumbing in :mod:`~robolearn.identification.consistency`;
- :mod:`~robolearn.identification.hybrid` - rigid-body + GP residual (scikit-learn GPs);
- :mod:`~robolearn.identification.identify` - :func:`identify`, data on a model in one call,
  and :data:`ESTIMATORS`, the estimator of each method (the course sheet's
  :class:`~robolearn.spinbot.sheet.SheetLS` among them);
- :mod:`~robolearn.identification.plausibility` - consistency verdicts with reasons;
- :mod:`~robolearn.identification.metrics` - nMSE and relative errors;
- :mod:`~robolearn.identification.truth` - comparison of a fit with the model's own parameters;
- :mod:`~robolearn.identification.plots` - measured vs predicted torques for any chain;
- :mod:`~robolearn.identification.excitation` - optimised Fourier-series excitation;
- :mod:`~robolearn.identification.study` - samples-vs-error comparison;
- :mod:`~robolearn.identification.report` - the identification part of ``robolearn reproduce``.

The names below are loaded on first use (PEP 562), so ``import robolearn.identification``
does not pay for MuJoCo, Pinocchio, SciPy, cvxpy or scikit-learn.
"""

from __future__ import annotations

import importlib
import sys
import types

_WHERE = {
    "BaseParameters": "base_parameters",
    "base_parameters": "base_parameters",
    "ESTIMATORS": "identify",
    "IdentificationResult": "identify",
    "identify": "identify",
    "OLS": "least_squares",
    "WLS": "least_squares",
    "HybridGP": "hybrid",
    "IdentifiabilityWarning": "base",
    "PhysicalLS": "physical",
    "nmse": "metrics",
    "relative_error": "metrics",
    "violations": "plausibility",
    "TorqueRegressor": "regressor",
    "random_states": "regressor",
    "RigidBodyModel": "robot",
    "load_robot": "robot",
    "compare_to_truth": "truth",
    "torque_figure": "plots",
}

__all__ = sorted(_WHERE)


#: Functions named like the submodule that defines them: the package attribute is the function
#: (as with an eager ``from .base_parameters import base_parameters``), even after the import
#: system binds the loaded submodule to the package.
_SHADOWED = frozenset({"base_parameters", "identify"})


class _Package(types.ModuleType):
    def __setattr__(self, name: str, value) -> None:
        if (name in _SHADOWED and isinstance(value, types.ModuleType)
                and value.__name__ == f"{self.__name__}.{name}" and hasattr(value, name)):
            value = getattr(value, name)
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package


def __getattr__(name: str):
    if name in _WHERE:
        value = getattr(importlib.import_module(f"{__name__}.{_WHERE[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
