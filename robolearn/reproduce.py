"""``robolearn reproduce``: every experiment of the exercise into one report.

The run is split into parts (model learning, identification, grid world,
policy search per profile, exploration strategies). Each part writes its
figures and a ``part.json`` (its configuration, numbers and report blocks) into
``DIR/<part>/``. A re-run with the same ``--out`` reuses every part whose
``part.json`` matches the requested configuration and whose figures still
exist, so an interrupted run continues where it stopped.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import json
import platform
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from robolearn import report as rp
from robolearn.errors import ParameterError
from robolearn.io import output_dir, to_jsonable, write_json

PROFILES = ("course", "physical")


@dataclass(frozen=True)
class Options:
    """What a reproduce run does; part of every part's cache key."""

    quick: bool = False
    profiles: tuple[str, ...] = ("course",)
    course_data: str | None = None
    seed: int = 0

    def key(self, part: str) -> dict:
        return {"part": part, "quick": self.quick, "profiles": list(self.profiles),
                "course_data": self.course_data, "seed": self.seed, "version": _version()}


def _version() -> str:
    from robolearn import __version__

    return __version__


def _figure_blocks(figures: list, base: Path) -> list[dict]:
    """Report blocks for the PNG figures of a part's result (each with a caption).

    A part writes under its (absolute) output directory, so its figure paths are
    absolute; a relative one is relative to ``base``, the part's directory. Joining
    ``base`` to a path that already contains it was the relative ``--out`` bug.
    """
    blocks = []
    for item in figures:
        if isinstance(item, dict):
            path, caption = Path(item["path"]), item.get("caption", "")
        else:
            path, caption = Path(item[0]), item[1]
        if path.suffix.lower() == ".png":
            blocks.append(rp.figure(path if path.is_absolute() else base / path, caption))
    return blocks


# --- parts --------------------------------------------------------------------------------


def part_model_learning(out: Path, opt: Options) -> dict:
    """The sheet's least squares on course data and on simulated data (clean/noisy/friction)."""
    from robolearn.simulate import Noise
    from robolearn.spinbot import fit_sheet_model, load_dataset, simulate_spinbot
    from robolearn.spinbot.evaluate import evaluate

    n = 1000 if opt.quick else 5000
    truth = {"m1": 0.5, "m2": 1.5, "g": 9.81}
    cases = {
        "noise-free": {},
        "noisy": {"noise": Noise(q=1e-4, dq=1e-3, ddq=0.05, u=0.2)},
        "encoders only (Savitzky-Golay dq, ddq)": {"noise": Noise(q=1e-5, u=0.2),
                                                    "estimate_derivatives": True},
        "friction": {"viscous": 1.0, "coulomb": 0.5, "noise": Noise(u=0.2)},
    }
    sets = {}
    if opt.course_data:
        sets["course data"] = load_dataset(opt.course_data)
    for i, (name, kwargs) in enumerate(cases.items()):
        sets[f"simulated, {name}"] = simulate_spinbot(n, seed=opt.seed + i, **kwargs)
    rows, numbers, blocks = [], {}, []
    for name, ds in sets.items():
        fit = fit_sheet_model(ds)
        ci = fit.confidence_intervals()
        phys = fit.physical
        numbers[name] = fit.to_dict() | {"samples": ds.n_samples}
        rows.append([name, ds.n_samples]
                    + [f"{phys[k]:.4f} [{ci[k][0]:.3f}, {ci[k][1]:.3f}]" for k in ("m1", "m2", "g")]
                    + [float(v) for v in fit.nmse] + ["yes" if fit.plausible else "**no**"])
    blocks.append(rp.paragraph(
        "Least squares with the sheet's features, theta = [m1+m2, m2, g(m1+m2)]; simulated "
        f"data from the MuJoCo Spinbot (true m1 = {truth['m1']}, m2 = {truth['m2']}, "
        f"g = {truth['g']}) tracking random minimum-jerk movements with PD + gravity "
        f"compensation at 500 Hz ({n} samples each). Intervals: 95%, normal approximation "
        "with a heteroscedasticity-consistent covariance (delta method for m1 and g)."))
    blocks.append(rp.table(["data", "N", "m1 [kg]", "m2 [kg]", "g [m/s^2]", "nMSE u1", "nMSE u2",
                            "nMSE u3", "plausible"], rows))
    if "course data" in numbers:
        c = numbers["course data"]
        blocks.append(rp.paragraph(
            f"On the course recording theta = [{c['theta'][0]:.4f}, {c['theta'][1]:.4f}, "
            f"{c['theta'][2]:.4f}], i.e. m1 = {c['m1']:.3f} kg (negative: implausible), "
            f"g = {c['g']:.3f} m/s^2 — the known course result. " + "; ".join(c["warnings"])))
    figures = []
    for name, ds in sets.items():
        if name not in ("course data", "simulated, noisy"):
            continue
        split = int(0.7 * ds.n_samples)
        train, test = ds.subset(slice(0, split)), ds.subset(slice(split, None))
        if train.rate is None:  # the course file has no rate; it was recorded at 500 Hz
            from robolearn.dataset import TorqueDataset

            train, test = (TorqueDataset(d.q, d.dq, d.ddq, d.u, 500.0, d.joint_names, d.units)
                           for d in (train, test))
        sub = out / ("course" if name == "course data" else "simulated")
        res = evaluate(train, test, fit_sheet_model(train), sub)
        numbers[name]["nmse_heldout"] = res["nmse_test"]
        png = [p for p in res["figures"] if p.suffix == ".png"]
        figures += [
            (png[0], f"Figure 1 ({name}): measured vs predicted u1, u2, u3 on the training part"),
            (png[2], f"Figure 1 ({name}): measured vs predicted on the held-out last 30%"),
            (png[3], f"Residuals on the held-out part ({name})"),
        ]
    blocks += _figure_blocks(figures, out)
    return {"title": "Model learning: the sheet's features", "numbers": numbers, "blocks": blocks}


