"""The model file as a prior of a physical estimate, and the bounds that make it plausible.

A real arm's short logs excite only some directions of its 70 inertial parameters; a
physically consistent fit alone then puts masses anywhere that fits (a 0.02 kg link
against 4.97 kg in the file). :class:`FilePrior` pulls every inertial parameter toward the
``--model`` file's value, in units that make the pull comparable across parameters (a link's
mass for its mass, mass x 0.1 m for its first moments, mass x (0.1 m)^2 for its inertia
entries), and bounds the estimate:

- each link's mass within a factor :data:`MASS_FACTOR` of the file's;
- the total mass of the moving links within :data:`TOTAL_MASS_MARGIN` of the file's;
- each link's centre of mass inside the link's box: the axis-aligned box (in the link's
  frame) around its joint, its children's joints and the file's centre of mass, padded by
  :data:`BOX_PADDING` (the stripped model files carry no geometry, the joints bound a link).

:meth:`FilePrior.plausibility` states this rule and checks it link by link. The weight of
the pull is chosen by validation (:class:`~robolearn.identification.physical.PhysicalLS`
with ``regularization="validate"``): where the data say nothing the estimate stays at the
file, where they speak it follows them.
"""

from __future__ import annotations

import numpy as np

__all__ = ["BOX_PADDING", "LENGTH", "MASS_FACTOR", "TOTAL_MASS_MARGIN", "FilePrior"]

#: A link's mass stays within this factor of the file's (both ways).
MASS_FACTOR = 3.0
#: The moving links' total mass stays within this fraction of the file's.
TOTAL_MASS_MARGIN = 0.25
#: Padding (m) of the box a link's centre of mass must stay in.
BOX_PADDING = 0.05
#: Length scale (m) that makes first moments and inertias comparable with masses in the prior.
LENGTH = 0.1


