"""``robolearn reproduce``: every experiment of the exercise into one report.

The run is a list of parts (model learning, identification, grid world, policy
search per profile, exploration strategies); each strand's ``report.part(out_dir,
options) -> Part`` (see :mod:`robolearn.report`) writes its figures into
``DIR/<part>/`` and returns its blocks and numbers. This module keeps only the
part list, the caching, the README gallery and the provenance.

A part's ``part.json`` holds its cache key, blocks and numbers: a re-run with the
same ``--out`` reuses every part whose key matches the requested options and whose
figures still exist, so an interrupted run continues where it stopped.
``results.json`` holds what the options determine (the numbers, the options, the
package versions): the same seed gives the same file. Wall times go to
``timings.json``.
"""

from __future__ import annotations

import importlib.metadata
import json
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path

from robolearn import report as rp
from robolearn.errors import ParameterError
from robolearn.io import output_dir, to_jsonable, write_json
from robolearn.report import Options, Part

PROFILES = ("course", "physical")
#: Keys of a part's numbers that hold wall times (kept out of results.json).
TIMING_KEYS = frozenset({"seconds", "wall_seconds"})

PartFunction = Callable[[Path, Options], Part]


def _version() -> str:
    from robolearn import __version__

    return __version__


def cache_key(options: Options, part: str) -> dict:
    """What a finished part must match to be reused.

    The profiles are not part of it: a policy-search part is named after its profile, and
    no other part depends on them (``--profile course`` after a run of both reuses the
    course part).
    """
    return {"part": part, "quick": options.quick,
            "course_data": options.course_data, "seed": options.seed, "version": _version()}


def _strand(module: str, **kwargs) -> PartFunction:
    """``robolearn.<module>.report.part``, imported when the part runs."""
    def run(out: Path, options: Options) -> Part:
        mod = importlib.import_module(f"robolearn.{module}.report")
        return mod.part(out, options, **kwargs)

    run.__name__ = f"{module}.report.part"
    return run


def parts_for(options: Options) -> list[tuple[str, PartFunction]]:
    """The parts of a run, in report order."""
    parts = [("model_learning", _strand("spinbot")),
             ("identification", _strand("identification")),
             ("gridworld", _strand("gridworld"))]
    parts += [(f"policy_search_{p}", _strand("policy_search", profile=p)) for p in options.profiles]
    parts.append(("exploration", _strand("exploration")))
    return parts


#: The folder of the blocks that compare two parts (figures they draw).
COMPARE_DIR = "policy_search_profiles"


def _cross_part_blocks(name: str, results: dict[str, dict], out: Path) -> list[dict]:
    """Blocks that compare two parts, placed after the second one (drawn from their saved runs)."""
    if name == "policy_search_physical" and "policy_search_course" in results:
        from robolearn.policy_search.report import profiles_side_by_side

        folder = out / COMPARE_DIR
        folder.mkdir(parents=True, exist_ok=True)
        return profiles_side_by_side(results["policy_search_course"]["numbers"], results[name]["numbers"],
                                     folder, out / "policy_search_course", out / name)
    return []


def _cross_part_numbers(results: dict[str, dict]) -> dict[str, dict]:
    """The numbers of the cross-part comparisons (for ``results.json``)."""
    if "policy_search_course" in results and "policy_search_physical" in results:
        from robolearn.policy_search.report import profile_comparison

        return {COMPARE_DIR: to_jsonable(profile_comparison(results["policy_search_course"]["numbers"],
                                                            results["policy_search_physical"]["numbers"]))}
    return {}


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
            "packages": packages}


def split_timings(numbers):
    """``(numbers without wall times, the wall times)``: nested dicts, keys in :data:`TIMING_KEYS`."""
    if isinstance(numbers, dict):
        kept, times = {}, {}
        for k, v in numbers.items():
            if k in TIMING_KEYS:
                times[k] = v
                continue
            kept[k], t = split_timings(v)
            if t:
                times[k] = t
        return kept, times
    if isinstance(numbers, list):
        pairs = [split_timings(v) for v in numbers]
        times = {str(i): t for i, (_, t) in enumerate(pairs) if t}
        return [k for k, _ in pairs], times
    return numbers, {}


