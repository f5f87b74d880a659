"""Contiguous K-fold cross-validation (``robolearn.identification.cross_validation``)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from robolearn.cli import main
from robolearn.dataset import save_dataset
from robolearn.errors import ParameterError
from robolearn.identification import OLS
from robolearn.identification.cross_validation import contiguous_folds, cross_validate
from robolearn.identification.metrics import nmse
from robolearn.identification.truth import exact_dataset


def test_folds_are_contiguous_and_cover_every_sample():
    assert contiguous_folds(10, 3) == [(0, 4), (4, 7), (7, 10)]
    with pytest.raises(ParameterError, match="k: 5 folds of 9 samples"):
        contiguous_folds(9, 5)
    with pytest.raises(ParameterError, match="k"):
        contiguous_folds(100, 1)
    # scikit-learn's KFold cuts exactly the former numpy.array_split folds (same numbers)
    for n_samples in (4, 9, 10, 101, 1000):
        for k in range(2, n_samples // 2 + 1, max(1, n_samples // 20)):
            split = np.array_split(np.arange(n_samples), k)
            assert contiguous_folds(n_samples, k) == [(int(f[0]), int(f[-1]) + 1) for f in split]


def test_each_fold_is_a_fresh_fit_on_the_other_folds():
    ds = exact_dataset("pend2d", 500, seed=0)
    U = ds.u + np.random.default_rng(1).normal(0.0, 0.05, ds.u.shape)
    est = OLS("pend2d")
    cv = cross_validate(est, ds.X, U, 5, joint_names=ds.joint_names)
    assert not hasattr(est, "coef_") and not hasattr(est, "base_parameters_")  # untouched
    assert cv["k"] == 5 and [f["start"] for f in cv["folds"]] == [0, 100, 200, 300, 400]
    third = cv["folds"][2]
    keep = np.r_[0:200, 300:500]
    ref = OLS("pend2d").fit(ds.X[keep], U[keep])
    np.testing.assert_allclose(list(third["nmse"].values()), nmse(U[200:300], ref.predict(ds.X[200:300])),
                               rtol=1e-10)
    S = np.array([list(f["nmse"].values()) for f in cv["folds"]])
    np.testing.assert_allclose(list(cv["mean"].values()), S.mean(axis=0))
    np.testing.assert_allclose(list(cv["std"].values()), S.std(axis=0))
    assert third["training_samples"] == 400


def test_spread_shows_a_fold_the_model_does_not_explain():
    """An unmodelled torque in the last fifth of the data (a contact, say): its fold's nMSE
    stands out, which one last-fraction hold-out mixed with the rest would not separate."""
    ds = exact_dataset("pend2d", 500, seed=0)
    U = ds.u.copy()
    U[400:] += 5.0 * np.sin(np.arange(100) / 5.0)[:, None]
    cv = cross_validate(OLS("pend2d"), ds.X, U, 5, joint_names=ds.joint_names)
    held = np.array([list(f["nmse"].values()) for f in cv["folds"]])
    assert held[4].min() > 10 * held[:4].max()
    assert np.all(np.array(list(cv["std"].values())) > 0.1 * np.array(list(cv["mean"].values())))


def test_identify_cv_cli(tmp_path, capsys):
    save_dataset(exact_dataset("pend2d", 500, seed=0), tmp_path / "d.npz")
    assert main(["identify", "--model", "pend2d", "--data", str(tmp_path / "d.npz"), "--cv", "5",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["cv"]["folds"]) == 5 and max(out["cv"]["mean"].values()) < 1e-20
    assert main(["identify", "--model", "pend2d", "--data", str(tmp_path / "d.npz"), "--cv", "5"]) == 0
    text = capsys.readouterr().out
    assert "5-fold cross-validation" in text and "fold 5" in text
    assert main(["identify", "--model", "pend2d", "--data", str(tmp_path / "d.npz"), "--cv", "1"]) == 2
    assert main(["identify", "--model", "pend2d", "--data", str(tmp_path / "d.npz"), "--cv", "3",
                 "--holdout", "0.2"]) == 2
