"""Excitation design study: parameter error and held-out nMSE against the number of samples.

Random point-to-point data versus an optimised Fourier-series excitation, with
measurement noise, for the Spinbot and the 2-link pendulum (pend2d). Writes, per
model, ``identification_study_<model>.png/.pdf`` and a JSON file with the table.

    python experiments/identification_study.py --out figures/identification [--quick]
"""

from __future__ import annotations

import argparse

from robolearn.identification.study import plot_study, sample_size_study
from robolearn.io import output_dir, write_json


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default="figures/identification", help="output folder")
    parser.add_argument("--models", nargs="+", default=["spinbot", "pend2d"], help="models to study")
    parser.add_argument("--quick", action="store_true", help="3 repeats, shorter optimisation")
    parser.add_argument("--seed", type=int, default=0, help="base seed (default 0)")
    args = parser.parse_args()
    out = output_dir(args.out)
    opts = {"n_starts": 1, "max_iter": 40} if args.quick else {"n_starts": 3, "max_iter": 100}
    repeats = 3 if args.quick else 10
    for model in args.models:
        res = sample_size_study(model, repeats=repeats, seed=args.seed, excitation_options=opts)
        paths = plot_study(res, out, f"identification_study_{model}")
        table = res.table()
        write_json(out / f"identification_study_{model}.json",
                   res.to_dict() | {"table": table, "files": [str(p) for p in paths]})
        print(table["title"])
        print("  " + " | ".join(table["header"]))
        for row in table["rows"]:
            print("  " + " | ".join(f"{v:.4g}" for v in row))
        for p in paths:
            print(f"wrote {p}")


if __name__ == "__main__":
    main()
