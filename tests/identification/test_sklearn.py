"""The scikit-learn contract of the estimators: base classes, tags, parameters, fitted state."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import sklearn.exceptions
from sklearn.base import clone, is_regressor
from sklearn.model_selection import KFold, cross_val_score
from sklearn.utils import get_tags
from sklearn.utils.estimator_checks import check_estimator

from robolearn import errors
from robolearn.identification import OLS, WLS, HybridGP, PhysicalLS
from robolearn.identification.base import EstimatorBase
from robolearn.simulate import SimulationConfig, simulate
from robolearn.spinbot import SheetLS, course_dataset

UNFITTED = [OLS("spinbot"), WLS("spinbot"), PhysicalLS("spinbot"), HybridGP("spinbot"), SheetLS()]


@pytest.mark.parametrize("est", UNFITTED, ids=lambda e: type(e).__name__)
def test_every_estimator_is_a_scikit_learn_regressor(est):
    assert isinstance(est, EstimatorBase) and is_regressor(est)
    tags = get_tags(est)
    assert tags.estimator_type == "regressor" and tags.target_tags.required
    assert tags.target_tags.multi_output and not tags.input_tags.allow_nan
    assert clone(est).get_params() == est.get_params()


@pytest.mark.parametrize("est", UNFITTED, ids=lambda e: type(e).__name__)
def test_predict_before_fit_raises_not_fitted(est):
    X = course_dataset().X
    for call in (lambda: est.predict(X), lambda: est.score(X, np.zeros((len(X), 3)))):
        with pytest.raises(sklearn.exceptions.NotFittedError, match="not fitted yet; call fit") as info:
            call()
        assert isinstance(info.value, errors.NotFittedError)  # the CLI's one error line, too
        assert isinstance(info.value, errors.RobolearnError)


def test_deep_parameters_expose_the_hybrid_models_rigid_body_estimator():
    est = HybridGP("spinbot", rbd=WLS("spinbot", max_iter=5))
    params = est.get_params(deep=True)
    assert params["rbd__max_iter"] == 5 and params["rbd__model"] == "spinbot"
    assert "rbd__max_iter" not in est.get_params(deep=False)
    est.set_params(rbd__max_iter=7, n_subset=40)
    assert est.rbd.max_iter == 7 and est.n_subset == 40
    twin = clone(est)
    assert twin.rbd is not est.rbd and twin.get_params(deep=True)["rbd__max_iter"] == 7
    with pytest.raises(errors.ParameterError, match="^max_iterations: unknown parameter of HybridGP"):
        est.set_params(max_iterations=3)
    with pytest.raises(errors.ParameterError, match="^rbd: must be one of"):
        HybridGP("spinbot", rbd=SheetLS()).fit(course_dataset().X, course_dataset().u)


def test_a_named_and_a_given_rigid_body_part_fit_the_same_numbers():
    ds = simulate("pend2d", SimulationConfig(300, seed=4))
    small = {"n_subset": 40, "n_inducing": 30, "seed": 1}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        named = HybridGP("pend2d", rbd="wls", **small).fit(ds.X, ds.u)
        given = HybridGP("pend2d", rbd=WLS("pend2d", seed=1), **small).fit(ds.X, ds.u)
    np.testing.assert_array_equal(named.predict(ds.X), given.predict(ds.X))
    assert isinstance(given.rbd_, WLS) and given.rbd_ is not given.rbd  # a clone was fitted


def test_cross_val_score_scores_each_fold_as_score_does():
    ds = course_dataset()
    folds = KFold(3)
    est = OLS("spinbot", check_plausibility=False)
    scores = cross_val_score(est, ds.X, ds.u, cv=folds)
    by_hand = [clone(est).fit(ds.X[a], ds.u[a]).score(ds.X[b], ds.u[b]) for a, b in folds.split(ds.X)]
    np.testing.assert_array_equal(scores, by_hand)
    assert np.all(scores > 0.9)  # the rigid-body model explains held-out course torques
    sheet = cross_val_score(SheetLS(), ds.X, ds.u, cv=folds)
    assert sheet.shape == (3,) and np.all(np.isfinite(sheet))


#: scikit-learn checks that do not apply, and why. The estimators take a model: their input is
#: ``X = [q, dq, ddq]`` of the model's n joints (3n columns), checked with an error naming the
#: expected shape, so every check that fits on generated data of another width fails on that.
WIDTH = "fits generated data of another width than the model's [q, dq, ddq]"
NOT_APPLICABLE = {name: WIDTH for name in (
    "check_fit_score_takes_y", "check_estimators_overwrite_params", "check_dont_overwrite_parameters",
    "check_estimators_fit_returns_self", "check_readonly_memmap_input",
    "check_n_features_in_after_fitting", "check_estimators_dtypes", "check_dtype_object",
    "check_pipeline_consistency", "check_estimators_pickle", "check_f_contiguous_array_estimator",
    "check_regressors_train", "check_regressor_multioutput", "check_regressors_no_decision_function",
    "check_supervised_y_2d", "check_regressors_int", "check_methods_sample_order_invariance",
    "check_methods_subset_invariance", "check_dict_unchanged", "check_fit_idempotent",
    "check_fit_check_is_fitted", "check_n_features_in", "check_fit2d_predict1d",
    "check_positive_only_tag_during_fit", "check_estimators_nan_inf", "check_estimator_sparse_tag",
    "check_estimator_sparse_array", "check_estimator_sparse_matrix", "check_requires_y_none",
)} | {
    # the error is raised, naming the argument, in this package's words rather than scikit-learn's
    "check_complex_data": "refused as 'complex values are not joint data'",
    "check_estimators_empty_data_messages": "refused with the expected [q, dq, ddq] shape",
    "check_fit2d_1sample": "refused with the expected [q, dq, ddq] shape",
    "check_fit2d_1feature": "refused with the expected [q, dq, ddq] shape",
    "check_regressor_data_not_an_array": "joint data are numpy arrays (complex input is checked first)",
    "check_array_api_input": "skipped by scikit-learn unless SCIPY_ARRAY_API is set",
}
#: The checks that apply and pass: construction, parameters, cloning, tags, repr, fitted state.
APPLICABLE = {
    "check_estimator_cloneable", "check_estimator_repr", "check_no_attributes_set_in_init",
    "check_parameters_default_constructible", "check_get_params_invariance", "check_set_params",
    "check_estimators_unfitted", "check_mixin_order", "check_valid_tag_types",
    "check_estimator_tags_renamed", "check_do_not_raise_errors_in_init_or_set_params",
    "check_n_features_in_after_fitting",
} - set(NOT_APPLICABLE)


@pytest.mark.parametrize("est", [SheetLS(), OLS("spinbot", check_plausibility=False)],
                         ids=lambda e: type(e).__name__)
def test_check_estimator_where_it_applies(est):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        results = check_estimator(est, on_fail=None)
    passed = {r["check_name"] for r in results if r["status"] == "passed"}
    failed = {r["check_name"] for r in results if r["status"] != "passed"}
    assert APPLICABLE <= passed, sorted(APPLICABLE - passed)
    assert failed <= set(NOT_APPLICABLE), sorted(failed - set(NOT_APPLICABLE))
