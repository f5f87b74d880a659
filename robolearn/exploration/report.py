"""The exploration part of the report: step-based versus episode-based exploration."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from robolearn.exploration.compare import curve_summary, run_comparison
from robolearn.report import Options, Part, PartSpec

__all__ = ["TITLE", "part", "parts", "report"]

TITLE = "Exploration: step-based versus episode-based"
_NAMES = {"episode": "episode-based (parameter noise)", "reinforce": "step-based REINFORCE",
          "gpomdp": "step-based G(PO)MDP"}


def _fmt(x: float) -> str:
    return f"{x:.4g}"


def _ci(summary: dict) -> str:
    lo, hi = summary["ci95"]
    return f"{_fmt(summary['mean'])} [{_fmt(lo)}, {_fmt(hi)}]"


def report(result: dict, out_dir: Path) -> dict:
    """Figures, tables and summary sentences of a :func:`~robolearn.exploration.compare.run_comparison`
    result (figures written into ``out_dir``) and its numbers."""
    from robolearn.exploration.plots import plot_learning_curves, plot_variance

    out_dir = Path(out_dir)
    cfg = result["settings"]
    curves = plot_learning_curves(result, out_dir / "exploration_learning_curves")
    var = plot_variance(result, out_dir / "exploration_gradient_variance")
    runs, tuning = result["runs"], result["tuning"]
    finals = {m: curve_summary(r["mean_returns"]) for m, r in runs.items()}
    explo = {m: curve_summary(r["returns"]) for m, r in runs.items()}
    budget = cfg["iterations"] * cfg["episodes"]
    t_final = ["method", "noise", "alpha", "episodes per trial", "final return of the mean "
               "[95% CI]", "final exploratory return [95% CI]", "diverged trials"]
    rows_final = []
    for m, r in runs.items():
        unit = "sigma_theta" if m == "episode" else "sigma_u [N m]"
        rows_final.append([_NAMES[m], f"{unit} = {r['config']['sigma']:.4g}", tuning[m]["alpha"],
                           budget, _ci(finals[m]), _ci(explo[m]),
                           f"{int(np.sum(r['diverged']))}/{r['returns'].shape[0]}"])
    rows_tune = []
    for m in runs:
        rows_tune.append([_NAMES[m]] + [_fmt(g["final"]) for g in tuning[m]["grid"]]
                         + [tuning[m]["alpha"]])
    alphas = [g["alpha"] for g in tuning[next(iter(runs))]["grid"]]
    rows_var = []
    for v in result["variance"]:
        rows_var.append([v["point"], v["factor"], _NAMES[v["method"]], _fmt(v["sigma"]),
                         _fmt(v["trace_cov"]), _fmt(v["relative_variance"]),
                         f"{v['projection']:.3f} ± {1.96 * v['projection_se']:.3f}",
                         f"{v['cosine']:.3f} ± {1.96 * v['cosine_se']:.3f}"])
    tables = [
        {"title": f"Final returns after {cfg['iterations']} iterations x {cfg['episodes']} "
                  f"episodes ({cfg['trials']} trials, Student-t 95% CI over trials)",
         "header": t_final, "rows": rows_final},
        {"title": f"Step-size tuning: median final return of the mean over "
                  f"{cfg['tune_trials']} tuning trials (seeds disjoint from the reported ones)",
         "header": ["method"] + [f"alpha = {a:g}" for a in alphas] + ["chosen"],
         "rows": rows_tune},
        {"title": f"Gradient estimates at fixed theta: {cfg['batches']} independent batches of "
                  f"{cfg['episodes']} episodes per row (factor: noise / reference noise)",
         "header": ["theta", "factor", "estimator", "sigma", "tr Cov(g)", "tr Cov / ||grad R||^2",
                    "g.grad R / ||grad R||^2 (95%)", "cos(g, grad R) (95%)"],
         "rows": rows_var},
    ]
    ref = {(v["point"], v["method"]): v for v in result["variance"] if v["factor"] == 1.0}
    if not ref:  # quick settings may skip factor 1: use the smallest factor
        fmin = min(v["factor"] for v in result["variance"])
        ref = {(v["point"], v["method"]): v for v in result["variance"] if v["factor"] == fmin}
    p0 = result["variance"][0]["point"]
    pl = result["variance"][-1]["point"]
    e0, s0, g0 = (ref[(p0, m)] for m in ("episode", "reinforce", "gpomdp"))
    noise = result["noise"]
    summary = [
        f"Noise matched on the ball's final-position spread at theta = 0: sigma_theta = "
        f"{noise['sigma_theta']:g} on the DMP weights spreads it like torque noise of "
        f"sigma_u = {noise['sigma_u']:.3g} N m per control step (trace of the covariance "
        f"{noise['ball_spread_episode']:.3g} vs {noise['ball_spread_step']:.3g} m^2).",
        f"At equal budgets ({budget} episodes per trial), the mean parameters reach "
        + "; ".join(f"{_NAMES[m]} {_ci(finals[m])}" for m in runs)
        + f" (mean over {cfg['trials']} trials, 95% CI; step sizes tuned per method).",
        f"At theta = 0 one batch of {cfg['episodes']} episodes gives a relative variance "
        f"tr Cov / ||grad R||^2 of {e0['relative_variance']:.3g} (episode-based) against "
        f"{s0['relative_variance']:.3g} (REINFORCE) and {g0['relative_variance']:.3g} "
        f"(G(PO)MDP), about {s0['relative_variance'] / e0['relative_variance']:.0f}x more, and "
        f"the mean cosine to the true gradient is {e0['cosine']:.2f} against "
        f"{s0['cosine']:.2f}: the step-based estimate projects 2 x 99 noise dimensions onto the "
        "10 weights, and most of the return's variation comes from noise directions the "
        "weights cannot reproduce.",
        _gpomdp_vs_reinforce(g0, s0),
        "Relative variance from the smallest to the largest noise level of the sweep: at "
        f"theta = 0 {_spread(result, 'episode', p0):.3g}x (episode-based) and "
        f"{_spread(result, 'reinforce', p0):.3g}x (step-based); at the episode-based final "
        f"mean (noise-free return {runs['episode']['mean_returns'][0, -1]:.4g}) "
        f"{_spread(result, 'episode', pl):.3g}x and {_spread(result, 'reinforce', pl):.3g}x. "
        "Where the return is close to linear in the noise the ratio stays near 1 (noise and "
        "signal of the likelihood ratio scale alike), so a different sigma_u does not close the "
        "gap; near the optimum the curved return makes larger noise worse for both. "
        "Both estimators stay unbiased at theta = 0 "
        f"(mean projection on the true gradient {e0['projection']:.2f} ± "
        f"{1.96 * e0['projection_se']:.2f} and {s0['projection']:.2f} ± "
        f"{1.96 * s0['projection_se']:.2f}; (N-1)/N = {(cfg['episodes'] - 1) / cfg['episodes']:.2f}"
        " expected with the batch-mean baseline).",
    ]
    figures = [
        {"path": str(curves[0]), "caption": "Learning curves at equal episode budgets: return of "
         "the mean parameters (left) and of the exploratory episodes (right), mean over trials "
         "with 95% band, symlog axis" + _overlap_note(finals) + "."},
        {"path": str(var[0]), "caption": "Gradient-variance estimates at fixed theta against "
         "the noise level: relative variance of one batch's estimate (left) and its mean cosine "
         "to the finite-difference gradient (right)."},
    ]
    numbers = {
        "noise": noise,
        "settings": {k: list(v) if isinstance(v, tuple) else v for k, v in cfg.items()},
        "alphas": {m: tuning[m]["alpha"] for m in runs},
        "tuning": {m: tuning[m]["grid"] for m in runs},
        "final_mean_return": finals,
        "final_exploratory_return": explo,
        "curves": {m: {"mean_returns_mean": r["mean_returns"].mean(axis=0).tolist(),
                       "returns_mean": r["returns"].mean(axis=0).tolist()}
                   for m, r in runs.items()},
        "variance": result["variance"],
        "points": result["points"],
        "wall_seconds": result["wall_seconds"],
    }
    return {"figures": figures, "tables": tables, "summary": summary} | numbers


def _gpomdp_vs_reinforce(g: dict, r: dict) -> str:
    """The G(PO)MDP / REINFORCE comparison at theta = 0, in the words its numbers allow."""
    ratio = g["relative_variance"] / r["relative_variance"]
    nums = (f"relative variance {g['relative_variance']:.3g} against {r['relative_variance']:.3g}, "
            f"ratio {ratio:.3f}")
    if abs(ratio - 1) < 0.1:
        return (f"G(PO)MDP and REINFORCE are almost identical here ({nums}): the return is "
                "dominated by the terminal distance cost, so the reward-to-go equals the return "
                "at every step except for the small torque-cost terms.")
    return f"G(PO)MDP against REINFORCE at theta = 0: {nums}."


def _overlap_note(finals: dict) -> str:
    """Say so when the REINFORCE and G(PO)MDP curves lie on top of each other."""
    if "reinforce" not in finals or "gpomdp" not in finals:
        return ""
    a, b = finals["reinforce"]["mean"], finals["gpomdp"]["mean"]
    if abs(a - b) <= 0.05 * max(abs(a), abs(b), 1e-12):
        return (f" (REINFORCE and G(PO)MDP nearly coincide: final {a:.4g} and {b:.4g}; the "
                "return is almost all terminal)")
    return ""


def _spread(result: dict, method: str, point: str) -> float:
    """Ratio of the largest to the smallest relative variance across noise levels at ``point``."""
    vals = [v["relative_variance"] for v in result["variance"]
            if v["point"] == point and v["method"] == method]
    return max(vals) / min(vals) if vals else float("nan")


def part(out_dir: Path, options: Options) -> Part:
    """Step-based versus episode-based exploration at equal episode budgets.

    Every trial, tuning run and gradient batch derives its seed from ``options.seed``.
    """
    from robolearn import report as rp

    res = report(run_comparison(quick=options.quick, seed=options.seed), Path(out_dir))
    blocks = [rp.paragraph(s) for s in res.pop("summary")]
    for tab in res.pop("tables"):
        blocks += rp.titled_table(tab["title"], tab["header"], tab["rows"])
    blocks += rp.figures(res.pop("figures"), base=out_dir)
    return Part(TITLE, blocks, res | {"seed": options.seed})


def parts(options: Options) -> list[PartSpec]:
    """This strand's report part, its place and its gallery figures."""
    return [PartSpec("exploration", part, order=50, gallery=(
        ("exploration_learning_curves.png", "Step-based vs episode-based exploration"),
        ("exploration_gradient_variance.png", "Gradient variance: step-based vs episode-based")))]
