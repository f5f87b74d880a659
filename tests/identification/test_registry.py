"""Estimators in one registry (issue 28 item 3): a new method is one declaration."""

from __future__ import annotations

import ast
import inspect

import numpy as np
import pytest

from robolearn.errors import ModelError, ParameterError
from robolearn.estimation.base import EstimatorBase, split_X
from robolearn.estimation.registry import ESTIMATORS, Method
from robolearn.identification import pipeline
from robolearn.identification.truth import exact_dataset


class MeanTorque(EstimatorBase):
    """A toy estimator: each joint's mean torque (a new method, declared in one place)."""

    def fit(self, X, U):
        self.mean_ = np.asarray(U, float).mean(axis=0)
        self.nmse_ = np.ones(self.mean_.size)
        self.plausible_, self.violations_ = True, []
        return self

    def predict(self, X):
        return np.broadcast_to(self.mean_, (np.asarray(X).shape[0], self.mean_.size)).copy()

    def parameter_dict(self):
        return {f"mean_{j}": float(v) for j, v in enumerate(self.mean_)}

    base_parameter_dict = std_error_dict = parameter_dict
    condition_number_ = 1.0

    def to_dict(self):
        return {"mean": self.mean_.tolist()}

    @staticmethod
    def check_model(robot, label):
        if robot.n_joints != 2:
            raise ModelError(f"mean: two joints only, {label} has {robot.n_joints}")


def test_the_registry_lists_every_strands_methods_in_order():
    assert tuple(ESTIMATORS) == ("ols", "wls", "physical", "hybrid", "sheet")
    assert ESTIMATORS["sheet"].__name__ == "SheetLS"  # declared by the Spinbot strand
    assert pipeline.ESTIMATORS is ESTIMATORS
    sheet = ESTIMATORS.method("sheet")
    assert not sheet.rigid_body and sheet.n_joints == 3
    assert ESTIMATORS.method("physical").options == ("solver",)
    with pytest.raises(ParameterError, match="unknown 'lasso'.*ols, wls, physical, hybrid, sheet"):
        ESTIMATORS.method("lasso")


def test_a_new_method_is_one_declaration():
    method = Method("mean", f"{__name__}:MeanTorque", order=99, rigid_body=False)
    ESTIMATORS.add(method)
    try:
        assert "mean" in ESTIMATORS.names()
        found = pipeline.identify("pend2d", exact_dataset("pend2d", 50, seed=0), "mean", holdout=0.2)
        assert found.summary["method"] == "mean" and "mean" in found.summary
        assert found.predicted.shape == (10, 2)
        with pytest.raises(ModelError, match="two joints only"):
            pipeline.identify("spinbot", exact_dataset("spinbot", 50, seed=0), "mean")
        with pytest.raises(ParameterError, match="two estimators named 'mean'"):
            ESTIMATORS.add(Method("mean", "elsewhere:Other"))
    finally:
        ESTIMATORS._methods.pop("mean")
    assert "mean" not in ESTIMATORS.names()


def test_identify_names_no_method():
    tree = ast.parse(inspect.getsource(pipeline.identify))
    literal = [c.value for n in ast.walk(tree) if isinstance(n, ast.Compare)
               for c in n.comparators if isinstance(c, ast.Constant) and c.value in ESTIMATORS]
    assert literal == []


def test_options_reach_the_estimator_and_unknown_ones_are_named():
    ds = exact_dataset("pend2d", 60, seed=1)
    found = pipeline.identify("pend2d", ds, "wls", options={"max_iter": 1})
    assert found.estimator.n_iter_ == 1
    with pytest.raises(ParameterError, match="max_iterations"):
        pipeline.identify("pend2d", ds, "wls", options={"max_iterations": 1})


def test_the_shared_bases_live_below_both_strands():
    from robolearn.identification import base, metrics
    from robolearn.spinbot import sheet

    assert base.EstimatorBase is EstimatorBase and sheet.split_X is split_X
    assert metrics.nmse is sheet.nmse
