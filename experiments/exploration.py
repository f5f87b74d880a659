"""Step-based versus episode-based exploration on the throwing task (issue 7).

Usage::

    python experiments/exploration.py --out DIR [--quick] [--seed S]

Writes ``DIR/exploration_learning_curves.{png,pdf}``,
``DIR/exploration_gradient_variance.{png,pdf}`` and ``DIR/exploration.json``
(tables, summary sentences and all numbers), and prints the summary.
A thin wrapper over :func:`robolearn.exploration.reproduce`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from robolearn.exploration import reproduce
from robolearn.io import write_json


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="output directory")
    parser.add_argument("--quick", action="store_true", help="reduced setting (~20 s)")
    parser.add_argument("--seed", type=int, default=0, help="base seed (default 0)")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    res = reproduce(args.out, args.quick, seed=args.seed)
    write_json(args.out / "exploration.json", res)
    for sentence in res["summary"]:
        print(sentence)
    print(f"wrote {', '.join(f['path'] for f in res['figures'])} and {args.out / 'exploration.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
