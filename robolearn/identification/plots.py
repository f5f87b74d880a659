"""Measured versus predicted joint forces for any chain, as a :class:`matplotlib.figure.Figure`.

Library code builds the figure and never selects a backend; ``robolearn identify --plot DIR``
saves it as PNG and PDF (:func:`robolearn.figures.save_figure`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from robolearn import validate
from robolearn.errors import ArgumentTypeError, ParameterError

__all__ = ["torque_figure"]


def torque_figure(
    u: np.ndarray,
    u_hat: np.ndarray,
    joint_names: Sequence[str],
    joint_types: Sequence[str],
    *,
    rate: float | None = None,
    title: str = "measured vs predicted joint forces",
    max_columns: int = 3,
):
    """One panel per joint (any number of joints): measured and predicted force over time.

    Parameters
    ----------
    u, u_hat
        Measured and predicted forces, shape (N, n).
    joint_names, joint_types
        Per joint; the unit follows the type (``"slide"``: N, ``"hinge"``: N m).
    rate
        Sample rate in Hz: the x axis is time in seconds (else the sample index).
    """
    from matplotlib.figure import Figure

    u = np.atleast_2d(validate.array("u", u, ndim=(1, 2), finite=False))
    u_hat = np.atleast_2d(validate.array("u_hat", u_hat, ndim=(1, 2), finite=False))
    for name, seq in (("joint_names", joint_names), ("joint_types", joint_types)):
        if isinstance(seq, str | bytes) or not isinstance(seq, Sequence):
            raise ArgumentTypeError(name, f"must be a sequence of strings, got {type(seq).__name__}")
    if rate is not None:
        rate = validate.positive("rate", rate)
    max_columns = validate.positive_int("max_columns", max_columns)
    if u.shape != u_hat.shape or u.shape[1] != len(joint_names) or len(joint_types) != len(joint_names):
        raise ParameterError("u_hat", f"shapes differ: u {u.shape}, u_hat {u_hat.shape}, "
                             f"{len(joint_names)} names, {len(joint_types)} types")
    n = u.shape[1]
    cols = max(1, min(max_columns, n))
    rows = -(-n // cols)
    fig = Figure(figsize=(4.2 * cols, 2.6 * rows + 0.6), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False)
    t = np.arange(u.shape[0]) / rate if rate else np.arange(u.shape[0])
    for j in range(rows * cols):
        ax = axes[j // cols, j % cols]
        if j >= n:
            ax.set_axis_off()
            continue
        label = "force [N]" if joint_types[j] == "slide" else "torque [N m]"
        ax.plot(t, u[:, j], color="0.2", lw=1.2, label="measured")
        ax.plot(t, u_hat[:, j], color="tab:orange", lw=1.0, ls="--", label="predicted")
        ax.set_title(joint_names[j], fontsize=10)
        ax.set_ylabel(label)
        ax.set_xlabel("time [s]" if rate else "sample")
        ax.grid(alpha=0.3)
        if j == 0:
            ax.legend(fontsize=8, loc="best")
    fig.suptitle(title)
    return fig
