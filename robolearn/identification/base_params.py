"""Numerical base parameters: the identifiable combinations of the standard parameters.

A regressor ``W`` stacked from many random states has the column space of the
model's regressor. A QR factorisation picks ``r = rank W`` independent columns
(``P1``); every other column is a combination of them,
``W P2 = W P1 beta`` with ``beta = R1^-1 R2``. Hence

    W pi = W P1 (pi_1 + beta pi_2) = W_b pi_b,     pi_b = K pi,  K = P1^T + beta P2^T

(Gautier 1991). The default column order is the standard one (base to tip,
Pinocchio's order within a body): a column is kept when its residual after
projection onto all earlier columns (``|R_jj|`` of the unpivoted QR) is above
the tolerance, so each base parameter is led by the most proximal parameter
of its group - ``m_carriage + m_turntable``, ``Iyy_link1 + m_link2`` - as in
the hand-derived tables. ``pivoting=True`` uses column-pivoted QR instead
(largest residual first). Each base parameter is named after its combination, e.g.
``m_carriage + m_turntable`` or ``Iyy_link1 + m_link2``. Standard parameters
whose column is identically zero do not act on the joint forces at all and are
listed as ``unidentifiable``; the others enter only through their combination.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from robolearn import validate
from robolearn.errors import ParameterError
from robolearn.identification.regressor import TorqueRegressor, random_states

__all__ = ["BaseParameters", "base_parameters", "base_parameters_from_matrix"]


@dataclass(frozen=True)
class BaseParameters:
    """The base-parameter reduction of a parameter vector.

    Attributes
    ----------
    standard_names : tuple of str
        Names of the ``p`` standard parameters.
    independent : ndarray of int, shape (r,)
        Indices of the standard parameters kept as the leading term of each base parameter;
        the base regressor is ``Y[..., independent]``.
    projection : ndarray, shape (r, p)
        ``K`` with ``pi_b = K pi``.
    names : tuple of str
        Readable combination of each base parameter.
    unidentifiable : tuple of str
        Standard parameters that never affect the joint forces (zero column).
    dependent : tuple of str
        Standard parameters that act only inside a combination with others.
    """

    standard_names: tuple[str, ...]
    independent: np.ndarray
    projection: np.ndarray
    names: tuple[str, ...]
    unidentifiable: tuple[str, ...]
    dependent: tuple[str, ...]

    @property
    def n_base(self) -> int:
        return len(self.names)

    @property
    def n_standard(self) -> int:
        return len(self.standard_names)

    def project(self, pi: np.ndarray) -> np.ndarray:
        """Base parameters ``K pi`` of a standard parameter vector (or of its columns)."""
        pi = validate.array("pi", pi, ndim=(1, 2), finite=False)
        if pi.shape[0] != self.n_standard:
            raise ParameterError("pi", f"must have {self.n_standard} rows (one per standard "
                                 f"parameter), got shape {pi.shape}")
        return self.projection @ pi

    def columns(self, Y: np.ndarray) -> np.ndarray:
        """The base regressor: the independent columns of a full regressor (last axis)."""
        Y = validate.array("Y", Y, shape=(..., self.n_standard), finite=False)
        return Y[..., self.independent]


def _term(coef: float, name: str, first: bool) -> str:
    c = float(f"{coef:.6g}")
    sign = "-" if c < 0 else "+"
    mag = abs(c)
    body = name if np.isclose(mag, 1.0, rtol=1e-9, atol=0) else f"{mag:g} {name}"
    if first:
        return body if sign == "+" else f"-{body}"
    return f" {sign} {body}"


def base_parameters_from_matrix(
    W: np.ndarray,
    names: list[str] | tuple[str, ...],
    *,
    rtol: float = 1e-8,
    pivoting: bool = False,
) -> BaseParameters:
    """Base parameters of a stacked regressor ``W`` (rows x p) with parameter ``names``.

    ``rtol`` is the rank tolerance relative to the largest column norm.
    Coefficients below ``1e-9`` (relative) in ``beta`` are round-off and dropped.
    """
    W = np.asarray(W, dtype=float)
    p = W.shape[1]
    if len(names) != p:
        raise ValueError(f"{p} columns but {len(names)} names")
    norms = np.linalg.norm(W, axis=0)
    scale = norms.max() if norms.size and norms.max() > 0 else 1.0
    zero = norms <= rtol * scale
    if pivoting:
        _, R, perm = scipy.linalg.qr(W, mode="economic", pivoting=True)
        diag = np.abs(np.diag(R))
        r = int(np.sum(diag > rtol * scale))
        ind = np.sort(perm[:r])
    else:
        R = np.linalg.qr(W, mode="r")
        ind = np.flatnonzero(np.abs(np.diag(R)) > rtol * scale)
    r = ind.size
    dep = np.setdiff1d(np.arange(p), ind)
    if r and dep.size:
        beta = np.linalg.lstsq(W[:, ind], W[:, dep], rcond=None)[0]
        beta[np.abs(beta) < 1e-9 * max(1.0, np.abs(beta).max())] = 0.0
    else:
        beta = np.zeros((r, dep.size))
    K = np.zeros((r, p))
    K[np.arange(r), ind] = 1.0
    K[:, dep] = beta
    labels = []
    for k in range(r):
        label = _term(1.0, names[ind[k]], True)
        for j in range(dep.size):
            if beta[k, j] != 0.0:
                label += _term(beta[k, j], names[dep[j]], False)
        labels.append(label)
    return BaseParameters(
        standard_names=tuple(names),
        independent=ind,
        projection=K,
        names=tuple(labels),
        unidentifiable=tuple(names[j] for j in range(p) if zero[j]),
        dependent=tuple(names[j] for j in dep if not zero[j]),
    )


def base_parameters(
    regressor: TorqueRegressor,
    *,
    n_samples: int | None = None,
    seed: int | np.random.Generator = 0,
    rtol: float = 1e-8,
    pivoting: bool = False,
) -> BaseParameters:
    """Base parameters of a model's regressor, from random in-range states.

    Parameters
    ----------
    regressor
        The :class:`~robolearn.identification.regressor.TorqueRegressor`.
    n_samples
        Random states to stack (default ``max(200, 20 p / n)``).
    seed
        Seed of the random states.
    rtol, pivoting
        See :func:`base_parameters_from_matrix`.
    """
    validate.instance("regressor", regressor, TorqueRegressor)
    p, n = regressor.n_parameters, regressor.n_joints
    if n_samples is None:
        n_samples = max(200, 20 * p // n)
    n_samples = validate.positive_int("n_samples", n_samples)
    q, dq, ddq = random_states(regressor.robot, n_samples, seed)
    W = regressor.stacked(q, dq, ddq)
    return base_parameters_from_matrix(W, regressor.names, rtol=rtol, pivoting=pivoting)