def part_identification(out: Path, opt: Options) -> dict:
    """Regressor-based identification (issue 3): OLS/WLS, physically consistent, hybrid GP."""
    from robolearn import identification

    course = Path(opt.course_data) if opt.course_data else None
    res = identification.reproduce(out, quick=opt.quick, course_data=course)
    return _generic_part("Model learning: regressor identification", res, out)


def part_gridworld(out: Path, opt: Options) -> dict:
    """Figures 2-4, the horizon analysis, the most common action, model-free convergence."""
    from robolearn import gridworld

    res = gridworld.reproduce(out, quick=opt.quick)
    fc, v15 = res["first_change"], res["values_T15"]
    mc, er, it = res["most_common_action"], res["expected_return"], res["iterations"]
    mf = res["model_free"]
    counts = ", ".join(f"{name} {n}" for name, n in
                       zip(("down", "right", "up", "left", "stay"), mc["reported"], strict=True))
    summary = [
        "The course world: 9 x 10 cells, rewards T 1000, C -3000, D 35, W -100, dangerous "
        "O -1e5 (passable), collected when an action starts; actions down, right, up, left, "
        "stay. Course state (9,4) is (8,3) in the 0-based indexing used here.",
        f"**At which horizon does the robot in (9,4) act differently?** Deterministic: for "
        f"T < {fc['deterministic']} it stays on its dirt cell; from T = {fc['deterministic']} "
        f"on it heads right, past the cat, to the toy (V_15 = {v15['deterministic']:g}; the "
        f"greedy path returns {res['greedy_path']['return']:g}). Stochastic: from T = "
        f"{fc['stochastic']} on it stays (V_15 = {v15['stochastic']:g}).",
        f"**Most common action, stochastic model, T = 15:** {mc['most_common_name']} "
        f"(counts with the lowest-id tie rule: {counts}; {mc['tied_cells']} cells have tied "
        "actions, counted explicitly in the results).",
        f"Infinite horizon, gamma = 0.8: value iteration stops after {it['deterministic']} "
        f"sweeps (deterministic) and {it['stochastic']} (stochastic) with the sup-norm rule "
        f"||V_n+1 - V_n|| < eps (1 - gamma) / gamma, eps = 1e-6; policy iteration needs "
        f"{it['deterministic_pi']} and {it['stochastic_pi']} exact evaluations.",
        f"Expected return of the stochastic T = 15 policy from {tuple(er['start'])}: "
        f"{er['exact']:.2f} exactly; Monte Carlo over {er['episodes']} episodes "
        f"{er['monte_carlo_mean']:.1f} +- {er['monte_carlo_stderr']:.1f} (one standard error; "
        "the -1e5 cells make the return heavy-tailed).",
        f"Model-free ({mf['episodes']} episodes): Q-learning reaches a relative sup-norm "
        f"error of {mf['q_learning_deterministic']:.1e} (deterministic) and "
        f"{mf['q_learning_stochastic']:.1e} (stochastic) against value iteration, TD(0) "
        f"{mf['td0_deterministic']:.1e} and {mf['td0_stochastic']:.1e}.",
    ]
    return _generic_part("Grid world: dynamic programming", res | {"summary": summary}, out)


