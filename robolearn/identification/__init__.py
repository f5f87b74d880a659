"""System identification for any MuJoCo hinge/slide chain (see ``docs/identification.md``).

- :mod:`~robolearn.identification.robot` - the chain as a Pinocchio model;
- :mod:`~robolearn.identification.regressor` - stacked joint-torque regressor with
  armature / viscous / Coulomb columns (by default those the MJCF declares);
- :mod:`~robolearn.identification.base_params` - numerical base parameters;
- :mod:`~robolearn.identification.base` - data checks and the scikit-learn estimator base;
- :mod:`~robolearn.identification.least_squares` - OLS and WLS on the base regressor;
- :mod:`~robolearn.identification.physical` - physically consistent least squares (an SDP),
  with the cvxpy plumbing in :mod:`~robolearn.identification.consistency`;
- :mod:`~robolearn.identification.hybrid` - rigid-body + GP residual (scikit-learn GPs);
- :mod:`~robolearn.identification.pipeline` - :func:`identify`, data on a model in one call,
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

from robolearn import lazy

__getattr__, __dir__, __all__ = lazy.exports(__name__, {
    "base_params": ("BaseParameters", "base_parameters"),
    "pipeline": ("ESTIMATORS", "IdentificationResult", "identify"),
    "least_squares": ("OLS", "WLS"),
    "hybrid": ("HybridGP",),
    "base": ("EstimatorNotFittedError", "IdentifiabilityWarning"),
    "physical": ("PhysicalLS",),
    "metrics": ("nmse", "relative_error"),
    "plausibility": ("violations",),
    "regressor": ("TorqueRegressor", "random_states"),
    "robot": ("RigidBodyModel", "load_robot"),
    "truth": ("compare_to_truth",),
    "plots": ("torque_figure",),
})
