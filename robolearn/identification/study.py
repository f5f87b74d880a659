"""Parameter error and held-out nMSE against the number of samples: random vs optimised data.

For each sample count ``N`` and repeat, two noisy training sets of ``N`` samples at
the same rate are recorded in MuJoCo with the same PD + gravity-compensation rig
and the same noise:

- **random**: random minimum-jerk point-to-point movements
  (:func:`robolearn.simulate.simulate`, a fresh seed per repeat);
- **excitation**: tracking the optimised Fourier trajectory
  (:func:`robolearn.identification.excitation.track`, same trajectory, fresh noise).

An estimator (default OLS) is fitted to each. Reported per ``N``: the relative
base-parameter error ``|theta_hat - theta| / |theta|`` (true ``theta`` from the
MJCF) and the nMSE (mean over joints) on a held-out, noise-free random
point-to-point trajectory, as the median and quartiles over the repeats.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from robolearn.errors import ParameterError
from robolearn.identification.base import IdentifiabilityWarning
from robolearn.identification.excitation import ExcitationResult, optimize_excitation, track
from robolearn.identification.hybrid import RBD_ESTIMATORS
from robolearn.identification.metrics import nmse
from robolearn.identification.regressor import TorqueRegressor
from robolearn.progress import progress
from robolearn.simulate import Noise, SimulationConfig, simulate

__all__ = ["DESIGNS", "STUDY_NOISE", "StudyResult", "plot_study", "sample_size_study"]

DESIGNS = ("random", "excitation")
#: Default measurement noise of the study (std per channel group).
STUDY_NOISE = Noise(q=1e-4, dq=1e-3, ddq=0.05, u=0.2)


@dataclass
class StudyResult:
    """Outcome of :func:`sample_size_study`.

    ``param_error[design]`` and ``nmse[design]`` are arrays (repeats, len(sample_counts));
    ``condition[design]`` the condition number of each training set's base regressor.
    """

    model: str
    sample_counts: list[int]
    param_error: dict[str, np.ndarray]
    nmse: dict[str, np.ndarray]
    condition: dict[str, np.ndarray]
    excitation: ExcitationResult
    noise: Noise
    estimator: str
    rate: float
    extra: dict = field(default_factory=dict)

    def summary(self, design: str, what: str = "param_error") -> np.ndarray:
        """Array (len(sample_counts), 3): 25th, 50th and 75th percentile over repeats."""
        if not isinstance(what, str) or what not in ("param_error", "nmse", "condition"):
            raise ParameterError("what", f"must be 'param_error', 'nmse' or 'condition', got "
                                 f"{what!r}")
        table = getattr(self, what)
        if not isinstance(design, str) or design not in table:
            raise ParameterError("design", f"must be one of {sorted(table)}, got {design!r}")
        data = table[design]
        return np.percentile(data, [25, 50, 75], axis=0).T

    def table(self) -> dict:
        """``{"title", "header", "rows"}`` with medians over the repeats."""
        header = ["N", "seconds"]
        for label in ("param. error", "held-out nMSE", "cond"):
            header += [f"{label} ({d})" for d in DESIGNS]
        rows = []
        for i, N in enumerate(self.sample_counts):
            row = [N, N / self.rate]
            for what in ("param_error", "nmse", "condition"):
                row += [float(np.median(getattr(self, what)[d][:, i])) for d in DESIGNS]
            rows.append(row)
        repeats = next(iter(self.param_error.values())).shape[0]
        title = (f"{self.model}: {self.estimator.upper()} from random point-to-point data vs "
                 f"optimised excitation (median of {repeats} repeats; noise std q {self.noise.q}, "
                 f"dq {self.noise.dq}, ddq {self.noise.ddq}, u {self.noise.u})")
        return {"title": title, "header": header, "rows": rows}

    def to_dict(self) -> dict:
        return {
            "model": self.model, "sample_counts": self.sample_counts, "estimator": self.estimator,
            "rate": self.rate, "noise": vars(self.noise),
            "param_error_median": {d: np.median(v, axis=0).tolist() for d, v in self.param_error.items()},
            "nmse_median": {d: np.median(v, axis=0).tolist() for d, v in self.nmse.items()},
            "condition_median": {d: np.median(v, axis=0).tolist() for d, v in self.condition.items()},
            "excitation": self.excitation.to_dict(),
        } | self.extra


def sample_size_study(
    model="spinbot",
    sample_counts: Sequence[int] = (250, 500, 1000, 2000, 5000),
    *,
    repeats: int = 5,
    noise: Noise = STUDY_NOISE,
    estimator: str = "ols",
    rate: float = 500.0,
    n_test: int = 2000,
    seed: int = 0,
    excitation: ExcitationResult | None = None,
    excitation_options: dict | None = None,
) -> StudyResult:
    """Run the comparison (see the module docstring).

    Parameters
    ----------
    model
        ``"spinbot"``, ``"pend2d"`` or an MJCF path / spec.
    sample_counts
        Training-set sizes ``N`` (samples at ``rate``).
    repeats
        Independent training sets per design and ``N``.
    noise
        Measurement noise on the training data (the test data are noise-free).
    estimator
        ``"ols"``, ``"wls"`` or ``"physical"``.
    n_test
        Samples of the held-out random trajectory.
    seed
        Base seed (training sets, noise, test set, excitation starts).
    excitation
        A precomputed :func:`~robolearn.identification.excitation.optimize_excitation`
        result; by default one is computed with ``excitation_options``.
    """
    counts = [int(c) for c in sample_counts]
    if not counts or min(counts) < 2:
        raise ParameterError("sample_counts", f"need sample counts >= 2, got {list(sample_counts)}")
    if isinstance(repeats, bool) or int(repeats) < 1:
        raise ParameterError("repeats", f"must be >= 1, got {repeats!r}")
    if estimator not in RBD_ESTIMATORS:
        raise ParameterError("estimator", f"unknown {estimator!r} (choose ols, wls, physical)")
    reg = TorqueRegressor(model)
    if excitation is None:
        excitation = optimize_excitation(reg, seed=seed, **(excitation_options or {}))
    test = simulate(model, SimulationConfig(int(n_test), rate=rate, seed=seed + 10_000))
    # the study reads errors, not verdicts: skip the plausibility SDP of every fit
    est0 = RBD_ESTIMATORS[estimator](model, check_plausibility=False).fit(test.X, test.u)
    truth = est0.base_.project(reg.true_parameters())
    shape = (int(repeats), len(counts))
    err = {d: np.empty(shape) for d in DESIGNS}
    score = {d: np.empty(shape) for d in DESIGNS}
    cond = {d: np.empty(shape) for d in DESIGNS}
    n_max = max(counts)
    for r in progress(range(int(repeats)), desc="excitation study repeats"):
        sets = {
            "random": simulate(model, SimulationConfig(n_max, rate=rate, seed=seed + 1 + r, noise=noise)),
            "excitation": track(model, excitation.trajectory, n_max, rate=rate,
                                seed=seed + 1000 + r, noise=noise),
        }
        for d, ds in sets.items():
            for i, N in enumerate(counts):
                part = ds.subset(slice(0, N))
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", IdentifiabilityWarning)
                    est = RBD_ESTIMATORS[estimator](model, check_plausibility=False).fit(part.X, part.u)
                theta = np.nan_to_num(est.base_parameters_, nan=0.0)
                err[d][r, i] = np.linalg.norm(theta - truth) / np.linalg.norm(truth)
                score[d][r, i] = float(np.mean(nmse(test.u, est.predict(test.X))))
                cond[d][r, i] = est.condition_number_
    name = model if isinstance(model, str) else getattr(model, "name", "model")
    return StudyResult(str(name), counts, err, score, cond, excitation, noise, estimator, rate)


def plot_study(result: StudyResult, out: Path, stem: str = "identification_study") -> list[Path]:
    """Parameter error and held-out nMSE vs N (median and quartiles); PNG + PDF paths."""
    import matplotlib.ticker

    from robolearn.figures import new_figure, save_figure

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    fig = new_figure((10, 4), constrained_layout=True)
    axes = fig.subplots(1, 2)
    N = np.asarray(result.sample_counts)
    styles = {"random": ("tab:orange", "s", "random point-to-point"),
              "excitation": ("tab:blue", "o", "optimised Fourier excitation")}
    for ax, what, ylabel in ((axes[0], "param_error", "relative base-parameter error"),
                             (axes[1], "nmse", "held-out nMSE (mean over joints)")):
        for d in DESIGNS:
            color, marker, label = styles[d]
            q25, q50, q75 = result.summary(d, what).T
            ax.plot(N, q50, marker=marker, color=color, label=label)
            ax.fill_between(N, q25, q75, color=color, alpha=0.2)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xticks(N, [str(int(v)) for v in N])
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel(f"training samples N (at {result.rate:g} Hz)")
        ax.set_ylabel(ylabel)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    axes[0].set_title("|theta_hat - theta| / |theta|")
    axes[1].set_title("prediction on a held-out random trajectory")
    n = result.noise
    fig.suptitle(f"{result.model}: {result.estimator.upper()}, noise std q {n.q}, dq {n.dq}, "
                 f"ddq {n.ddq}, u {n.u} (median, quartiles shaded)")
    return save_figure(fig, out / stem)