def part_policy_search(profile: str) -> Callable[[Path, Options], dict]:
    def run(out: Path, opt: Options) -> dict:
        from robolearn import policy_search

        res = policy_search.reproduce(out, quick=opt.quick, profile=profile)
        confs = res["configurations"]
        rows = []
        for c in confs.values():
            lo, hi = c["final_ci95"]
            rows.append([c["label"], float(c["final_mean_return"]), f"[{rp.fmt(lo)}, {rp.fmt(hi)}]",
                         "**yes**" if c["diverged"] else "no", int(c["episodes"])])
        summary = [
            f"{res['trials']} trials x {res['iterations']} iterations x {res['samples']} "
            f"episodes per configuration{' (quick setting)' if opt.quick else ''}; search "
            "distribution N(mu, sigma^2 I) with mu_0 = 0, sigma_0 = 10; 95% intervals are "
            "Student-t over the trials' average returns at the final iteration."
        ]
        facts = res.get("course_facts")
        if facts:
            summary.append(
                "Course expectations: no baseline at alpha 0.1 diverges -> "
                f"{'diverged' if facts['no_baseline_diverges']['measured'] else 'did not diverge'}; "
                f"mean baseline alpha 0.1 about -1.7e3 after 100 iterations -> "
                f"{facts['mean_baseline_a0.1_final']['measured']:.4g} after "
                f"{facts['mean_baseline_a0.1_final']['iterations']}; alpha 0.4 plateaus near "
                f"-60 within about 50 iterations -> {facts['mean_baseline_a0.4_at_50']['measured']:.4g}"
                f" at 50, {facts['mean_baseline_a0.4_final']['measured']:.4g} at the end.")
        best_name = max(confs, key=lambda k: -np.inf if confs[k]["diverged"]
                        else confs[k]["best_theta_return"])
        best = confs[best_name]
        tables = [{"title": f"Final returns ({profile} profile)",
                   "header": ["configuration", "final mean return", "95% interval", "diverged",
                              "episodes"], "rows": rows}]
        figures = list(res["figures"])
        strip = out / f"best_throw_{profile}.png"
        figures.append(_throw_filmstrip(best["best_theta"], profile, strip,
                                        f"Best throw ({best['label']}, {profile} profile): "
                                        f"return {best['best_theta_return']:.4g}"))
        res = res | {"summary": summary, "tables": tables, "figures": figures}
        return _generic_part(f"Policy search ({profile} profile)", res, out)

    run.__doc__ = f"Figures 5-8 and the method comparison on the {profile} profile."
    return run


