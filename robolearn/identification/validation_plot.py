"""The validation figure: measured against predicted joint torque on the validation samples,
for the fit and for the model file's own parameters, with the physical estimate's parameter
table and its plausibility column (``robolearn identify --validate ... --plot DIR``)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from robolearn.errors import ParameterError
from robolearn.identification.metrics import nmse

__all__ = ["validation_figure"]


def validation_figure(u: np.ndarray, fit: np.ndarray, baseline: np.ndarray, joint_names: Sequence[str],
                      joint_types: Sequence[str], *, rate: float | None = None,
                      physical: Mapping | None = None, title: str = "validation", max_columns: int = 3):
    """One panel per joint: measured, fitted and the file's torques over time, each panel's
    title giving both nMSE; with ``physical`` (``summary["physical"]``) a last panel tables each
    link's mass, the file's, and the verdict of the stated rule."""
    from matplotlib.figure import Figure

    u, fit, baseline = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (u, fit, baseline))
    if not (u.shape == fit.shape == baseline.shape) or u.shape[1] != len(joint_names):
        raise ParameterError("fit", f"shapes differ: u {u.shape}, fit {fit.shape}, baseline "
                             f"{baseline.shape}, {len(joint_names)} joints")
    n = u.shape[1]
    panels = n + (physical is not None)
    cols = max(1, min(max_columns, panels))
    rows = -(-panels // cols)
    fig = Figure(figsize=(4.4 * cols, 2.7 * rows + 0.7), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False)
    t = np.arange(u.shape[0]) / rate if rate else np.arange(u.shape[0])
    e_fit, e_file = nmse(u, fit), nmse(u, baseline)
    for j in range(rows * cols):
        ax = axes[j // cols, j % cols]
        if j >= n:
            ax.set_axis_off()
            continue
        ax.plot(t, u[:, j], color="0.15", lw=1.3, label="measured")
        ax.plot(t, fit[:, j], color="tab:blue", lw=1.0, label="fit")
        ax.plot(t, baseline[:, j], color="tab:orange", lw=1.0, ls="--", label="model file")
        ax.set_title(f"{joint_names[j]}: nMSE fit {e_fit[j]:.3g}, file {e_file[j]:.3g}", fontsize=9)
        ax.set_ylabel("force [N]" if joint_types[j] == "slide" else "torque [N m]")
        ax.set_xlabel("time [s]" if rate else "sample")
        ax.grid(alpha=0.3)
        if j == 0:
            ax.legend(fontsize=7, loc="best")
    if physical is not None:
        ax = axes[n // cols, n % cols]
        ax.set_axis_off()
        cells = [[r["link"], f"{r['mass']:.3g}", f"{r['file_mass']:.3g}", "yes" if r["plausible"] else "no"]
                 for r in physical["links"]]
        cells.append(["total", f"{physical['total_mass']:.3g}", f"{physical['file_total_mass']:.3g}",
                      "yes" if physical["total_mass_ok"] else "no"])
        table = ax.table(cellText=cells, colLabels=["link", "mass [kg]", "file [kg]", "plausible"],
                         loc="center", cellLoc="left")
        table.auto_set_font_size(False)
        table.set_fontsize(7)
        table.auto_set_column_width(col=list(range(4)))
        ax.set_title(f"physical estimate (distance to the file {physical['distance_to_file']:.3g})",
                     fontsize=9)
    fig.suptitle(f"{title}: mean nMSE fit {np.mean(e_fit):.3g}, model file {np.mean(e_file):.3g}")
    return fig
