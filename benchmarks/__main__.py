"""Run every benchmark, print one table, write ``benchmarks/results.json``.

``--only NAME`` re-runs some benchmarks and merges their rows into the existing
table (the other benchmarks' rows are kept), so a partial run never replaces the
committed full table. ``--only NAME:PART`` runs one part of a module that lists its
``PARTS`` (``identification:excitation``); its rows replace the module's rows of the
same benchmark names, and the module's recorded wall time stays that of its full run.
``--quick`` results go to ``benchmarks/results-quick.json`` unless ``--out`` says
otherwise: smoke-run sizes are not the reference numbers.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import platform
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from robolearn.io import write_json  # noqa: E402


def machine() -> dict:
    import mujoco
    import numpy as np

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "mujoco": mujoco.__version__,
        "platform": platform.platform(),
    }


def format_table(rows: list[dict]) -> str:
    header = ("benchmark", "case", "value", "unit", "ratio", "baseline", "target")
    cells = [header]
    for r in rows:
        ratio = r.get("ratio")
        cells.append((
            r["benchmark"], r["case"], f"{r['value']:.4g}", r["unit"],
            "" if ratio is None else f"{ratio:.3g}x", r.get("baseline", ""), r.get("target", ""),
        ))
    widths = [max(len(str(c[i])) for c in cells) for i in range(len(header))]
    lines = ["| " + " | ".join(str(c[i]).ljust(widths[i]) for i in range(len(header))) + " |"
             for c in cells]
    lines.insert(1, "|" + "|".join("-" * (w + 2) for w in widths) + "|")
    return "\n".join(lines)


def merge(previous: dict | None, rows: list[dict], timings: dict,
          partial: frozenset[str] = frozenset()) -> tuple[list[dict], dict]:
    """Rows and timings of ``previous`` with those of the re-run benchmark modules replaced.

    A row carries the module that produced it (``"module"``); a row of an older file
    without one belongs to a re-run module when that module produced its benchmark name.
    Of a module in ``partial`` (some of its parts re-run, no entry in ``timings``) only
    the rows whose benchmark names the new rows carry are replaced.
    """
    if not previous:
        return rows, timings
    rerun = set(timings)
    names = {r["benchmark"] for r in rows}
    part_names = {(r.get("module"), r["benchmark"]) for r in rows if r.get("module") in partial}

    def replaced(r: dict) -> bool:
        module = r.get("module")
        if module in partial:
            return (module, r["benchmark"]) in part_names
        return module in rerun if module else r["benchmark"] in names

    kept = [r for r in previous.get("rows", []) if not replaced(r)]
    order = list(previous.get("wall_seconds", {}))
    merged = kept + rows
    rank = {m: i for i, m in enumerate(order + sorted((rerun | set(partial)) - set(order)))}
    merged.sort(key=lambda r: rank.get(r.get("module", ""), -1))  # stable: keeps each module's order
    return merged, {**previous.get("wall_seconds", {}), **timings}


def reruns(previous: dict, updated: list[str], date: str, machine: dict) -> list[dict]:
    """The partial re-runs a merged table records, each with its date and machine.

    A re-run module (``bench_x``) or part (``bench_x:part``) leaves the older entries that
    named it (a whole module also covers its parts), so every row is credited to the run
    that produced it; entries left with nothing are dropped.
    """
    def covered(name: str) -> bool:
        return any(name == u or name.startswith(u + ":") for u in updated)

    old = previous.get("reruns")
    if old is None and previous.get("updated"):  # the single re-run an older table records
        old = [{"modules": previous["updated"], "date": previous.get("updated_date", "?"),
                "machine": previous.get("updated_machine", {})}]
    kept = []
    for entry in old or []:
        left = [m for m in entry.get("modules", []) if not covered(m)]
        if left:
            kept.append(entry | {"modules": left})
    last = kept[-1] if kept else None
    if last is not None and last.get("date") == date and last.get("machine") == machine:
        last["modules"] = sorted(set(last["modules"]) | set(updated))
        return kept
    return [*kept, {"modules": sorted(updated), "date": date, "machine": machine}]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__)
    parser.add_argument("--quick", action="store_true", help="smaller sizes, for a smoke run")
    parser.add_argument("--only", action="append", default=[], metavar="NAME[:PART]",
                        help="run only bench_NAME, or only its part PART (repeatable)")
    parser.add_argument("--out", type=Path, default=None,
                        help="result file (default: benchmarks/results.json, or "
                             "benchmarks/results-quick.json with --quick)")
    args = parser.parse_args(argv)
    if args.out is None:
        args.out = HERE / ("results-quick.json" if args.quick else "results.json")
    names = sorted(p.stem for p in HERE.glob("bench_*.py"))
    parts: dict[str, list[str] | None] = {}  # module -> the parts asked for (None: all of it)
    if args.only:
        known = {n.removeprefix("bench_") for n in names}
        for item in args.only:
            short, _, part = item.partition(":")
            short = short.removeprefix("bench_")
            if short not in known:
                parser.error(f"--only: unknown benchmark {short!r} (choose from {', '.join(sorted(known))})")
            name = f"bench_{short}"
            if not part or parts.get(name, []) is None:
                parts[name] = None
                continue
            listed = getattr(importlib.import_module(f"benchmarks.{name}"), "PARTS", ())
            if part not in listed:
                parser.error(f"--only {item}: {name} has no part {part!r}"
                             + (f" (choose from {', '.join(listed)})" if listed else " (it has no parts)"))
            parts[name] = [*parts.get(name, []), part]
        names = [n for n in names if n in parts]
    rows, timings, updated = [], {}, []
    for name in names:
        module = importlib.import_module(f"benchmarks.{name}")
        chosen = parts.get(name)
        print(f"running {name}{'' if chosen is None else ' (' + ', '.join(chosen) + ')'} ...",
              file=sys.stderr, flush=True)
        t0 = time.perf_counter()
        kwargs = {} if chosen is None else {"parts": chosen}
        rows += [r | {"module": name} for r in module.run(quick=args.quick, **kwargs)]
        if chosen is None:
            timings[name] = time.perf_counter() - t0
            updated.append(name)
        else:
            updated += [f"{name}:{p}" for p in chosen]
    partial = frozenset(n for n in names if parts.get(n) is not None)
    print(format_table(rows))
    result = {"machine": machine(), "quick": args.quick, "rows": rows, "wall_seconds": timings,
              "date": time.strftime("%Y-%m-%d")}
    previous = None
    if args.only and args.out.is_file():
        try:
            previous = json.loads(args.out.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            previous = None
        if previous is not None and previous.get("quick") != args.quick:
            parser.error(f"--out {args.out}: holds a {'quick' if previous.get('quick') else 'full'} "
                         f"table; a {'quick' if args.quick else 'full'} partial run cannot be merged "
                         "into it (give another --out)")
    if previous is not None:
        merged, all_timings = merge(previous, rows, timings, partial)
        # the table's machine stays that of the rows kept; the re-run's is recorded beside it
        result |= {"rows": merged, "wall_seconds": all_timings,
                   "machine": previous.get("machine", result["machine"]),
                   "date": previous.get("date", result["date"]),
                   "reruns": reruns(previous, updated, result["date"], result["machine"])}
    result["table"] = format_table(result["rows"])
    write_json(args.out, result)
    how = f"merged {', '.join(sorted(updated))} into" if previous is not None else "wrote"
    print(f"\n{how} {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
