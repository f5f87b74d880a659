"""Reproduce the course's grid-world Figures 2-4 (plus world, mesh, horizon sweep, model-free).

    python experiments/gridworld_figures.py --out figures/gridworld [--quick] [--seed S]

Writes PNG + PDF per figure and ``gridworld_summary.json`` with the key numbers
(the written files under ``files``). A thin wrapper over
:func:`robolearn.gridworld.report.course_results`.
"""

from __future__ import annotations

import argparse

from robolearn.gridworld.report import course_results
from robolearn.io import output_dir, write_json


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="figures/gridworld", help="output folder")
    parser.add_argument("--quick", action="store_true", help="shorter learning runs")
    parser.add_argument("--seed", type=int, default=0, help="seed of the Monte Carlo and learning runs")
    args = parser.parse_args()
    out = output_dir(args.out)
    summary = course_results(out, quick=args.quick, seed=args.seed)
    figures = summary.pop("figures")
    files = [f[k] for f in figures for k in ("path", "pdf")]
    write_json(out / "gridworld_summary.json", summary | {"files": files})
    for fig in figures:
        print(f"{fig['path']}: {fig['caption']}")
    print(summary["answers"])


if __name__ == "__main__":
    main()
