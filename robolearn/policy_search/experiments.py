"""The course's policy-search experiments (Figures 5-8) and the method comparison.

:data:`COURSE_SET` lists the six runs of the course's Figures 5-8 (10 trials x 100
iterations x 25 episodes each, mu_0 = 0, sigma = 10): Figure 5 no baseline at
alpha 0.1; Figure 6 the mean baseline at alpha 0.1; Figure 7 alphas 0.2 and 0.4 (with
Figure 6's 0.1); Figure 8 learned against fixed variance at alpha 0.4. The fixed-
variance run of Figure 8 is the same configuration (and seed) as Figure 7's alpha 0.4,
so the report (:mod:`robolearn.policy_search.report`) runs it once; the benchmark runs
all six like the course did. :data:`COURSE_VARIANTS` executes the course's own sigma
update (``pg-course``: Sigma <- Sigma + alpha Sigma / N, floor 1) for Figure 8.
:data:`COMPARISON` adds the natural gradient, EM and CMA-ES, :data:`LAB_METHODS` REPS,
MORE, PoWER and PGPE at their default settings, and :data:`ABLATION` each of those four
in its faithful form and with one adaptation at a time.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from robolearn.errors import ParameterError
from robolearn.policy_search.config import RunConfig, method_config
from robolearn.policy_search.runner import run_many
from robolearn.settings import Settings

__all__ = ["ABLATION", "COMPARISON", "COURSE_SET", "COURSE_VARIANTS", "LAB_METHODS", "SETTINGS",
           "course_facts", "run_set", "settings"]

#: name -> (legend label, RunConfig keyword arguments)
COURSE_SET: dict[str, tuple[str, dict[str, Any]]] = {
    "fig5_no_baseline_a0.1": ("no baseline, alpha=0.1", {"baseline": "none", "alpha": 0.1}),
    "fig6_mean_baseline_a0.1": ("mean baseline, alpha=0.1", {"alpha": 0.1}),
    "fig7_mean_baseline_a0.2": ("mean baseline, alpha=0.2", {"alpha": 0.2}),
    "fig7_mean_baseline_a0.4": ("mean baseline, alpha=0.4", {"alpha": 0.4}),
    "fig8_learned_sigma_a0.4": (
        "learned sigma (log sigma, sigma_min=0.1), alpha=0.4",
        {"alpha": 0.4, "learn_sigma": True, "sigma_min": 0.1},
    ),
    "fig8_fixed_sigma_a0.4": ("fixed sigma=10, alpha=0.4", {"alpha": 0.4}),
}
#: Beyond the course, compared with the best gradient run (learned sigma, alpha 0.4).
COMPARISON: dict[str, tuple[str, dict[str, Any]]] = {
    "natural_kl2": (
        "natural gradient (KL<=2, optimal baseline)",
        {"method": "natural", "baseline": "optimal", "epsilon": 2.0},
    ),
    "em_lambda7": ("EM / reward-weighted ML (lambda=7)", {"method": "em", "temperature": 7.0}),
    "cma": ("CMA-ES (popsize 25)", {"method": "cma"}),
}
#: The course's own sigma update, executed (Figure 8; issue 30).
COURSE_VARIANTS: dict[str, tuple[str, dict[str, Any]]] = {
    "fig8_course_sigma_a0.4": (
        "course's sigma update (Sigma <- Sigma + alpha Sigma/N, floor 1), alpha=0.4",
        {"method": "pg-course", "alpha": 0.4},
    ),
}


def _labelled(kw: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    """(the method's own label of ``kw``, ``kw``)."""
    method = kw["method"]
    return method_config(method, **{k: v for k, v in kw.items() if k != "method"}).label(), kw


#: The lab's episodic methods (issue 29), each at its default settings.
LAB_METHODS: dict[str, tuple[str, dict[str, Any]]] = {
    name: _labelled({"method": name}) for name in ("reps", "more", "power", "pgpe")
}

#: Faithful against adapted, one adaptation at a time (issue 29): name -> (label, kwargs).
_ABLATION_ROWS: list[tuple[str, str, dict[str, Any]]] = [
    ("reps_faithful", "REPS faithful (KL 0.5, ML around the new mean, no floor)",
     {"method": "reps", "centre": "new", "spread_floor": 0.0}),
    ("reps_old_centre", "REPS + covariance around the old mean",
     {"method": "reps", "spread_floor": 0.0}),
    ("reps_floor", "REPS + spread floor 0.6", {"method": "reps", "centre": "new"}),
    ("reps_diagonal", "REPS adapted, diagonal covariance",
     {"method": "reps", "covariance": "diagonal"}),
    ("reps_adapted", "REPS adapted (default)", {"method": "reps"}),
    ("more_faithful", "MORE faithful (KL 0.05)", {"method": "more", "epsilon": 0.05}),
    ("more_kl1", "MORE, KL step 1", {"method": "more", "epsilon": 1.0}),
    ("more_adapted", "MORE adapted (default, KL step 2)", {"method": "more"}),
    ("more_diagonal", "MORE adapted, diagonal surrogate",
     {"method": "more", "surrogate": "diagonal"}),
    ("power_faithful", "PoWER faithful (variance re-estimated, no floor)",
     {"method": "power", "spread_floor": 0.0}),
    ("power_fixed_sigma", "PoWER, mean only (sigma fixed)",
     {"method": "power", "learn_sigma": False}),
    ("power_adapted", "PoWER adapted (default, spread floor 0.9)", {"method": "power"}),
    ("pgpe_faithful", "PGPE faithful (Sehnke's max normalisation, alpha 0.2 / 0.1)",
     {"method": "pgpe", "normalise": "max", "alpha": 0.2, "alpha_sigma": 0.1}),
    ("pgpe_std", "PGPE, standardised returns (steps in sigma units)",
     {"method": "pgpe", "normalise": "std"}),
    ("pgpe_fixed_sigma", "PGPE adapted, sigma fixed", {"method": "pgpe", "alpha_sigma": 0.0}),
    ("pgpe_adapted", "PGPE adapted (default)", {"method": "pgpe"}),
]
ABLATION: dict[str, tuple[str, dict[str, Any]]] = {
    name: (label, kw) for name, label, kw in _ABLATION_ROWS}
_DUPLICATE = {"fig8_fixed_sigma_a0.4": "fig7_mean_baseline_a0.4"}

#: Trials, iterations and episodes per iteration of the course set, per profile; the
#: quick physical setting is smaller (~15x the cost per episode of the course profile).
SETTINGS: dict[str, Settings] = {
    "course": Settings(quick={"trials": 4, "iterations": 60, "samples": 25},
                       full={"trials": 10, "iterations": 100, "samples": 25}),
    "physical": Settings(quick={"trials": 2, "iterations": 30, "samples": 25},
                         full={"trials": 10, "iterations": 100, "samples": 25}),
}


def settings(quick: bool, profile: str) -> dict[str, int]:
    """Trials, iterations and episodes per iteration of the course set (quick or full)."""
    if profile not in SETTINGS:
        raise ParameterError("profile", f"unknown profile {profile!r} (choose from {', '.join(SETTINGS)})")
    return SETTINGS[profile].pick(quick)


def run_set(
    names: list[str],
    out_dir: Path | None,
    *,
    profile: str = "course",
    trials: int = 10,
    iterations: int = 100,
    samples: int = 25,
    seed: int = 0,
    workers: int = 1,
    reuse_duplicates: bool = True,
) -> dict[str, dict[str, Any]]:
    """Run the named configurations; return ``name -> summary`` (with arrays).

    All configurations advance together (:func:`run_many`): one batched call per
    iteration evaluates every trial of every configuration.
    """
    table = COURSE_SET | COURSE_VARIANTS | COMPARISON | LAB_METHODS | ABLATION
    unknown = [n for n in names if n not in table]
    if unknown:
        raise ParameterError("configuration", f"unknown configuration {unknown[0]!r}")
    todo = [n for n in dict.fromkeys(names)
            if not (reuse_duplicates and n in _DUPLICATE and _DUPLICATE[n] in names)]
    configs = [RunConfig(profile=profile, trials=trials, iterations=iterations, samples=samples,
                         seed=seed, **table[n][1]) for n in todo]
    dirs = [None if out_dir is None else Path(out_dir) / n for n in todo]
    summaries = run_many(configs, dirs, resume=True, workers=workers, desc="policy search")
    out: dict[str, dict[str, Any]] = {}
    for name, summary, run_dir in zip(todo, summaries, dirs, strict=True):
        if "arrays" not in summary:
            assert run_dir is not None  # summaries without arrays come from a folder
            with np.load(Path(run_dir) / "results.npz", allow_pickle=False) as data:
                summary["arrays"] = {k: data[k] for k in data.files}
        out[name] = summary
    for name in names:
        if name not in out:
            out[name] = out[_DUPLICATE[name]]
    return out


def course_facts(runs: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The course's expectations next to the measured values."""
    nb = runs["fig5_no_baseline_a0.1"]
    m01 = runs["fig6_mean_baseline_a0.1"]["arrays"]["mean_returns"].mean(axis=0)
    m04 = runs["fig7_mean_baseline_a0.4"]["arrays"]["mean_returns"].mean(axis=0)
    it50 = min(50, m04.size)
    return {
        "no_baseline_diverges": {"expected": True, "measured": bool(nb["diverged"])},
        "mean_baseline_a0.1_final": {"expected": -1.7e3, "measured": float(m01[-1]),
                                     "iterations": int(m01.size)},
        "mean_baseline_a0.4_at_50": {"expected": -60.0, "measured": float(m04[it50 - 1])},
        "mean_baseline_a0.4_final": {"expected": -60.0, "measured": float(m04[-1])},
    }