def reproduce(out: str | Path, opt: Options, *, log: Callable[[str], None] | None = None,
              only: tuple[str, ...] | None = None) -> dict:
    """Run (or reuse) every part, then write report.md, report.html, results.json, timings.json.

    ``only`` restricts the run to the named parts (report order is kept). Returns
    ``{"numbers", "options", "provenance", "timings", "files"}``.
    """
    # Every part gets an absolute directory: strands return the paths they wrote, and
    # those must not depend on the working directory (a relative ``out`` used to be
    # joined to itself: ``reproduce/model_learning/reproduce/model_learning/...``).
    out = output_dir(out, "out").absolute()
    log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    for p in opt.profiles:
        if p not in PROFILES:
            raise ParameterError("--profile", f"unknown profile {p!r} (choose {PROFILES})")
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
        key = cache_key(opt, name)
        cached = _cached(part_dir, key)
        if cached is not None:
            log(f"[{i}/{len(parts)}] {name}: reusing finished part")
            results[name], timing[name] = cached, cached["seconds"]
            reused.append(name)
            continue
        log(f"[{i}/{len(parts)}] {name} ...")
        t0 = time.perf_counter()
        part = fn(part_dir, opt)
        seconds = time.perf_counter() - t0
        res = {"title": part.title, "numbers": to_jsonable(part.numbers), "blocks": part.blocks,
               "key": key, "seconds": seconds}
        write_json(part_dir / "part.json", res | {"blocks": _blocks_to_json(part.blocks, out)})
        results[name], timing[name] = res, seconds
        log(f"[{i}/{len(parts)}] {name}: done in {seconds:.1f} s")

    mode = "Quick run (reduced trials and iterations, see each part)" if opt.quick else "Full run"
    blocks = [rp.heading("robolearn: the robot-learning exercise, reproduced", 1),
              rp.paragraph(f"{mode}, seed {opt.seed}, profiles: {', '.join(opt.profiles)}. "
                           f"Generated {time.strftime('%Y-%m-%d %H:%M')} by `robolearn reproduce`.")]
    for name, _ in parts:
        res = results[name]
        blocks.append(rp.heading(res["title"], 2))
        blocks += res["blocks"]
        blocks.append(rp.paragraph(f"_{name}: {timing[name]:.1f} s_"
                                   + (" (reused)" if name in reused else "")))
        blocks += _cross_part_blocks(name, results, out)
    prov = provenance()
    blocks.append(rp.heading("Provenance", 2))
    blocks.append(rp.table(["package", "version"], [[k, v] for k, v in prov["packages"].items()]))
    blocks.append(rp.table(["part", "wall time [s]"], [[k, float(v)] for k, v in timing.items()]))
    md, page = rp.write_report(blocks, out, "robolearn report")
    write_gallery(out, out / "gallery")
    numbers, part_times = {}, {}
    for name, res in results.items():
        numbers[name], part_times[name] = split_timings(res["numbers"])
    numbers |= _cross_part_numbers(results)
    options = {"quick": opt.quick, "seed": opt.seed, "profiles": list(opt.profiles),
               "course_data": opt.course_data, "parts": [name for name, _ in parts]}
    timings = {"wall_seconds": timing, "reused": reused, "parts": part_times, "argv": sys.argv,
               "date": time.strftime("%Y-%m-%d %H:%M:%S")}
    write_json(out / "results.json", {"options": options, "numbers": numbers, "provenance": prov})
    write_json(out / "timings.json", timings)
    files = [md, page, out / "results.json", out / "timings.json"]
    return {"numbers": numbers, "options": options, "provenance": prov, "timings": timings,
            "files": [str(f) for f in files]}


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
     "Figure 5: no baseline, alpha 0.1"),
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


def find_course_data(explicit: str | None) -> str | None:
    """The course data file: ``explicit`` if given, else the recording shipped in the package."""
    if explicit:
        path = Path(explicit)
        if not path.is_file():
            raise FileNotFoundError(2, "No such file or directory", str(path))
        return str(path.resolve())
    from robolearn.spinbot import course_data_path

    return str(course_data_path())


__all__ = ["GALLERY", "Options", "Part", "find_course_data", "parts_for", "reproduce", "write_gallery"]
