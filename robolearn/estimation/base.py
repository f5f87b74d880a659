"""What every estimator shares: the data checks and the scikit-learn estimator base.

All estimators take ``X = [q, dq, ddq]`` (shape (N, 3n), :attr:`robolearn.dataset.TorqueDataset.X`)
and ``U`` (shape (N, n)); hyper-parameters go to ``__init__``, ``fit`` returns
``self``, fitted attributes end in ``_``, ``predict(X)`` returns (N, n) and
``score`` is scikit-learn's R^2 (``1 - nMSE`` averaged over joints).
"""

from __future__ import annotations

import numpy as np
import sklearn.exceptions
from sklearn.base import BaseEstimator, RegressorMixin

from robolearn import validate
from robolearn.errors import NotFittedError, ParameterError
from robolearn.estimation.metrics import nmse

__all__ = [
    "MAX_ABS",
    "EstimatorBase",
    "EstimatorNotFittedError",
    "IdentifiabilityWarning",
    "check_U",
    "split_X",
]

#: Largest magnitude accepted in q, dq, ddq and u: beyond it the data are badly scaled (wrong
#: units or an exploded simulation) and the least squares would overflow or lose all precision.
MAX_ABS = 1e8
class IdentifiabilityWarning(UserWarning):
    """The data do not excite some base parameters (e.g. a joint that never moved)."""


def _as_real(name: str, a) -> np.ndarray:
    """``a`` as a float array; complex or non-numeric input is an error, never truncated."""
    if np.iscomplexobj(a):
        raise ParameterError(name, "complex values are not joint data (a real array is needed)")
    try:
        return np.asarray(a, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(name, "must be a real numeric array") from None


def _check_scale(name: str, a: np.ndarray) -> None:
    if not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))[0]
        raise ParameterError(name, f"contains non-finite values (first at sample {bad[0]})")
    big = float(np.abs(a).max(initial=0.0))
    if big > MAX_ABS:
        raise ParameterError(
            name, f"values up to {big:.3g} are badly scaled for identification (limit {MAX_ABS:.0e}): "
            "check the units, or whether the simulation that produced them diverged",
        )


def split_X(X: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``X = [q, dq, ddq]`` (N, 3n) into its three (N, n) blocks, validated."""
    X = _as_real("X", X)
    if X.ndim != 2 or X.shape[1] != 3 * n:
        raise ParameterError(
            "X", f"expected shape (N, {3 * n}) = [q, dq, ddq] of {n} joints, got {X.shape}"
        )
    _check_scale("X", X)
    return X[:, :n], X[:, n : 2 * n], X[:, 2 * n :]


def check_U(U: np.ndarray, N: int, n: int) -> np.ndarray:
    U = _as_real("U", U)
    if U.ndim == 1 and n == 1:
        U = U[:, None]
    if U.shape != (N, n):
        raise ParameterError("U", f"expected shape ({N}, {n}), got {U.shape}")
    _check_scale("U", U)
    return U


class EstimatorNotFittedError(NotFittedError, sklearn.exceptions.NotFittedError):
    """``predict`` or ``score`` before ``fit``: both :class:`robolearn.errors.NotFittedError`
    and scikit-learn's :class:`~sklearn.exceptions.NotFittedError`."""


class EstimatorBase(RegressorMixin, BaseEstimator):
    """The scikit-learn estimator protocol, from scikit-learn's base classes.

    ``get_params`` / ``set_params`` (nested ``rbd__...`` parameters included, so
    :func:`sklearn.base.clone` and :func:`~sklearn.model_selection.cross_val_score`
    work), ``__sklearn_tags__`` (a regressor of one output per joint), ``predict``
    before ``fit`` raising :class:`EstimatorNotFittedError`, and ``score``: R^2
    averaged over joints (``1 - nMSE``, as ``RegressorMixin.score`` with uniform
    averaging, with this package's nMSE for a joint whose torque never varies).
    """

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.required = True
        tags.target_tags.multi_output = True  # U holds one column per joint
        tags.input_tags.allow_nan = False
        return tags

    def __sklearn_is_fitted__(self) -> bool:
        """scikit-learn's rule: fitted once ``fit`` has set an attribute ending in ``_``."""
        return any(k.endswith("_") and not k.startswith("__") for k in vars(self))

    def check_fitted(self) -> None:
        """Raise :class:`EstimatorNotFittedError` unless ``fit`` has run."""
        if not self.__sklearn_is_fitted__():
            raise EstimatorNotFittedError(
                f"this {type(self).__name__} is not fitted yet; call fit(X, U) before predict or score"
            )

    def set_params(self, **params):
        """Set parameters (``name=value``, nested ``rbd__name=value``); an unknown name is a
        :class:`~robolearn.errors.ParameterError` naming it."""
        valid = self.get_params(deep=False)
        for key in params:
            if key.split("__", 1)[0] not in valid:
                raise ParameterError(key, f"unknown parameter of {type(self).__name__} "
                                          f"(known: {sorted(valid)})")
        return super().set_params(**params)

    def score(self, X, U, sample_weight=None) -> float:
        """Mean over joints of ``1 - nMSE`` (the coefficient of determination R^2)."""
        if sample_weight is not None:
            raise ParameterError("sample_weight", "is not supported (the fit weighs every sample alike)")
        U = validate.array("U", U, ndim=(1, 2))  # NaN targets scored 1.0 before: refused
        predicted = self.predict(X)
        if U.shape != predicted.shape:
            raise ParameterError("U", f"must have the shape of the predictions "
                                 f"{predicted.shape}, got {U.shape}")
        return float(np.mean(1.0 - nmse(U, predicted)))
