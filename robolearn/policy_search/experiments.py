"""The course's policy-search experiments (Figures 5-8) and the method comparison.

:data:`COURSE_SET` lists the six runs of the course's Figures 5-8 (10 trials x 100
iterations x 25 episodes each, mu_0 = 0, sigma = 10): Figure 5 no baseline at
alpha 0.1; Figure 6 the mean baseline at alpha 0.1; Figure 7 alphas 0.2 and 0.4 (with
Figure 6's 0.1); Figure 8 learned against fixed variance at alpha 0.4. The fixed-
variance run of Figure 8 is the same configuration (and seed) as Figure 7's alpha 0.4,
so :func:`reproduce` runs it once; the benchmark runs all six like the course did.
:data:`COMPARISON` adds the natural gradient, EM and CMA-ES.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from robolearn.errors import ParameterError
from robolearn.policy_search.config import RunConfig
from robolearn.policy_search.runner import run_many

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
_DUPLICATE = {"fig8_fixed_sigma_a0.4": "fig7_mean_baseline_a0.4"}

FIGURES: list[tuple[str, str, list[str], str]] = [
    ("fig5_no_baseline", "Figure 5: policy gradient without baseline (alpha 0.1)",
     ["fig5_no_baseline_a0.1"],
     "Without a baseline the gradient estimate is dominated by the return scale (-2e5) and "
     "the mean jumps away: the return explodes (diverged trials end with a cross)."),
    ("fig6_mean_baseline", "Figure 6: policy gradient with the mean baseline (alpha 0.1)",
     ["fig6_mean_baseline_a0.1"],
     "Subtracting the mean return makes learning stable; the course reached about -1.7e3 "
     "after 100 iterations."),
    ("fig7_learning_rates", "Figure 7: learning rates with the mean baseline",
     ["fig6_mean_baseline_a0.1", "fig7_mean_baseline_a0.2", "fig7_mean_baseline_a0.4"],
     "Larger steps learn faster; alpha 0.4 plateaus around -60 within about 50 iterations "
     "(the exploration noise of sigma=10 limits the average return)."),
    ("fig8_learned_variance", "Figure 8: learned against fixed variance (alpha 0.4)",
     ["fig8_learned_sigma_a0.4", "fig7_mean_baseline_a0.4"],
     "Learning log sigma (standardised returns, own step size 0.1, floor 0.1) removes the "
     "noise plateau of the fixed sigma=10."),
    ("comparison", "Natural gradient, EM and CMA-ES against the best gradient run",
     ["fig8_learned_sigma_a0.4", "natural_kl2", "em_lambda7", "cma"],
     "Beyond the course: the same budget of episodes for the natural gradient (KL bound 2), "
     "reward-weighted ML (lambda 7, mean only) and CMA-ES."),
]


def _settings(quick: bool, profile: str) -> dict[str, int]:
    if not quick:
        return {"trials": 10, "iterations": 100, "samples": 25}
    if profile == "physical":  # ~15x the cost per episode of the course profile
        return {"trials": 2, "iterations": 30, "samples": 25}
    return {"trials": 4, "iterations": 60, "samples": 25}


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
    table = COURSE_SET | COMPARISON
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
            with np.load(Path(run_dir) / "results.npz") as data:
                summary["arrays"] = {k: data[k] for k in data.files}
        out[name] = summary
    for name in names:
        if name not in out:
            out[name] = out[_DUPLICATE[name]]
    return out


def reproduce(out_dir: Path, quick: bool, profile: str = "course") -> dict[str, Any]:
    """Run Figures 5-8 and the comparison on ``profile``; write figures; return numbers.

    Parameters
    ----------
    out_dir : Path
        Output folder: ``runs/<quick|full>/<configuration>/`` run directories (reused
        when present) and ``policy_search_<profile>_<figure>.png/.pdf``.
    quick : bool
        Reduced setting: course 4 trials x 60 iterations, physical 2 x 30 (25 episodes
        each); otherwise the course's 10 x 100 x 25.
    profile : {"course", "physical"}

    Returns
    -------
    dict
        ``profile``, ``quick``, ``trials``, ``iterations``, ``samples``, ``seed``;
        ``configurations``: name -> {``label``, ``final_mean_return``, ``final_ci95``
        ([lo, hi], Student-t over trials), ``diverged``, ``diverged_trials``,
        ``best_theta`` (final mean of the best trial), ``best_theta_return``,
        ``episodes``, ``wall_seconds``, ``config``}; ``course_facts``: the course's
        expectations with the measured values (course profile only); ``figures``: list
        of {``path`` (PNG), ``pdf``, ``caption``}; ``wall_seconds``.
    """
    from robolearn.policy_search.plots import plot_curves

    out_dir = Path(out_dir)
    settings = _settings(quick, profile)
    t0 = time.perf_counter()
    names = list(COURSE_SET) + list(COMPARISON)
    runs = run_set(names, out_dir / "runs" / ("quick" if quick else "full") / profile,
                   profile=profile, **settings)
    table = COURSE_SET | COMPARISON
    configurations = {}
    for name in names:
        s = runs[name]
        configurations[name] = {
            "label": table[name][0],
            "final_mean_return": s["final_mean_return"],
            "final_ci95": s["final_ci95"],
            "diverged": s["diverged"],
            "diverged_trials": s["diverged_trials"],
            "best_theta": np.asarray(s["best_theta"]).tolist(),
            "best_theta_return": s["best_theta_return"],
            "episodes": s["episodes"],
            "wall_seconds": s["wall_seconds"],
            "config": s["config"],
        }
    figures = []
    setting = f"{settings['trials']} trials x {settings['iterations']} it. x {settings['samples']}"
    for key, title, members, caption in FIGURES:
        series = [(table[m][0], runs[m]["arrays"]["mean_returns"]) for m in members]
        png, pdf = plot_curves(series, out_dir / f"policy_search_{profile}_{key}.png",
                               title=f"{title} [{profile}]", symlog=True,
                               note=f"{setting} episodes; shaded: 95% t-interval over trials")
        figures.append({"path": str(png), "pdf": str(pdf),
                        "caption": f"{caption} Profile {profile}, {setting} episodes."})
    result = {
        "profile": profile, "quick": bool(quick), **settings, "seed": 0,
        "configurations": configurations, "figures": figures,
        "wall_seconds": time.perf_counter() - t0,
    }
    if profile == "course":
        result["course_facts"] = course_facts(runs)
    return result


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
