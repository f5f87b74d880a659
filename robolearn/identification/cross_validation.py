"""K-fold cross-validation in time: does a fit generalise beyond the samples it saw?

The samples are cut into ``K`` contiguous folds (scikit-learn's unshuffled
:class:`~sklearn.model_selection.KFold`, so fold sizes differ by at most one). Each fold
in turn is held out: a fresh copy of the estimator (:func:`sklearn.base.clone`, the same
hyper-parameters) is fitted on the other ``K - 1`` folds and predicts the held-out one.
Contiguous folds, not shuffled samples: a recording's neighbouring samples are nearly
equal, so a shuffled hold-out would test on data the fit has practically seen. The
last-fraction hold-out (``identify --holdout``) is one such fold; ``K`` of them give the
spread as well as the level.
"""

from __future__ import annotations

import warnings

import numpy as np

from robolearn import validate
from robolearn.errors import ParameterError
from robolearn.estimation.base import split_X
from robolearn.estimation.metrics import nmse
from robolearn.progress import progress

__all__ = ["contiguous_folds", "cross_validate"]


def _kfold(n_samples: int, k: int):
    """scikit-learn's unshuffled ``KFold`` of ``k`` folds for ``n_samples`` (checked): contiguous
    test folds in time order, the first ``n_samples % k`` one sample longer."""
    from sklearn.model_selection import KFold

    k = validate.integer("k", k, minimum=2)
    if n_samples < 2 * k:
        raise ParameterError("k", f"{k} folds of {n_samples} samples leave fewer than 2 samples per fold")
    return KFold(n_splits=k, shuffle=False).split(np.empty((n_samples, 0)))


def contiguous_folds(n_samples: int, k: int) -> list[tuple[int, int]]:
    """``[(start, stop), ...]`` of ``k`` contiguous folds covering ``range(n_samples)``."""
    return [(int(test[0]), int(test[-1]) + 1) for _, test in _kfold(n_samples, k)]


def cross_validate(estimator, X, U, k: int = 5, *, joint_names=None) -> dict:
    """Per-joint held-out nMSE of ``estimator`` over ``k`` contiguous folds.

    Parameters
    ----------
    estimator
        An unfitted or fitted estimator; each fold fits a clone, ``estimator`` is untouched.
    X, U
        ``[q, dq, ddq]`` (N, 3n) and the forces (N, n), in time order.
    k
        Number of folds (>= 2).
    joint_names
        Labels of the ``n`` joints (default ``q1 .. qn``).

    Returns
    -------
    dict
        ``folds``: per fold its ``start``/``stop`` sample index, ``training_samples`` and
        per-joint ``nmse``; ``mean`` and ``std`` (population, over the folds) per joint;
        ``k``; ``warnings``: identifiability warnings raised by the fold fits.
    """
    from sklearn.base import clone

    X, U = np.asarray(X, dtype=float), np.asarray(U, dtype=float)
    if U.ndim == 1:
        U = U[:, None]
    if X.ndim != 2 or U.ndim != 2 or X.shape[0] != U.shape[0]:
        raise ParameterError("X", f"X {X.shape} and U {U.shape} must be (N, 3n) and (N, n)")
    n = U.shape[1]
    names = list(joint_names) if joint_names is not None else [f"q{j + 1}" for j in range(n)]
    if len(names) != n:
        raise ParameterError("joint_names", f"{len(names)} names for {n} joints")
    from robolearn.identification.least_squares import OLS, WLS

    folds, scores, notes = [], [], []
    # OLS / WLS: the regressor is evaluated once for all folds, and a fold's fit skips the
    # plausibility SDP (only its predictions are scored)
    shared = type(estimator) in (OLS, WLS)
    if shared:
        template = clone(estimator).set_params(check_plausibility=False)
        reg = template.regressor_for()
        Y = reg(*split_X(X, n))
    for i, (train, test) in enumerate(progress(_kfold(X.shape[0], k), desc="cross-validation folds",
                                               total=k)):
        start, stop = int(test[0]), int(test[-1]) + 1
        est = clone(template if shared else estimator)
        with warnings.catch_warnings(record=True) as caught, np.errstate(all="ignore"):
            warnings.simplefilter("always")
            if shared:
                est.fit(X[train], U[train], regressor_rows=Y[train])
                held = nmse(U[start:stop], est.predict_rows(Y[start:stop]))
            else:
                est.fit(X[train], U[train])
                held = nmse(U[start:stop], est.predict(X[start:stop]))
        notes += [f"fold {i + 1}: {w.message}" for w in caught if issubclass(w.category, UserWarning)]
        scores.append(held)
        folds.append({"fold": i + 1, "start": start, "stop": stop, "training_samples": int(train.size),
                      "nmse": dict(zip(names, held.tolist(), strict=True))})
    S = np.array(scores)
    return {"k": len(folds), "folds": folds,
            "mean": dict(zip(names, S.mean(axis=0).tolist(), strict=True)),
            "std": dict(zip(names, S.std(axis=0).tolist(), strict=True)),
            "warnings": notes}