class FilePrior:
    """The model file's inertial parameters as a prior, with the bounds of the module docstring.

    Parameters
    ----------
    regressor
        The :class:`~robolearn.identification.regressor.TorqueRegressor` of the fit; its
        ``true_parameters()`` are the file's values (friction, armature and offsets: no pull).
    """

    def __init__(self, regressor) -> None:
        self.regressor = regressor
        robot = regressor.robot
        self.n_links = robot.n_joints
        self.links = list(robot.link_names)
        self.values = regressor.true_parameters()
        pi = self.values[: 10 * self.n_links].reshape(self.n_links, 10)
        self.masses = pi[:, 0].copy()
        if np.any(self.masses <= 0):
            bad = [link for link, m in zip(self.links, self.masses, strict=True) if m <= 0]
            raise ValueError(f"the model file gives no positive mass to {', '.join(bad)}")
        self.total_mass = float(self.masses.sum())
        # per-parameter scale of the pull (inertial only; the rest gets no pull)
        unit = np.array([1.0, LENGTH, LENGTH, LENGTH, *[LENGTH**2] * 6])
        self.scale = np.full(regressor.n_parameters, np.inf)
        self.scale[: 10 * self.n_links] = (self.masses[:, None] * unit[None, :]).ravel()
        self.boxes = self._boxes(robot)

    def _boxes(self, robot) -> np.ndarray:
        """(n, 2, 3): each link's box (low, high corners) in its joint frame."""
        pm = robot.pin_model
        points = [[np.zeros(3), np.asarray(pm.inertias[j + 1].lever, float)] for j in range(self.n_links)]
        for j in range(1, pm.njoints):
            parent = int(pm.parents[j])
            if parent > 0:
                points[parent - 1].append(np.asarray(pm.jointPlacements[j].translation, float))
        out = np.empty((self.n_links, 2, 3))
        for i, pts in enumerate(points):
            corners = np.asarray(pts)
            out[i, 0], out[i, 1] = corners.min(axis=0) - BOX_PADDING, corners.max(axis=0) + BOX_PADDING
        return out

    @property
    def rule(self) -> str:
        """The plausibility rule, in words."""
        return (f"plausible: every link's pseudo-inertia positive semidefinite (a realisable mass "
                f"distribution), its mass within a factor {MASS_FACTOR:g} of the model file's, the "
                f"total mass of the moving links within {100 * TOTAL_MASS_MARGIN:g}% of the file's "
                f"({self.total_mass:.4g} kg), and its centre of mass inside the link's box (around its "
                f"joint, its children's joints and the file's centre of mass, padded by "
                f"{100 * BOX_PADDING:g} cm)")

    def distance(self, pi: np.ndarray) -> float:
        """Root-mean-square scaled difference of the inertial parameters from the file's."""
        k = 10 * self.n_links
        return float(np.sqrt(np.mean(((pi[:k] - self.values[:k]) / self.scale[:k]) ** 2)))

    def penalty(self, pi):
        """cvxpy expression: the mean squared scaled difference from the file (inertial part)."""
        import cvxpy as cp

        k = 10 * self.n_links
        return cp.sum_squares(cp.multiply(1.0 / self.scale[:k], pi[:k] - self.values[:k])) / k

    def constraints(self, Js) -> list:
        """cvxpy constraints on the pseudo-inertia variables ``Js`` (one 4 x 4 per link, mass
        ``J[3, 3]``, first moment ``J[:3, 3]``): the mass, total-mass and centre-of-mass bounds."""
        import cvxpy as cp

        m = cp.hstack([J[3, 3] for J in Js])
        h = cp.vstack([J[:3, 3] for J in Js])  # (n, 3)
        total = cp.sum(m)
        mm = cp.vstack([m, m, m]).T  # (n, 3): each link's mass beside its three moments
        return [m >= self.masses / MASS_FACTOR, m <= self.masses * MASS_FACTOR,
                total >= (1 - TOTAL_MASS_MARGIN) * self.total_mass,
                total <= (1 + TOTAL_MASS_MARGIN) * self.total_mass,
                # m lo <= m c <= m hi: linear in (m, h)
                h >= cp.multiply(self.boxes[:, 0, :], mm), h <= cp.multiply(self.boxes[:, 1, :], mm)]

    def plausibility(self, pi: np.ndarray, *, rtol: float = 1e-6) -> dict:
        """The rule checked on the standard parameters ``pi``: per link, total mass, verdict."""
        from robolearn.identification.plausibility import violations

        psd = violations(self.regressor, pi)
        links, ok = [], True
        for i, link in enumerate(self.links):
            m = float(pi[10 * i])
            com = (np.asarray(pi[10 * i + 1:10 * i + 4], float) / m).tolist() if m > 0 else [np.nan] * 3
            lo, hi = self.boxes[i]
            tol = rtol * max(1.0, float(np.abs(self.boxes[i]).max()))
            mass_ok = bool(self.masses[i] / MASS_FACTOR * (1 - rtol) <= m
                           <= self.masses[i] * MASS_FACTOR * (1 + rtol))
            c = np.asarray(com)
            com_ok = bool(m > 0 and np.all(c >= lo - tol) and np.all(c <= hi + tol))
            psd_ok = not any(v.startswith(f"body {link}:") for v in psd)
            good = mass_ok and com_ok and psd_ok
            ok &= good
            links.append({"link": link, "mass": m, "file_mass": float(self.masses[i]), "com": com,
                          "mass_ok": mass_ok, "com_ok": com_ok, "psd_ok": psd_ok, "plausible": good})
        total = float(sum(pi[10 * i] for i in range(self.n_links)))
        total_ok = abs(total - self.total_mass) <= TOTAL_MASS_MARGIN * self.total_mass * (1 + rtol)
        return {"rule": self.rule, "plausible": bool(ok and total_ok and not psd), "total_mass": total,
                "file_total_mass": self.total_mass, "total_mass_ok": bool(total_ok),
                "distance_to_file": self.distance(pi), "violations": psd, "links": links}

