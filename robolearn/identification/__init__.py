"""System identification for any MuJoCo hinge/slide chain (see the README section "Identification").

- :mod:`~robolearn.identification.robot` - the chain as a Pinocchio model;
- :mod:`~robolearn.identification.regressor` - stacked joint-torque regressor with
  armature / viscous / Coulomb columns;
- :mod:`~robolearn.identification.base_parameters` - numerical base parameters;
- :mod:`~robolearn.identification.estimators` - OLS, WLS, physically consistent SDP,
  hybrid rigid-body + GP;
- :mod:`~robolearn.identification.excitation` - optimised Fourier-series excitation;
- :mod:`~robolearn.identification.study` - samples-vs-error comparison;
- :mod:`~robolearn.identification.report` - the identification part of ``robolearn reproduce``.
"""

from robolearn.identification.base_parameters import BaseParameters, base_parameters
from robolearn.identification.estimators import (
    ESTIMATORS,
    OLS,
    WLS,
    HybridGP,
    IdentifiabilityWarning,
    PhysicalLS,
    nmse,
)
from robolearn.identification.regressor import TorqueRegressor, random_states
from robolearn.identification.robot import RigidBodyModel, load_robot

__all__ = [
    "ESTIMATORS",
    "OLS",
    "WLS",
    "BaseParameters",
    "HybridGP",
    "IdentifiabilityWarning",
    "PhysicalLS",
    "RigidBodyModel",
    "TorqueRegressor",
    "base_parameters",
    "load_robot",
    "nmse",
    "random_states",
]
