"""What every estimator shares: the data checks and the scikit-learn estimator protocol.

All estimators take ``X = [q, dq, ddq]`` (shape (N, 3n), :attr:`robolearn.dataset.TorqueDataset.X`)
and ``U`` (shape (N, n)); hyper-parameters go to ``__init__``, ``fit`` returns
``self``, fitted attributes end in ``_``, ``predict(X)`` returns (N, n) and
``score`` is scikit-learn's R^2 (``1 - nMSE`` averaged over joints).
"""

from __future__ import annotations

import inspect

import numpy as np

from robolearn.errors import ParameterError
from robolearn.identification.metrics import nmse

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

class EstimatorBase:
    """scikit-learn's estimator protocol without importing scikit-learn: ``get_params``,
    ``set_params`` (so :func:`sklearn.base.clone` works), a readable ``repr`` and ``score``
    (R^2 averaged over joints, as ``RegressorMixin.score`` with uniform averaging)."""

    @classmethod
    def _param_names(cls) -> list[str]:
        sig = inspect.signature(cls.__init__)
        return [p for p in sig.parameters if p != "self"]

    def get_params(self, deep: bool = True) -> dict:
        return {name: getattr(self, name) for name in self._param_names()}

    def set_params(self, **params):
        valid = self._param_names()
        for key, value in params.items():
            if key not in valid:
                raise ParameterError(key, f"unknown parameter of {type(self).__name__} (known: {valid})")
            setattr(self, key, value)
        return self

    def __repr__(self) -> str:
        defaults = {k: v.default for k, v in inspect.signature(type(self).__init__).parameters.items()}
        shown = [f"{k}={v!r}" for k, v in self.get_params().items()
                 if not (isinstance(defaults.get(k), str | int | float | bool | type(None))
                         and defaults.get(k) == v)]
        return f"{type(self).__name__}({', '.join(shown)})"

    def score(self, X, U) -> float:
        """Mean over joints of ``1 - nMSE`` (the coefficient of determination R^2)."""
        U = np.asarray(U, dtype=float)
        return float(np.mean(1.0 - nmse(U, self.predict(X))))

