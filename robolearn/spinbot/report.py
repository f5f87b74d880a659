"""The model-learning part of the report: the sheet's least squares on course and simulated data."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from robolearn import report as rp
from robolearn.report import Options, Part
from robolearn.settings import Settings
from robolearn.spinbot.model import TRUTH

__all__ = ["SETTINGS", "TITLE", "find_course_data", "part", "parts"]

TITLE = "Model learning: the sheet's features"
#: Samples of each simulated data set.
SETTINGS = Settings(quick={"samples": 1000}, full={"samples": 5000})


def _nmse(values) -> str:
    """nMSE per joint for prose: ``u1 / u2 / u3``."""
    return " / ".join(f"{float(v):.3g}" for v in values)


def part(out_dir: Path, options: Options) -> Part:
    """Fit theta = [m1+m2, m2, g(m1+m2)] on the course recording and on simulated data.

    Simulated sets (noise-free, noisy, encoders only, friction) use seeds
    ``options.seed + i``; Figure 1 (measured vs predicted, training and held-out
    last 30%) is drawn for the course data and the noisy simulation.
    """
    from robolearn.simulate import Noise, SimulationConfig
    from robolearn.spinbot import load_dataset, simulate_spinbot
    from robolearn.spinbot.evaluate import evaluate
    from robolearn.spinbot.sheet import fit_sheet_model

    out_dir = Path(out_dir)
    n = SETTINGS.pick(options.quick)["samples"]
    cases = {
        "noise-free": {},
        "noisy": {"noise": Noise(q=1e-4, dq=1e-3, ddq=0.05, u=0.2)},
        "encoders only (Savitzky-Golay dq, ddq)": {"noise": Noise(q=1e-5, u=0.2),
                                                    "estimate_derivatives": True},
        "friction": {"viscous": 1.0, "coulomb": 0.5, "noise": Noise(u=0.2)},
    }
    sets = {}
    if options.course_data:
        sets["course data"] = load_dataset(options.course_data)
    for i, (name, kwargs) in enumerate(cases.items()):
        sets[f"simulated, {name}"] = simulate_spinbot(SimulationConfig(n, seed=options.seed + i, **kwargs))
    rows: list[list[Any]] = []
    numbers: dict[str, Any] = {}
    blocks: list[Any] = []
    for name, ds in sets.items():
        fit = fit_sheet_model(ds)
        ci = fit.confidence_intervals()
        phys = fit.physical_
        numbers[name] = fit.to_dict() | {"samples": ds.n_samples}
        rows.append([name, ds.n_samples]
                    + [f"{phys[k]:.4f} [{ci[k][0]:.3f}, {ci[k][1]:.3f}]"  # type: ignore[index]
                       if ci[k] is not None
                       else f"{phys[k]:.4f} [no interval]" for k in ("m1", "m2", "g")]
                    + [float(v) for v in fit.nmse_] + ["yes" if fit.plausible_ else "**no**"])
    blocks.append(rp.paragraph(
        "Least squares with the sheet's features, theta = [m1+m2, m2, g(m1+m2)]; simulated "
        f"data from the MuJoCo Spinbot (true m1 = {TRUTH['m1']}, m2 = {TRUTH['m2']}, "
        f"g = {TRUTH['g']}) tracking random minimum-jerk movements with PD + gravity "
        f"compensation at 500 Hz ({n} samples each, seeds {options.seed}..{options.seed + 3}). "
        "Intervals: 95%, normal approximation with a heteroscedasticity-consistent covariance "
        "(delta method for m1 and g)."))
    blocks.append(rp.table(["data", "N", "m1 [kg]", "m2 [kg]", "g [m/s^2]", "nMSE u1", "nMSE u2",
                            "nMSE u3", "plausible"], rows))
    if "course data" in numbers:
        c = numbers["course data"]
        # The fit's warnings say what is wrong (a negative m1, ...); the verdict is only
        # written out where no warning gives it.
        verdict = "" if c["warnings"] else (" (plausible)" if c["plausible"] else " (implausible)")
        text = (f"On the course recording theta = [{c['theta'][0]:.4f}, {c['theta'][1]:.4f}, "
                f"{c['theta'][2]:.4f}], i.e. m1 = {c['m1']:.3f} kg, m2 = {c['m2']:.3f} kg and "
                f"g = {c['g']:.3f} m/s^2{verdict}.")
        if c["warnings"]:
            text += " The fit warns: " + "; ".join(w.rstrip(".") for w in c["warnings"]) + "."
        blocks.append(rp.paragraph(text))
    figures = []
    for name, ds in sets.items():
        if name not in ("course data", "simulated, noisy"):
            continue
        split = int(0.7 * ds.n_samples)
        train, test = ds.subset(slice(0, split)), ds.subset(slice(split, None))
        if train.rate is None:  # the course file has no rate; it was recorded at 500 Hz
            from robolearn.dataset import TorqueDataset

            train, test = (TorqueDataset(d.q, d.dq, d.ddq, d.u, 500.0, d.joint_names, d.units)
                           for d in (train, test))
        sub = out_dir / ("course" if name == "course data" else "simulated")
        res = evaluate(train, test, fit_sheet_model(train), sub, test_start=split, residuals=("test",))
        numbers[name]["nmse_heldout"] = res["nmse_test"]
        numbers[name]["nmse_train_split"] = res["nmse_train"]
        png = [p for p in res["figures"] if p.suffix == ".png"]  # train, test, test residuals
        n_all = ds.n_samples
        fit_on = (f"fitted on the first {split} of the {n_all} samples (the table above fits all "
                  f"{n_all}: nMSE {_nmse(numbers[name]['nmse'])} there)")
        figures += [
            (png[0], f"Figure 1 ({name}): measured vs predicted u1, u2, u3 on the {split} training "
                     f"samples, {fit_on}; nMSE {_nmse(res['nmse_train'])}."),
            (png[1], f"Figure 1 ({name}): measured vs predicted on the held-out samples "
                     f"{split + 1}-{n_all} (the last 30%, time continuing the training part's) by the "
                     f"same fit; nMSE {_nmse(res['nmse_test'])}."),
            (png[2], f"Residuals u - û on the held-out samples {split + 1}-{n_all} ({name}), "
                     "same fit."),
        ]
    blocks += rp.figures(figures, base=out_dir)
    return Part(TITLE, blocks, numbers)


def parts(options: Options) -> list[rp.PartSpec]:
    """This strand's report part, its place and its gallery figure."""
    return [rp.PartSpec("model_learning", part, order=10, gallery=(
        ("course/spinbot_prediction_train.png",
         "Figure 1: measured vs predicted Spinbot torques (course data, sheet features)"),))]


def find_course_data(explicit: str | None) -> str:
    """The course data file: ``explicit`` if given, else the recording shipped in the package."""
    if explicit:
        path = Path(explicit)
        if not path.is_file():
            raise FileNotFoundError(2, "No such file or directory", str(path))
        return str(path.resolve())
    from robolearn.spinbot import course_data_path

    return str(course_data_path())
