"""The identification part of the report: every estimator on course and simulated data."""

from __future__ import annotations

import time
import warnings
from pathlib import Path

import numpy as np

from robolearn.dataset import TorqueDataset
from robolearn.identification.base import IdentifiabilityWarning
from robolearn.identification.hybrid import HybridGP
from robolearn.identification.least_squares import OLS, WLS
from robolearn.identification.metrics import nmse
from robolearn.identification.physical import PhysicalLS
from robolearn.identification.study import STUDY_NOISE, plot_study, sample_size_study
from robolearn.report import Options, Part, PartSpec
from robolearn.settings import Settings
from robolearn.simulate import Noise, SimulationConfig
from robolearn.spinbot import model as spinbot

__all__ = [
    "M1", "M2", "METHODS", "SETTINGS", "TITLE", "Z95", "identify_all", "part", "parts",
    "sheet_structure",
]

TITLE = "Model learning: regressor identification"

Z95 = 1.959963984540054
M1, M2 = "m_carriage + m_turntable", "m_arm"
METHODS = ("sheet", "ols", "wls", "physical", "hybrid")
#: Training samples per simulated set, the hybrid GP's size, and the excitation study's
#: sample counts, repeats and optimiser budget (the Spinbot study keeps the 5 harmonics of
#: 0.5 Hz it was designed with; the arms' default is 10 of 0.25 Hz).
SETTINGS = Settings(
    quick={"samples": 1000, "hybrid": {"n_subset": 150, "n_inducing": 200},
           "study_counts": (250, 500, 1000, 2000), "study_repeats": 2,
           "excitation": {"n_starts": 1, "max_iter": 30, "harmonics": 5, "frequency": 0.5}},
    full={"samples": 5000, "hybrid": {"n_subset": 300, "n_inducing": 500},
          "study_counts": (250, 500, 1000, 2000, 5000), "study_repeats": 4,
          "excitation": {"n_starts": 2, "max_iter": 80, "harmonics": 5,
                         "frequency": 0.5}})


def sheet_structure() -> dict[str, float]:
    """The sheet's point-mass Spinbot as ``fixed`` parameters: every moment and inertia 0,
    the turntable massless; only m_carriage (m1) and m_arm (m2) free."""
    from robolearn.identification.robot import INERTIAL_PARAMETERS

    fixed = {f"{p}_{b}": 0.0 for b in ("carriage", "turntable", "arm") for p in INERTIAL_PARAMETERS[1:]}
    return fixed | {"m_turntable": 0.0}


def _cases(quick: bool) -> dict[str, dict]:
    return {
        "noise-free": {},
        "noisy": {"noise": STUDY_NOISE},
        "friction": {"viscous": 1.0, "coulomb": 0.5, "noise": Noise(u=0.2)},
    }


def _fmt(value: float, lo: float | None = None, hi: float | None = None) -> str:
    if lo is None or hi is None:  # a rank-deficient fit reports no interval
        return f"{value:.4f} [no interval]"
    return f"{value:.4f} [{lo:.3f}, {hi:.3f}]"


def _fit_all(train: TorqueDataset, test: TorqueDataset, quick: bool, seed: int) -> dict:
    """Every method on one train/test split: masses with intervals, held-out nMSE, timing."""
    from robolearn.spinbot.sheet import fit_sheet_model

    out: dict[str, dict] = {}
    t0 = time.perf_counter()
    sheet = fit_sheet_model(train)
    ci = sheet.confidence_intervals()
    pred = sheet.predict(test.X)
    out["sheet"] = {
        "m1": sheet.physical_["m1"], "m2": sheet.physical_["m2"], "g": sheet.physical_["g"],
        "ci95": {k: None if v is None else list(v) for k, v in ci.items()},
        "plausible": sheet.plausible_,
        "nmse_test": nmse(test.u, pred).tolist(), "seconds": time.perf_counter() - t0,
    }
    hybrid_size = SETTINGS.pick(quick)["hybrid"]
    estimators = {
        "ols": OLS("spinbot", seed=seed),
        "wls": WLS("spinbot", seed=seed),
        "physical": PhysicalLS("spinbot", seed=seed, solver="CLARABEL"),
        "hybrid": HybridGP("spinbot", seed=seed, **hybrid_size),
    }
    for name, est in estimators.items():
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", IdentifiabilityWarning)
            est.fit(train.X, train.u)
        seconds = time.perf_counter() - t0
        rbd = est.rbd_ if name == "hybrid" else est
        base = dict(zip(rbd.base_.names, rbd.base_parameters_.tolist(), strict=True))
        se = dict(zip(rbd.base_.names, rbd.std_errors_.tolist(), strict=True))
        entry = {
            "m1": base[M1], "m2": base[M2],
            "ci95": {"m1": [base[M1] - Z95 * se[M1], base[M1] + Z95 * se[M1]],
                     "m2": [base[M2] - Z95 * se[M2], base[M2] + Z95 * se[M2]]},
            "base_parameters": base, "std_errors": se,
            "plausible": bool(rbd.plausible_), "condition_number": rbd.condition_number_,
            "nmse_test": nmse(test.u, est.predict(test.X)).tolist(), "seconds": seconds,
        }
        out[name] = entry
    return out