def _profiles_side_by_side(course: dict, physical: dict) -> list[dict]:
    """One table of every configuration's final return on both profiles."""
    rows = []
    for key, c in course["configurations"].items():
        p = physical["configurations"].get(key)
        if p is None:
            continue
        cells = []
        for conf in (c, p):
            lo, hi = conf["final_ci95"]
            flag = " (diverged)" if conf["diverged"] else ""
            cells.append(f"{rp.fmt(float(conf['final_mean_return']))} "
                         f"[{rp.fmt(lo)}, {rp.fmt(hi)}]{flag}")
        rows.append([c["label"], *cells])
    setting = (f"course {course['trials']} x {course['iterations']}, physical "
               f"{physical['trials']} x {physical['iterations']} (trials x iterations, "
               f"{course['samples']} episodes each)")
    return [rp.heading("Policy search: course and physical profiles side by side", 2),
            rp.paragraph(f"Final mean return with its 95% interval; {setting}. The physical "
                         "profile adds gravity, real link inertia and a welded ball, so its "
                         "returns are not on the course's scale: compare rankings."),
            rp.table(["configuration", "course profile", "physical profile"], rows)]


def _throw_filmstrip(theta, profile: str, path: Path, caption: str) -> dict:
    """The best throw as a filmstrip: MuJoCo off-screen frames, or a schematic without GL."""
    from robolearn.throw import filmstrip
    from robolearn.throw.render import gl_backend

    backend = gl_backend()
    filmstrip(np.asarray(theta), profile, path, renderer="mujoco" if backend else "schematic")
    how = (f"MuJoCo off-screen render ({backend})" if backend else
           "schematic drawn from the MuJoCo rollout: no OpenGL backend here")
    return {"path": str(path), "caption": f"{caption}; frames at steps 1, 25, 50, 75, 100 ({how})."}


def part_exploration(out: Path, opt: Options) -> dict:
    """Step-based versus episode-based exploration at equal episode budgets."""
    from robolearn import exploration

    res = exploration.reproduce(out, quick=opt.quick)
    return _generic_part("Exploration: step-based versus episode-based", res, out)


def _generic_part(title: str, res: dict, out: Path) -> dict:
    """Turn a strand's ``reproduce`` result into report blocks.

    A strand returns ``figures`` (path + caption), optional ``blocks`` (report
    blocks it composed itself), ``tables`` (``{"title", "header", "rows"}``) and
    ``summary`` (a list of sentences); every other key is kept as numbers.
    """
    blocks: list[dict] = []
    for sentence in res.get("summary", []):
        blocks.append(rp.paragraph(sentence))
    blocks += res.get("blocks", [])
    for tab in res.get("tables", []):
        if tab.get("title"):
            blocks.append(rp.paragraph(f"**{tab['title']}**"))
        blocks.append(rp.table(tab["header"], tab["rows"]))
    blocks += _figure_blocks(res.get("figures", []), out)
    numbers = {k: v for k, v in res.items() if k not in ("figures", "blocks", "tables", "summary")}
    return {"title": title, "numbers": numbers, "blocks": blocks}


def _provides(module: str, attr: str = "reproduce") -> bool:
    try:
        return hasattr(importlib.import_module(module), attr)
    except ImportError:
        return False


def parts_for(opt: Options) -> list[tuple[str, Callable[[Path, Options], dict]]]:
    """The parts of a run, in report order."""
    parts = [("model_learning", part_model_learning, None),
             ("identification", part_identification, "robolearn.identification"),
             ("gridworld", part_gridworld, "robolearn.gridworld")]
    parts += [(f"policy_search_{p}", part_policy_search(p), "robolearn.policy_search")
              for p in opt.profiles]
    parts.append(("exploration", part_exploration, "robolearn.exploration"))
    return [(name, fn) for name, fn, module in parts if module is None or _provides(module)]


# --- caching and orchestration ------------------------------------------------------------


def _blocks_to_json(blocks: list[dict], base: Path) -> list[dict]:
    out = []
    for b in blocks:
        b = dict(b)
        if b["kind"] == "figure":
            b["path"] = str(Path(b["path"]).resolve().relative_to(base.resolve()))
        out.append(b)
    return out


def _blocks_from_json(blocks: list[dict], base: Path) -> list[dict]:
    return [dict(b, path=base / b["path"]) if b["kind"] == "figure" else b for b in blocks]


