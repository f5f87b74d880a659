"""The policy-search part of the report: Figures 5-8 and the method comparison on one profile.

Captions and sentences are written from the run's own numbers (a quick run whose
no-baseline trials do not diverge says so).
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from robolearn import report as rp
from robolearn.policy_search.experiments import COMPARISON, COURSE_SET, course_facts, run_set, settings
from robolearn.report import Options, Part

#: (file key, title, members) of each figure.
FIGURES: list[tuple[str, str, list[str]]] = [
    ("fig5_no_baseline", "Figure 5: policy gradient without baseline (alpha 0.1)",
     ["fig5_no_baseline_a0.1"]),
    ("fig6_mean_baseline", "Figure 6: policy gradient with the mean baseline (alpha 0.1)",
     ["fig6_mean_baseline_a0.1"]),
    ("fig7_learning_rates", "Figure 7: learning rates with the mean baseline",
     ["fig6_mean_baseline_a0.1", "fig7_mean_baseline_a0.2", "fig7_mean_baseline_a0.4"]),
    ("fig8_learned_variance", "Figure 8: learned against fixed variance (alpha 0.4)",
     ["fig8_learned_sigma_a0.4", "fig7_mean_baseline_a0.4"]),
    ("comparison", "Natural gradient, EM and CMA-ES against the best gradient run",
     ["fig8_learned_sigma_a0.4", "natural_kl2", "em_lambda7", "cma"]),
]


def _g(value: Any) -> str:
    """A return for prose: ``n/a`` when missing or not finite."""
    if value is None or not math.isfinite(float(value)):
        return "n/a (diverged)"
    return f"{float(value):.4g}"


def _diverged(conf: dict) -> str:
    return f"{conf['diverged_trials']}/{conf['trials']} trials diverged"


def captions(confs: dict[str, dict], facts: dict | None) -> dict[str, str]:
    """The figure captions, from the measured numbers of this run."""
    nb, m01 = confs["fig5_no_baseline_a0.1"], confs["fig6_mean_baseline_a0.1"]
    m02, m04 = confs["fig7_mean_baseline_a0.2"], confs["fig7_mean_baseline_a0.4"]
    ls = confs["fig8_learned_sigma_a0.4"]
    if nb["diverged_trials"]:
        fig5 = (f"Without a baseline the gradient estimate is dominated by the return scale and "
                f"the mean jumps away: {_diverged(nb)} (each ends with a cross), as in the course.")
    else:
        fig5 = (f"Without a baseline the gradient estimate is dominated by the return scale; in "
                f"this run no trial diverged within {nb['iterations']} iterations (final mean "
                f"return {_g(nb['final_mean_return'])}), unlike the course's 100-iteration run.")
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
    better = (ls["final_mean_return"] is not None and m04["final_mean_return"] is not None
              and ls["final_mean_return"] > m04["final_mean_return"])
    fig8 = ("Learning log sigma (standardised returns, own step size 0.1, floor 0.1) "
            + ("lifts the noise plateau of the fixed sigma = 10" if better else
               "does not beat the fixed sigma = 10 in this run")
            + f": final mean return {_g(ls['final_mean_return'])} against {_g(m04['final_mean_return'])}.")
    comp = ("Beyond the course, at the same budget of episodes: "
            + "; ".join(f"{confs[k]['label']} {_g(confs[k]['final_mean_return'])}"
                        for k in ("fig8_learned_sigma_a0.4", "natural_kl2", "em_lambda7", "cma"))
            + " (final mean return).")
    return {"fig5_no_baseline": fig5, "fig6_mean_baseline": fig6, "fig7_learning_rates": fig7,
            "fig8_learned_variance": fig8, "comparison": comp}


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
    setting = settings(quick, profile)
    t0 = time.perf_counter()
    names = list(COURSE_SET) + list(COMPARISON)
    runs = run_set(names, out_dir / "runs" / ("quick" if quick else "full") / f"seed{seed}" / profile,
                   profile=profile, seed=seed, **setting)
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
            "trials": setting["trials"],
            "iterations": setting["iterations"],
            "best_theta": np.asarray(s["best_theta"]).tolist(),
            "best_theta_return": s["best_theta_return"],
            "episodes": s["episodes"],
            "wall_seconds": s["wall_seconds"],
            "config": s["config"],
        }
    facts = course_facts(runs) if profile == "course" else None
    text = captions(configurations, facts)
    figures = []
    per = f"{setting['trials']} trials x {setting['iterations']} iterations x {setting['samples']}"
    for key, title, members in FIGURES:
        series = [(table[m][0], runs[m]["arrays"]["mean_returns"]) for m in members]
        png, pdf = plot_curves(series, out_dir / f"policy_search_{profile}_{key}.png",
                               title=f"{title} [{profile}]", symlog=True,
                               note=f"{per} episodes; shaded: 95% t-interval over trials")
        figures.append({"path": str(png), "pdf": str(pdf),
                        "caption": f"{text[key]} Profile {profile}, {per} episodes."})
    result = {
        "profile": profile, "quick": bool(quick), **setting, "seed": seed,
        "configurations": configurations, "figures": figures,
        "wall_seconds": time.perf_counter() - t0,
    }
    if facts is not None:
        result["course_facts"] = facts
    return result


def part(out_dir: Path, options: Options, profile: str = "course") -> Part:
    """Figures 5-8, the method comparison and the best throw on ``profile``."""
    out_dir = Path(out_dir)
    res = run_figures(out_dir, quick=options.quick, profile=profile, seed=options.seed)
    confs = res["configurations"]
    rows = []
    for c in confs.values():
        lo, hi = c["final_ci95"]
        rows.append([c["label"], c["final_mean_return"], f"[{rp.fmt(lo)}, {rp.fmt(hi)}]",
                     f"**{c['diverged_trials']}/{c['trials']}**" if c["diverged"] else "no",
                     int(c["episodes"])])
    blocks = [rp.paragraph(
        f"{res['trials']} trials x {res['iterations']} iterations x {res['samples']} "
        f"episodes per configuration{' (quick setting)' if options.quick else ''}, run seed "
        f"{res['seed']}; search distribution N(mu, sigma^2 I) with mu_0 = 0, sigma_0 = 10; 95% "
        "intervals are Student-t over the trials' average returns at the final iteration.")]
    facts = res.get("course_facts")
    if facts:
        nb = facts["no_baseline_diverges"]["measured"]
        blocks.append(rp.paragraph(
            "Course expectations: no baseline at alpha 0.1 diverges -> "
            f"{'diverged' if nb else 'did not diverge in this run'}; "
            f"mean baseline alpha 0.1 about -1.7e3 after 100 iterations -> "
            f"{_g(facts['mean_baseline_a0.1_final']['measured'])} after "
            f"{facts['mean_baseline_a0.1_final']['iterations']}; alpha 0.4 plateaus near "
            f"-60 within about 50 iterations -> {_g(facts['mean_baseline_a0.4_at_50']['measured'])}"
            f" at 50, {_g(facts['mean_baseline_a0.4_final']['measured'])} at the end."))
    blocks += rp.titled_table(f"Final returns ({profile} profile)",
                              ["configuration", "final mean return", "95% interval", "diverged",
                               "episodes"], rows)
    best = confs[best_configuration(confs)]
    figures = list(res.pop("figures"))
    figures.append(throw_filmstrip(best["best_theta"], profile, out_dir / f"best_throw_{profile}.png",
                                   f"Best throw ({best['label']}, {profile} profile): "
                                   f"return {best['best_theta_return']:.4g}"))
    blocks += rp.figures(figures, base=out_dir)
    return Part(f"Policy search ({profile} profile)", blocks, res)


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
                     "scales: gravity, link inertia and the welded ball change the task; compare rankings)")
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
        with np.load(path) as data:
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
            lo, hi = conf["final_ci95"]
            if conf["diverged"] or not _finite(conf["final_mean_return"]):
                cells.append(f"diverged ({conf.get('diverged_trials', '?')}/{conf['trials']} trials)")
            else:
                cells.append(f"{rp.fmt(conf['final_mean_return'])} [{rp.fmt(lo)}, {rp.fmt(hi)}]")
        rows.append([c["label"], *cells])
    setting = (f"course {course['trials']} x {course['iterations']}, physical "
               f"{physical['trials']} x {physical['iterations']} (trials x iterations, "
               f"{course['samples']} episodes each)")
    cmp = profile_comparison(course, physical)
    blocks = [rp.heading("Policy search: course and physical profiles side by side", 2),
              rp.paragraph(physics_changes(cmp)),
              rp.paragraph(f"Final mean return with its 95% interval; {setting}. The physical "
                           "profile adds gravity, real link inertia and a welded ball, so its "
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
    table = COURSE_SET | COMPARISON
    curves = {"course": _curves(course_dir, course), "physical": _curves(physical_dir, physical)}
    text = {n: captions(r["configurations"], None) for n, r in (("course", course), ("physical", physical))}
    for key, title, members in FIGURES:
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
            for p in options.profiles]
