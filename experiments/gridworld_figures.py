"""Reproduce the course's grid-world Figures 2-4 (plus world, mesh, horizon sweep, model-free).

    python experiments/gridworld_figures.py --out figures/gridworld [--quick]

Writes PNG + PDF per figure and ``gridworld_summary.json`` with the key numbers.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from robolearn.gridworld import reproduce
from robolearn.io import write_json


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("figures/gridworld"))
    parser.add_argument("--quick", action="store_true", help="shorter learning runs")
    args = parser.parse_args()
    summary = reproduce(args.out, quick=args.quick)
    write_json(args.out / "gridworld_summary.json", summary)
    for fig in summary["figures"]:
        print(f"{fig['path']}: {fig['caption']}")
    print(summary["answers"])


if __name__ == "__main__":
    main()
