"""``robolearn reproduce``: every experiment of the exercise into one report.

The run is a list of parts, declared by the strands: each
``robolearn/<strand>/report.py`` has ``parts(options) -> list[PartSpec]`` (see
:mod:`robolearn.report`) naming its parts, their place in the report, their README
gallery figures and the comparisons between two parts; a part's ``run(out_dir,
options) -> Part`` writes its figures into ``DIR/<part>/`` and returns its blocks and
numbers. This module names no strand: it collects the declarations, runs and caches
the parts, and writes the report, the gallery and the provenance.

A part's ``part.json`` holds its cache key, blocks and numbers: a re-run with the
same ``--out`` reuses every part whose key matches the requested options and whose
figures still exist, so an interrupted run continues where it stopped.
``results.json`` holds what the options determine (the numbers, the options, the
package versions): the same seed gives the same file. Wall times go to
``timings.json``.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import logging
import pkgutil
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path

from robolearn import report as rp
from robolearn.errors import ParameterError
from robolearn.io import output_dir, read_json, to_jsonable, write_json
from robolearn.progress import ticker
from robolearn.report import Comparison, Options, Part, PartSpec

#: The progress lines (``[i/n] part ...``) go to this logger; the CLI shows them on stderr.
logger = logging.getLogger(__name__)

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


def parts_for(options: Options) -> list[PartSpec]:
    """The parts every strand declares (``robolearn/<strand>/report.py``, ``parts``), in report order."""
    root = Path(__file__).resolve().parent
    specs: list[PartSpec] = []
    for info in sorted(pkgutil.iter_modules([str(root)]), key=lambda m: m.name):
        if info.ispkg and (root / info.name / "report.py").is_file():
            specs += importlib.import_module(f"robolearn.{info.name}.report").parts(options)
    return sorted(specs, key=lambda spec: spec.order)


def _comparisons(parts: list[PartSpec], results: dict[str, dict]) -> list[Comparison]:
    """The declared comparisons whose two parts both ran."""
    return [c for spec in parts for c in spec.comparisons if all(p in results for p in c.parts)]


def _comparison_blocks(name: str, parts: list[PartSpec], results: dict[str, dict],
                       out: Path) -> list[dict]:
    """Blocks of the comparisons whose later part is ``name`` (placed after it)."""
    order = [spec.name for spec in parts]
    blocks = []
    for c in _comparisons(parts, results):
        if max(c.parts, key=order.index) == name:
            folder = out / c.name
            folder.mkdir(parents=True, exist_ok=True)
            first, second = c.parts
            blocks += c.blocks(results[first]["numbers"], results[second]["numbers"], folder,
                               out / first, out / second)
    return blocks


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
        saved = read_json(path)  # bounded: a crafted cache is recomputed, never an internal error
    except (OSError, ValueError):
        return None
    if saved.get("key") != to_jsonable(key):
        return None
    blocks = _blocks_from_json(saved["blocks"], part_dir.parent)
    if not all(Path(b["path"]).is_file() for b in blocks if b["kind"] == "figure"):
        return None
    return saved | {"blocks": blocks}


def provenance() -> dict:
    packages: dict[str, str | None] = {}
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

    ``only`` restricts the run to the named parts (report order is kept). The progress
    lines go to ``log``, by default the ``robolearn.reproduce`` logger (level INFO). Returns
    ``{"numbers", "options", "provenance", "timings", "files"}``.
    """
    # Every part gets an absolute directory: strands return the paths they wrote, and
    # those must not depend on the working directory (a relative ``out`` used to be
    # joined to itself: ``reproduce/<part>/reproduce/<part>/...``).
    out = output_dir(out, "out").absolute()
    log = log or logger.info
    with ticker("collecting the parts"):  # imports every strand's report module
        declared = parts_for(opt)
    parts = declared
    if only:
        names = [spec.name for spec in parts]
        unknown = [p for p in only if p not in names]
        if unknown:
            raise ParameterError("--only", f"unknown part {unknown[0]!r} (choose from {', '.join(names)})")
        parts = [spec for spec in parts if spec.name in only]
    out.mkdir(parents=True, exist_ok=True)
    results, timing, reused = {}, {}, []
    for i, spec in enumerate(parts, start=1):
        name = spec.name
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
        with ticker(f"[{i}/{len(parts)}] {name}"):  # alive between the part's own bars
            part = spec.run(part_dir, opt)
        seconds = time.perf_counter() - t0
        res = {"title": part.title, "numbers": to_jsonable(part.numbers), "blocks": part.blocks,
               "key": key, "seconds": seconds}
        write_json(part_dir / "part.json", res | {"blocks": _blocks_to_json(part.blocks, out)})
        results[name], timing[name] = res, seconds
        log(f"[{i}/{len(parts)}] {name}: done in {seconds:.1f} s")

    mode = "Quick run (reduced trials and iterations, see each part)" if opt.quick else "Full run"
    blocks = [rp.heading("robolearn: the robot-learning exercise, reproduced", 1),
              rp.paragraph(f"{mode}, seed {opt.seed}, profiles: {', '.join(opt.profiles or ())}. "
                           f"Generated {time.strftime('%Y-%m-%d %H:%M')} by `robolearn reproduce`.")]
    for spec in parts:
        name = spec.name
        res = results[name]
        blocks.append(rp.heading(res["title"], 2))
        blocks += res["blocks"]
        blocks.append(rp.paragraph(f"_Wall time of {name}: {timing[name]:.1f} s"
                                   + (" (reused from an earlier run)" if name in reused else "") + "._"))
        blocks += _comparison_blocks(name, parts, results, out)
    prov = provenance()
    blocks.append(rp.heading("Provenance", 2))
    blocks.append(rp.table(["package", "version"], [[k, v] for k, v in prov["packages"].items()]))
    blocks.append(rp.table(["part", "wall time [s]"], [[k, float(v)] for k, v in timing.items()]))
    md, page = rp.write_report(blocks, out, "robolearn report")
    write_gallery(out, out / "gallery", declared)
    numbers, part_times = {}, {}
    for name, res in results.items():
        numbers[name], part_times[name] = split_timings(res["numbers"])
    for c in _comparisons(parts, results):
        first, second = c.parts
        numbers[c.name] = to_jsonable(c.numbers(results[first]["numbers"], results[second]["numbers"]))
    options = {"quick": opt.quick, "seed": opt.seed, "profiles": list(opt.profiles or ()),
               "course_data": opt.course_data, "parts": [spec.name for spec in parts]}
    timings = {"wall_seconds": timing, "reused": reused, "parts": part_times, "argv": sys.argv,
               "date": time.strftime("%Y-%m-%d %H:%M:%S")}
    write_json(out / "results.json", {"options": options, "numbers": numbers, "provenance": prov})
    write_json(out / "timings.json", timings)
    files = [md, page, out / "results.json", out / "timings.json"]
    return {"numbers": numbers, "options": options, "provenance": prov, "timings": timings,
            "files": [str(f) for f in files]}


def write_gallery(out: Path, dest: Path, parts: list[PartSpec],
                  width: int = 640) -> list[tuple[Path, str]]:
    """Downscaled copies (PNG, ``width`` px wide) of the parts' gallery figures under ``dest``.

    ``parts`` are the declarations (:func:`parts_for`); a figure not (yet) under ``out``
    is skipped.
    """
    from PIL import Image

    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    written = []
    for name, rel, caption in [(spec.name, rel, cap) for spec in parts for rel, cap in spec.gallery]:
        src = Path(out) / name / rel
        if not src.is_file():
            continue
        with Image.open(src) as opened:
            img = opened.convert("RGB")
            height = round(img.height * width / img.width)
            small = img.resize((width, height), Image.Resampling.LANCZOS)
            target = dest / src.name
            small.quantize(256).save(target, optimize=True)  # plots need few colours
        written.append((target, caption))
    return written


__all__ = ["Options", "Part", "PartSpec", "parts_for", "reproduce", "write_gallery"]