def part(out_dir: Path, options: Options) -> Part:
    """The identification part of the report (see :func:`identify_all`)."""
    from robolearn import report as rp

    res = identify_all(out_dir, options.quick, options.course_data, seed=options.seed)
    blocks = [rp.paragraph(s) for s in res.pop("summary")]
    for tab in res.pop("tables"):
        blocks += rp.titled_table(tab.get("title", ""), tab["header"], tab["rows"])
    blocks += rp.figures(res.pop("figures"), base=out_dir)
    return Part(TITLE, blocks, res)


def identify_all(out_dir: Path, quick: bool = False, course_data: Path | str | None = None,
                 seed: int = 0) -> dict:
    """Identification on the course data (if given) and on simulated Spinbot data.

    Data sets: the course recording (first 70% to fit, last 30% held out) and
    simulated Spinbot data (true m1 = 0.5, m2 = 1.5, g = 9.81), noise-free, noisy and
    with viscous + Coulomb friction, each with a separate noise-free held-out
    trajectory. Methods: the sheet's three features, full-regressor OLS and WLS,
    the physically consistent SDP and the hybrid RBD + sparse GP. Plus the
    excitation study (random point-to-point vs optimised Fourier data) on the Spinbot.

    Returns
    -------
    dict
        ``figures`` (path, caption), ``tables`` (title, header, rows), ``summary``
        (sentences) and the numbers (``results`` per data set and method, ``study``).
        Simulated training sets use seeds ``seed + 1..3``, their held-out sets
        ``seed + 101..103``, the estimators and the excitation study ``seed``.
    """
    from robolearn.spinbot import load_dataset, simulate_spinbot

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    setting = SETTINGS.pick(quick)
    n = setting["samples"]
    sets: dict[str, tuple[TorqueDataset, TorqueDataset]] = {}
    if course_data is not None:
        ds = load_dataset(course_data)
        split = int(0.7 * ds.n_samples)
        sets["course data"] = (ds.subset(slice(0, split)), ds.subset(slice(split, None)))
    for i, (name, kwargs) in enumerate(_cases(quick).items()):
        train = simulate_spinbot(SimulationConfig(n, seed=seed + 1 + i, **kwargs))
        clean = {k: v for k, v in kwargs.items() if k != "noise"}
        test = simulate_spinbot(SimulationConfig(2000, seed=seed + 101 + i, **clean))
        sets[f"simulated, {name}"] = (train, test)
    results = {name: _fit_all(train, test, quick, seed) for name, (train, test) in sets.items()}
    course_fix = {}
    if course_data is not None:  # the sheet's point-mass structure on the whole recording
        full = load_dataset(course_data)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", IdentifiabilityWarning)
            ols = OLS("spinbot", fixed=sheet_structure()).fit(full.X, full.u)
            phys = PhysicalLS("spinbot", fixed=sheet_structure(), solver="CLARABEL").fit(full.X, full.u)
        course_fix = {
            "ols": {"m1": ols.base_parameter_dict()["m_carriage"],
                    "m2": ols.base_parameter_dict()["m_arm"], "plausible": bool(ols.plausible_),
                    "nmse": ols.nmse_.tolist(), "rss": ols.rss_},
            "physical": {"m1": phys.parameter_dict()["m_carriage"],
                         "m2": phys.parameter_dict()["m_arm"], "plausible": True,
                         "nmse": phys.nmse_.tolist(), "rss": phys.rss_},
        }

    mass_rows, nmse_rows = [], []
    for name, res in results.items():
        for method in METHODS:
            r = res[method]
            g = (_fmt(r["g"], *(r["ci95"]["g"] or ())) if method == "sheet"
                 else f"{spinbot.G} (from the MJCF)")
            mass_rows.append([name, method, _fmt(r["m1"], *(r["ci95"]["m1"] or ())),
                              _fmt(r["m2"], *(r["ci95"]["m2"] or ())), g, "yes" if r["plausible"] else "no"])
        nmse_rows.append([name, sets[name][0].n_samples]
                         + [float(np.mean(res[m]["nmse_test"])) for m in METHODS])

    counts = setting["study_counts"]
    study = sample_size_study("spinbot", counts, repeats=setting["study_repeats"],
                              seed=seed, n_test=1000, excitation_options=setting["excitation"])
    paths = plot_study(study, out_dir, "excitation_study_spinbot")
    study_table = study.table()

    summary = []
    if "course data" in results:
        c = results["course data"]
        summary.append(
            f"Course data ({sets['course data'][0].n_samples} fitting samples): the sheet's features "
            f"give m1 = {c['sheet']['m1']:.3f} kg (plausible: {c['sheet']['plausible']}); the full "
            f"regressor gives m1 = {c['ols']['m1']:.3f}, m2 = {c['ols']['m2']:.3f} kg (OLS) and "
            f"m1 = {c['physical']['m1']:.3f}, m2 = {c['physical']['m2']:.3f} kg (physically "
            f"consistent); held-out nMSE (mean over joints) sheet {np.mean(c['sheet']['nmse_test']):.3g}, "
            f"OLS {np.mean(c['ols']['nmse_test']):.3g}, physical {np.mean(c['physical']['nmse_test']):.3g}, "
            f"hybrid {np.mean(c['hybrid']['nmse_test']):.3g}.")
        o, p = course_fix["ols"], course_fix["physical"]
        summary.append(
            f"Course data, the sheet's point-mass structure (g = {spinbot.G} fixed, all {full.n_samples} "
            f"samples): OLS m1 = {o['m1']:.3f}, m2 = {o['m2']:.3f} kg (implausible); the physically "
            f"consistent SDP (CLARABEL) m1 = {p['m1']:.3f}, m2 = {p['m2']:.3f} kg, at the cost of "
            f"a {100 * (p['rss'] / o['rss'] - 1):.1f}% larger residual sum of squares "
            f"(training nMSE per joint {', '.join(f'{v:.3g}' for v in o['nmse'])} -> "
            f"{', '.join(f'{v:.3g}' for v in p['nmse'])}).")
    f = results["simulated, friction"]
    summary.append(
        "With friction in the simulation (viscous 1.0, Coulomb 0.5, not in the rigid-body model), "
        f"held-out nMSE: OLS {np.mean(f['ols']['nmse_test']):.3g}, WLS {np.mean(f['wls']['nmse_test']):.3g}, "
        f"physical {np.mean(f['physical']['nmse_test']):.3g}, hybrid RBD + sparse GP "
        f"{np.mean(f['hybrid']['nmse_test']):.3g}.")
    nz = results["simulated, noisy"]
    summary.append(
        f"Noisy simulated data ({n} samples): OLS m1 = {nz['ols']['m1']:.4f}, m2 = {nz['ols']['m2']:.4f} kg "
        f"(truth {spinbot.M1}, {spinbot.M2}); WLS m1 = {nz['wls']['m1']:.4f}, m2 = {nz['wls']['m2']:.4f} kg.")
    med = study.to_dict()["param_error_median"]
    repeats = int(np.asarray(study.param_error["random"]).shape[0])
    summary.append(
        f"Optimised Fourier excitation: its design condition number (of the base regressor on "
        f"the reference trajectory) is {study.excitation.condition_number:.3g}; on the tracked, "
        f"noisy samples the study fits it is {float(np.median(study.condition['excitation'][:, -1])):.3g} "
        f"at N = {counts[-1]} (the table's last row, median of {repeats} repeats), against "
        f"{float(np.median(study.condition['random'][:, -1])):.3g} for random point-to-point data. "
        f"Relative parameter error {med['excitation'][0]:.2g} vs {med['random'][0]:.2g} at "
        f"N = {counts[0]}, {med['excitation'][-1]:.2g} vs {med['random'][-1]:.2g} at N = {counts[-1]}.")
    return {
        "figures": [{"path": str(paths[0]),
                     "caption": "Spinbot: relative base-parameter error and held-out nMSE against "
                                "the number of samples, random point-to-point data vs optimised "
                                "Fourier excitation, with measurement noise (OLS)."}],
        "tables": [
            {"title": "Recovered masses (kg) and g (m/s^2) with 95% intervals",
             "header": ["data", "method", "m1", "m2", "g", "plausible"], "rows": mass_rows},
            {"title": "Held-out nMSE (mean over joints)",
             "header": ["data", "N train", *METHODS], "rows": nmse_rows},
            study_table,
        ],
        "summary": summary,
        "results": results,
        "course_sheet_structure": course_fix,
        "study": study.to_dict() | {"repeats": repeats},
        "samples": n,
    }


def parts(options: Options) -> list[PartSpec]:
    """This strand's report part, its place and its gallery figure."""
    return [PartSpec("identification", part, order=20, gallery=(
        ("excitation_study_spinbot.png", "Identification: random data vs optimised Fourier excitation"),))]
