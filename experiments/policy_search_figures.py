"""Reproduce the course's policy-search Figures 5-8, the method comparison and every method.

    python experiments/policy_search_figures.py --out figures/policy_search [--quick]
        [--profiles course physical]

Writes ``policy_search_<profile>_<figure>.png/.pdf`` for each profile, side-by-side
``policy_search_profiles_<figure>.png/.pdf`` figures when both profiles run, and
``policy_search_results.json`` with the numbers (see
:func:`robolearn.policy_search.report.run_figures`).
"""

from __future__ import annotations

import argparse

from robolearn.io import output_dir, write_json
from robolearn.policy_search.experiments import COMPARISON, COURSE_SET, COURSE_VARIANTS, LAB_METHODS
from robolearn.policy_search.plots import plot_side_by_side
from robolearn.policy_search.report import FIGURES, run_figures
from robolearn.policy_search.rundir import load_run


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--out", required=True, help="output folder")
    ap.add_argument("--quick", action="store_true", help="reduced trials and iterations")
    ap.add_argument("--profiles", nargs="+", default=["course", "physical"],
                    choices=["course", "physical"])
    ap.add_argument("--seed", type=int, default=0, help="run seed of every configuration (default 0)")
    args = ap.parse_args()
    out = output_dir(args.out)
    results = {p: run_figures(out, args.quick, p, seed=args.seed) for p in args.profiles}
    files = [f[k] for r in results.values() for f in r.pop("figures") for k in ("path", "pdf")]
    if len(args.profiles) > 1:
        table = COURSE_SET | COURSE_VARIANTS | COMPARISON | LAB_METHODS
        mode = "quick" if args.quick else "full"
        for key, title, members in FIGURES:
            panels = []
            for p in args.profiles:
                series = []
                for m in members:
                    name = "fig7_mean_baseline_a0.4" if m == "fig8_fixed_sigma_a0.4" else m
                    run = load_run(out / "runs" / mode / f"seed{args.seed}" / p / name)
                    series.append((table[m][0], run["arrays"]["mean_returns"]))
                panels.append((f"profile {p}", series))
            png, pdf = plot_side_by_side(panels, out / f"policy_search_profiles_{key}.png",
                                         title=title, symlog=True)
            files += [str(png), str(pdf)]
            print(png)
    write_json(out / "policy_search_results.json", results | {"files": files})
    for p in args.profiles:
        for name, c in results[p]["configurations"].items():
            lo, hi = c["final_ci95"]
            print(f"{p:9s} {name:26s} {c['final_mean_return']:12.5g}  [{lo:.5g}, {hi:.5g}]"
                  f"  diverged={c['diverged']}")


if __name__ == "__main__":
    main()
