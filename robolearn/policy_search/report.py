"""The policy-search part of the report: Figures 5-8 and the method comparison on one profile.

Captions and sentences are written from the run's own numbers (a quick run whose
no-baseline trials do not diverge says so). On the course profile two of the course's
findings get the evidence they need:

- Figure 5's "without a baseline the learning diverges" is a rate: the no-baseline and
  mean-baseline runs are repeated for :data:`STUDY_SEEDS` run seeds (30 trials in the
  full run), and the divergence rates are reported with 95% Wilson intervals;
- Figure 8's "learning the variance makes almost no difference" is the course's update,
  whose sigma gradient is overwritten by Sigma itself (Sigma <- Sigma + alpha Sigma / N,
  floor 1): sigma grows by sqrt(1 + alpha/N) per iteration whatever the returns. The
  figure runs that rule (method ``pg-course``) beside the fixed sigma and this project's
  corrected update (log sigma on standardised returns).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from robolearn import report as rp
from robolearn.policy_search.experiments import (
    COMPARISON,
    COURSE_SET,
    COURSE_VARIANTS,
    LAB_METHODS,
    course_facts,
    run_set,
    settings,
)
from robolearn.report import Options, Part
from robolearn.stats import finite_statistics, proportion_interval

__all__ = [
    "ALPHAS", "COURSE_SIGMA", "FIGURES", "GALLERY", "METHODS",
    "SIDE_BY_SIDE", "STUDY", "STUDY_SEEDS", "best_configuration", "captions", "divergence_study",
    "fig5_caption", "fig8_caption", "final_cells", "finite_final", "part", "parts",
    "physics_changes", "profile_comparison", "profiles_side_by_side", "run_figures",
    "study_paragraph", "throw_filmstrip", "variance_paragraph",
]

#: Run seeds of the divergence study (Figure 5, course profile): the run seed and the next ones.
STUDY_SEEDS = 3
#: The two configurations whose divergence rates Figure 5 compares.
STUDY = ("fig5_no_baseline_a0.1", "fig6_mean_baseline_a0.1")
#: The course's own sigma update, executed (method pg-course).
COURSE_SIGMA = "fig8_course_sigma_a0.4"

#: (file key, title, members) of each figure.
FIGURES: list[tuple[str, str, list[str]]] = [
    ("fig5_no_baseline", "Figure 5: policy gradient without baseline (alpha 0.1)",
     ["fig5_no_baseline_a0.1"]),
    ("fig6_mean_baseline", "Figure 6: policy gradient with the mean baseline (alpha 0.1)",
     ["fig6_mean_baseline_a0.1"]),
    ("fig7_learning_rates", "Figure 7: learning rates with the mean baseline",
     ["fig6_mean_baseline_a0.1", "fig7_mean_baseline_a0.2", "fig7_mean_baseline_a0.4"]),
    ("fig8_learned_variance", "Figure 8: learned against fixed variance (alpha 0.4)",
     ["fig8_learned_sigma_a0.4", "fig8_fixed_sigma_a0.4", COURSE_SIGMA]),
    ("comparison", "Natural gradient, EM and CMA-ES against the best gradient run",
     ["fig8_learned_sigma_a0.4", "natural_kl2", "em_lambda7", "cma"]),
    ("all_methods", "Every search method at the same budget",
     ["fig8_learned_sigma_a0.4", "natural_kl2", "em_lambda7", "cma", *LAB_METHODS]),
]


def _g(value: Any) -> str:
    """A return for prose: ``n/a`` when missing or not finite."""
    if value is None or not math.isfinite(float(value)):
        return "n/a (diverged)"
    return f"{float(value):.4g}"


def _diverged(conf: dict) -> str:
    return f"{conf['diverged_trials']}/{conf['trials']} trials diverged"


def finite_final(final_returns: Sequence[float] | np.ndarray) -> dict[str, Any]:
    """Mean and Student-t 95% interval of the finite final returns, and how many there are."""
    m, (lo, hi), n = finite_statistics(np.asarray(final_returns, float))
    if n == 0:
        return {"mean": None, "ci95": [None, None], "finite": 0}
    return {"mean": m, "ci95": [lo, hi] if n > 1 else [None, None], "finite": n}


def _rate(d: dict) -> str:
    lo, hi = d["ci95"]
    return (f"{d['diverged']}/{d['trials']} trials ({100 * d['rate']:.0f}%, 95% Wilson interval "
            f"{100 * lo:.0f}-{100 * hi:.0f}%)")


def fig5_caption(nb: dict, study: dict | None) -> str:
    """Figure 5's caption: the divergence rates of the study (or of this run's trials)."""
    if study is None:
        if nb["diverged_trials"]:
            return (f"Without a baseline the gradient estimate is dominated by the return scale and "
                    f"the mean can jump away: {_diverged(nb)} (each ends with a cross) in this "
                    f"profile's {nb['trials']} trials of one run seed, too few for a rate.")
        return (f"Without a baseline the gradient estimate is dominated by the return scale; in "
                f"this run no trial diverged within {nb['iterations']} iterations (final mean "
                f"return {_g(nb['final_mean_return'])}), in {nb['trials']} trials of one run seed.")
    a, b = study["configurations"][STUDY[0]], study["configurations"][STUDY[1]]
    text = (f"Divergence over {a['trials']} trials ({study['seeds']} run seeds x {study['trials_per_seed']}, "
            f"{study['iterations']} iterations): without a baseline {_rate(a)}, with the mean "
            f"baseline {_rate(b)}. ")
    if study["finding_holds"]:
        text += ("As in the course, the run without a baseline is unstable: its divergence rate's "
                 "interval lies above the mean baseline's. ")
    elif a["diverged"] > b["diverged"]:
        text += ("More no-baseline trials diverge, but the two intervals overlap: these trials do "
                 "not resolve the course's finding that no baseline is unstable. ")
    else:
        text += "The course's finding, that no baseline is unstable, does not show in these trials. "
    fa, fb = a["final"], b["final"]
    if fa["mean"] is not None and fb["mean"] is not None:
        text += (f"The trials that stay finite end at {_g(fa['mean'])} without a baseline "
                 f"({fa['finite']} trials) and {_g(fb['mean'])} with it ({fb['finite']}).")
    return text


def fig8_caption(ls: dict, fixed: dict, course: dict | None) -> str:
    """Figure 8's caption: this project's update against the fixed sigma (and the course's)."""
    better = (_finite(ls["final_mean_return"]) and _finite(fixed["final_mean_return"])
              and ls["final_mean_return"] > fixed["final_mean_return"])
    text = ("Learning log sigma (this project's update: standardised returns, own step size 0.1, "
            "floor 0.1) "
            + ("lifts the noise plateau of the fixed sigma = 10" if better else
               "does not beat the fixed sigma = 10 in this run")
            + f": final mean return {_g(ls['final_mean_return'])} against {_g(fixed['final_mean_return'])}.")
    if course is not None:
        gap = abs(course["final_mean_return"] - fixed["final_mean_return"]) if (
            _finite(course["final_mean_return"]) and _finite(fixed["final_mean_return"])) else None
        text += (f" The course's update (its sigma gradient overwritten by Sigma itself: Sigma "
                 f"grows by 1 + alpha/N per iteration, sigma from 10 to "
                 f"{course.get('final_sigma', math.nan):.3g}) ends at "
                 f"{_g(course['final_mean_return'])}"
                 + (f", {gap:.3g} from the fixed sigma: the course's \"almost no difference\"."
                    if gap is not None and gap < abs(fixed["final_mean_return"] - ls["final_mean_return"])
                    else "."))
    return text


def captions(confs: dict[str, dict], facts: dict | None, study: dict | None = None,
             course_sigma: dict | None = None) -> dict[str, str]:
    """The figure captions, from the measured numbers of this run."""
    nb, m01 = confs["fig5_no_baseline_a0.1"], confs["fig6_mean_baseline_a0.1"]
    m02, m04 = confs["fig7_mean_baseline_a0.2"], confs["fig7_mean_baseline_a0.4"]
    ls = confs["fig8_learned_sigma_a0.4"]
    fig5 = fig5_caption(nb, study)
    fig6 = (f"Subtracting the mean return: final mean return {_g(m01['final_mean_return'])} after "
            f"{m01['iterations']} iterations (the course reached about -1.7e3 after 100).")
    finals = [m01["final_mean_return"], m02["final_mean_return"], m04["final_mean_return"]]
    ordered = (all(v is not None and math.isfinite(v) for v in finals)
               and finals[0] < finals[1] < finals[2])
    at50 = (f"; alpha 0.4 at iteration 50: {_g(facts['mean_baseline_a0.4_at_50']['measured'])}"
            if facts else "")
    fig7 = (("Larger steps learn faster" if ordered else "The step sizes do not order the returns here")
            + f": final mean return alpha 0.1 {_g(finals[0])}, 0.2 {_g(finals[1])}, 0.4 "
            f"{_g(finals[2])}{at50} (the course: alpha 0.4 plateaus near -60 within about 50 "
            "iterations, the exploration noise of sigma = 10 limiting the average return).")
    fig8 = fig8_caption(ls, m04, course_sigma)
    comp = ("Beyond the course, at the same budget of episodes: "
            + "; ".join(f"{confs[k]['label']} {_g(confs[k]['final_mean_return'])}"
                        for k in ("fig8_learned_sigma_a0.4", "natural_kl2", "em_lambda7", "cma"))
            + " (final mean return).")
    members = next(m for key, _, m in FIGURES if key == "all_methods")
    shown = [k for k in members if k in confs]
    every = ("Every method on one symlog axis, each at its default settings and the same budget "
             "(final mean return; diverged trials): "
             + "; ".join(f"{confs[k]['label']} {_g(confs[k]['final_mean_return'])} "
                         f"({confs[k]['diverged_trials']}/{confs[k]['trials']})" for k in shown)
             + ".")
    return {"fig5_no_baseline": fig5, "fig6_mean_baseline": fig6, "fig7_learning_rates": fig7,
            "fig8_learned_variance": fig8, "comparison": comp, "all_methods": every}


def run_figures(out_dir: Path, quick: bool, profile: str = "course", seed: int = 0) -> dict[str, Any]:
    """Run Figures 5-8 and the comparison on ``profile``; write the figures; return the numbers.

    Parameters
    ----------
    out_dir : Path
        Output folder: ``runs/<quick|full>/seed<seed>/<profile>/<configuration>/`` run
        directories (reused when present) and ``policy_search_<profile>_<figure>.png/.pdf``.
    quick : bool
        Reduced setting: course 4 trials x 60 iterations, physical 2 x 30 (25 episodes
        each); otherwise the course's 10 x 100 x 25.
    profile : {"course", "physical"}
    seed : int
        Run seed of every configuration (trials spawn their generators from it).

    Returns
    -------
    dict
        ``profile``, ``quick``, ``trials``, ``iterations``, ``samples``, ``seed``;
        ``configurations``: name -> {``label``, ``final_mean_return``, ``final_ci95``
        ([lo, hi], Student-t over trials), ``diverged``, ``diverged_trials``, ``trials``,
        ``iterations``, ``best_theta`` (final mean of the best trial), ``best_theta_return``,
        ``episodes``, ``wall_seconds``, ``config``}; ``course_facts`` (course profile only);
        ``figures``: list of {``path`` (PNG), ``pdf``, ``caption``}; ``wall_seconds``.
    """
    from robolearn.policy_search.plots import plot_curves

    out_dir = Path(out_dir)
    setting: dict[str, Any] = settings(quick, profile)
    t0 = time.perf_counter()
    table = COURSE_SET | COURSE_VARIANTS | COMPARISON | LAB_METHODS
    names = list(table)
    root = out_dir / "runs" / ("quick" if quick else "full")
    runs = run_set(names, root / f"seed{seed}" / profile, profile=profile, seed=seed, **setting)
    configurations = {name: _configuration(table[name][0], runs[name], setting) for name in names}
    study = None
    # Figure 8's course update: the course's rule executed, with the spread it ends at
    course_sigma = configurations[COURSE_SIGMA] | {
        "seed": seed, "final_sigma": float(np.mean(runs[COURSE_SIGMA]["arrays"]["final_sigma"]))}
    if profile == "course":
        # The seed's finding needs more than one seed's trials: Figure 5's rates come from
        # STUDY_SEEDS seeds.
        extra = {s: run_set(list(STUDY), root / f"seed{s}" / profile, profile=profile, seed=s,
                            **setting)
                 for s in range(seed + 1, seed + STUDY_SEEDS)}
        study = divergence_study({seed: runs} | extra, setting)
    facts = course_facts(runs) if profile == "course" else None
    text = captions(configurations, facts, study, course_sigma)
    figures = []
    per = f"{setting['trials']} trials x {setting['iterations']} iterations x {setting['samples']}"
    for key, title, members in FIGURES:
        series = [(table[m][0], runs[m]["arrays"]["mean_returns"]) for m in members]
        png_path = out_dir / f"policy_search_{profile}_{key}.png"
        caption = f"{text[key]} Profile {profile}, {per} episodes."
        if key == "fig5_no_baseline" and study is not None:
            from robolearn.policy_search.plots import plot_divergence_study

            png, pdf = plot_divergence_study(
                [(table[m][0], study["curves"][m]) for m in STUDY],
                [(table[m][0], study["configurations"][m]) for m in STUDY], png_path,
                title=f"{title} [{profile}]: {study['seeds']} run seeds")
            caption = (f"{text[key]} Left: the learning curves of all these trials; right: the "
                       f"divergence rates. Profile {profile}, {study['seeds']} run seeds x {per} "
                       "episodes; shaded: 95% t-interval over trials.")
        else:
            png, pdf = plot_curves(series, png_path, title=f"{title} [{profile}]", symlog=True,
                                   note=f"{per} episodes; shaded: 95% t-interval over trials")
        figures.append({"path": str(png), "pdf": str(pdf), "caption": caption})
    result = {
        "profile": profile, "quick": bool(quick), **setting, "seed": seed,
        "configurations": configurations, "figures": figures,
        "wall_seconds": time.perf_counter() - t0,
    }
    result["course_sigma_update"] = course_sigma
    if study is not None:
        result["divergence_study"] = {k: v for k, v in study.items() if k != "curves"}
    if facts is not None:
        result["course_facts"] = facts
    return result


def _configuration(label: str, s: dict, setting: dict) -> dict[str, Any]:
    """One configuration's numbers for the report, from its run summary (with arrays)."""
    final = finite_final(np.asarray(s["arrays"]["mean_returns"], float)[:, -1])
    return {
        "label": label,
        "final_mean_return": s["final_mean_return"],
        "final_ci95": s["final_ci95"],
        "final_mean_return_finite": final["mean"],
        "final_ci95_finite": final["ci95"],
        "finite_trials": final["finite"],
        "diverged": s["diverged"],
        "diverged_trials": s["diverged_trials"],
        "trials": setting["trials"],
        "iterations": setting["iterations"],
        "best_theta": np.asarray(s["best_theta"]).tolist(),
        "best_theta_return": s["best_theta_return"],
        "episodes": s["episodes"],
        "wall_seconds": s["wall_seconds"],
        "config": s["config"],
    }


def divergence_study(runs: dict[int, dict[str, dict]], setting: dict) -> dict[str, Any]:
    """Divergence rates of :data:`STUDY` over the trials of several run seeds.

    ``runs`` maps a run seed to its :func:`run_set` summaries. Returns ``seeds``,
    ``trials_per_seed``, ``iterations``; ``configurations``: name -> {``diverged``,
    ``trials``, ``rate``, ``ci95`` (Wilson), ``per_seed`` (seed -> diverged trials),
    ``final`` (:func:`finite_final` of the final returns)}; ``finding_holds`` (the
    no-baseline rate's interval lies above the mean baseline's); ``curves``: name ->
    mean returns (all trials x iterations).
    """
    out: dict[str, Any] = {"seeds": len(runs), "trials_per_seed": setting["trials"],
                           "iterations": setting["iterations"], "configurations": {}, "curves": {}}
    for name in STUDY:
        per_seed = {int(s): int(r[name]["diverged_trials"]) for s, r in runs.items()}
        k, n = sum(per_seed.values()), setting["trials"] * len(runs)
        curves = np.concatenate([np.asarray(r[name]["arrays"]["mean_returns"], float)
                                 for r in runs.values()])
        out["configurations"][name] = {"diverged": k, "trials": n, "rate": k / n,
                                       "ci95": list(proportion_interval(k, n)), "per_seed": per_seed,
                                       "final": finite_final(curves[:, -1])}
        out["curves"][name] = curves
    a, b = (out["configurations"][n] for n in STUDY)
    out["finding_holds"] = bool(a["ci95"][0] > b["ci95"][1])
    return out


def part(out_dir: Path, options: Options, profile: str = "course") -> Part:
    """Figures 5-8, the method comparison and the best throw on ``profile``."""
    out_dir = Path(out_dir)
    res = run_figures(out_dir, quick=options.quick, profile=profile, seed=options.seed)
    confs = res["configurations"]
    rows = [[c["label"], *final_cells(c), int(c["episodes"])] for c in confs.values()]
    blocks = [rp.paragraph(
        f"{res['trials']} trials x {res['iterations']} iterations x {res['samples']} "
        f"episodes per configuration{' (quick setting)' if options.quick else ''}, run seed "
        f"{res['seed']}; search distribution N(mu, sigma^2 I) with mu_0 = 0, sigma_0 = 10; 95% "
        "intervals are Student-t over the trials' average returns at the final iteration. A "
        "trial that diverges has no final return: the table gives the statistics of the "
        "finite trials and counts the diverged ones.")]
    facts = res.get("course_facts")
    study = res.get("divergence_study")
    if facts:
        if study:
            a = study["configurations"][STUDY[0]]
            nb_text = (f"{'holds' if study['finding_holds'] else 'is not resolved'} over "
                       f"{a['trials']} trials of {study['seeds']} run seeds ({a['diverged']} diverged)")
        else:
            nb_text = ("diverged" if facts["no_baseline_diverges"]["measured"]
                       else "did not diverge in this run")
        blocks.append(rp.paragraph(
            f"Course expectations: no baseline at alpha 0.1 diverges -> {nb_text}; "
            f"mean baseline alpha 0.1 about -1.7e3 after 100 iterations -> "
            f"{_g(facts['mean_baseline_a0.1_final']['measured'])} after "
            f"{facts['mean_baseline_a0.1_final']['iterations']}; alpha 0.4 plateaus near "
            f"-60 within about 50 iterations -> {_g(facts['mean_baseline_a0.4_at_50']['measured'])}"
            f" at 50, {_g(facts['mean_baseline_a0.4_final']['measured'])} at the end."))
    if study:
        blocks.append(rp.paragraph(study_paragraph(study, options.quick)))
    if res.get("course_sigma_update"):
        blocks.append(rp.paragraph(variance_paragraph(confs, res["course_sigma_update"])))
    blocks += rp.titled_table(f"Final returns ({profile} profile)",
                              ["configuration", "final mean return (finite trials)", "95% interval",
                               "diverged trials", "episodes"], rows)
    best = confs[best_configuration(confs)]
    figures = list(res.pop("figures"))
    figures.append(throw_filmstrip(best["best_theta"], profile, out_dir / f"best_throw_{profile}.png",
                                   f"Best throw ({best['label']}, {profile} profile): "
                                   f"return {best['best_theta_return']:.4g}"))
    blocks += rp.figures(figures, base=out_dir)
    return Part(f"Policy search ({profile} profile)", blocks, res)


def final_cells(c: dict) -> list[str]:
    """``[mean, interval, diverged]`` table cells: the finite trials' statistics, never nan."""
    n, k = c["trials"], c["diverged_trials"]
    if "finite_trials" not in c:  # numbers saved before the finite-trial statistics
        c = c | {"final_mean_return_finite": None if c["diverged"] else c["final_mean_return"],
                 "final_ci95_finite": [None, None] if c["diverged"] else c["final_ci95"],
                 "finite_trials": 0 if c["diverged"] else n}
    m, (lo, hi), finite = c["final_mean_return_finite"], c["final_ci95_finite"], c["finite_trials"]
    if not finite:
        return ["none finite", "n/a", f"**{k}/{n}**"]
    mean = rp.fmt(m) + (f" ({finite} of {n} trials)" if finite < n else "")
    interval = f"[{rp.fmt(lo)}, {rp.fmt(hi)}]" if lo is not None else "n/a (one finite trial)"
    return [mean, interval, f"**{k}/{n}**" if k else "0"]


def study_paragraph(study: dict, quick: bool) -> str:
    """What the divergence study shows (Figure 5), from its numbers."""
    a, b = (study["configurations"][n] for n in STUDY)
    seeds = ", ".join(f"seed {s}: {a['per_seed'][s]}/{study['trials_per_seed']}" for s in a["per_seed"])
    text = (f"**Is the run without a baseline unstable?** One seed's {study['trials_per_seed']} "
            "trials cannot tell: the count varies from seed to seed "
            f"({seeds}, no baseline). Over all {a['trials']} trials {_rate(a)} diverge without a "
            f"baseline and {_rate(b)} with the mean baseline")
    if study["finding_holds"]:
        text += ": the intervals do not overlap, so the course's finding is reproduced."
    else:
        text += (": the intervals overlap, so these trials do not resolve the course's finding"
                 + (" (the quick setting runs fewer trials and iterations: "
                    f"{study['seeds']} x {study['trials_per_seed']} x {study['iterations']})."
                    if quick else "."))
    return text


def variance_paragraph(confs: dict, course: dict) -> str:
    """What the course's sigma update does, and what a working update needs (Figure 8)."""
    ls, fixed = confs["fig8_learned_sigma_a0.4"], confs["fig7_mean_baseline_a0.4"]
    cfg = course["config"]
    return ("**Learning the variance (Figure 8).** The course's update overwrites the sigma "
            "gradient with Sigma itself (gradient_sigma = diag(diag(Sigma))) and then steps "
            "Sigma <- Sigma + alpha gradient_sigma / N with a floor of 1 on the diagonal, so the "
            "\"learned\" variance ignores the returns and grows by the factor 1 + alpha/N = "
            f"{1 + cfg['alpha'] / cfg['samples']:.4g} every iteration: sigma ends at "
            f"{course['final_sigma']:.3g} after {course['iterations']} iterations (from "
            f"{cfg['sigma0']:g}). Run as the course wrote it (method pg-course), it ends at "
            f"{_g(course['final_mean_return'])} against the fixed sigma's "
            f"{_g(fixed['final_mean_return'])}. A working update has a second obstacle: the "
            "returns shrink from about -2e5 to -10 while learning, so a raw gradient step on "
            "sigma that is safe at the start does nothing later, and one large enough to matter "
            "later blows sigma up at the start. This project steps log sigma (relative steps, "
            "sigma stays positive) on returns divided by their batch standard deviation (the same "
            f"step at every return scale), with a floor of 0.1: it ends at {_g(ls['final_mean_return'])}.")


def best_configuration(confs: dict[str, dict]) -> str:
    """The configuration whose best trial threw best (diverged configurations last)."""
    return max(confs, key=lambda k: -np.inf if confs[k]["diverged"] or confs[k]["best_theta_return"] is None
               else confs[k]["best_theta_return"])


def throw_filmstrip(theta, profile: str, path: Path, caption: str) -> dict:
    """The best throw as a filmstrip: MuJoCo off-screen frames, or a schematic without GL."""
    from robolearn.throw import filmstrip
    from robolearn.throw.render import gl_backend

    backend = gl_backend()
    filmstrip(np.asarray(theta), profile, path, renderer="mujoco" if backend else "schematic")
    how = (f"MuJoCo off-screen render ({backend})" if backend else
           "schematic drawn from the MuJoCo rollout: no OpenGL backend here")
    return {"path": str(path), "caption": f"{caption}; frames at steps 1, 25, 50, 75, 100 ({how})."}


#: The learning rates of Figure 7 and the methods of the comparison, by configuration.
ALPHAS = {"fig6_mean_baseline_a0.1": 0.1, "fig7_mean_baseline_a0.2": 0.2, "fig7_mean_baseline_a0.4": 0.4}
METHODS = ("fig8_learned_sigma_a0.4", "natural_kl2", "em_lambda7", "cma")


def _finite(value) -> bool:
    return value is not None and math.isfinite(float(value))


def _ranked(confs: dict[str, dict], names) -> dict | None:
    """The best of ``names`` by final mean return, and whether its 95% interval clears the runner-up's.

    ``None`` when fewer than two of them have a finite final return (nothing to rank).
    """
    ok = [n for n in names if n in confs and not confs[n]["diverged"]
          and _finite(confs[n]["final_mean_return"])]
    if len(ok) < 2:
        return None
    ok.sort(key=lambda n: confs[n]["final_mean_return"], reverse=True)
    first, second = confs[ok[0]], confs[ok[1]]
    lo, hi = first["final_ci95"][0], second["final_ci95"][1]
    return {"best": ok[0], "runner_up": ok[1], "resolved": bool(_finite(lo) and _finite(hi) and lo > hi)}


def profile_comparison(course: dict, physical: dict) -> dict[str, Any]:
    """What the physical profile changes in the course's conclusions, from both runs' numbers.

    ``course`` and ``physical`` are :func:`run_figures` results (``iterations`` and
    ``configurations`` with ``final_mean_return``, ``final_ci95``, ``diverged``,
    ``diverged_trials``, ``trials``, ``best_theta_return``). Returns, per profile:
    ``iterations``; ``no_baseline_diverged`` [diverged, trials];
    ``best_alpha`` (the mean-baseline learning rate with the best final return, or ``None``)
    and ``best_alpha_resolved`` (its 95% interval above the runner-up's);
    ``learned_sigma_wins`` (learned variance above the fixed one at alpha 0.4; ``None`` when
    either diverged) and ``learned_sigma_resolved``; ``best_method`` / ``best_method_resolved``
    among learned-sigma gradient, natural gradient, EM and CMA-ES; ``best_final_return``;
    ``best_throw`` (configuration) and ``best_throw_return``.
    """
    out: dict[str, Any] = {}
    for name, res in (("course", course), ("physical", physical)):
        confs = res["configurations"]
        nb = confs["fig5_no_baseline_a0.1"]
        alpha = _ranked(confs, ALPHAS)
        method = _ranked(confs, METHODS)
        ls, fixed = confs["fig8_learned_sigma_a0.4"], confs["fig7_mean_baseline_a0.4"]
        pair = _ranked({k: confs[k] for k in ("fig8_learned_sigma_a0.4", "fig7_mean_baseline_a0.4")},
                       ("fig8_learned_sigma_a0.4", "fig7_mean_baseline_a0.4"))
        finals = [c["final_mean_return"] for c in confs.values()
                  if not c["diverged"] and _finite(c["final_mean_return"])]
        best = best_configuration(confs)
        out[name] = {
            "iterations": int(res["iterations"]),
            "no_baseline_diverged": [int(nb["diverged_trials"]), int(nb["trials"])],
            "best_alpha": ALPHAS[alpha["best"]] if alpha else None,
            "best_alpha_resolved": bool(alpha and alpha["resolved"]),
            "learned_sigma_wins": (None if pair is None else pair["best"] == "fig8_learned_sigma_a0.4"),
            "learned_sigma_resolved": bool(pair and pair["resolved"]),
            "learned_sigma_final": ls["final_mean_return"], "fixed_sigma_final": fixed["final_mean_return"],
            "best_method": method["best"] if method else None,
            "best_method_resolved": bool(method and method["resolved"]),
            "best_final_return": max(finals) if finals else None,
            "best_throw": best, "best_throw_return": confs[best]["best_theta_return"],
        }
    return out


def _label(key: str | None) -> str:
    return "none" if key is None else (COURSE_SET | COMPARISON)[key][0]


def _ranking(c: dict, p: dict, key: str, what: str, lead: str, show) -> str:
    """One sentence comparing the winner ``key`` of the course (``c``) and physical (``p``) runs."""
    if c[key] is None or p[key] is None:
        return f"{what} cannot be ranked on both profiles (too few finite returns)"
    same = c[key] == p[key]
    return (f"{lead} {show(c[key])} on the course profile and {show(p[key])} on the physical one"
            + (" (the same conclusion" if same else " (the conclusion changes")
            + _hedge(c[f"{key}_resolved"], p[f"{key}_resolved"]))


def _hedge(resolved_course: bool, resolved_physical: bool) -> str:
    """The end of a ranking's parenthesis: which profile's ranking this run does not resolve."""
    which = [n for n, r in (("course", resolved_course), ("physical", resolved_physical)) if not r]
    if not which:
        return ")"
    where = "both profiles" if len(which) == 2 else f"the {which[0]} profile"
    return (f", but on {where} the 95% intervals of the best two overlap, "
            "so this run does not resolve that ranking)")


def physics_changes(cmp: dict[str, Any]) -> str:
    """A paragraph, from :func:`profile_comparison`'s numbers, on what rigid-body physics changes."""
    c, p = cmp["course"], cmp["physical"]
    sentences = []
    (dc, nc), (dp, np_) = c["no_baseline_diverged"], p["no_baseline_diverged"]
    if bool(dc) == bool(dp):
        verb = ("still diverges" if dc else
                f"does not diverge on either profile within this run's {c['iterations']} (course) and "
                f"{p['iterations']} (physical) iterations")
        sentences.append(f"Without a baseline the gradient run {verb}"
                         f" ({dc}/{nc} course trials, {dp}/{np_} physical trials)")
    else:
        sentences.append(
            f"Without a baseline {dc}/{nc} course trials and {dp}/{np_} physical trials diverged: "
            + ("with rigid-body physics the no-baseline run no longer diverges" if dc else
               "rigid-body physics makes the no-baseline run diverge where the course's did not"))
    sentences.append(_ranking(c, p, "best_alpha", "the learning rates",
                              "the best learning rate with the mean baseline is",
                              lambda a: f"alpha {a:g}"))
    if c["learned_sigma_wins"] is None or p["learned_sigma_wins"] is None:
        sentences.append("learned and fixed variance cannot be compared on both profiles (a run diverged)")
    else:
        def side(d):
            return ((f"learned variance wins ({_g(d['learned_sigma_final'])} against fixed "
                     f"{_g(d['fixed_sigma_final'])})") if d["learned_sigma_wins"] else
                    (f"fixed variance wins ({_g(d['fixed_sigma_final'])} against learned "
                     f"{_g(d['learned_sigma_final'])})"))
        keeps = c["learned_sigma_wins"] == p["learned_sigma_wins"]
        sentences.append(f"at alpha 0.4 {side(c)} on the course profile and {side(p)} on the physical one"
                         + (" (the same conclusion" if keeps else " (the conclusion changes")
                         + _hedge(c["learned_sigma_resolved"], p["learned_sigma_resolved"]))
    sentences.append(_ranking(c, p, "best_method", "the methods",
                              "the best method at the same budget of episodes is", _label))
    sentences.append(f"the best final mean return is {_g(c['best_final_return'])} on the course profile and "
                     f"{_g(p['best_final_return'])} on the physical one (the returns are on different "
                     "scales: gravity, link inertia and the held ball change the task; compare rankings)")
    text = "; ".join(sentences) + "."
    return "**What rigid-body physics changes.** " + text[0].upper() + text[1:]


def _curves(part_dir: Path, res: dict) -> dict[str, np.ndarray]:
    """The mean-return curves (trials x iterations) of a finished :func:`run_figures` run."""
    runs = (Path(part_dir) / "runs" / ("quick" if res["quick"] else "full") / f"seed{res['seed']}"
            / res["profile"])
    out = {}
    for name in res["configurations"]:
        path = runs / name / "results.npz"
        if not path.is_file():  # run once for both names (see experiments._DUPLICATE)
            path = runs / "fig7_mean_baseline_a0.4" / "results.npz"
        with np.load(path, allow_pickle=False) as data:
            out[name] = data["mean_returns"]
    return out


def profiles_side_by_side(course: dict, physical: dict, out_dir: Path | None = None,
                          course_dir: Path | None = None, physical_dir: Path | None = None) -> list[dict]:
    """Report blocks setting the course and physical profiles side by side.

    A table of every configuration's final return on both profiles, the best throw of
    each, and a paragraph on what rigid-body physics changes (:func:`physics_changes`).
    With ``out_dir`` and both parts' folders (``course_dir``, ``physical_dir``, which hold
    the finished runs and the best-throw filmstrips) it adds Figures 5-8 and the comparison
    as two-panel figures written under ``out_dir``, and both filmstrips.
    """
    rows = []
    for key, c in course["configurations"].items():
        p = physical["configurations"].get(key)
        if p is None:
            continue
        cells = []
        for conf in (c, p):
            mean, interval, _ = final_cells(conf)
            k, n = conf["diverged_trials"], conf["trials"]
            cells.append(f"diverged ({k}/{n} trials)" if mean == "none finite" else
                         f"{mean} {interval}" + (f"; {k}/{n} diverged" if k else ""))
        rows.append([c["label"], *cells])
    setting = (f"course {course['trials']} x {course['iterations']}, physical "
               f"{physical['trials']} x {physical['iterations']} (trials x iterations, "
               f"{course['samples']} episodes each)")
    cmp = profile_comparison(course, physical)
    blocks = [rp.heading("Policy search: course and physical profiles side by side", 2),
              rp.paragraph(physics_changes(cmp)),
              rp.paragraph(f"Final mean return of the finite trials with its 95% interval (and the "
                           f"count of diverged trials); {setting}. The physical "
                           "profile adds gravity, real link inertia and a ball held rigidly, so its "
                           "returns are not on the course's scale: compare rankings."),
              rp.table(["configuration", "course profile", "physical profile"], rows)]
    throws = []
    for name, res in (("course", course), ("physical", physical)):
        conf = res["configurations"][cmp[name]["best_throw"]]
        throws.append([name, conf["label"], conf["best_theta_return"], conf["final_mean_return"]])
    blocks += rp.titled_table("Best throw of each profile",
                              ["profile", "configuration", "best trial's return", "final mean return"],
                              throws)
    if out_dir is None or course_dir is None or physical_dir is None:
        return blocks
    from robolearn.policy_search.plots import plot_side_by_side

    out_dir = Path(out_dir)
    table = COURSE_SET | COURSE_VARIANTS | COMPARISON | LAB_METHODS
    curves = {"course": _curves(course_dir, course), "physical": _curves(physical_dir, physical)}
    text = {n: captions(r["configurations"], None, r.get("divergence_study"), r.get("course_sigma_update"))
            for n, r in (("course", course), ("physical", physical))}
    for key, title, members in FIGURES:
        # numbers saved by an earlier version lack the newer configurations: draw what is there
        members = [m for m in members if m in curves["course"] and m in curves["physical"]]
        if not members:
            continue
        panels = [(f"{name} profile ({res['trials']} x {res['iterations']} x {res['samples']} episodes)",
                   [(table[m][0], curves[name][m]) for m in members])
                  for name, res in (("course", course), ("physical", physical))]
        png, _ = plot_side_by_side(panels, out_dir / f"policy_search_profiles_{key}.png",
                                   title=title + ": course (left) and physical (right)", symlog=True)
        blocks.append(rp.figure(png, f"{title}. Course: {text['course'][key]} Physical: "
                                     f"{text['physical'][key]} Shaded: 95% t-interval over trials."))
    for name, res, folder in (("course", course, course_dir), ("physical", physical, physical_dir)):
        png = Path(folder) / f"best_throw_{name}.png"
        if png.is_file():
            best = res["configurations"][cmp[name]["best_throw"]]
            blocks.append(rp.figure(png, f"Best throw on the {name} profile ({best['label']}): return "
                                         f"{_g(best['best_theta_return'])}."))
    return blocks


#: README gallery figures of the course profile's part (relative to its folder).
GALLERY = (
    ("policy_search_course_fig5_no_baseline.png", "Figure 5: no baseline, alpha 0.1"),
    ("policy_search_course_fig6_mean_baseline.png", "Figure 6: mean baseline, alpha 0.1"),
    ("policy_search_course_fig7_learning_rates.png", "Figure 7: learning rates with the mean baseline"),
    ("policy_search_course_fig8_learned_variance.png", "Figure 8: learned against fixed variance"),
    ("policy_search_course_comparison.png", "Natural gradient, EM and CMA-ES against the best gradient run"),
    ("best_throw_course.png", "The best throw"),
)

#: The two profiles' parts set side by side (figures in ``DIR/policy_search_profiles/``).
SIDE_BY_SIDE = rp.Comparison(
    "policy_search_profiles", ("policy_search_course", "policy_search_physical"),
    blocks=profiles_side_by_side, numbers=profile_comparison)


def parts(options: Options) -> list[rp.PartSpec]:
    """One part per profile of ``options.profiles``; the course part holds the gallery
    figures, the physical one the side-by-side comparison with the course part."""
    def runner(profile: str):
        def run(out_dir: Path, opts: Options) -> Part:
            return part(out_dir, opts, profile=profile)
        return run

    return [rp.PartSpec(f"policy_search_{p}", runner(p), order=40,
                        gallery=GALLERY if p == "course" else (),
                        comparisons=(SIDE_BY_SIDE,) if p == "physical" else ())
            for p in options.profiles or ()]