def _cached(part_dir: Path, key: dict) -> dict | None:
    path = part_dir / "part.json"
    if not path.is_file():
        return None
    try:
        saved = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None
    if saved.get("key") != to_jsonable(key):
        return None
    blocks = _blocks_from_json(saved["blocks"], part_dir.parent)
    if not all(Path(b["path"]).is_file() for b in blocks if b["kind"] == "figure"):
        return None
    return saved | {"blocks": blocks}


def provenance() -> dict:
    packages = {}
    for name in ("robolearn", "mujoco", "pin", "dm-control", "numpy", "scipy", "matplotlib",
                 "gymnasium", "scikit-learn", "cvxpy", "cma"):
        try:
            packages[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            packages[name] = None
    return {"python": platform.python_version(), "platform": platform.platform(),
            "packages": packages, "argv": sys.argv}


def reproduce(out: Path, opt: Options, *, log: Callable[[str], None] | None = None,
              only: tuple[str, ...] | None = None) -> dict:
    """Run (or reuse) every part, then write report.md, report.html and results.json.

    ``only`` restricts the run to the named parts (report order is kept).
    """
    # Every part gets an absolute directory: strands return the paths they wrote, and
    # those must not depend on the working directory (a relative ``out`` used to be
    # joined to itself: ``reproduce/model_learning/reproduce/model_learning/...``).
    out = output_dir(out, "out").absolute()
    log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    for p in opt.profiles:
        if p not in PROFILES:
            raise ParameterError("--profile", f"unknown profile {p!r} (choose {PROFILES})")
    if isinstance(opt.seed, bool) or not isinstance(opt.seed, int | np.integer) or opt.seed < 0:
        raise ParameterError("--seed", f"must be a non-negative integer, got {opt.seed!r}")
    parts = parts_for(opt)
    if only:
        names = [name for name, _ in parts]
        unknown = [p for p in only if p not in names]
        if unknown:
            raise ParameterError("--only", f"unknown part {unknown[0]!r} (choose from {', '.join(names)})")
        parts = [(name, fn) for name, fn in parts if name in only]
    out.mkdir(parents=True, exist_ok=True)
    results, timing, reused = {}, {}, []
    for i, (name, fn) in enumerate(parts, start=1):
        part_dir = out / name
        key = opt.key(name)
        cached = _cached(part_dir, key)
        if cached is not None:
            log(f"[{i}/{len(parts)}] {name}: reusing finished part")
            results[name], timing[name] = cached, cached["seconds"]
            reused.append(name)
            continue
        log(f"[{i}/{len(parts)}] {name} ...")
        t0 = time.perf_counter()
        res = fn(part_dir, opt)
        seconds = time.perf_counter() - t0
        res |= {"key": key, "seconds": seconds}
        write_json(part_dir / "part.json", res | {"blocks": _blocks_to_json(res["blocks"], out)})
        results[name], timing[name] = res, seconds
        log(f"[{i}/{len(parts)}] {name}: done in {seconds:.1f} s")

    blocks = [rp.heading("robolearn: the robot-learning exercise, reproduced", 1),
              rp.paragraph(
                  f"{'Quick run (reduced trials and iterations, see each part)' if opt.quick else 'Full run'}"
                  f", seed {opt.seed}, profiles: {', '.join(opt.profiles)}. Generated "
                  f"{time.strftime('%Y-%m-%d %H:%M')} by `robolearn reproduce`.")]
    for name, _ in parts:
        res = results[name]
        blocks.append(rp.heading(res["title"], 2))
        blocks += res["blocks"]
        blocks.append(rp.paragraph(f"_{name}: {timing[name]:.1f} s_"
                                   + (" (reused)" if name in reused else "")))
        if name == "policy_search_physical" and "policy_search_course" in results:
            blocks += _profiles_side_by_side(results["policy_search_course"]["numbers"],
                                             results[name]["numbers"])
    prov = provenance() | {"seed": opt.seed, "quick": opt.quick,
                           "wall_seconds": timing, "reused": reused}
    blocks.append(rp.heading("Provenance", 2))
    blocks.append(rp.table(["package", "version"], [[k, v] for k, v in prov["packages"].items()]))
    blocks.append(rp.table(["part", "wall time [s]"], [[k, float(v)] for k, v in timing.items()]))
    md, page = rp.write_report(blocks, out, "robolearn report")
    write_gallery(out, out / "gallery")
    summary = {"numbers": {k: r["numbers"] for k, r in results.items()}, "provenance": prov,
               "report": str(md), "html": str(page)}
    write_json(out / "results.json", summary)
    return summary


#: Figures of the README gallery (relative to a reproduce directory), with their captions.
GALLERY = (
    ("model_learning/course/spinbot_prediction_train.png",
     "Figure 1: measured vs predicted Spinbot torques (course data, sheet features)"),
    ("identification/excitation_study_spinbot.png",
     "Identification: random data vs optimised Fourier excitation"),
    ("gridworld/gridworld_world.png", "The course grid world"),
    ("gridworld/gridworld_fig2_finite_T15_deterministic.png", "Figure 2: T = 15, deterministic"),
    ("gridworld/gridworld_fig3_infinite_gamma0.8.png", "Figure 3: infinite horizon, gamma = 0.8"),
    ("gridworld/gridworld_fig4_finite_T15_stochastic.png", "Figure 4: T = 15, stochastic"),
    ("gridworld/gridworld_mesh_gamma0.8.png", "Mesh plot of V, gamma = 0.8"),
    ("gridworld/gridworld_horizon_sweep.png", "When the robot in (9,4) acts differently"),
    ("gridworld/gridworld_model_free_convergence.png", "Q-learning and TD(0) converge to V*"),
    ("policy_search_course/policy_search_course_fig5_no_baseline.png",
     "Figure 5: no baseline, alpha 0.1 (diverges)"),
    ("policy_search_course/policy_search_course_fig6_mean_baseline.png",
     "Figure 6: mean baseline, alpha 0.1"),
    ("policy_search_course/policy_search_course_fig7_learning_rates.png",
     "Figure 7: learning rates with the mean baseline"),
    ("policy_search_course/policy_search_course_fig8_learned_variance.png",
     "Figure 8: learned against fixed variance"),
    ("policy_search_course/policy_search_course_comparison.png",
     "Natural gradient, EM and CMA-ES against the best gradient run"),
    ("policy_search_course/best_throw_course.png", "The best throw"),
    ("exploration/exploration_learning_curves.png", "Step-based vs episode-based exploration"),
    ("exploration/exploration_gradient_variance.png",
     "Gradient variance: step-based vs episode-based"),
)


def write_gallery(out: Path, dest: Path, width: int = 640) -> list[tuple[Path, str]]:
    """Downscaled copies (PNG, ``width`` px wide) of the :data:`GALLERY` figures under ``dest``."""
    from PIL import Image

    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    written = []
    for rel, caption in GALLERY:
        src = Path(out) / rel
        if not src.is_file():
            continue
        with Image.open(src) as img:
            img = img.convert("RGB")
            height = round(img.height * width / img.width)
            small = img.resize((width, height), Image.LANCZOS)
            target = dest / src.name
            small.quantize(256).save(target, optimize=True)  # plots need few colours
        written.append((target, caption))
    return written


def total_figures(out: Path) -> int:
    """Number of PNG figures under ``out`` (for summaries)."""
    return sum(1 for _ in Path(out).rglob("*.png"))


def find_course_data(explicit: str | None) -> str | None:
    """The course data file: ``explicit`` if given, else the recording shipped in the package."""
    if explicit:
        path = Path(explicit)
        if not path.is_file():
            raise FileNotFoundError(2, "No such file or directory", str(path))
        return str(path.resolve())
    from robolearn.spinbot import course_data_path

    return str(course_data_path())


__all__ = ["Options", "find_course_data", "reproduce", "total_figures"]
