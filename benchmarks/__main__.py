"""Run every benchmark, print one table, write ``benchmarks/results.json``."""

from __future__ import annotations

import argparse
import importlib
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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__)
    parser.add_argument("--quick", action="store_true", help="smaller sizes, for a smoke run")
    parser.add_argument("--only", action="append", default=[], metavar="NAME",
                        help="run only bench_NAME (repeatable)")
    parser.add_argument("--out", type=Path, default=HERE / "results.json")
    args = parser.parse_args(argv)
    names = sorted(p.stem for p in HERE.glob("bench_*.py"))
    if args.only:
        names = [n for n in names if n.removeprefix("bench_") in args.only or n in args.only]
    rows, timings = [], {}
    for name in names:
        module = importlib.import_module(f"benchmarks.{name}")
        print(f"running {name} ...", file=sys.stderr, flush=True)
        t0 = time.perf_counter()
        rows += module.run(quick=args.quick)
        timings[name] = time.perf_counter() - t0
    table = format_table(rows)
    print(table)
    write_json(args.out, {"machine": machine(), "quick": args.quick, "rows": rows,
                          "wall_seconds": timings, "table": table,
                          "date": time.strftime("%Y-%m-%d")})
    print(f"\nwrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
