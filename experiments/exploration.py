"""Step-based versus episode-based exploration on the throwing task.

Usage::

    python experiments/exploration.py --out DIR [--quick] [--seed S]

Writes ``DIR/exploration_learning_curves.{png,pdf}``,
``DIR/exploration_gradient_variance.{png,pdf}`` and ``DIR/exploration.json``
(tables, summary sentences, all numbers and the written ``files``), and prints
the summary. A thin wrapper over :func:`robolearn.exploration.report.report`.
"""

from __future__ import annotations

import argparse

from robolearn.exploration.compare import run_comparison
from robolearn.exploration.report import report
from robolearn.io import output_dir, write_json


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, help="output folder")
    parser.add_argument("--quick", action="store_true", help="reduced setting (~20 s)")
    parser.add_argument("--seed", type=int, default=0, help="base seed (default 0)")
    args = parser.parse_args(argv)
    out = output_dir(args.out)
    res = report(run_comparison(quick=args.quick, seed=args.seed), out)
    files = [f["path"] for f in res["figures"]] + [str(out / "exploration.json")]
    write_json(out / "exploration.json", res | {"files": files})
    for sentence in res["summary"]:
        print(sentence)
    print(f"wrote {', '.join(files)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
