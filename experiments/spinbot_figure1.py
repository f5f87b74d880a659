"""Reproduce the course's Figure 1: measured vs predicted Spinbot torques.

Fits theta = [m1+m2, m2, g(m1+m2)] by least squares on the course recording
(shipped as ``robolearn/data/spinbotdata.txt``) and on a simulated data set
of the same layout, and writes the measured-versus-predicted and residual
figures (PNG and PDF) for the training part and the held-out last 30%.

    python experiments/spinbot_figure1.py --out figures/spinbot

A thin wrapper over :func:`robolearn.spinbot.report.part`.
"""

from __future__ import annotations

import argparse
import json

from robolearn.io import output_dir, to_jsonable
from robolearn.report import Options
from robolearn.spinbot.report import find_course_data, part


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default="figures/spinbot", help="output folder")
    parser.add_argument("--course-data", help="course recording (default: the copy shipped with robolearn)")
    parser.add_argument("--quick", action="store_true", help="1000 instead of 5000 samples")
    parser.add_argument("--seed", type=int, default=0, help="base seed (default 0)")
    args = parser.parse_args()
    out = output_dir(args.out)
    opt = Options(quick=args.quick, course_data=find_course_data(args.course_data), seed=args.seed)
    result = part(out.absolute(), opt)
    for path in result.figures:
        print(f"wrote {path}")
    summary = {k: {p: v[p] for p in ("m1", "m2", "g", "nmse", "plausible")}
               for k, v in result.numbers.items()}
    print(json.dumps(to_jsonable(summary), indent=2))


if __name__ == "__main__":
    main()
