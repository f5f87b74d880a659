"""Batching across trials and configurations: bitwise the numbers of running each trial
(and configuration) alone; serial, pool and Dask give byte-identical results.npz."""

from __future__ import annotations

import numpy as np
import pytest

from robolearn.policy_search.config import RunConfig
from robolearn.policy_search.objectives import Quadratic, ThrowObjective
from robolearn.policy_search.runner import run_experiment, run_many

QUAD = Quadratic(center=[2.0, -1.0, 0.5, 3.0], scale=[1.0, 0.3, 2.0, 0.5])
CONFIGS = [
    RunConfig(trials=3, iterations=5, samples=6, sigma0=1.0, alpha=0.05),
    RunConfig(trials=2, iterations=7, samples=4, sigma0=1.0, alpha=0.1, learn_sigma=True,
              baseline="optimal"),
    RunConfig(method="natural", trials=3, iterations=4, samples=5, sigma0=1.0, epsilon=0.3),
    RunConfig(method="em", trials=2, iterations=6, samples=5, sigma0=1.0),
    RunConfig(method="cma", trials=2, iterations=5, samples=6, sigma0=1.0, seed=4),
]


def _equal(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def test_batched_configurations_equal_each_run_alone():
    together = run_many(CONFIGS, objective=QUAD)
    for cfg, s in zip(CONFIGS, together, strict=True):
        alone = run_experiment(cfg, None, objective=QUAD)
        _equal(s["arrays"], alone["arrays"])
        # and a trial alone: a one-trial run is trial 0 (the per-trial streams are unchanged)
        first = run_experiment(RunConfig.from_dict(cfg.to_dict() | {"trials": 1}), None,
                               objective=QUAD)
        np.testing.assert_array_equal(first["arrays"]["returns"][0], s["arrays"]["returns"][0])


def test_batched_throw_configurations_equal_each_run_alone():
    cfgs = [RunConfig(trials=2, iterations=3, samples=5, alpha=0.4),
            RunConfig(trials=2, iterations=2, samples=5, alpha=0.4, learn_sigma=True),
            RunConfig(method="cma", trials=1, iterations=3, samples=5)]
    together = run_many(cfgs)
    for cfg, s in zip(cfgs, together, strict=True):
        _equal(s["arrays"], run_experiment(cfg, None)["arrays"])


def test_throw_reward_depends_only_on_its_own_theta():
    obj = ThrowObjective("course")
    rng = np.random.default_rng(3)
    th = 10.0 * rng.standard_normal((1000, 10))
    th[::97] *= 1e3  # some wild throws among them
    ref, ref_bad = obj.evaluate(th)
    for b in (1, 7, 25, 250):
        n = 250 if b == 1 else 1000
        parts = [obj.evaluate(th[i:min(i + b, n)]) for i in range(0, n, b)]
        np.testing.assert_array_equal(np.concatenate([p[0] for p in parts]), ref[:n], err_msg=b)
        np.testing.assert_array_equal(np.concatenate([p[1] for p in parts]), ref_bad[:n])
    perm = rng.permutation(1000)
    r, _ = obj.evaluate(th[perm])
    np.testing.assert_array_equal(r, ref[perm])


@pytest.fixture(scope="module")
def cluster():
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as c:
        yield c


def test_serial_pool_and_dask_write_byte_identical_results(tmp_path, cluster):
    cfg = RunConfig(trials=3, iterations=3, samples=5, alpha=0.4, learn_sigma=True)
    run_experiment(cfg, tmp_path / "serial")
    run_experiment(cfg, tmp_path / "pool", workers=2)
    run_experiment(cfg, tmp_path / "dask", scheduler=cluster.scheduler_address)
    ref = (tmp_path / "serial" / "results.npz").read_bytes()
    assert (tmp_path / "pool" / "results.npz").read_bytes() == ref
    assert (tmp_path / "dask" / "results.npz").read_bytes() == ref
    for it in (1, 3):
        name = f"log/iter_{it:04d}.json"
        assert (tmp_path / "pool" / name).read_bytes() == (tmp_path / "serial" / name).read_bytes()


def test_pool_and_dask_batch_several_configurations_identically(cluster):
    serial = run_many(CONFIGS[:3], objective=QUAD)
    pool = run_many(CONFIGS[:3], objective=QUAD, workers=2)
    dask = run_many(CONFIGS[:3], objective=QUAD, scheduler=cluster.scheduler_address)
    for a, b, c in zip(serial, pool, dask, strict=True):
        _equal(a["arrays"], b["arrays"])
        _equal(a["arrays"], c["arrays"])


def test_dask_runs_every_registered_method_like_serial(cluster):
    """REPS, MORE, PoWER, PGPE and pg-course (issue 29, 30) on Dask: the numbers of a
    serial run, bit for bit (every registered method, so a new one is covered too)."""
    from robolearn.policy_search.config import METHODS

    cfgs = [RunConfig(method=m, trials=2, iterations=3, samples=6, sigma0=1.0) for m in METHODS]
    serial = run_many(cfgs, objective=QUAD)
    dask = run_many(cfgs, objective=QUAD, scheduler=cluster.scheduler_address)
    for a, c in zip(serial, dask, strict=True):
        _equal(a["arrays"], c["arrays"])
